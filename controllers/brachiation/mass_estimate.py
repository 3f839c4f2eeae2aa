r"""An online estimate of the robot's three link masses for the travelling controllers' prediction
(``controller.mass_estimate``): an extended Kalman filter whose state is the masses.

The links' centres of mass and inertias about them are the model's; paper 001's eq. (1)-(3) are
affine in the masses p = (m_arm1, m_arm2, m_body) (world labels: the chain of hand 2 has the two
arms exchanged). The masses are a random walk, and each tick's measured state is the model's
one-period prediction from the last tick's, under the torque that acted between them (the same
RK4 stage as the RTI's, :func:`~cablesim.robots.brachiation.dynamics_symbolic.step_function`):

$$
p_k = p_{k-1} + w_k,\quad w_k \sim \mathcal N(0, Q\,T), \qquad
x_k = F(x_{k-1}, u_{k-1}, T; p_k) + v_k,\quad v_k \sim \mathcal N(0, R),
$$

with $Q = \mathrm{diag}(\sigma_d\, \bar p)^2$ (``drift``, per second), $R$ the noise of one
prediction (``angle_noise``, ``rate_noise``: the sensors' noise and the model's own error over a
period) and the prior $\mathcal N(\bar p, \mathrm{diag}(\sigma_0 \bar p)^2)$ at the model's
masses $\bar p$ (``prior``). Each update is the EKF's, $H = \partial F / \partial p$ at the
current estimate:

$$
P^- = P + Q T,\quad S = H P^- H^T + R,\quad K = P^- H^T S^{-1},\quad
p \leftarrow p + K (x_k - F),\quad P \leftarrow (I - K H) P^-.
$$

A tick whose normalised innovation $e^T S^{-1} e$ exceeds ``gate`` is not used (the model does
not hold across it: a grasp or release, the joint stop, an obstacle), nor one whose last tick
had another fixed hand. The estimate is kept within ``bounds`` times the model's masses. On a
moving line the controllers keep the model's masses: the pivot's spring model of the line is
too rough to tell them by.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cablesim.codegen import compile_function
from cablesim.lazy import lazy_module
from cablesim.robots.brachiation.dynamics import LinkChain
from cablesim.robots.brachiation.dynamics_symbolic import NX, step_function
from cablesim.setting_fields import setting

ca = lazy_module("casadi")

CHAIN_ORDER = {1: [0, 1, 2], 2: [1, 0, 2]}  # world masses (arm 1, arm 2, body) -> the hand's chain


@dataclass(frozen=True)
class MassEstimateSettings:
    enabled: bool = setting(True, "estimate the link masses online and predict with the estimate")
    prior: float = setting(
        0.3, "prior standard deviation of each mass, a fraction of the model's", "", 0.0, 10.0
    )
    drift: float = setting(
        0.01, "random walk of each mass per square-root second, a fraction of the model's", "1/sqrt(s)",
        0.0, 10.0,
    )  # fmt: skip
    angle_noise: float = setting(
        1e-3, "standard deviation of one period's predicted joint angle", "rad", 0.0, 10.0, lo_open=True
    )
    rate_noise: float = setting(
        0.05, "standard deviation of one period's predicted joint rate", "rad/s", 0.0, 100.0, lo_open=True
    )
    gate: float = setting(
        50.0, "a tick whose normalised innovation (chi-square, 6 dof) exceeds this is not used", "", 0.0, 1e9,
        lo_open=True,
    )  # fmt: skip
    bounds: tuple[float, float] = setting(
        (0.5, 2.0), "the estimate stays within these factors of the model's masses", "", 0.0, 100.0
    )


def sensitivity_function(chain: LinkChain, substeps: int):
    """(x, u, dt, masses 3) -> (F, dF/dmasses): one stage of the RTI's prediction and its
    derivative in the chain's link masses."""
    x, u, dt, masses = ca.SX.sym("x", NX), ca.SX.sym("u"), ca.SX.sym("dt"), ca.SX.sym("masses", 3)
    nxt = step_function(chain, "rk4", substeps, masses=True)(x, u, dt, masses)
    return ca.Function("brachiation_mass_sensitivity", [x, u, dt, masses], [nxt, ca.jacobian(nxt, masses)])


class _Stage:
    """One hand's stage and sensitivity, compiled (or CasADi's own call without a compiler)."""

    def __init__(self, chain: LinkChain, substeps: int):
        self.fn = sensitivity_function(chain, substeps)
        self.compiled = compile_function(self.fn)

    def __call__(self, x, u: float, dt: float, masses) -> tuple[np.ndarray, np.ndarray]:
        if self.compiled is not None:
            f, jac = self.compiled.call_flat(x, np.array([u]), np.array([dt]), masses)
            return f.copy(), jac.reshape(3, NX).T.copy()
        f, jac = self.fn(x, u, dt, masses)
        return np.asarray(f).ravel(), np.asarray(jac)


class MassEstimator:
    """``update`` each tick with the measured state, ``acted`` with the torque sent; ``masses``
    is the estimate (world labels) and ``chain_masses(hand)`` its order in the hand's chain."""

    def __init__(
        self, chains: dict[int, LinkChain], substeps: int, period: float, settings: MassEstimateSettings
    ):
        self.settings, self.period, self.substeps = settings, period, substeps
        self.chains = chains
        self.nominal = np.array(chains[1].masses, dtype=float)
        self.stages: dict[int, _Stage] = {}
        s = settings
        self.noise = np.array([s.angle_noise**2] * 3 + [s.rate_noise**2] * 3)
        self.walk = np.diag((s.drift * self.nominal) ** 2 * period)
        self.lo, self.hi = s.bounds[0] * self.nominal, s.bounds[1] * self.nominal
        self.reset()

    def reset(self) -> None:
        self.masses = self.nominal.copy()
        self.covariance = np.diag((self.settings.prior * self.nominal) ** 2)
        self.last: tuple | None = None  # (phase, x) of the last tick
        self.u = 0.0  # the torque on theta2 since the last tick
        self.used = 0
        self.skipped = 0

    def prepare(self) -> None:
        """Every hand's stage built (generated and compiled, or read from the cache) before the
        run, not at the first tick of its first phase (30-40 ms)."""
        if self.settings.enabled:
            for hand in self.chains:
                self._stage(hand)

    def _stage(self, hand: int) -> _Stage:
        if hand not in self.stages:
            self.stages[hand] = _Stage(self.chains[hand], self.substeps)
        return self.stages[hand]

    def chain_masses(self, hand: int) -> np.ndarray:
        return self.masses[CHAIN_ORDER[hand]]

    def update(self, phase: tuple[int, int], x: np.ndarray) -> None:
        """The EKF's step (the module text) from the last tick to this one's measured state ``x``
        (the chain's), where both are of the same ``phase`` (fixed hand, grasps)."""
        last, self.last = self.last, (phase, np.array(x, dtype=float))
        if not self.settings.enabled or last is None or last[0] != phase:
            return
        hand = phase[0]
        order = CHAIN_ORDER[hand]
        predicted, jac = self._stage(hand)(last[1], self.u, self.period, self.masses[order])
        h = jac[:, order]  # d F / d (world masses): the order is its own inverse
        noise = self.noise
        prior = self.covariance + self.walk
        innovation_cov = h @ prior @ h.T + np.diag(noise)
        error = np.asarray(x, dtype=float) - predicted
        try:
            weighted = np.linalg.solve(innovation_cov, error)
        except np.linalg.LinAlgError:
            self.skipped += 1
            return
        if not np.isfinite(weighted).all() or error @ weighted > self.settings.gate:
            self.covariance = prior
            self.skipped += 1
            return
        gain = prior @ h.T @ np.linalg.inv(innovation_cov)
        self.masses = np.clip(self.masses + gain @ error, self.lo, self.hi)
        self.covariance = (np.eye(3) - gain @ h) @ prior
        self.covariance = 0.5 * (self.covariance + self.covariance.T)
        self.used += 1

    def acted(self, u: float) -> None:
        """The torque on theta2 that acts until the next tick (as the controller believes)."""
        self.u = float(u)
