"""Cable kinematics: inverse (pose -> cable lengths, batched) and forward by Newton's method.

Inverse kinematics, paper 000 section 2: ``L_i = |a_i - R(eta) b_i - c|``. Its derivative is
the structure matrix of eq. (2): ``dL/dt = -J^T [c_dot; omega]``, so with Z-Y-X Euler angles
(``omega = E(eta) eta_dot``) the Jacobian of the lengths in the pose is ``-J^T diag(I, E)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cablesim.robots.cable.dynamics import CableRobotParameters, cable_vectors_batch
from cablesim.rotations import rotation_from_euler

CHORD_ITERATIONS = 8
CHORD_REFRESH_STEPS = 4  # more chord steps than this: the next call gets a fresh Jacobian
CHORD_CONTRACTION = 0.1  # a chord step must shrink the residual at least tenfold
PITCH_LIMIT = 1.5  # rad: a pose beyond it is refused (Z-Y-X angles are singular at pi/2)


def cable_lengths_batch(params: CableRobotParameters, poses: np.ndarray) -> np.ndarray:
    """Lengths (n, m) of poses (n, 6) = [x, y, z, roll, pitch, yaw]."""
    poses = np.atleast_2d(poses)
    _, vec = cable_vectors_batch(params, poses[:, :3], rotation_from_euler(poses[:, 3:]))
    return np.sqrt((vec * vec).sum(axis=1))


def _rotation_floats(pose: list[float]):
    """R(eta) of Z-Y-X angles row by row, and (cos, sin) of pitch and yaw, in Python floats."""
    roll, pitch, yaw = pose[3:]
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rows = (
        cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
        sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
        -sp, cp * sr, cp * cr,
    )  # fmt: skip
    return rows, (cp, sp, cy, sy)


def _solve(a: np.ndarray, b: list[float]) -> list[float]:
    """a^-1 b as floats (numpy's LAPACK solve; a LinAlgError when ``a`` is singular); for more
    rows than columns (more cables than degrees of freedom) the least-squares step a^+ b."""
    if a.shape[0] == a.shape[1]:
        return np.linalg.solve(a, b).tolist()
    return np.linalg.lstsq(a, b, rcond=None)[0].tolist()


@dataclass
class FkResult:
    """A forward-kinematics answer: ``ok`` is False when no pose fits the lengths."""

    pose: np.ndarray
    iterations: int
    residual_m: float  # largest |L_i(pose) - L_i measured|
    ok: bool
    reason: str = ""


class NewtonFk:
    """Damped Newton (Levenberg-Marquardt) on the m length equations ``L(x) = L_measured`` (with
    m > 6, Gauss-Newton's least-squares fit of the pose to all m lengths).

    First the chord iteration (:meth:`_chord`); when it stops contracting even with a fresh
    Jacobian, Newton's step while it reduces the residual, Levenberg-Marquardt's damped step
    when it does not. Warm-started from the last pose it returned or the caller's prediction.
    Converged when the largest length residual is below ``tol_m`` (1e-12 m: exact lengths give
    the pose to about 1e-12 m); a pose whose residual stays above ``fit_m`` after
    ``max_iterations`` is refused (``ok`` False).
    """

    def __init__(
        self,
        params: CableRobotParameters,
        max_iterations: int = 30,
        tol_m: float = 1e-12,
        fit_m: float = 1e-6,
    ):
        self.params = params
        self.pairs = list(zip(params.anchors.tolist(), params.attachments.tolist(), strict=True))
        self.max_iterations = max_iterations
        self.tol_m = tol_m
        self.fit_m = fit_m
        self.redundant = len(self.pairs) > 6  # more lengths than the pose has coordinates: least squares
        self.last: np.ndarray | None = None
        self._inverse: list | None = None  # the chord iteration's inverted Jacobian, kept across calls

    def reset(self, pose: np.ndarray) -> None:
        self.last = np.array(pose, dtype=float)
        self._inverse = None

    def residual(self, pose: list[float], measured: list[float]) -> list[float]:
        """r = L(pose) - measured, in Python floats."""
        px, py, pz = pose[:3]
        (r00, r01, r02, r10, r11, r12, r20, r21, r22), _ = _rotation_floats(pose)
        out = []
        for ((ax, ay, az), (bx, by, bz)), target in zip(self.pairs, measured, strict=True):
            vx = ax - r00 * bx - r01 * by - r02 * bz - px
            vy = ay - r10 * bx - r11 * by - r12 * bz - py
            vz = az - r20 * bx - r21 * by - r22 * bz - pz
            out.append(math.sqrt(vx * vx + vy * vy + vz * vz) - target)
        return out

    def _inverse_jacobian(self, pose: list[float], target: list[float]) -> list | None:
        _, jac = self.residual_and_jacobian(pose, target)
        a = np.array(jac)
        try:  # m > 6 lengths: the Gauss-Newton chord a^+ (every length counts)
            return (np.linalg.inv(a) if a.shape[0] == a.shape[1] else np.linalg.pinv(a)).tolist()
        except np.linalg.LinAlgError:
            return None

    def _chord(self, pose: list[float], r: list[float], inverse: list, target: list[float]):
        """Newton's chord iteration: one inverted Jacobian for every step. It converges linearly
        at a rate of about (distance from where the Jacobian was taken) / (platform size), so a
        Jacobian from the last tick's pose and a guess to a millimetre take three or four steps
        of one length evaluation each. Returns (pose, r, steps), or None when a step fails to
        shrink the residual tenfold. With more lengths than degrees of freedom (a least-squares
        fit, whose residual is the lengths' noise) the steps must shrink tenfold instead, and it
        has converged when a step is below ``tol_m``."""
        size, moved = max(map(abs, r)), math.inf
        for steps in range(1, CHORD_ITERATIONS + 1):
            trial = [
                p - sum(a * v for a, v in zip(row, r, strict=True))
                for p, row in zip(pose, inverse, strict=True)
            ]
            r_trial = self.residual(trial, target)
            trial_size = max(map(abs, r_trial))
            step = max(abs(a - b) for a, b in zip(trial, pose, strict=True))
            if not (
                trial_size < CHORD_CONTRACTION * size or (self.redundant and step < CHORD_CONTRACTION * moved)
            ):
                return None
            pose, r, size, moved = trial, r_trial, trial_size, step
            if size <= self.tol_m or (self.redundant and step <= self.tol_m):
                return pose, r, steps
        return None

    def residual_and_jacobian(self, pose: list[float], measured: list[float]):
        """r = L(pose) - measured and the rows of dr/dpose, as Python floats: for six cables
        plain float arithmetic is several times faster than numpy's per-call overhead."""
        px, py, pz = pose[:3]
        (r00, r01, r02, r10, r11, r12, r20, r21, r22), (cp, sp, cy, sy) = _rotation_floats(pose)
        # E(eta): omega = E eta_dot for Z-Y-X angles (columns: roll, pitch, yaw rates).
        e00, e01, e02 = cy * cp, -sy, 0.0
        e10, e11, e12 = sy * cp, cy, 0.0
        e20, e21, e22 = -sp, 0.0, 1.0
        residual, rows = [], []
        for ((ax, ay, az), (bx, by, bz)), target in zip(self.pairs, measured, strict=True):
            wx = r00 * bx + r01 * by + r02 * bz
            wy = r10 * bx + r11 * by + r12 * bz
            wz = r20 * bx + r21 * by + r22 * bz
            vx, vy, vz = ax - wx - px, ay - wy - py, az - wz - pz
            length = math.sqrt(vx * vx + vy * vy + vz * vz)
            ux, uy, uz = vx / length, vy / length, vz / length
            mx, my, mz = wy * uz - wz * uy, wz * ux - wx * uz, wx * uy - wy * ux  # R b_i x l_i
            residual.append(length - target)
            rows.append(
                (
                    -ux,
                    -uy,
                    -uz,
                    -(mx * e00 + my * e10 + mz * e20),
                    -(mx * e01 + my * e11 + mz * e21),
                    -(mx * e02 + my * e12 + mz * e22),
                )
            )
        return residual, rows

    def solve(self, measured: np.ndarray, guess: np.ndarray | None = None) -> FkResult:
        """The pose whose cable lengths are ``measured``, from ``guess`` (default: the last)."""
        start = guess if guess is not None else self.last
        if start is None:
            raise ValueError("NewtonFk needs a first guess (reset it with the initial pose)")
        target = np.asarray(measured, dtype=float).tolist()
        if not all(math.isfinite(v) and v > 0 for v in target):
            return FkResult(
                np.array(start, dtype=float), 0, math.inf, False, "lengths not finite and positive"
            )
        pose = np.asarray(start, dtype=float).tolist()
        r = self.residual(pose, target)
        if max(map(abs, r)) <= self.tol_m:
            return self._result(np.array(pose), 0, max(map(abs, r)))
        # The chord iteration with the last tick's inverted Jacobian, then with a fresh one.
        fresh = False
        for _ in range(2):
            if self._inverse is None:
                self._inverse, fresh = self._inverse_jacobian(pose, target), True
            fast = self._chord(pose, r, self._inverse, target) if self._inverse is not None else None
            if fast is not None:
                if fast[2] > CHORD_REFRESH_STEPS and not fresh:  # contracting slowly: a new Jacobian
                    self._inverse = self._inverse_jacobian(fast[0], target)
                return self._result(np.array(fast[0]), fast[2], max(map(abs, fast[1])))
            self._inverse = None
            if fresh:
                break
        r, jac = self.residual_and_jacobian(pose, target)
        cost = math.fsum(v * v for v in r)
        damping = 0.0
        iterations = 0
        while iterations < self.max_iterations and max(map(abs, r)) > self.tol_m:
            iterations += 1
            a = np.array(jac)
            try:
                if damping == 0.0:  # Newton's step on the square system
                    step = _solve(a, r)
                else:  # Levenberg-Marquardt's, after a step that did not reduce |r|
                    normal = a.T @ a
                    normal[np.diag_indices(6)] += damping * (1.0 + normal.diagonal())
                    step = _solve(normal, (a.T @ np.array(r)).tolist())
            except np.linalg.LinAlgError:
                damping = max(10 * damping, 1e-6)
                continue
            trial = [p - d for p, d in zip(pose, step, strict=True)]
            r_trial, jac_trial = self.residual_and_jacobian(trial, target)
            cost_trial = math.fsum(v * v for v in r_trial)
            if math.isfinite(cost_trial) and cost_trial < cost:
                pose, r, jac, cost = trial, r_trial, jac_trial, cost_trial
                damping = 0.0 if damping <= 1e-6 else damping / 10
                if self.redundant and max(map(abs, step)) <= self.tol_m:
                    break  # the least-squares fit: converged in its pose
            else:
                damping = max(10 * damping, 1e-6)
                if damping > 1e8:
                    break
        return self._result(np.array(pose), iterations, max(map(abs, r)))

    def _result(self, pose: np.ndarray, iterations: int, residual: float) -> FkResult:
        if residual > self.fit_m:
            return FkResult(
                pose, iterations, residual, False, f"no pose fits the lengths (residual {residual:.3g} m)"
            )
        if abs(pose[4]) > PITCH_LIMIT:
            return FkResult(
                pose, iterations, residual, False, f"pitch {pose[4]:.3g} rad is beyond +-{PITCH_LIMIT}"
            )
        self.last = pose
        return FkResult(pose, iterations, residual, True)
