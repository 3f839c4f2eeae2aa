"""The five-cable recovery's path to rest (controllers/cable/five_cable_recovery.py): on the tick a
cable is detected slack, the motion that brings the platform to rest with the least excursion,
by one optimal control problem.

From the state at detection x0 = [y; y'] (pose and rate, paper 000 eq. 4), over a duration T in
``path_stages`` stages of h = T / path_stages (one RK4 step a stage, the six tensions held per stage, the
failed ones bounded to 0), IPOPT solves

    min  e / EXCURSION_SCALE + TENSION_WEIGHT |u|^2 + CHANGE_WEIGHT sum_k |u_(k+1) - u_k|^2
         + RATE_WEIGHT h sum_k |y'_k|^2
    s.t. x_(k+1) = F(x_k, u_k),  x_0 = x0,  0 <= u_k <= umax,
         |p_k - p0|^2 <= e                            (e: the squared excursion from p0),
         cos(roll_k) cos(pitch_k) >= cos(tilt_max)     (the tilt of the platform's z axis),
         y'_N = 0,  P(y_N, 0) + W(y_N) u_(N-1) = 0      (at rest at the end, on the last tensions),
         u_(N-1) within tension_margin of its bounds    (a resting pose with margins).

The end is a static equilibrium on the five cables, so the plan chooses the resting orientation
(typically 40-60 deg of yaw away) and the path there together: the statics alone
(:mod:`cablesim.robots.cable.five_cable_statics`) cannot tell how far the turn carries the
platform. The change weight keeps the tensions from switching bang-bang between stages, which
the recovery's MPC, on a grid shifted by each tick, could not follow.

The settings are ``controller.recovery.path_*`` (:class:`RecoverySettings`); tilt_max is
``path_tilt_max``, under the recovery criterion by its margin. The durations of ``path_times``
are tried in turn, the first whose excursion is at most ``excursion_accept`` kept (else the
least): a short one rests soonest where the statics allow
it, a longer one turns the platform with less travel where they do not. Each solve starts from
the platform held still at x0's pose, with the tensions of
``path_guess_tensions`` in turn. The four weights of the cost define the problem (they shape
its compiled code) and are constants here.

The NLP is built once per model and its functions compiled to C
(:func:`cablesim.codegen.compile_nlp`, cached: about a minute the first time, then 0.2-2.4 s a
plan, median 0.35 s, instead of 2-10 s interpreted)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from cablesim.codegen import compile_nlp
from cablesim.integrators import rk4_step
from cablesim.lazy import lazy_module
from cablesim.robots.cable.dynamics_symbolic import output_map
from controllers.cable.recovery_settings import RecoverySettings

ca = lazy_module("casadi")

EXCURSION_SCALE = 0.1  # m: the squared excursion e is weighed as e / EXCURSION_SCALE
CHANGE_WEIGHT = 3e-6  # N^-2 m: on the tensions' change from stage to stage (a path the MPC can follow)
TENSION_WEIGHT = 1e-7  # N^-2 m: regularizes the tensions' choice
RATE_WEIGHT = 1e-4  # s^-1 per (m/s)^2: a calm path among those of equal excursion


@dataclass(frozen=True)
class RecoveryPath:
    """States (path_stages + 1, 12) and six tensions (path_stages, 6) on stages of ``step`` s from ``t0``;
    its excursion from p0; ``terminal``: the recovery MPC's terminal weight at its end, where
    computed off the tick (None: the MPC computes it)."""

    t0: float
    step: float
    states: np.ndarray
    tensions: np.ndarray
    excursion: float
    terminal: np.ndarray | None = None

    def states_at(self, t: np.ndarray | float) -> np.ndarray:
        """The states at times ``t`` (interpolated between nodes; the end state after it)."""
        grid = (np.asarray(t, float) - self.t0) / self.step
        nodes = np.arange(len(self.states))
        return np.stack([np.interp(grid, nodes, column) for column in self.states.T], axis=-1)

    def moved(self, t0: float, position: np.ndarray) -> RecoveryPath:
        """The same path from ``t0``, its positions moved so that it starts at ``position`` (a
        template placed where the cable snapped)."""
        states = self.states.copy()
        states[:, :3] += np.asarray(position, float) - states[0, :3]
        return dataclasses.replace(self, t0=t0, states=states)


class RecoveryPlanner:
    """``RecoveryPlanner(dyn, settings)(t0, x0, p0, failed)`` -> :class:`RecoveryPath`, or None
    where no duration of ``path_times`` gives one (IPOPT finds the problem infeasible from x0, or
    does not converge within ``path_max_iter`` from any first guess)."""

    def __init__(self, dyn, settings: RecoverySettings):
        self.umax = np.asarray(dyn.params.tension_max, float)
        self.settings = settings
        self.solver = self._build(dyn)

    def _build(self, dyn):
        n = self.settings.path_stages
        xs, us = ca.SX.sym("x", 12), ca.SX.sym("u", 6)
        drift, gain, _ = output_map(dyn)(xs[:6], xs[6:])
        rate = ca.Function("rate", [xs, us], [ca.vertcat(xs[6:], drift + gain @ us)])
        xm, um, hm = ca.MX.sym("x", 12), ca.MX.sym("u", 6), ca.MX.sym("h")  # RK4 of calls: small code
        step = ca.Function("step", [xm, um, hm], [rk4_step(rate, xm, um, hm)])
        x, u, e = ca.MX.sym("X", 12, n + 1), ca.MX.sym("U", 6, n), ca.MX.sym("e")
        params = ca.MX.sym("p", 16)  # x0, p0, h
        h = params[15]
        offsets = x[:3, :] - ca.repmat(params[12:15], 1, n + 1)
        g = [
            ca.vec(x[:, 0] - params[:12]),
            ca.vec(x[:, 1:] - step.map(n)(x[:, :-1], u, h)),
            ca.vec(ca.cos(x[3, :]) * ca.cos(x[4, :])),  # >= cos(tilt_max)
            ca.vec(ca.sum1(offsets**2) - e),  # <= 0
            x[6:, n],
            rate(x[:, n], u[:, n - 1])[6:],
        ]
        cost = (
            e / EXCURSION_SCALE
            + TENSION_WEIGHT * ca.sumsqr(u)
            + CHANGE_WEIGHT * ca.sumsqr(ca.diff(u, 1, 1))
            + RATE_WEIGHT * h * ca.sumsqr(x[6:, :])
        )
        nlp = {"x": ca.vertcat(ca.vec(x), ca.vec(u), e), "f": cost, "g": ca.vertcat(*g), "p": params}
        options = {
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "print_time": False,
            "show_eval_warnings": False,
            "ipopt.max_iter": self.settings.path_max_iter,
        }
        interpreted = ca.nlpsol("five_cable_recovery_path", "ipopt", nlp, options)
        library = compile_nlp(interpreted, "the five-cable recovery's path planner (about a minute)")
        if library is None:
            return interpreted
        return ca.nlpsol("five_cable_recovery_path", "ipopt", str(library), options)

    def _bounds(self, failed: np.ndarray) -> dict:
        n, inf, margin = self.settings.path_stages, np.inf, self.settings.tension_margin
        umax = np.where(failed, 0.0, self.umax)
        u_lo, u_hi = np.zeros((n, 6)), np.tile(umax, (n, 1))
        u_lo[-1] = np.where(failed, 0.0, margin)  # at rest: the margins
        u_hi[-1] = np.where(failed, 0.0, umax - margin)
        dynamics = 12 * (n + 1)
        return {
            "lbx": np.concatenate([np.full(dynamics, -inf), u_lo.ravel(), [0.0]]),
            "ubx": np.concatenate([np.full(dynamics, inf), u_hi.ravel(), [inf]]),
            "lbg": np.concatenate(
                [
                    np.zeros(dynamics),
                    np.full(n + 1, math.cos(self.settings.path_tilt_max)),
                    np.full(n + 1, -inf),
                    np.zeros(12),
                ]
            ),
            "ubg": np.concatenate([np.zeros(dynamics), np.full(n + 1, inf), np.zeros(n + 1), np.zeros(12)]),
        }

    def __call__(self, t0: float, x0: np.ndarray, p0: np.ndarray, failed: np.ndarray) -> RecoveryPath | None:
        """The path of the first duration of ``path_times`` whose excursion is at most
        ``excursion_accept``, else the one of least excursion."""
        failed = np.asarray(failed, bool)
        bounds = self._bounds(failed)
        best = None
        for duration in self.settings.path_times:
            path = self._solve(t0, np.asarray(x0, float), np.asarray(p0, float), failed, duration, bounds)
            if path is not None and (best is None or path.excursion < best.excursion):
                best = path
            if best is not None and best.excursion <= self.settings.excursion_accept:
                break
        return best

    def _solve(self, t0, x0, p0, failed, duration, bounds) -> RecoveryPath | None:
        n = self.settings.path_stages
        x_guess = np.tile(np.concatenate([x0[:6], np.zeros(6)]), (n + 1, 1))
        x_guess[0] = x0
        params = np.concatenate([x0, p0, [duration / n]])
        for share in self.settings.path_guess_tensions:
            u_guess = np.tile(np.where(failed, 0.0, share * self.umax), (n, 1))
            guess = np.concatenate([x_guess.ravel(), u_guess.ravel(), [0.0]])
            result = self.solver(x0=guess, p=params, **bounds)
            if self.solver.stats()["success"]:
                break
        else:
            return None
        w = np.asarray(result["x"]).ravel()
        states = w[: 12 * (n + 1)].reshape(n + 1, 12)
        tensions = np.clip(w[12 * (n + 1) : -1].reshape(n, 6), 0.0, np.where(failed, 0.0, self.umax))
        excursion = math.sqrt(max(float(w[-1]), 0.0))
        return RecoveryPath(t0, duration / n, states, tensions, excursion)
