"""``nmpc``: nonlinear MPC of the brachiation robot's shoulder torque (paper 001, §III-IV).

Two presets of one multiple-shooting OCP (:mod:`controllers.brachiation.nmpc_ocp`):

* ``paper``: the paper's problem as written: explicit Euler (eq. 18), N = 4 stages of one
  sampling interval T (``sample_time``, default the control period), cost (19) with
  Q = 30 I, R = 0.15 on the free hand's position error to the target grasp point,
  |u| <= 30 N m, |theta_i| <= 4 pi / 3. The paper scenarios set T = 0.4 s and RK4.
* ``swing`` (default): one whole swing per phase. After each grasp a catch time
  ``swing_time`` ahead is planned; the N stages (RK4) span the time left to it (never less
  than ``min_horizon_time``), the cost weighs torque and the hand error along the way and, at
  the end, the hand's error and velocity. Re-solved every tick from the measured state,
  warm-started from the previous plan resampled onto the new stage grid.

With ``solver=sqpmethod`` the paper preset convexifies the Hessian (eigen-clip) on a phase's
cold start only; its warm-started ticks take the exact Hessian (``convexify``), and a warm solve
that fails is solved again convexified. ``codegen`` runs the whole sqpmethod as generated C.

``cold_starts`` adds solves from the measured state at each sample, the torque held at each
given fraction of u_max over the horizon (the states rolled out on the prediction model); the
lowest-cost converged solution of these and the warm-started solve is applied. The OCP is not
convex: from the shifted last plan alone the paper preset settles in a fold (the cost's nearest
local minimum, docs/robots/brachiation.md), which starts from a whole-horizon push avoid.

A solve that fails, or that exceeds ``wall_time_cap`` of wall time, is replaced by the last
feasible plan shifted by one tick; each such tick is counted (status and ``failed``). The
swing preset plans a new swing from a cold start when a catch is ``retry_after`` late or
after ``reset_after_failures`` failed solves in a row. fatrop
can hang after a diverging iterate, so it runs in a worker process that is killed after
``kill_after`` seconds (status ``guard_timeout``).
"""

from __future__ import annotations

import functools
import json
import time
from dataclasses import replace

import numpy as np

from cablesim.errors import SettingsError, SolverError
from cablesim.protocol import Status, StepResult
from cablesim.robots.brachiation.dynamics import (
    BrachiationModel,
    LinkChain,
    free_hand_position,
    wrap_angle,
)
from cablesim.robots.brachiation.dynamics_symbolic import NX, step_function
from controllers.brachiation.nmpc_ocp import OcpProblem, OcpWeights, build_ocp, solver_options
from controllers.brachiation.nmpc_settings import NmpcSettings


def catch_pose(chain: LinkChain, target: np.ndarray, theta_now: np.ndarray) -> np.ndarray:
    """Joint angles with the free hand on ``target`` (shoulder below the line) and the body
    hanging, each angle taken nearest to its current value: the swing's initial guess."""
    d = float(np.linalg.norm(target))
    reach = chain.l1 + chain.l2
    d = min(max(d, abs(chain.l1 - chain.l2) + 1e-6), reach - 1e-6)
    direction = np.arctan2(target[1], target[0])
    cos_a = (chain.l1**2 + d**2 - chain.l2**2) / (2 * chain.l1 * d)
    theta1 = direction - np.arccos(np.clip(cos_a, -1.0, 1.0))  # shoulder below the line
    shoulder = chain.l1 * np.array([np.cos(theta1), np.sin(theta1)])
    to_hand = np.arctan2(target[1] - shoulder[1], target[0] - shoulder[0])
    raw = np.array([theta1, to_hand - theta1, -np.pi / 2 - theta1])
    nearest = theta_now + np.mod(raw - theta_now + np.pi, 2 * np.pi) - np.pi
    nearest[1] = wrap_angle(raw[1])  # the shoulder joint has stops: never a full turn
    return nearest


@functools.lru_cache(maxsize=16)
def _built_ocp(problem: OcpProblem, opts_json: str, hessian, convexify, guard, codegen, tol):
    """The OCP of these settings,
    built once per process (a sweep's worker reuses it from run to run; the NLP solver keeps no
    state between calls, every guess is passed in). With
    ``convexify="cold-start"``, sqpmethod's warm-started solves take the exact Hessian
    unconvexified (quadratic convergence near the last solution: 3 iterations against 9 on
    ``brachiation-sim1``); a cold start keeps eigen-clip, which finds IPOPT's optimum."""
    solver = problem.solver
    warm = {"convexify_strategy": "none"} if solver == "sqpmethod" and convexify == "cold-start" else None
    ocp = build_ocp(problem, json.loads(opts_json), hessian, warm)
    if guard > 0:
        ocp.guard_with(guard)
    if codegen:  # without a C compiler: the interpreted solver, with one message
        ocp.compile(tol)
    return ocp


def _cost_if_converged(sol, stats) -> float:
    """A solve's cost, or +inf when it did not converge to a finite answer."""
    cost = float(np.asarray(sol["f"], dtype=float).ravel()[0])
    success = bool(stats.get("success", False)) and np.all(np.isfinite(np.asarray(sol["x"], dtype=float)))
    return cost if success and np.isfinite(cost) else np.inf


def _fingerprint(obs) -> bytes:
    """What the tick's OCP depends on in an observation."""
    return np.concatenate(
        [[obs.t, obs.fixed_hand, obs.grasps], obs.theta, obs.theta_dot, obs.target_relative]
    ).tobytes()


class NmpcController:
    robot = "brachiation"
    Settings = NmpcSettings

    def __init__(self, model: BrachiationModel, settings: NmpcSettings, period: float):
        if not isinstance(model, BrachiationModel):
            raise SolverError("nmpc needs the brachiation robot's model")
        self.model = model
        self.settings = settings
        self.cfg = settings.resolved()
        self.period = period
        cfg = self.cfg
        self.sample_time = period if cfg.sample_time is None else cfg.sample_time
        ratio = self.sample_time / period
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise SettingsError(
                f"controller.sample_time={self.sample_time:g} s is not a multiple of the run "
                f"period {period:g} s"
            )
        weights = OcpWeights(
            cfg.q,
            cfg.r,
            cfg.terminal_weight,
            cfg.terminal_velocity_weight,
            time_weighted=cfg.preset == "swing",
            soft_weight=cfg.soft_weight,
        )
        opts = solver_options(cfg.solver, cfg.max_iter, cfg.tol, cfg.wall_time_cap)
        guard = cfg.kill_after if cfg.solver == "fatrop" and cfg.kill_after > 0 else 0.0
        self.ocps = {
            hand: _built_ocp(
                OcpProblem(
                    chain=chain,
                    n=cfg.horizon,
                    weights=weights,
                    integrator=cfg.integrator,
                    substeps=cfg.substeps,
                    u_max=model.torque_max,
                    theta_max=model.theta_max - cfg.limit_margin,
                    solver=cfg.solver,
                ),
                json.dumps(opts, sort_keys=True),
                cfg.hessian,
                cfg.convexify,
                guard,
                cfg.codegen,
                cfg.tol,
            )
            for hand, chain in model.chains.items()
        }
        self.rollout_steps = {  # the cold starts' rollouts: built only when there are any
            hand: step_function(chain, cfg.integrator, cfg.substeps)
            for hand, chain in model.chains.items()
            if cfg.cold_starts
        }
        self.reset(None)

    def reset(self, observation) -> None:
        self.plan: tuple | None = None  # (times from the plan's start, states, inputs, start time)
        self.phase_key: tuple | None = None
        self.catch_time = 0.0  # set by the first phase (_solve)
        self.lam_g: np.ndarray | None = None
        self.fallbacks = 0
        self.failed_in_a_row = 0
        self.replans = 0
        # (phase, the last solve's result as a held tick, when the next sample is due)
        self.held: tuple | None = None
        # The first tick's solve is a cold start (5x a warm tick on brachiation-traverse): it is
        # made here, from the initial observation, before the run's clock starts, and used by
        # the first step if that step sees the same observation.
        self.first = None if observation is None else (_fingerprint(observation), self._solve(observation))

    # -- horizon ---------------------------------------------------------------------------
    def _stage_length(self, obs) -> float:
        if self.cfg.preset == "paper":
            return self.sample_time
        remaining = self.catch_time - obs.t
        if remaining < -self.cfg.retry_after:  # the catch was missed: plan a new swing, cold
            self._replan(obs.t)
            remaining = self.cfg.swing_time
        return max(remaining, self.cfg.min_horizon_time) / self.cfg.horizon

    def _replan(self, t: float) -> None:
        self.catch_time = t + self.cfg.swing_time
        self.plan = None
        self.lam_g = None
        self.replans += 1

    def _initial_guess(self, ocp, obs, x_meas, dt) -> np.ndarray:
        n = self.cfg.horizon
        times = dt * np.arange(n + 1)
        if self.plan is not None:
            p_times, p_states, p_inputs, p_start = self.plan
            shifted = times + (obs.t - p_start)
            xs = np.column_stack([np.interp(shifted, p_times, p_states[:, i]) for i in range(NX)])
            us = np.interp(shifted[:-1], p_times[:-1], p_inputs)
            xs[0] = x_meas
            return ocp.pack(xs, us)
        xs = np.tile(x_meas, (n + 1, 1))
        if self.cfg.preset == "swing":
            goal = catch_pose(self.model.chains[obs.fixed_hand], obs.target_relative, obs.theta)
            frac = (times / times[-1])[:, None]
            xs[:, :3] = obs.theta + frac * (goal - obs.theta)
            xs[1:, 3:] = (goal - obs.theta) / times[-1]
        return ocp.pack(xs, np.zeros(n))

    # -- protocol --------------------------------------------------------------------------
    def _solve(self, obs):
        """The tick's OCP from ``obs``: (ocp, measured state, stage length, solution, stats,
        wall time)."""
        key = (obs.fixed_hand, obs.grasps)
        if key != self.phase_key:  # a switch re-assigned the joints: old plans are void
            self.phase_key = key
            self.plan = None
            self.lam_g = None
            self.catch_time = obs.t + self.cfg.swing_time
        ocp = self.ocps[obs.fixed_hand]
        x_meas = np.concatenate([obs.theta, obs.theta_dot])
        dt = self._stage_length(obs)
        p = np.concatenate([x_meas, obs.target_relative, [dt]])
        w0 = self._initial_guess(ocp, obs, x_meas, dt)
        t0 = time.perf_counter()
        sol, stats = ocp.solve(w0, p, self.lam_g)
        if self.cfg.cold_starts:
            sol, stats = self._best_of_cold_starts(ocp, obs.fixed_hand, x_meas, p, dt, sol, stats)
        return ocp, x_meas, dt, sol, stats, time.perf_counter() - t0

    def _best_of_cold_starts(self, ocp, hand, x_meas, p, dt, sol, stats):
        """The lowest-cost converged solution among ``(sol, stats)`` and the solves started
        from the measured state with the torque held at each ``cold_starts`` fraction of u_max;
        the stats' iterations and wall time are those of all the solves, ``start`` the winner's
        index (0: the first solve, k: the k-th cold start)."""
        n, step = self.cfg.horizon, self.rollout_steps[hand]
        best, best_cost, start = (sol, stats), _cost_if_converged(sol, stats), 0
        iterations, wall = int(stats.get("iter_count", 0)), float(stats.get("t_wall_total", 0.0))
        for k, fraction in enumerate(self.cfg.cold_starts, 1):
            u = fraction * self.model.torque_max
            xs = [x_meas]
            for _ in range(n):
                xs.append(np.asarray(step(xs[-1], u, dt), dtype=float).ravel())
            cold = ocp.solve(ocp.pack(np.array(xs), np.full(n, u)), p, None)
            iterations += int(cold[1].get("iter_count", 0))
            wall += float(cold[1].get("t_wall_total", 0.0))
            cost = _cost_if_converged(*cold)
            if cost < best_cost:
                best, best_cost, start = cold, cost, k
        return best[0], {**best[1], "iter_count": iterations, "t_wall_total": wall, "start": start}

    def step(self, obs) -> StepResult:
        """A new solve at each sample instant and at each switch; between them the last
        command is held (eq. 16-17: h is constant over the sampling interval)."""
        phase = (obs.fixed_hand, obs.grasps)
        if self.held is not None and self.held[0] == phase and obs.t < self.held[2] - 1e-9:
            return self.held[1]
        result = self._solved_step(obs)
        held = replace(result, status=Status.OK, detail="held", solver_iterations=0, solver_time_s=0.0)
        self.held = (phase, held, obs.t + self.sample_time)
        return result

    def _solved_step(self, obs) -> StepResult:
        first, self.first = self.first, None
        if first is not None and first[0] == _fingerprint(obs):
            ocp, x_meas, dt, sol, stats, wall = first[1]
        else:
            ocp, x_meas, dt, sol, stats, wall = self._solve(obs)
        w = np.asarray(sol["x"], dtype=float).ravel()
        detail = str(stats.get("return_status", "unknown"))
        status = Status.OK
        success = bool(stats.get("success", False)) and np.all(np.isfinite(w))
        over_time = self.cfg.wall_time_cap is not None and wall > self.cfg.wall_time_cap
        failed = not success or over_time
        times = dt * np.arange(self.cfg.horizon + 1)
        fallback = failed and (self.plan is not None or not np.all(np.isfinite(w)))
        if fallback and self.plan is not None:
            self.fallbacks += 1
            p_times, p_states, p_inputs, p_start = self.plan
            u = float(np.interp(obs.t - p_start, p_times[:-1], p_inputs))
            status = Status.FALLBACK
            detail = f"last plan ({'wall-time cap' if over_time else detail})"
        elif fallback:  # nothing usable and no plan yet in this phase: let the robot swing
            self.fallbacks += 1
            u = 0.0
            status = Status.FALLBACK
            detail = f"zero torque ({detail})"
        else:
            xs, us = ocp.unpack(w)
            self.plan = (times, xs, us, obs.t)
            self.lam_g = np.asarray(sol["lam_g"], dtype=float).ravel()
            u = float(us[0])
            if failed:
                status = Status.UNCONVERGED
        chain = self.model.chains[obs.fixed_hand]
        states = self.plan[1] if self.plan is not None else np.tile(x_meas, (2, 1))
        self.failed_in_a_row = self.failed_in_a_row + 1 if failed else 0
        if self.failed_in_a_row >= self.cfg.reset_after_failures and self.cfg.preset == "swing":
            self._replan(obs.t)  # warm starts from a stale plan keep failing: start afresh
            self.failed_in_a_row = 0
        hand_path = np.array([free_hand_position(chain, s[:3]) for s in states])
        return StepResult(
            command=np.array([u]),
            cost=float(np.asarray(sol["f"], dtype=float).ravel()[0]),
            status=status,
            detail=detail,
            solver_iterations=int(stats.get("iter_count", 0)),
            solver_time_s=float(stats.get("t_wall_total", wall)),
            prediction=hand_path,
            extra={
                "horizon_time_s": dt * self.cfg.horizon,
                "fallback": float(fallback),
                "replans": float(self.replans),
                "start": float(stats.get("start", 0)),
            },
        )
