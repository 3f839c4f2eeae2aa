"""Before a run: the reference over the whole run stays in the anchors' box and, at each pose's
own orientation, in the wrench-feasible workspace (tensions in [0, umax] hold it at rest)."""

from __future__ import annotations

import mujoco
import numpy as np

from cablesim.errors import SettingsError
from cablesim.robots.cable.dynamics import CableRobotParameters, structure_matrix_batch
from cablesim.robots.cable.reference import make_reference
from cablesim.robots.cable.wrench_zonotope import margins
from cablesim.rotations import rotation_from_euler

SAMPLES_PER_S = 100


def sample_times(duration: float) -> np.ndarray:
    """Every 10 ms over [0, duration], both ends included."""
    return np.linspace(0.0, duration, max(2, int(round(duration * SAMPLES_PER_S)) + 1))


def structure_batch(params: CableRobotParameters, rot: np.ndarray):
    """points (n, 3) -> structure matrices (n, 6, m) at the fixed rotation ``rot``."""
    return lambda points: structure_matrix_batch(params, points, rot)


def frame_box(params: CableRobotParameters) -> tuple[np.ndarray, np.ndarray]:
    """The frame's box: x and y over the anchors' footprint, z from the floor to the anchors."""
    a = params.anchors
    return np.array([a[:, 0].min(), a[:, 1].min(), 0.0]), np.array(
        [a[:, 0].max(), a[:, 1].max(), a[:, 2].max()]
    )


def static_margins(params: CableRobotParameters, poses: np.ndarray, wrench: np.ndarray) -> np.ndarray:
    """Per pose, how far bounded tensions are from holding it (N; < 0: infeasible): the exact
    margin of :func:`cablesim.robots.cable.wrench_zonotope.margins` (m = 6: the static tensions'
    smallest distance to their bounds)."""
    jac = structure_matrix_batch(params, poses[:, :3], rotation_from_euler(poses[:, 3:]))
    return margins(jac, np.broadcast_to(wrench, (len(poses), 6)), params.tension_min, params.tension_max)


def _point(p: np.ndarray) -> str:
    return f"({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m"


def check_reference(model: mujoco.MjModel, task, duration: float) -> str | None:
    """Refuse (SettingsError, one line naming the time and the point) a reference that leaves
    the anchors' box before ``duration``, or the wrench-feasible workspace with
    ``task.workspace_check="refuse"``; with ``"warn"`` the latter is returned as a warning line
    instead, and ``"off"`` skips it (the box is always checked)."""
    params = CableRobotParameters.from_model(model)
    t = sample_times(duration)
    poses, _, _ = make_reference(task, model).sample(t)
    low, high = frame_box(params)
    out_of_box = np.any((poses[:, :3] < low) | (poses[:, :3] > high), axis=1)
    if out_of_box.any():
        i = int(np.argmax(out_of_box))
        raise SettingsError(
            f"task.reference={task.reference!r} leaves the anchors' box at t = {t[i]:.2f} s, at "
            f"{_point(poses[i])} (box {_point(low)} to {_point(high)}); shorten --duration or "
            "change the reference"
        )
    if task.workspace_check == "off":
        return None
    weight = -np.concatenate([params.mass * params.gravity, np.zeros(3)])
    margin = static_margins(params, poses, weight)
    if not (margin < 0).any():
        return None
    i = int(np.argmax(margin < 0))
    line = (
        f"task.reference={task.reference!r} leaves the wrench-feasible workspace at t = {t[i]:.2f} s, "
        f"at {_point(poses[i])}: holding it needs tensions {-margin[i]:.1f} N outside their bounds "
        "(task.workspace_check=warn runs it anyway)"
    )
    if task.workspace_check == "refuse":
        raise SettingsError(line)
    return line
