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
from cablesim.robots.cable.dynamics import CableRobotDynamics, structure_matrix_batch
from cablesim.robots.cable.five_cable_statics import rest_margins, tilt_grid
from cablesim.robots.cable.reference import make_reference
from cablesim.robots.cable.reference_check import frame_box, sample_times
from cablesim.robots.cable.wrench_workspace import Workspace, cell_axes
from cablesim.robots.cable.wrench_zonotope import margins as zonotope_margins
from cablesim.rotations import rotation_from_euler

DOF = 6

TILT_STEP_DEG = 5.0  # the (roll, pitch) grid of the resting orientations searched
YAW_SAMPLES = 72  # the yaw scan (5 deg)
MAX_RESOLUTION = 60


def check_failed_cable(cable, n_cables: int) -> int:
    if isinstance(cable, bool) or not isinstance(cable, int) or not 1 <= cable <= n_cables:
        raise SettingsError(f"--failed-cable must be a cable 1..{n_cables}, got {cable!r}")
    return cable


def check_max_tilt(degrees) -> float:
    if not (isinstance(degrees, int | float) and math.isfinite(degrees) and 0 < degrees <= 60):
        raise SettingsError(f"--max-tilt must lie in (0, 60] deg, got {degrees!r}")
    return float(degrees)


def compute(model: mujoco.MjModel, cable: int, max_tilt_deg: float, resolution: int):
    """The grid (a :class:`Workspace`, tensions not kept) and its description."""
    dyn = CableRobotDynamics.from_model(model)
    cable, max_tilt_deg = check_failed_cable(cable, dyn.params.n_cables), check_max_tilt(max_tilt_deg)
    if not 2 <= resolution <= MAX_RESOLUTION:
        raise SettingsError(f"--resolution with --failed-cable: 2..{MAX_RESOLUTION}, got {resolution}")
    low, high = frame_box(dyn.params)
    axes = cell_axes(low, high, resolution)
    points = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    margin = margins(dyn, points, cable, max_tilt_deg).reshape((resolution,) * 3)
    cell = float(np.prod((high - low) / resolution))
    ws = Workspace(axes, cell, np.full((*margin.shape, 0), np.nan), margin, np.isfinite(margin))
    meta = {"failed_cable": cable, "max_tilt_deg": max_tilt_deg, "low": low.tolist(), "high": high.tolist()}
    return ws, meta


def margins(dyn: CableRobotDynamics, points: np.ndarray, cable: int, max_tilt_deg: float) -> np.ndarray:
    """Per point, the best margin of a resting orientation with tilt <= ``max_tilt_deg`` (-inf
    where there is none). Five cables left: the resting orientations of
    :mod:`cablesim.robots.cable.five_cable_statics`. Six or more: the cables left hold the
    platform in every direction, so each (roll, pitch) of the tilt grid at yaw 0 is tested
    exactly (:func:`cablesim.robots.cable.wrench_zonotope.margins`)."""
    pairs = tilt_grid(math.radians(max_tilt_deg), math.radians(min(TILT_STEP_DEG, max_tilt_deg)))
    if dyn.params.n_cables - 1 >= DOF:
        return _held_margins(dyn.without([cable - 1]).params, points, pairs)
    failed = np.zeros(dyn.params.n_cables, bool)
    failed[cable - 1] = True
    return rest_margins(dyn, points, failed, pairs, dyn.params.tension_max, YAW_SAMPLES)


def _held_margins(params, points: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    weight = np.concatenate([-params.mass * params.gravity, np.zeros(3)])
    best = np.full(len(points), -np.inf)
    for roll, pitch in pairs:
        rot = rotation_from_euler(np.array([roll, pitch, 0.0]))
        jac = structure_matrix_batch(params, points, rot)
        w = np.broadcast_to(weight, (len(points), 6))
        best = np.maximum(best, zonotope_margins(jac, w, params.tension_min, params.tension_max))
    return np.where(best >= 0, best, -np.inf)


def reference_check(model: mujoco.MjModel, task, duration: float, cable: int, max_tilt_deg: float) -> dict:
    """The share of the reference's positions (100 per second) inside the post-failure workspace."""
    dyn = CableRobotDynamics.from_model(model)
    t = sample_times(duration)
    poses, _, _ = make_reference(task, model).sample(t)
    inside = np.isfinite(margins(dyn, poses[:, :3], cable, max_tilt_deg))
    return {"samples": int(t.size), "fraction_inside": float(inside.mean()), "inside": bool(inside.all())}
