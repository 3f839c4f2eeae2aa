"""Static equilibria of the platform on five cables (one cable failed).

With cable k gone, the platform rests at pose (c, eta) when the gravity wrench ``w = J u``
(eq. 2 at rest: ``w = -D = [-m g; 0]``) lies in the cone of the five remaining columns of
``J(c, eta)`` with tensions in [lo, hi]. Five columns span a hyperplane of the six wrenches,
so the first condition is one equation on the orientation,

    det [J_r(c, eta) | w] = 0,

and at a fixed position the resting orientations form a surface in (roll, pitch, yaw). For
each (roll, pitch) of a grid within the tilt bound this module scans the yaw for sign changes
of that determinant, refines each root by bisection, solves the five tensions exactly and
keeps the roots whose tensions lie in [lo, hi]. Tilt is the angle between the platform's z
axis and the vertical, ``cos(tilt) = cos(roll) cos(pitch)`` (Z-Y-X angles).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cablesim.robots.cable.dynamics import CableRobotDynamics, structure_matrix_batch
from cablesim.rotations import rotation_from_euler

YAW_TOLERANCE = 1e-8  # rad: the yaw roots are bisected to this


@dataclass(frozen=True)
class Equilibria:
    """Resting orientations at one position: ``eta`` (n, 3) and the tensions (n, 6), the
    failed cables' entries 0."""

    eta: np.ndarray
    tensions: np.ndarray

    def __len__(self) -> int:
        return self.eta.shape[0]

    def scores(self, eta_now: np.ndarray, tilt_cost: float = 0.0) -> np.ndarray:
        """Each equilibrium's rotation angle from ``eta_now`` plus ``tilt_cost`` times its tilt
        (rad)."""
        r_now = rotation_from_euler(np.asarray(eta_now, float))
        cos = (np.einsum("ij,nij->n", r_now, rotation_from_euler(self.eta)) - 1.0) / 2.0
        return np.arccos(np.clip(cos, -1.0, 1.0)) + tilt_cost * tilt_of(self.eta)

    def nearest(self, eta_now: np.ndarray, tilt_cost: float = 0.0) -> int:
        """The index of the equilibrium with the least :meth:`scores`."""
        return int(np.argmin(self.scores(eta_now, tilt_cost)))


def tilt_of(eta: np.ndarray) -> np.ndarray:
    """Tilt (rad) of Z-Y-X angles, any leading shape."""
    eta = np.asarray(eta, float)
    return np.arccos(np.clip(np.cos(eta[..., 0]) * np.cos(eta[..., 1]), -1.0, 1.0))


def tilt_grid(tilt_max: float, step: float, centre=(0.0, 0.0), span: float | None = None) -> np.ndarray:
    """(roll, pitch) pairs on a square grid of ``step`` around ``centre`` (within ``span`` of
    it, default the whole tilt bound) whose tilt is at most ``tilt_max``: (n, 2)."""
    span = tilt_max if span is None else span
    count = int(math.floor(span / step + 1e-9))
    offsets = step * np.arange(-count, count + 1)
    roll, pitch = np.meshgrid(centre[0] + offsets, centre[1] + offsets, indexing="ij")
    pairs = np.stack([roll.ravel(), pitch.ravel()], axis=1)
    return pairs[tilt_of(np.column_stack([pairs, np.zeros(len(pairs))])) <= tilt_max + 1e-12]


def resting_orientations(
    dyn: CableRobotDynamics,
    position: np.ndarray,
    failed: np.ndarray,
    pairs: np.ndarray,
    lo: float,
    hi: np.ndarray,
    yaw_range: tuple[float, float] = (-math.pi, math.pi),
    yaw_samples: int = 144,
) -> Equilibria:
    """Every resting orientation with (roll, pitch) in ``pairs`` and yaw in ``yaw_range``
    whose five tensions lie in [lo, hi] (module docstring)."""
    failed = np.asarray(failed, bool)
    keep = np.flatnonzero(~failed)
    position = np.asarray(position, float)
    yaw = np.linspace(yaw_range[0], yaw_range[1], yaw_samples + 1)
    grid = np.empty((len(pairs), yaw.size, 3))
    grid[:, :, :2] = pairs[:, None, :]
    grid[:, :, 2] = yaw[None, :]
    det = _minor_det(dyn, np.broadcast_to(position, (grid[..., 0].size, 3)), keep, grid.reshape(-1, 3))
    det = det.reshape(len(pairs), yaw.size)
    rows, cols = np.nonzero(np.sign(det[:, :-1]) * np.sign(det[:, 1:]) < 0)
    if rows.size == 0:
        return Equilibria(np.zeros((0, 3)), np.zeros((0, failed.size)))
    a, b = yaw[cols].copy(), yaw[cols + 1].copy()
    fa = det[rows, cols].copy()
    base = pairs[rows]
    for _ in range(int(math.ceil(math.log2(max((yaw[1] - yaw[0]) / YAW_TOLERANCE, 1.0))))):
        mid = 0.5 * (a + b)
        fm = _minor_det(dyn, np.broadcast_to(position, (len(mid), 3)), keep, np.column_stack([base, mid]))
        left = np.sign(fm) == np.sign(fa)
        a = np.where(left, mid, a)
        fa = np.where(left, fm, fa)
        b = np.where(left, b, mid)
    eta = np.column_stack([base, 0.5 * (a + b)])
    u_keep, exact = _five_tensions(dyn, np.broadcast_to(position, (len(eta), 3)), keep, eta)
    hi_keep = np.asarray(hi, float)[keep]
    ok = exact & (u_keep >= lo).all(axis=1) & (u_keep <= hi_keep).all(axis=1)
    tensions = np.zeros((int(ok.sum()), failed.size))
    tensions[:, keep] = u_keep[ok]
    return Equilibria(eta[ok], tensions)


def rest_margins(
    dyn: CableRobotDynamics,
    positions: np.ndarray,
    failed: np.ndarray,
    pairs: np.ndarray,
    hi: np.ndarray,
    yaw_samples: int = 72,
    chunk: int = 64,
) -> np.ndarray:
    """For each position (n, 3), the best tension margin min_i min(u_i, hi_i - u_i) (N) over
    the resting orientations with (roll, pitch) in ``pairs`` and any yaw (the scan of the
    module docstring, batched over positions); -inf where the platform cannot rest there."""
    failed = np.asarray(failed, bool)
    keep = np.flatnonzero(~failed)
    hi_keep = np.asarray(hi, float)[keep]
    yaw = np.linspace(-math.pi, math.pi, yaw_samples + 1)
    out = np.full(len(positions), -np.inf)
    for start in range(0, len(positions), chunk):
        block = np.asarray(positions[start : start + chunk], float)
        p, k, y = len(block), len(pairs), yaw.size
        eta = np.empty((p, k, y, 3))
        eta[..., :2] = pairs[None, :, None, :]
        eta[..., 2] = yaw
        where = np.broadcast_to(block[:, None, None, :], (p, k, y, 3)).reshape(-1, 3)
        det = _minor_det(dyn, where, keep, eta.reshape(-1, 3)).reshape(p, k, y)
        ip, ik, iy = np.nonzero(np.sign(det[..., :-1]) * np.sign(det[..., 1:]) < 0)
        if ip.size == 0:
            continue
        base, at = pairs[ik], block[ip]

        def f(z, at=at, base=base):
            return _minor_det(dyn, at, keep, np.column_stack([base, z]))

        root = _refine(f, yaw[iy], yaw[iy + 1], det[ip, ik, iy], det[ip, ik, iy + 1])
        u, exact = _five_tensions(dyn, at, keep, np.column_stack([base, root]))
        margin = np.where(exact, np.minimum(u, hi_keep - u).min(axis=1), -np.inf)
        np.maximum.at(out, start + ip, margin)
    return np.where(out >= 0, out, -np.inf)


def _minor_det(dyn: CableRobotDynamics, positions: np.ndarray, keep, eta: np.ndarray) -> np.ndarray:
    """det [J_r | w] / weight for one position per orientation (n, 3) each."""
    jac = structure_matrix_batch(dyn.params, positions, rotation_from_euler(eta))
    return np.linalg.det(jac[:, [0, 1, 3, 4, 5]][:, :, keep])


def _five_tensions(dyn: CableRobotDynamics, positions: np.ndarray, keep, eta: np.ndarray):
    """The intact cables' tensions J_r u = w at each (position, orientation), by the normal
    equations (w lies in the span at a root: exact), and whether they hold it exactly."""
    jac = structure_matrix_batch(dyn.params, positions, rotation_from_euler(eta))
    weight = dyn.bias(np.eye(3), np.zeros(3))
    reduced = jac[:, :, keep]
    normal = np.transpose(reduced, (0, 2, 1))
    u = np.linalg.solve(normal @ reduced, (normal @ weight)[:, :, None])[:, :, 0]
    residual = np.linalg.norm(np.einsum("nij,nj->ni", reduced, u) - weight, axis=1)
    return u, residual < 1e-6 * np.linalg.norm(weight)


def _refine(f, a: np.ndarray, b: np.ndarray, fa: np.ndarray, fb: np.ndarray) -> np.ndarray:
    """Roots of ``f`` bracketed by [a, b] (opposite signs): eight bisections, then secant
    steps kept inside the bracket (to about YAW_TOLERANCE)."""
    for _ in range(8):
        mid = 0.5 * (a + b)
        fm = f(mid)
        left = np.sign(fm) == np.sign(fa)
        a, fa = np.where(left, mid, a), np.where(left, fm, fa)
        b, fb = np.where(left, b, mid), np.where(left, fb, fm)
    x = 0.5 * (a + b)
    for _ in range(4):
        x = np.clip(b - fb * (b - a) / np.where(fb != fa, fb - fa, 1.0), np.minimum(a, b), np.maximum(a, b))
        fx = f(x)
        left = np.sign(fx) == np.sign(fa)
        a, fa = np.where(left, x, a), np.where(left, fx, fa)
        b, fb = np.where(left, b, x), np.where(left, fb, fx)
    return x
