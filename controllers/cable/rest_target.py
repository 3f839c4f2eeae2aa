"""After a cable snaps on a redundant robot: where the cables left cannot hold the reference,
bring the platform to rest where they can (:class:`MoveToRest`), instead of tracking what they
cannot hold.

:func:`reference_held` asks whether the cables left hold the reference, statically at its own
poses, over the next :data:`LOOK_AHEAD_S` (the exact test of
:func:`cablesim.robots.cable.wrench_zonotope.margins`). Where they do not,
:func:`nearest_rest` finds the nearest level position that they hold with
:data:`REST_SHARE` of each cable's range to spare, searched on a grid around the platform (out
to :data:`SEARCH_M`, :data:`SEARCH_STEP_M` apart), and the platform moves there on a quintic
rest-to-rest path of :data:`MOVE_S_PER_M` per metre (at least :data:`MIN_MOVE_S`).
"""

from __future__ import annotations

import math

import numpy as np

from cablesim.robots.cable.dynamics import CableRobotParameters, structure_matrix_batch
from cablesim.robots.cable.wrench_zonotope import margins
from cablesim.rotations import rotation_from_euler

LOOK_AHEAD_S = 3.0
LOOK_AHEAD_SAMPLES = 61
REST_SHARE = 0.05
SEARCH_M, SEARCH_STEP_M = 1.5, 0.1
MOVE_S_PER_M, MIN_MOVE_S = 3.0, 1.0


def _weight(params: CableRobotParameters) -> np.ndarray:
    return np.concatenate([-params.mass * params.gravity, np.zeros(3)])


def held(params: CableRobotParameters, poses: np.ndarray, share: float = 0.0) -> np.ndarray:
    """Which poses (n, 6) the cables hold at rest, each tension ``share`` of its range inside."""
    kept = share * (params.tension_max - params.tension_min)
    jac = structure_matrix_batch(params, poses[:, :3], rotation_from_euler(poses[:, 3:]))
    w = np.broadcast_to(_weight(params), (len(poses), 6))
    return margins(jac, w, params.tension_min + kept, params.tension_max - kept) >= 0


def reference_held(params: CableRobotParameters, reference, t: float) -> bool:
    poses, _, _ = reference.sample(np.linspace(t, t + LOOK_AHEAD_S, LOOK_AHEAD_SAMPLES))
    return bool(held(params, poses).all())


def nearest_rest(params: CableRobotParameters, position: np.ndarray) -> np.ndarray | None:
    """The nearest level position held with :data:`REST_SHARE` to spare, or None."""
    axis = np.arange(-SEARCH_M, SEARCH_M + 1e-9, SEARCH_STEP_M)
    offsets = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)
    offsets = offsets[np.argsort(np.linalg.norm(offsets, axis=1), kind="stable")]
    points = position + offsets
    poses = np.hstack([points, np.zeros((len(points), 3))])
    ok = held(params, poses, REST_SHARE)
    return points[int(np.argmax(ok))] if ok.any() else None


class MoveToRest:
    """A reference from ``pose`` at ``t0`` to the level pose at ``target``, rest to rest, held there."""

    def __init__(self, pose: np.ndarray, target: np.ndarray, t0: float):
        self.start = np.asarray(pose, dtype=float).copy()
        self.end = np.concatenate([target, np.zeros(3)])
        self.t0 = float(t0)
        self.duration = max(MIN_MOVE_S, MOVE_S_PER_M * float(np.linalg.norm(target - self.start[:3])))
        self.t_start, self.t_end = self.t0, self.t0 + self.duration
        self.rest_time = self.t_end

    def sample(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        s = np.clip((t - self.t0) / self.duration, 0.0, 1.0)
        blend = s**3 * (10 - 15 * s + 6 * s**2)
        rate = 30 * s**2 * (1 - s) ** 2 / self.duration
        acc = 60 * s * (1 - s) * (1 - 2 * s) / self.duration**2
        d = self.end - self.start
        return self.start + blend[:, None] * d, rate[:, None] * d, acc[:, None] * d

    def pose_at(self, t: float) -> np.ndarray:
        return self.sample(t)[0][0]


def rest_reference(params: CableRobotParameters, obs) -> MoveToRest | None:
    """Where the cables left cannot hold ``obs``'s reference: the move to the nearest rest
    (None: they hold it, or no rest is found near; then the reference is tracked)."""
    if reference_held(params, obs.reference, obs.t):
        return None
    target = nearest_rest(params, obs.pose[:3])
    return None if target is None or not math.isfinite(target.sum()) else MoveToRest(obs.pose, target, obs.t)
