"""``iol-lmpc``: input-output linearization + constraint mapping + linear MPC (paper 000, §4-5).

Each tick: measure the pose y and its rate, evaluate y'' = P(X) + W(X) u along the horizon
(§4, eq. 4) and map 0 <= u <= umax onto v (§5.1, ``mapping``) in one compiled call
(controllers/cable/horizon_map.py), solve the QP of eq. (10)-(14) through the QP layer (DAQP by
default; built once, warm-started; condensed, on a working set of its bound rows at long
horizons, or stage-wise with HPIPM: ``qp_form``), and apply tensions with W u = v_0 - P: eq. (16)
u = W^-1 (v_0 - P) with six cables, a tension distribution with more
(controllers/cable/tension_distribution.py; the exact mapping guarantees one exists).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Literal

import numpy as np

from cablesim.errors import SolverError
from cablesim.lazy import lazy_module
from cablesim.protocol import Status, StepResult
from cablesim.setting_fields import require, setting
from controllers.cable.lmpc_qp import (
    NY,
    CondensedLmpc,
    SlotMatrix,
    block_diagonal_slots,
    steady_state_target,
)
from controllers.cable.tension_distribution import Method, distribute, distribution_setting
from controllers.common.actuator import ActuatorInverse
from controllers.common.delay import InFlight
from controllers.common.disturbance_observer import DisturbanceKalman

# the solver stack, imported when the controller is built (not when it is named: cablesim list)
horizon_map = lazy_module("controllers.cable.horizon_map")
lmpc_stagewise = lazy_module("controllers.cable.lmpc_stagewise")
qp_layer = lazy_module("controllers.common.qp")

WORKING_SET_FROM = 50  # auto: the working-set form from this horizon on (the measured crossover)
WORKING_SET_ROWS = 48  # the working set's first size (it doubles when the binding rows need more)


def qp_form_for(settings: IolLmpcSettings) -> str:
    """The form ``auto`` stands for: condensed below WORKING_SET_FROM stages, the working set
    from there on (with DAQP). The stage-wise form is never chosen: measured slower than both
    at every horizon up to 200 (docs/controllers/iol-lmpc.md)."""
    if settings.qp_form != "auto":
        return settings.qp_form
    long = settings.horizon >= WORKING_SET_FROM and settings.qp_solver == "daqp"
    return "working-set" if long else "condensed"


@dataclass(frozen=True)
class IolLmpcSettings:
    horizon: int = setting(25, "N, prediction stages", "", 1, 200)
    q: float = setting(
        100.0,
        "Q = q I on the outputs (the paper: 1, see docs/controllers/iol-lmpc.md)",
        "",
        0.0,
        1e8,
        lo_open=True,
    )
    r: float = setting(1.0, "R = r I on the input increments", "", 0.0, 1e8)
    s: float = setting(0.01, "S = s I on the input's distance to its target", "", 0.0, 1e8)
    qs: float = setting(
        1.0, "Qs of the steady-state target calculation, eq. (15)", "", 0.0, 1e8, lo_open=True
    )
    mapping: Literal["exact", "box"] = setting(
        "exact", "tension bounds onto v: exact coupled rows or eq. (7)-(9)"
    )
    margin: float = setting(0.5, "kept from each tension bound (exact mapping)", "N", 0.0, 1e4)
    tension_distribution: Method = distribution_setting()
    terminal: Literal["soft", "hard"] = setting(
        "soft", "terminal condition: Riccati weight or the paper's equality"
    )
    terminal_weight: float = setting(1.0, "soft: multiple of the discrete Riccati solution", "", 0.0, 1e6)
    target: Literal["preview", "steady"] = setting("preview", "references along the horizon or eq. (15)")
    eps: float = setting(1e-5, "QP tolerance (OSQP eps_abs = eps_rel)", "", 1e-10, 0.1)
    max_iter: int = setting(4000, "QP solver iterations", "", 10, 10**7)
    qp_solver: Literal["osqp", "daqp"] = setting("daqp", "QP backend (controllers/common/qp/)")
    qp_form: Literal["auto", "condensed", "working-set", "stagewise"] = setting(
        "auto",
        "the QP's form: condensed (every bound row to the backend), working-set (condensed, the rows given "
        "to DAQP as they bind), stagewise (states and inputs per stage, HPIPM); auto: by the horizon",
    )
    codegen: bool = setting(
        True, "evaluate the horizon's mapping from generated C code (cached; numpy without a compiler)"
    )
    unconstrained_first: bool = setting(
        True,
        "skip the QP backend when the unconstrained optimum meets every bound (then it is the solution)",
    )
    offset_free: bool = setting(True, "estimate a constant output-acceleration disturbance and cancel it")
    delay: float = setting(
        0.0, "loop delay to compensate: the state is predicted this far ahead (controllers/common/delay.py)",
        "s", 0.0, 1.0,
    )  # fmt: skip
    actuator_response: float = setting(
        1.0, "the actuators' response k to compensate (controllers/common/actuator.py); 1: ideal",
        "", 0.0, 2.0, lo_open=True,
    )  # fmt: skip
    observer_accel_noise: float = setting(
        1.0, "offset-free observer: std of the white unmodelled output acceleration (model error)",
        "m/s^2, rad/s^2", 0.0, 1e4, lo_open=True,
    )  # fmt: skip
    observer_drift: float = setting(
        3.5, "offset-free observer: std of the disturbance's random walk, per square root of a second",
        "m/s^2/sqrt(s)", 0.0, 1e4, lo_open=True,
    )  # fmt: skip
    push_slack: float = setting(
        0.5, "push detector: CUSUM slack k, in standard deviations of the rate innovation", "", 0.0, 100.0
    )
    push_threshold: float = setting(
        3.0, "push detector: CUSUM alarm level h, in standard deviations (1e9: never)", "", 0.0, 1e9,
        lo_open=True,
    )  # fmt: skip

    def __post_init__(self):
        require(self.r + self.s > 0, "r + s must be > 0")
        require(
            self.qp_form != "working-set" or self.qp_solver == "daqp",
            "qp_form=working-set needs qp_solver=daqp",
        )


class IolLmpcController:
    robot = "cable"
    Settings = IolLmpcSettings
    compensates = {"delay": "delay", "actuator_response": "actuator_response"}  # for the battery

    def __init__(self, model, settings: IolLmpcSettings, period: float):
        self.dyn = model
        self.settings = settings
        self.period = period
        n = settings.horizon
        umax, umin = model.params.tension_max, model.params.tension_min
        margin = settings.margin if settings.mapping == "exact" else 0.0
        if np.any(umax - umin - 2 * margin <= 0):
            raise SolverError("margin leaves no room between the tension bounds")
        self.u_lo = umin + margin
        self.u_hi = umax - margin
        self.umin, self.umax = umin, umax
        self.qp_form = qp_form_for(settings)
        self.horizon_map = horizon_map.HorizonMap(
            model, n, settings.mapping, self.u_lo, self.u_hi, settings.codegen
        )
        soft_weight = settings.terminal_weight if settings.terminal == "soft" else 0.0
        self.qp = CondensedLmpc(period, n, settings.q, settings.r, settings.s, soft_weight)
        self.fallback_qp = (
            CondensedLmpc(period, n, settings.q, settings.r, settings.s, max(settings.terminal_weight, 1.0))
            if settings.terminal == "hard"
            else None
        )
        self.in_flight = InFlight(settings.delay, period, period)  # v: exact steps of the double integrator
        self.actuator = ActuatorInverse(settings.actuator_response, umin, umax)
        self.observer = DisturbanceKalman(
            NY, period, settings.observer_accel_noise, settings.observer_drift,
            settings.push_slack, settings.push_threshold,
        )  # fmt: skip
        self.problem = self._build(self.qp, hard=settings.terminal == "hard")
        self.fallback = self._build(self.fallback_qp, hard=False) if self.fallback_qp else None
        self.reset(None)

    # -- problem construction --------------------------------------------------------------
    def _build(self, qp: CondensedLmpc, hard: bool):
        n = self.settings.horizon
        nv = n * NY
        k = self.horizon_map.k
        extra = qp.last_rows if hard else None
        if self.settings.mapping == "exact":
            slots = block_diagonal_slots(n, NY, extra, rows=k)
            block_vals = np.tile(np.eye(k, NY).ravel(), n)
        else:
            rows = np.arange(nv)
            n_extra = 0 if extra is None else extra.shape[0]
            er, ec = (a.ravel() for a in np.meshgrid(np.arange(n_extra), np.arange(nv), indexing="ij"))
            slots = SlotMatrix(
                np.concatenate([rows, nv + er]), np.concatenate([rows, ec]), (nv + n_extra, nv)
            )
            block_vals = np.ones(nv)
        values = block_vals if extra is None else np.concatenate([block_vals, extra.ravel()])
        a_mat = slots.with_values(values)
        m = a_mat.shape[0]
        solver = qp_layer.QpSolver(
            qp_layer.backend_options(self.settings.qp_solver, self.settings.eps, self.settings.max_iter),
            qp_layer.KroneckerHessian(qp.hessian1, NY),
            a_mat,
            unconstrained_first=self.settings.unconstrained_first,
            working_set=WORKING_SET_ROWS if self.qp_form == "working-set" else 0,
        )
        stagewise = None
        if self.qp_form == "stagewise":
            stagewise = lmpc_stagewise.StagewiseLmpc(
                qp, hard, eps=min(self.settings.eps, 1e-6), max_iter=200, rows_per_stage=k
            )
        box_values = np.ones(n * NY)
        return {
            "qp": qp,
            "solver": solver,
            "stagewise": stagewise,
            "slots": slots,
            "extra": extra,
            "hard": hard,
            "m": m,
            "box_values": box_values,
        }

    # -- protocol --------------------------------------------------------------------------
    def reset(self, observation) -> None:
        self.plan: np.ndarray | None = None  # predicted [y; y_dot] for j = 1..N from the last solve
        self.v_plan = None
        self.v_prev = np.zeros(NY)
        self.d_hat = np.zeros(NY)  # estimated disturbance on y'' (offset-free)
        self._states = np.zeros((self.settings.horizon, 2 * NY))
        self.in_flight.reset()
        self.actuator.reset()
        self.observer.reset()
        for problem in (self.problem, self.fallback):
            if problem is not None:
                problem["solver"].forget()
                if problem["stagewise"] is not None:
                    problem["stagewise"].forget()
        self.last_t: float | None = None  # the last tick's time (ticks the loop skipped leave a gap)

    def _targets(self, t: float, reference):
        n, dt = self.settings.horizon, self.period
        if self.settings.target == "preview":
            pose, rate, acc = reference.sample(t + dt * np.arange(n + 1))
            return np.hstack([pose[1:], rate[1:]]), acc[:n]
        pose, _, _ = reference.sample(t)
        xi_d, v_d = steady_state_target(self.qp.a, self.qp.b, pose[0], qs=self.settings.qs)
        return np.tile(xi_d, (n, 1)), np.tile(v_d, (n, 1))

    def _horizon_states(self, xi0):
        """X(k+j|k-1) from the previous solution (eq. 9), (n, 12); X(k|k) is the measurement."""
        states = self._states
        states[0] = xi0
        # eq. (8): on the first tick, the current state over the whole horizon
        states[1:] = xi0 if self.plan is None else self.plan[1 : self.settings.horizon]
        return states

    def step(self, obs) -> StepResult:
        t = obs.t
        # what acted over the last interval: the v's that arrived then, under a delay
        acting = self.in_flight.mean_command(t - self.period, t) if self.in_flight.delay > 0 else None
        xi0 = np.concatenate([obs.pose, obs.pose_rate])
        if self.settings.offset_free:
            self._update_disturbance(obs, self.v_prev if acting is None else acting)
            if obs.estimate is not None:  # from the lengths: the observer's own [y, y'] (with d)
                xi0 = self.observer.pose_and_rate()
        if self.in_flight.delay > 0:  # the state when this tick's v starts to act, under the v's in flight
            xi0 = self.in_flight.predict(xi0, t, lambda x, v: np.concatenate([x[NY:], v]))
            t += self.in_flight.delay
        xi_ref, v_ref = self._targets(t, obs.reference)
        states = self._horizon_states(xi0)
        # W u = v - P - d_hat: the mapped bounds use the disturbance estimate
        drift, gain, inverse, rows, lo, hi = self.horizon_map(states, self.d_hat)
        self.last_qp = {
            "xi0": xi0,
            "xi_ref": xi_ref,
            "v_ref": v_ref,
            "v_prev": self.v_prev.copy(),
            "drift": drift.copy(),
            "rows": rows.copy(),
            "lo": lo.copy(),
            "hi": hi.copy(),
        }  # this tick's QP data, for benchmarks
        result = self._solve(self.problem, xi0, xi_ref, v_ref, rows, lo, hi)
        status = Status.OK
        if not result["solved"] and self.fallback is not None:
            result = self._solve(self.fallback, xi0, xi_ref, v_ref, rows, lo, hi)
            status = Status.SOFTENED
        if not result["solved"]:
            if self.v_plan is None:
                raise SolverError(f"OSQP failed on the first tick ({result['status']})")
            v = np.vstack([self.v_plan[1:], self.v_plan[-1:]])  # hold the shifted last plan
            status = Status.FALLBACK
        else:
            v = result["x"].reshape(-1, NY)
        self.last_qp["v0"] = v[0].copy()
        u, distributed = self._tensions(gain[0], inverse[0], v[0] - drift[0])  # eq. (16)
        self.v_plan = v
        self.v_prev = v[0]
        self.in_flight.record(obs.t, v[0])
        self.plan = plan = self.qp.predict(xi0, v)
        return StepResult(
            command=self.actuator.command(u),
            cost=result["cost"],
            status=status,
            detail=result["status"],
            solver_iterations=result["iter"],
            solver_time_s=result["solve_time"],
            prediction=plan[:, :NY],
            extra={
                "tension_distribution_ok": float(distributed),
                "disturbance_norm": math.sqrt(self.d_hat @ self.d_hat),
                "v0_norm": math.sqrt(v[0] @ v[0]),
                "qp_update_time_s": result["update_time"],
            },
        )

    def _tensions(self, gain: np.ndarray, inverse: np.ndarray, accel: np.ndarray) -> tuple[np.ndarray, bool]:
        """Tensions with W u = ``accel`` within the margin's bounds, else within the bounds
        (the box mapping's v may need tensions outside: then the method's best effort); the
        base cables' W_B^-1 accel is the particular solution (with six cables, the answer)."""
        method = self.settings.tension_distribution
        particular = np.zeros(gain.shape[1])
        particular[self.horizon_map.base_index] = inverse @ accel
        found = distribute(method, gain, accel, self.u_lo, self.u_hi, particular)
        if not found.feasible:
            found = distribute(method, gain, accel, self.umin, self.umax, particular)
        return found.tensions, found.feasible

    def _update_disturbance(self, obs, acting: np.ndarray) -> None:
        """Offset-free estimate of a disturbance d on y'' = P + W u + d: with
        u = W^-1 (v - P - d_hat) the plant gives y'' = (v - d_hat) + d, so the acceleration
        known over the last tick is the v that acted then (with a delay, the v's that arrived)
        less the d_hat it was computed with. A Kalman filter per output on [y, y', d]
        (controllers/common/disturbance_observer.py) fuses the measured pose and rate with the
        noise the sensing path states (exact: the floors), and a CUSUM on its innovations
        widens var(d) for a push."""
        estimate = obs.estimate
        if estimate is not None:  # measured lengths: the FK pose, the one white measurement
            y, rate, pose_std, rate_std = estimate.fk.pose, obs.pose_rate, estimate.fk_std, None
        else:
            y, rate = obs.pose, obs.pose_rate
            pose_std = np.zeros(NY) if obs.pose_std is None else obs.pose_std
            rate_std = np.zeros(NY) if obs.rate_std is None else obs.rate_std
        dt = None if self.last_t is None else obs.t - self.last_t
        self.last_t = obs.t
        self.d_hat = self.observer.step(acting - self.d_hat, y, rate, pose_std, rate_std, dt)

    def _solve(self, problem, xi0, xi_ref, v_ref, rows, lo, hi):
        """One QP: the mapping's rows (n, k, 6) and bounds (n, k) from the horizon map."""
        qp = problem["qp"]
        q, constant = qp.objective_terms(xi0, xi_ref, v_ref, self.v_prev)
        exact = self.settings.mapping == "exact"
        values = rows.reshape(-1) if exact else problem["box_values"]
        lo, hi = lo.ravel(), hi.ravel()
        if problem["hard"]:
            target = xi_ref[-1] - qp.a_pow_n @ xi0
            values = np.concatenate([values, problem["extra"].ravel()])
            lo, hi = np.concatenate([lo, target]), np.concatenate([hi, target])
        if problem["stagewise"] is not None:
            return self._solve_stagewise(problem, q, constant, values, lo, hi, xi0, xi_ref, v_ref, rows)
        solver = problem["solver"]
        a_values = problem["slots"].csc_values(values) if exact else None
        solver.update(q=q, l=lo, u=hi, a_values=a_values)
        if self.v_plan is not None:
            solver.warm_start(np.vstack([self.v_plan[1:], self.v_plan[-1:]]).ravel())
        res = solver.solve()
        return {
            "solved": res.solved,
            "status": res.detail,
            "x": res.x,
            "iter": res.iterations,
            "cost": res.objective + constant,
            "solve_time": res.solve_time_s,
            "update_time": res.update_time_s,
        }

    def _solve_stagewise(self, problem, q, constant, values, lo, hi, xi0, xi_ref, v_ref, rows):
        """The same QP in stage-wise form (HPIPM), after the condensed form's unconstrained
        optimum where it meets every row; the cost is reported as the condensed form's."""
        qp, start = problem["qp"], time.perf_counter()
        x = qp.unconstrained(q)
        detail, iterations = "unconstrained optimum meets the bounds", 0
        ax = problem["slots"].with_values(values) @ x
        if not (self.settings.unconstrained_first and (ax >= lo).all() and (ax <= hi).all()):
            sw = problem["stagewise"]
            n, k = self.settings.horizon, rows.shape[1]
            target = xi_ref[-1] if problem["hard"] else None
            sw.update(xi0, xi_ref, v_ref, self.v_prev, rows, lo[: n * k].reshape(n, k),
                      hi[: n * k].reshape(n, k), target)  # fmt: skip
            if self.v_plan is not None:
                sw.warm_start(self.v_plan, self.plan)
            res = sw.solve()
            if not res.solved:
                return {"solved": False, "status": res.detail, "x": None, "iter": res.iterations,
                        "cost": math.nan, "solve_time": res.solve_time_s, "update_time": 0.0}  # fmt: skip
            x, detail, iterations = res.x, res.detail, res.iterations
        vm = x.reshape(-1, NY)
        cost = 0.5 * float(np.vdot(vm, qp.hessian1 @ vm)) + float(q @ x) + constant
        return {"solved": True, "status": detail, "x": x, "iter": iterations, "cost": cost,
                "solve_time": time.perf_counter() - start, "update_time": 0.0}  # fmt: skip
