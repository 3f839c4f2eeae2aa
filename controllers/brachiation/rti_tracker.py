"""Real-time iteration (RTI) of the brachiation swing OCP: one Gauss-Newton SQP step per tick (the
acados scheme) on paper 001's model, eq. (3), with RK4, warm-started from a planned swing.

Over N stages of one control period dt, with x_0 the measurement and x_{k+1} = F(x_k, u_k, dt),
|u_k| <= u_max, minimize the sum of squares of

    sqrt(q) (x_k - xr_k)                  k = 1..N   the plan's states (its shape of the swing)
    sqrt(r) (u_k - ur_k)                  k = 0..N-1 the plan's torque
    sqrt(w_line) max(0, hand_y(x_k) - c_k) k = 1..N   never above the line (soft), c_k = 0;
                                                     and no catch before the point: where the
                                                     catch rule could close the hand short of
                                                     its point (within its radius, more than
                                                     EARLY_GUARD short), c_k = -(band + EARLY_MARGIN)
    sqrt(q_hand) (hand(x_g) - goal)                  the plan's free hand at stage g: the
                                                     horizon's end, or the plan's grasp once
                                                     the horizon reaches it

Each tick: F, its Jacobians and the residuals' Jacobians at the guess (x̄, ū) in one call of
generated C code (:mod:`cablesim.codegen`), the shooting gaps kept; condensed to a dense QP in
the N input steps; the unconstrained step, else DAQP. The full step updates the guess, which is
shifted by one stage for the next tick (the stage is the control period: no resampling).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cablesim.codegen import compile_function
from cablesim.lazy import lazy_module
from cablesim.robots.brachiation.dynamics import LinkChain, free_hand_position
from cablesim.robots.brachiation.dynamics_symbolic import NX, NX_PIVOT, pivot_step_function, step_function
from controllers.common.condensing import condense
from controllers.common.qp import solve_dense

ca = lazy_module("casadi")

EARLY_GUARD = 0.02  # m: the hand this far short of its point and more keeps below the catch band ...
EARLY_MARGIN = 0.002  # m: ... by this much (the planned approach's depth: 22 mm, the band 20 mm)


@dataclass(frozen=True)
class RtiWeights:
    q_angle: float
    q_rate: float
    r: float
    q_hand: float
    w_line: float
    damping: float  # Levenberg-Marquardt: on each tick's change of the torque guess


def linearization(chain: LinkChain, n: int, substeps: int, moving_pivot: bool = False):
    """CasADi function (x̄ 6 x (N+1), ū 1 x N, dt, target 2, link masses 3) -> F 6 x N,
    A 6 x 6N, B 6 x N, line height at x̄_1..N (1 x N) and its gradient (6 x N), the hand's
    residual hand - target at x̄_1..N (2 x N) and its Jacobians (2 x 6N). The masses are an
    input so that an estimate of them (:mod:`controllers.brachiation.mass_estimate`) enters the
    prediction. With ``moving_pivot`` the state has the pivot's two more (8), and three more
    inputs in place of the masses (the chain's own): the line's local stiffness, damping and mass
    (:func:`~cablesim.robots.brachiation.dynamics_symbolic.pivot_state_derivative`)."""
    nx = NX_PIVOT if moving_pivot else NX
    x, u, dt, target = ca.SX.sym("x", nx), ca.SX.sym("u"), ca.SX.sym("dt"), ca.SX.sym("target", 2)
    masses = ca.SX.sym("masses", 3)
    if moving_pivot:  # the chain's own masses: a moving line's controllers estimate none
        line_sx = [ca.SX.sym("k"), ca.SX.sym("c"), ca.SX.sym("m")]
        nxt = pivot_step_function(chain, substeps)(x, u, dt, *line_sx)
        stage_in = [x, u, dt, *line_sx]
    else:
        nxt = step_function(chain, "rk4", substeps, masses=True)(x, u, dt, masses)
        stage_in = [x, u, dt, masses]
    stage = ca.Function("stage", stage_in, [nxt, ca.jacobian(nxt, x), ca.jacobian(nxt, u)])
    hand = free_hand_position(chain, x[:3], ca)
    line = ca.Function("line", [x], [hand[1], ca.jacobian(hand[1], x).T])
    end = ca.Function("end", [x, target], [hand - target, ca.jacobian(hand, x)])
    xs, us = ca.MX.sym("xs", nx, n + 1), ca.MX.sym("us", 1, n)
    dt_mx, target_mx = ca.MX.sym("dt"), ca.MX.sym("target", 2)
    line_mx = [ca.MX.sym("k"), ca.MX.sym("c"), ca.MX.sym("m")] if moving_pivot else []
    masses_mx = [] if moving_pivot else [ca.MX.sym("masses", 3)]
    f, a, b = stage.map(n, "serial")(
        xs[:, :n], us, ca.repmat(dt_mx, 1, n), *(ca.repmat(p, 1, n) for p in line_mx + masses_mx)
    )
    heights, grads = line.map(n, "serial")(xs[:, 1:])
    res, jac = end.map(n, "serial")(xs[:, 1:], ca.repmat(target_mx, 1, n))
    name = "brachiation_rti_pivot" if moving_pivot else "brachiation_rti"
    inputs = [xs, us, dt_mx, target_mx, *line_mx, *masses_mx]
    return ca.Function(name, inputs, [f, a, b, heights, grads, res, jac])


class RtiTracker:
    """The swing OCP of one chain; ``step`` does one RTI iteration."""

    def __init__(
        self,
        chain: LinkChain,
        n: int,
        substeps: int,
        u_max: float,
        weights: RtiWeights,
        response: float = 1.0,
        moving_pivot: bool = False,
    ):
        self.n, self.u_max, self.weights = n, u_max, weights
        self.moving_pivot = moving_pivot
        self.nx = nx = NX_PIVOT if moving_pivot else NX
        self.response = float(response)  # the motor's response k (controllers/common/actuator.py)
        if self.response < 1.0:  # the torque a motor of response k can reach from the last one
            self.rate_rows = np.eye(n) - (1.0 - self.response) * np.eye(n, k=-1)
        fn = linearization(chain, n, substeps, moving_pivot)
        self.compiled = compile_function(fn)
        self.interpreted = fn if self.compiled is None else None
        self.q = np.tile([weights.q_angle] * 3 + [weights.q_rate] * 3 + [0.0] * (nx - NX), n)
        self.r, self.w_line, self.damping = weights.r, weights.w_line, weights.damping
        self.end_weight = np.sqrt(weights.q_hand)
        self.nominal_masses = np.array(chain.masses, dtype=float)
        self.x_bar = np.zeros((n + 1, nx))
        self.u_bar = np.zeros(n)
        self.feedback = np.zeros(nx)  # d u_0 / d x_0 of the last QP (real-time fallback)

    def _linearize(self, dt: float, target: np.ndarray, line: tuple[float, ...], masses: np.ndarray):
        n, nx = self.n, self.nx
        if self.compiled is not None:
            f, a, b, heights, grads, res, jac = self.compiled.call_flat(
                self.x_bar.reshape(-1), self.u_bar, np.array([dt]), target, *(np.array([p]) for p in line),
                *([] if self.moving_pivot else [masses]),
            )  # fmt: skip
            a = a.reshape(n, nx, nx).transpose(0, 2, 1)
            return (
                f.reshape(n, nx),
                a,
                b.reshape(n, nx),
                heights,
                grads.reshape(n, nx),
                res.reshape(n, 2),
                jac.reshape(n, nx, 2).transpose(0, 2, 1),
            )
        assert self.interpreted is not None  # no compiled code: the CasADi function itself
        out = self.interpreted(
            self.x_bar.T, self.u_bar[None, :], dt, target, *line, *([] if self.moving_pivot else [masses])
        )
        f, a, b, heights, grads, res, jac = (np.asarray(o) for o in out)
        a = a.reshape(nx, n, nx).transpose(1, 0, 2)
        return f.T, a, b.T, heights.ravel(), grads.T, res.T, jac.reshape(2, n, nx).transpose(1, 0, 2)

    @property
    def states(self) -> np.ndarray:
        """The guess's chain states (N+1, 6), the pivot's left out."""
        return self.x_bar[:, :NX]

    def _reachable(self, level: float | None):
        """Rows R and bounds of R du for |u_k - (1 - k) u_(k-1)| <= k u_max (none for k >= 1)."""
        n = self.n
        if self.response >= 1.0:
            return np.zeros((0, n)), np.zeros(0), np.zeros(0)
        k, reach = self.response, self.response * self.u_max
        moved = self.rate_rows @ self.u_bar
        if level is None:  # the first stage is free
            rows, moved = self.rate_rows[1:], moved[1:]
        else:
            rows = self.rate_rows
            moved = moved - np.eye(n)[0] * (1.0 - k) * level
        return rows, -reach - moved, reach - moved

    def _ceiling(self, hand_x: np.ndarray, goal_stage: int, catch) -> np.ndarray:
        """c_k of the line rows (the module text): 0, and below the catch band where the hand at
        the guess is in the catch rule's reach short of its point, before the goal stage."""
        ceiling = np.zeros(self.n)
        if catch is None or not np.isfinite(catch[2]):
            return ceiling
        point, band, radius = catch
        early = (hand_x >= point - radius) & (hand_x <= point - EARLY_GUARD)
        early &= np.arange(1, self.n + 1) < goal_stage
        ceiling[early] = -(band + EARLY_MARGIN)
        return ceiling

    def warm_start(self, x_guess: np.ndarray, u_guess: np.ndarray) -> None:
        self.x_bar[:, :NX] = x_guess
        self.x_bar[:, NX:] = 0.0  # a moving pivot: at its equilibrium
        self.u_bar[:] = np.clip(u_guess, -self.u_max, self.u_max)

    def shift(self, x_next: np.ndarray, u_next: float) -> None:
        """The last solution moved on by one stage; the new last stage from the plan."""
        self.x_bar[:-1] = self.x_bar[1:]
        self.x_bar[-1, :NX] = x_next
        self.u_bar[:-1] = self.u_bar[1:]
        self.u_bar[-1] = np.clip(u_next, -self.u_max, self.u_max)

    def step(self, x_meas, x_ref, u_ref, dt: float, goal: np.ndarray, goal_stage: int, tracked: np.ndarray,
             level: float | None = None, line: tuple[float, ...] = (),
             masses: np.ndarray | None = None, catch: tuple[float, float, float] | None = None):  # fmt: skip
        """One RTI iteration; x_ref (N+1, 6), u_ref (N,); the free hand at ``goal`` at stage
        ``goal_stage`` (1..N); ``tracked`` (N,) the weight of each stage's state residual (0 past
        the plan's grasp, where it has no state to follow). With a slow motor (response k < 1)
        each stage's torque must be reachable from the last by a command in range,
        |u_k - (1 - k) u_(k-1)| <= k u_max, u_(-1) = ``level`` (the motor's now, when known).
        With a moving pivot, x_meas has its two states too and ``line`` is (k, c, m) under it; the
        pivot is predicted, not tracked. ``masses``: the chain's link masses to predict with (the
        model's where None). ``catch``: (the grasp point's x from the fixed hand, the catch rule's
        band and radius), for the stages short of the point (the module text). Returns (u_0, QP
        iterations, cost)."""
        n, nx = self.n, self.nx
        self.x_bar[0] = x_meas
        f, a, b, heights, grads, res, jac = self._linearize(
            dt, goal, line, self.nominal_masses if masses is None else np.asarray(masses, dtype=float)
        )
        gaps = f - self.x_bar[1:]
        condensed = condense(a, b.reshape(n, nx, 1), gaps)  # dx_(k+1) = Phi_k dx_0 + G_k dU + h_k
        g, h0, phi = condensed.inputs, condensed.offset, condensed.initial
        flat_g = g.reshape(n * nx, n)
        ref = np.pad(x_ref[1:], ((0, 0), (0, nx - NX)))
        track = (self.x_bar[1:] - ref).reshape(-1) + h0.reshape(-1)
        heights = heights - self._ceiling(res[:, 0] + goal[0], goal_stage, catch)
        over = heights + np.einsum("ki,ki->k", grads, h0) > 0.0  # the line rows that bind
        line_g = np.einsum("ki,kij->kj", grads[over], g[over])
        line_r = heights[over] + np.einsum("ki,ki->k", grads[over], h0[over])
        k = goal_stage - 1
        end_g = self.end_weight * jac[k] @ g[k]
        end_r = self.end_weight * (res[k] + jac[k] @ h0[k])
        q = self.q * np.repeat(tracked, nx)
        qg = flat_g * q[:, None]
        hess = (
            flat_g.T @ qg
            + self.w_line * line_g.T @ line_g
            + end_g.T @ end_g
            + (self.r + self.damping) * np.eye(n)
        )
        u_err = self.u_bar - u_ref
        grad = qg.T @ track + self.w_line * line_g.T @ line_r + end_g.T @ end_r + self.r * u_err
        cost = float(
            track @ (q * track) + self.w_line * line_r @ line_r + end_r @ end_r + self.r * u_err @ u_err
        )
        lo, hi = -self.u_max - self.u_bar, self.u_max - self.u_bar
        rows, row_lo, row_hi = self._reachable(level)
        du = -np.linalg.solve(hess, grad)
        iterations = 0
        moves = rows @ du
        if np.any(du < lo) or np.any(du > hi) or np.any(moves < row_lo) or np.any(moves > row_hi):
            result = solve_dense(hess, grad, lo, hi, rows, row_lo, row_hi)
            if not result.solved:  # the reachable set and the plan part ways (a fresh plan): the box alone
                result = solve_dense(hess, grad, lo, hi)
            du = result.x if result.x is not None else np.clip(du, lo, hi)
            iterations = result.iterations
        # d grad / d x_0 of this QP: its feedback gain, for a tick whose step comes too late
        sens = qg.T @ phi.reshape(n * nx, nx) + end_g.T @ (self.end_weight * jac[k] @ phi[k])
        sens += self.w_line * line_g.T @ np.einsum("ki,kij->kj", grads[over], phi[over])
        self.feedback = -np.linalg.solve(hess, sens)[0]
        self.u_bar = np.clip(self.u_bar + du, -self.u_max, self.u_max)
        self.x_bar[1:] += (g @ du) + h0
        return float(self.u_bar[0]), iterations, cost


@dataclass(frozen=True)
class TrackingNlp:
    """The OCP that :meth:`RtiTracker.step` takes one Gauss-Newton step of, written as an NLP for
    a general solver (IPOPT, the benchmark's peers): ``w = [x_1..x_N, u_0..u_{N-1}]``,
    ``p = [dt, x_0, x_ref_1..N, u_ref_0..N-1, goal, tracked_1..N, at_goal_1..N]`` (at_goal: 1 at
    the goal stage), the shooting gaps as equalities, ``|u| <= u_max`` as bounds."""

    nlp: dict
    n: int
    u_max: float

    def params(self, dt: float, x0, x_ref, u_ref, goal, goal_stage: int, tracked) -> np.ndarray:
        at_goal = (np.arange(1, self.n + 1) == goal_stage).astype(float)
        refs = [np.ravel(x_ref[1 : self.n + 1]), u_ref[: self.n], goal, tracked, at_goal]
        return np.concatenate([[dt], x0, *refs])

    def guess(self, x_guess: np.ndarray, u_guess: np.ndarray) -> np.ndarray:
        return np.concatenate([np.ravel(x_guess[1 : self.n + 1]), u_guess[: self.n]])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo = np.concatenate([np.full(NX * self.n, -np.inf), np.full(self.n, -self.u_max)])
        return lo, -lo

    def first_input(self, w) -> float:
        return float(np.asarray(w).ravel()[NX * self.n])


def tracking_nlp(chain: LinkChain, n: int, substeps: int, u_max: float, weights: RtiWeights) -> TrackingNlp:
    """:class:`TrackingNlp` of these weights (the damping, a property of the iteration, is not in
    the OCP)."""
    step = step_function(chain, "rk4", substeps)
    dt, x0 = ca.SX.sym("dt"), ca.SX.sym("x0", NX)
    xs = [x0] + [ca.SX.sym(f"x{k}", NX) for k in range(1, n + 1)]
    us = [ca.SX.sym(f"u{k}") for k in range(n)]
    x_ref, u_ref = ca.SX.sym("x_ref", NX, n), ca.SX.sym("u_ref", n)
    goal, tracked, at_goal = ca.SX.sym("goal", 2), ca.SX.sym("tracked", n), ca.SX.sym("at_goal", n)
    q = ca.DM([weights.q_angle] * 3 + [weights.q_rate] * 3)
    cost, gaps = 0, []
    for k in range(n):
        gaps.append(xs[k + 1] - step(xs[k], us[k], dt))
        e = xs[k + 1] - x_ref[:, k]
        hand = free_hand_position(chain, xs[k + 1][:3], ca)
        cost += tracked[k] * ca.dot(q * e, e) + weights.r * (us[k] - u_ref[k]) ** 2
        cost += weights.w_line * ca.fmax(0, hand[1]) ** 2 + at_goal[k] * weights.q_hand * ca.sumsqr(
            hand - goal
        )
    p = ca.vertcat(dt, x0, ca.vec(x_ref), u_ref, goal, tracked, at_goal)
    nlp = {"x": ca.vertcat(*xs[1:], *us), "p": p, "f": cost, "g": ca.vertcat(*gaps)}
    return TrackingNlp(nlp, n, u_max)
