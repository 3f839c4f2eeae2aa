"""Kalman filter of decoupled double integrators ``q'' = a + w`` with the acceleration ``a``
known (the robot's model applied to the commanded input) and ``w`` white, measuring ``q``.

Discrete model over a period ``dt`` (given at each prediction), the acceleration constant over it:
``x+ = F x + G (a + w)``, ``F = [[1, dt], [0, 1]]``, ``G = [dt^2 / 2, dt]``,
``Q = sigma_a^2 G G^T``, ``z = q + v``, ``v ~ N(0, sigma_z^2)``. Each axis has its own 2 x 2
covariance; the axes are filtered together as arrays (no Python loop over them).
"""

from __future__ import annotations

import numpy as np


class DoubleIntegratorKalman:
    def __init__(self, accel_std: np.ndarray, meas_std: np.ndarray, initial_std: np.ndarray, rate_std=None):
        self.q = np.asarray(accel_std, dtype=float) ** 2
        self.r = np.asarray(meas_std, dtype=float) ** 2
        self.initial_var = np.asarray(initial_std, dtype=float) ** 2
        self.initial_rate_var = (
            self.initial_var if rate_std is None else np.asarray(rate_std, dtype=float) ** 2
        )
        self.n = self.q.size
        self.position = np.zeros(self.n)
        self.rate = np.zeros(self.n)
        self._reset_covariance()

    def _reset_covariance(self) -> None:
        self.p00 = self.initial_var.copy()  # var(q)
        self.p01 = np.zeros(self.n)  # cov(q, q')
        self.p11 = self.initial_rate_var.copy()  # var(q')

    def reset(self, position: np.ndarray, rate: np.ndarray | None = None) -> None:
        self.position = np.array(position, dtype=float)
        self.rate = np.zeros(self.n) if rate is None else np.array(rate, dtype=float)
        self._reset_covariance()

    def predict(self, accel: np.ndarray, dt: float) -> None:
        """Propagate ``dt`` seconds under the known acceleration."""
        half = 0.5 * dt * dt
        self.position = self.position + dt * self.rate + half * accel
        self.rate = self.rate + dt * accel
        p00, p01, p11, q = self.p00, self.p01, self.p11, self.q
        self.p00 = p00 + 2 * dt * p01 + dt * dt * p11 + q * half * half
        self.p01 = p01 + dt * p11 + q * half * dt
        self.p11 = p11 + q * dt * dt

    def update(self, measured: np.ndarray, meas_std: np.ndarray | None = None) -> None:
        """Fuse a measurement of the positions (of ``meas_std``, default the constructor's)."""
        s = self.p00 + (self.r if meas_std is None else meas_std * meas_std)
        k0 = self.p00 / s
        k1 = self.p01 / s
        innovation = measured - self.position
        self.position = self.position + k0 * innovation
        self.rate = self.rate + k1 * innovation
        p00, p01, p11 = self.p00, self.p01, self.p11
        self.p00 = (1 - k0) * p00
        self.p01 = (1 - k0) * p01
        self.p11 = p11 - k1 * p01

    def covariance(self) -> np.ndarray:
        """(n, 2, 2) covariance of [q, q'] per axis."""
        return np.stack([np.stack([self.p00, self.p01], -1), np.stack([self.p01, self.p11], -1)], -2)
