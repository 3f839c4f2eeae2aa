"""Offset-free estimation of an output-acceleration disturbance, designed from stated noises.

Each output of a linearized plant ``y'' = a + d`` (``a`` the acceleration commanded, ``d`` an
unknown disturbance: model error, a push) is filtered on its own over the period ``T``:

    x = [y, y', d],   x+ = A x + B a + w,   z = [y, y'] + n  (or z = y + n),

    A = [[1, T, T^2/2], [0, 1, T], [0, 0, 1]],   B = [T^2/2, T, 0],
    Q = sigma_a^2 G G^T + diag(0, 0, sigma_d^2 T),   G = [T^2/2, T, 0],   R = diag(sigma_y^2, sigma_y'^2),

with ``sigma_a`` the white unmodelled acceleration, ``sigma_d`` the disturbance's random walk
(per square root of a second) and ``sigma_y``, ``sigma_y'`` the measurement's noise, which the
sensing path states each tick. The gain is the Kalman filter's, run as a covariance recursion so
that it follows the stated noises; with constant noises it converges to the steady-state gain of
the discrete algebraic Riccati equation (``steady_state``, scipy).

A step in ``d`` (a push) is found by a two-sided CUSUM on the normalized innovation of ``y'``,
``g+ = max(0, g+ + nu / sqrt(S) - k)`` (and ``g-`` with ``-nu``), alarmed at ``g > h``: the
disturbance's variance is then widened by the square of the step's size, estimated from the
mean innovation since the sum last started less two standard deviations of such a mean under
noise alone (so that a false alarm widens it little; at most to ``WIDEST`` times its steady
state), so the filter takes the step in within a few ticks and returns to its steady-state gain
as the covariance recursion settles (Basseville & Nikiforov, *Detection of Abrupt Changes*,
1993, sec. 2.2). Both ``k`` and ``h`` count innovation standard deviations, so
the detector scales with the noise: a noisier sensor raises ``S``, not the alarm rate.
"""

from __future__ import annotations

import numpy as np

NX = 3  # [y, y', d]; z = [y, y'] or, where the rate is not measured on its own, [y]
WIDEST = 1e4  # an alarm widens var(d) to at most this multiple of its steady state (100x the std)
STD_FLOOR = (1e-7, 1e-6)  # m and m/s (or rad, rad/s): the least noise a measurement is given


def transition(period: float) -> tuple[np.ndarray, np.ndarray]:
    """A and B of one output over ``period``."""
    t = period
    a = np.array([[1.0, t, 0.5 * t * t], [0.0, 1.0, t], [0.0, 0.0, 1.0]])
    return a, np.array([0.5 * t * t, t, 0.0])


def process_noise(period: float, accel_std: float, drift_std: float) -> np.ndarray:
    """Q of one output: white acceleration through G, and the disturbance's random walk."""
    g = np.array([0.5 * period * period, period, 0.0])
    q = accel_std**2 * np.outer(g, g)
    q[2, 2] += drift_std**2 * period
    return q


def steady_state(period: float, accel_std: float, drift_std: float, r: np.ndarray):
    """The steady-state prior covariance P (DARE) and gain K = P C^T (C P C^T + R)^-1 of one
    output, measuring [y, y'] (R 2 x 2) or [y] (R 1 x 1)."""
    a, _ = transition(period)
    c = np.eye(NX)[: r.shape[0]]
    from scipy.linalg import solve_discrete_are  # when built: listing the controllers stays light

    p = solve_discrete_are(a.T, c.T, process_noise(period, accel_std, drift_std), r)
    k = p @ c.T @ np.linalg.inv(c @ p @ c.T + r)
    return p, k


class DisturbanceKalman:
    """``n`` outputs filtered side by side as (n, 3, 3) arrays (no Python loop over them)."""

    def __init__(
        self,
        n: int,
        period: float,
        accel_std: float | np.ndarray,
        drift_std: float | np.ndarray,
        cusum_slack: float,
        cusum_threshold: float,
    ):
        self.n, self.period = n, period
        self.accel_std = np.broadcast_to(np.asarray(accel_std, dtype=float), (n,)).copy()
        self.drift_std = np.broadcast_to(np.asarray(drift_std, dtype=float), (n,)).copy()
        self.slack, self.threshold = cusum_slack, cusum_threshold
        self.a, self.b, self.q = self._model(period)
        # the steady state for exactly measured [y, y'] (the floors), computed here and not on
        # the first tick; the recursion moves to the stated noises' own within a few ticks
        floors = self._r(np.zeros(n), np.zeros(n))
        noises = zip(self.accel_std, self.drift_std, floors, strict=True)
        self.p0 = np.stack([steady_state(period, s, d, r)[0] for s, d, r in noises])
        self.reset()

    def _model(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a, b = transition(dt)
        q = np.stack([process_noise(dt, s, d) for s, d in zip(self.accel_std, self.drift_std, strict=True)])
        return a, b, q

    def reset(self) -> None:
        self.x: np.ndarray | None = None  # (n, 3) posterior [y, y', d]
        self.p: np.ndarray | None = None  # (n, 3, 3) prior covariance of the next update
        self.g_up = np.zeros(self.n)
        self.g_down = np.zeros(self.n)
        self.run_sum = np.zeros(self.n)  # raw innovations since the CUSUM last started
        self.run_len = np.zeros(self.n)
        self.alarms = 0

    @property
    def disturbance(self) -> np.ndarray:
        return np.zeros(self.n) if self.x is None else self.x[:, 2]

    def pose_and_rate(self) -> np.ndarray:
        """The filtered [y_1..y_n, y'_1..y'_n]."""
        assert self.x is not None, "step comes first"
        return self.x[:, :2].T.ravel()

    def _r(self, position_std: np.ndarray, rate_std: np.ndarray | None) -> np.ndarray:
        nz = 1 if rate_std is None else 2
        r = np.zeros((self.n, nz, nz))
        r[:, 0, 0] = np.maximum(position_std, STD_FLOOR[0]) ** 2
        if rate_std is not None:
            r[:, 1, 1] = np.maximum(rate_std, STD_FLOOR[1]) ** 2
        return r

    def start(self, y: np.ndarray, rate: np.ndarray) -> None:
        """From a first measurement, with ``d`` = 0 and the steady-state covariance."""
        self.p = self.p0.copy()
        self.x = np.stack([y, rate, np.zeros(self.n)], axis=1).astype(float)

    def step(
        self,
        accel: np.ndarray,
        y: np.ndarray,
        rate: np.ndarray,
        position_std: np.ndarray,
        rate_std: np.ndarray | None,
        dt: float | None = None,
    ) -> np.ndarray:
        """Predict over ``dt`` (default the period; longer after ticks the loop skipped) under
        the commanded ``accel`` (without ``d``) and fuse the measurement: the rate too unless
        ``rate_std`` is None (a rate derived from the positions, not measured on its own, would
        count them twice), nothing where ``position_std`` is inf. Then test for a step; returns
        the new disturbance estimate."""
        if self.x is None or self.p is None:
            self.start(y, rate)
            return self.disturbance
        a, b, q = (self.a, self.b, self.q) if dt is None or abs(dt - self.period) < 1e-12 else self._model(dt)
        x = self.x @ a.T + accel[:, None] * b
        p = self.p if a is self.a else self._reprior(a, q)
        if not np.isfinite(position_std).all():  # nothing measured this tick: predict only
            self.x, self.p = x, self.a @ p @ self.a.T + self.q
            return self.disturbance
        r = self._r(position_std, rate_std)
        nz = r.shape[1]
        s = p[:, :nz, :nz] + r  # C P C^T + R
        gain = np.linalg.solve(s, p[:, :nz, :]).transpose(0, 2, 1)  # P C^T S^-1, S symmetric
        z = np.stack([y, rate], axis=1)[:, :nz]
        innovation = z - x[:, :nz]
        self.x = x + np.einsum("nij,nj->ni", gain, innovation)
        posterior = p - gain @ p[:, :nz, :]
        self.p = self.a @ posterior @ self.a.T + self.q  # the next update's prior
        self._detect(innovation[:, -1], s[:, -1, -1], b[nz - 1])
        return self.disturbance

    def _reprior(self, a: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The prior over ``dt`` instead of the period: the stored one is A P A^T + Q of the
        last posterior P, so undo the period's step and take ``dt``'s."""
        assert self.p is not None
        a_inv = np.linalg.inv(self.a)
        posterior = a_inv @ (self.p - self.q) @ a_inv.T
        return a @ posterior @ a.T + q

    def _detect(self, nu: np.ndarray, variance: np.ndarray, unit: float) -> None:
        """Two-sided CUSUM on the normalized innovation of the last measured component (an
        acceleration step D moves it by about D ``unit`` a tick); an alarm widens var(d)."""
        z = nu / np.sqrt(variance)
        self.g_up = np.maximum(0.0, self.g_up + z - self.slack)
        self.g_down = np.maximum(0.0, self.g_down - z - self.slack)
        live = (self.g_up > 0) | (self.g_down > 0)
        self.run_sum = np.where(live, self.run_sum + nu, 0.0)
        self.run_len = np.where(live, self.run_len + 1, 0.0)
        alarm = (self.g_up > self.threshold) | (self.g_down > self.threshold)
        if not alarm.any():
            return
        assert self.p is not None
        # the step's size from the mean innovation, less what noise alone gives a mean of
        # run_len innovations (2 standard deviations): a false alarm widens var(d) little
        count = np.maximum(self.run_len, 1.0)
        jump = np.maximum(np.abs(self.run_sum / count) - 2.0 * np.sqrt(variance / count), 0.0) / unit
        widened = np.minimum(self.p[:, 2, 2] + jump * jump, WIDEST * self.p0[:, 2, 2])
        self.p[:, 2, 2] = np.where(alarm, np.maximum(widened, self.p[:, 2, 2]), self.p[:, 2, 2])
        self.alarms += int(alarm.sum())
        self.g_up[alarm] = self.g_down[alarm] = 0.0
        self.run_sum[alarm] = self.run_len[alarm] = 0.0

    def gain(self, position_std: np.ndarray, rate_std: np.ndarray | None) -> np.ndarray:
        """(n, 3, nz) gain the next update would use, for the given measurement noise."""
        assert self.p is not None
        r = self._r(position_std, rate_std)
        nz = r.shape[1]
        return np.linalg.solve(self.p[:, :nz, :nz] + r, self.p[:, :nz, :]).transpose(0, 2, 1)
