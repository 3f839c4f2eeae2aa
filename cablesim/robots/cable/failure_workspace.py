"""The post-failure workspace (``cablesim workspace --failed-cable I``): the positions where
the five intact cables hold the platform at rest at some orientation with tilt <= ``max_tilt``
and every tension in [0, umax] (cablesim/robots/cable/five_cable_statics.py), on a grid over the
frame's box; the margin of a cell is the best tension margin min_i min(u_i, umax_i - u_i) over
its resting orientations."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from cablesim.errors import SettingsError
from cablesim.robots.cable.dynamics import N_CABLES, CableRobotDynamics
from cablesim.robots.cable.five_cable_statics import rest_margins, tilt_grid
from cablesim.robots.cable.reference import make_reference
from cablesim.robots.cable.reference_check import frame_box, sample_times
from cablesim.robots.cable.wrench_workspace import Workspace, cell_axes

TILT_STEP_DEG = 5.0  # the (roll, pitch) grid of the resting orientations searched
YAW_SAMPLES = 72  # the yaw scan (5 deg)
MAX_RESOLUTION = 60


def check_failed_cable(cable) -> int:
    if isinstance(cable, bool) or not isinstance(cable, int) or not 1 <= cable <= N_CABLES:
        raise SettingsError(f"--failed-cable must be a cable 1..{N_CABLES}, got {cable!r}")
    return cable


def check_max_tilt(degrees) -> float:
    if not (isinstance(degrees, int | float) and math.isfinite(degrees) and 0 < degrees <= 60):
        raise SettingsError(f"--max-tilt must lie in (0, 60] deg, got {degrees!r}")
    return float(degrees)


def compute(model: mujoco.MjModel, cable: int, max_tilt_deg: float, resolution: int):
    """The grid (a :class:`Workspace`, tensions not kept) and its description."""
    cable, max_tilt_deg = check_failed_cable(cable), check_max_tilt(max_tilt_deg)
    if not 2 <= resolution <= MAX_RESOLUTION:
        raise SettingsError(f"--resolution with --failed-cable: 2..{MAX_RESOLUTION}, got {resolution}")
    dyn = CableRobotDynamics.from_model(model)
    low, high = frame_box(dyn.params)
    axes = cell_axes(low, high, resolution)
    points = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    margin = margins(dyn, points, cable, max_tilt_deg).reshape((resolution,) * 3)
    cell = float(np.prod((high - low) / resolution))
    ws = Workspace(axes, cell, np.full((*margin.shape, 0), np.nan), margin, np.isfinite(margin))
    meta = {"failed_cable": cable, "max_tilt_deg": max_tilt_deg, "low": low.tolist(), "high": high.tolist()}
    return ws, meta


def margins(dyn: CableRobotDynamics, points: np.ndarray, cable: int, max_tilt_deg: float) -> np.ndarray:
    failed = np.zeros(N_CABLES, bool)
    failed[cable - 1] = True
    pairs = tilt_grid(math.radians(max_tilt_deg), math.radians(min(TILT_STEP_DEG, max_tilt_deg)))
    return rest_margins(dyn, points, failed, pairs, dyn.params.tension_max, YAW_SAMPLES)


def reference_check(model: mujoco.MjModel, task, duration: float, cable: int, max_tilt_deg: float) -> dict:
    """The share of the reference's positions (100 per second) inside the post-failure workspace."""
    dyn = CableRobotDynamics.from_model(model)
    t = sample_times(duration)
    poses, _, _ = make_reference(task).sample(t)
    inside = np.isfinite(margins(dyn, poses[:, :3], cable, max_tilt_deg))
    return {"samples": int(t.size), "fraction_inside": float(inside.mean()), "inside": bool(inside.all())}
