"""Exact distances between the robot's link capsules and the line's obstacles, in the robot's
plane (vectorized over poses).

Every capsule axis lies in the plane of the line (MuJoCo's x-z plane) and every obstacle is
symmetric about the line, so the closest points lie in that plane: a cylinder is the rectangle
[start, end] x [-radius, radius] about the line there, a sphere its disc. The distance of a
capsule (segment PQ, radius rc) is then the planar segment-to-rectangle (or -disc) distance less
rc: for two disjoint convex polygons it is attained at a vertex of one of them, so it is the
least of the segment's ends to the rectangle and the rectangle's corners to the segment; it is
negative (-rc) where the axis crosses the obstacle. Tested against MuJoCo's ``mj_geomDistance``.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from cablesim.robots.brachiation.obstacles import Obstacle


@dataclass(frozen=True)
class LinkCapsules:
    """The three link capsules, read from the compiled model's geoms: arm radii and the body's
    length and radius (the arms' lengths are the chains')."""

    l1: float
    l2: float
    arm_radius: float
    body_length: float
    body_radius: float

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> LinkCapsules:
        arm1, arm2, body = (model.geom(n) for n in ("arm_1", "arm_2", "body"))
        return cls(
            l1=2 * float(arm1.size[1]),
            l2=2 * float(arm2.size[1]),
            arm_radius=float(arm1.size[0]),
            body_length=2 * float(body.size[1]),
            body_radius=float(body.size[0]),
        )

    def segments(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Ends (n, 3, 2) and (n, 3, 2) of the fixed arm, the free arm and the body, relative to
        the fixed hand, and their radii (3,), for joint angles ``theta`` (n, 3) of eq. (1)."""
        theta = np.atleast_2d(theta)
        p1, p2, p3 = theta[:, 0], theta[:, 0] + theta[:, 1], theta[:, 0] + theta[:, 2]
        shoulder = self.l1 * np.stack([np.cos(p1), np.sin(p1)], axis=1)
        hand = shoulder + self.l2 * np.stack([np.cos(p2), np.sin(p2)], axis=1)
        foot = shoulder + self.body_length * np.stack([np.cos(p3), np.sin(p3)], axis=1)
        start = np.stack([np.zeros_like(shoulder), shoulder, shoulder], axis=1)
        end = np.stack([shoulder, hand, foot], axis=1)
        return start, end, np.array([self.arm_radius, self.arm_radius, self.body_radius])


def geom_segments(
    model: mujoco.MjModel, data: mujoco.MjData, geoms
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The capsules ``geoms`` as MuJoCo placed them: their axes' ends in the line's plane (x, z),
    each (k, 2), and their radii (k,), for the distance along the swing as flown."""
    geoms = np.asarray(geoms)
    axis = data.geom_xmat[geoms].reshape(-1, 3, 3)[:, :, 2] * model.geom_size[geoms, 1][:, None]
    centre = data.geom_xpos[geoms]
    start, end = centre - axis, centre + axis
    return start[:, [0, 2]], end[:, [0, 2]], model.geom_size[geoms, 0].copy()


def _point_segment(c: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """|c - segment pq| for broadcastable (..., 2) arrays."""
    d = q - p
    t = np.clip(np.sum((c - p) * d, axis=-1) / np.maximum(np.sum(d * d, axis=-1), 1e-300), 0.0, 1.0)
    return np.linalg.norm(c - (p + t[..., None] * d), axis=-1)


def _point_box(c: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.maximum(np.maximum(lo - c, c - hi), 0.0), axis=-1)


def _segment_crosses_box(p: np.ndarray, q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Liang-Barsky: does segment pq meet the box [lo, hi]?"""
    d = q - p
    t0, t1 = np.zeros(p.shape[:-1]), np.ones(p.shape[:-1])
    for axis in range(2):
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = (lo[..., axis] - p[..., axis]) / d[..., axis]
            tb = (hi[..., axis] - p[..., axis]) / d[..., axis]
        flat = d[..., axis] == 0
        inside = (p[..., axis] >= lo[..., axis]) & (p[..., axis] <= hi[..., axis])
        near, far = np.minimum(ta, tb), np.maximum(ta, tb)
        t0 = np.where(flat, np.where(inside, t0, 2.0), np.maximum(t0, near))
        t1 = np.where(flat, np.where(inside, t1, -1.0), np.minimum(t1, far))
    return t0 <= t1


def segment_obstacle_distance(p: np.ndarray, q: np.ndarray, obstacle: Obstacle, line_y: float) -> np.ndarray:
    """Planar distance of segments pq (..., 2) to ``obstacle`` about the line at height
    ``line_y`` (x along the line in the same frame); 0 where they meet."""
    if obstacle.shape == "sphere":
        centre = np.array([obstacle.centre, line_y])
        return np.maximum(_point_segment(centre, p, q) - obstacle.radius, 0.0)
    lo = np.array([obstacle.start, line_y - obstacle.radius])
    hi = np.array([obstacle.end, line_y + obstacle.radius])
    corners = np.array([[lo[0], lo[1]], [lo[0], hi[1]], [hi[0], lo[1]], [hi[0], hi[1]]])
    dist = np.minimum(_point_box(p, lo, hi), _point_box(q, lo, hi))
    for c in corners:
        dist = np.minimum(dist, _point_segment(c, p, q))
    return np.where(_segment_crosses_box(p, q, lo, hi), 0.0, dist)


def clearance(
    capsules: LinkCapsules,
    theta: np.ndarray,
    fixed_hand: np.ndarray,
    obstacles: tuple[Obstacle, ...],
    line_y: float,
) -> np.ndarray:
    """(n, k): the least distance of any link capsule to each obstacle (world x along the line,
    ``line_y`` its height), for poses ``theta`` (n, 3) of the chain held at ``fixed_hand`` (x, y);
    negative (minus the capsule's radius at most) where a capsule's axis meets an obstacle."""
    start, end, radii = capsules.segments(theta)
    return segments_clearance(start, end, radii, fixed_hand, obstacles, line_y)


def segments_clearance(
    start: np.ndarray,
    end: np.ndarray,
    radii: np.ndarray,
    fixed_hand: np.ndarray,
    obstacles: tuple[Obstacle, ...],
    line_y: float,
) -> np.ndarray:
    """:func:`clearance` of link segments already computed (``LinkCapsules.segments``, relative
    to the fixed hand, any leading shape (..., 3, 2)): (..., k)."""
    start, end = start + fixed_hand, end + fixed_hand
    out = np.full((*start.shape[:-2], len(obstacles)), np.inf)
    for k, o in enumerate(obstacles):
        out[..., k] = (segment_obstacle_distance(start, end, o, line_y) - radii).min(axis=-1)
    return out
