"""The cable robot as it is really run (paper 000 section 6): measured cable lengths -> forward
kinematics -> Kalman filter -> the pose and twist the controller sees.

Per tick: the filter propagates its estimate over the last period with the acceleration the
controller's model gives for the tensions applied (``y'' = P + W u``, section 4), the lengths
are measured (with the plant's faults), the forward kinematics turns them into a pose
(``task.fk``: ``newton`` warm-started from the filter's prediction, ``network``, or
``network+newton``) and the filter fuses it. A pose the FK refuses is skipped: the filter
then only predicts.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from cablesim.robots.cable.dynamics import CableRobotDynamics
from cablesim.robots.cable.estimation.faults import SensorFaults
from cablesim.robots.cable.estimation.kalman import DoubleIntegratorKalman
from cablesim.robots.cable.kinematics import FkResult, NewtonFk

INITIAL_RATE_STD = 0.05  # m/s and rad/s: the platform starts at rest, give or take
LENGTH_STD_FLOOR = 1e-6  # m: the least length noise the filter assumes (exact lengths: the FK's own)
NETWORK_FIT_M = 0.01  # a network pose whose lengths miss the measured ones by more is refused


@dataclass
class Estimate:
    """One tick of the sensing chain."""

    pose: np.ndarray  # the filter's pose
    rate: np.ndarray  # and its rate
    pose_std: np.ndarray  # the filter's standard deviations of them (its covariance's diagonal)
    rate_std: np.ndarray
    fk_std: np.ndarray  # the FK pose's (inf where the FK refused the lengths)
    lengths: np.ndarray  # measured (with the plant's faults)
    fk: FkResult
    fk_time_s: float


class LengthSensing:
    """Measured lengths -> FK -> filter. ``nominal`` is the model the controller knows."""

    def __init__(
        self,
        nominal: mujoco.MjModel,
        task,
        faults: SensorFaults,
    ):
        self.dyn = CableRobotDynamics.from_model(nominal)
        self.faults = faults
        # the lengths' stated noise: white noise and an encoder's quantization (q^2 / 12)
        stated = math.hypot(faults.noise_std, faults.resolution / math.sqrt(12))
        # a least-squares fit to m > 6 lengths misses them by their noise: a pose fits within 6 sigma
        fit = max(1e-6, 6 * stated) if self.dyn.params.n_cables > 6 else 1e-6
        self.newton = NewtonFk(self.dyn.params, fit_m=fit)  # the solver, or the fit check of a network pose
        self.refine = "newton" in task.fk
        self.network = None
        if "network" in task.fk:  # trained once (with a message) when the cache lacks it
            from cablesim.robots.cable.fk_network import load_or_train

            self.network, _, _ = load_or_train(nominal, task)
        self.length_std = max(stated, LENGTH_STD_FLOOR)
        self.stated = (task.estimator_position_noise, task.estimator_angle_noise)
        self.filter = DoubleIntegratorKalman(
            accel_std=np.array([task.estimator_accel_noise] * 3 + [task.estimator_angular_accel_noise] * 3),
            meas_std=np.full(6, self.length_std),  # each update gives the FK pose's own
            initial_std=np.full(6, 10 * self.length_std),  # reset sets it from the first FK pose
            rate_std=np.full(6, INITIAL_RATE_STD),
        )
        self.t_last: float | None = None
        self.last_tensions = np.zeros(self.dyn.params.n_cables)

    def fk_pose_std(self, pose: np.ndarray, lengths: np.ndarray) -> np.ndarray:
        """The FK pose's standard deviations: white length noise sigma_l through the inverse
        kinematics' Jacobian J = dl/dpose at ``pose``, sqrt(diag(J^-1 J^-T)) sigma_l (first
        order); or the stated ``task.estimator_*_noise``."""
        position, angle = self.stated
        if position is not None and angle is not None:
            return np.array([position] * 3 + [angle] * 3)
        _, rows = self.newton.residual_and_jacobian(pose.tolist(), lengths.tolist())
        jac = np.array(rows)  # m > 6: the least-squares fit's J^+, J^+ J^+T = (J^T J)^-1
        inverse = np.linalg.inv(jac) if jac.shape[0] == jac.shape[1] else np.linalg.pinv(jac)
        std = self.length_std * np.sqrt(np.einsum("ij,ij->i", inverse, inverse))
        if position is not None:
            std[:3] = position
        if angle is not None:
            std[3:] = angle
        return std

    def forward_kinematics(self, lengths: np.ndarray, guess: np.ndarray) -> FkResult:
        if self.network is None:
            return self.newton.solve(lengths, guess)
        pose = self.network.predict_one(lengths)
        if self.refine:
            return self.newton.solve(lengths, pose)
        if not self.network.inside(lengths):
            return FkResult(pose, 0, math.nan, False, "lengths outside the network's training range")
        residual, _ = self.newton.residual_and_jacobian(pose.tolist(), lengths.tolist())
        miss = max(map(abs, residual))
        if miss > NETWORK_FIT_M:
            return FkResult(pose, 0, miss, False, f"network pose misses the lengths by {miss:.3g} m")
        return FkResult(pose, 0, miss, True)

    def reset(self, true_lengths: np.ndarray, t: float, initial_pose: np.ndarray, correct=None) -> Estimate:
        """Start from the first measurement; the platform is assumed at rest. ``correct`` maps
        the measured lengths to the FK's (an elastic cable's stretch added; None: as measured)."""
        lengths = self.faults.apply(true_lengths)
        if correct is not None:
            lengths = correct(lengths)
        self.newton.reset(initial_pose)
        start = time.perf_counter()
        fk = self.forward_kinematics(lengths, np.asarray(initial_pose, dtype=float))
        fk_time = time.perf_counter() - start
        start_pose = fk.pose if fk.ok else np.asarray(initial_pose, dtype=float)
        fk_std = self.fk_pose_std(start_pose, lengths)
        self.filter.initial_var = (10 * fk_std) ** 2
        self.filter.reset(start_pose)
        self.t_last = t
        self.last_tensions = np.zeros(self.dyn.params.n_cables)
        return self._estimate(lengths, fk, fk_time, fk_std if fk.ok else np.full(6, np.inf))

    def _estimate(self, lengths: np.ndarray, fk: FkResult, fk_time: float, fk_std: np.ndarray) -> Estimate:
        f = self.filter
        return Estimate(
            f.position.copy(), f.rate.copy(), np.sqrt(f.p00), np.sqrt(f.p11), fk_std, lengths, fk, fk_time
        )

    def applied(self, tensions: np.ndarray) -> None:
        """The tensions applied over the coming period (the filter's known input)."""
        self.last_tensions = np.array(tensions, dtype=float)

    def step(self, true_lengths: np.ndarray, t: float, correct=None) -> Estimate:
        assert self.t_last is not None, "LengthSensing.reset comes first"
        dt = t - self.t_last
        if dt > 0:
            drift, gain = self.dyn.output_affine(self.filter.position, self.filter.rate)
            self.filter.predict(drift + gain @ self.last_tensions, dt)
        self.t_last = t
        lengths = self.faults.apply(true_lengths)
        if correct is not None:
            lengths = correct(lengths)
        start = time.perf_counter()
        fk = self.forward_kinematics(lengths, self.filter.position)
        fk_time = time.perf_counter() - start
        fk_std = np.full(6, np.inf)
        if fk.ok:
            fk_std = self.fk_pose_std(fk.pose, lengths)
            self.filter.update(fk.pose, fk_std)
        return self._estimate(lengths, fk, fk_time, fk_std)
