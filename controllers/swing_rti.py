"""``swing-rti``: the brachiation robot's travelling controller. Each swing follows a plan made
offline by trajectory optimization (:mod:`controllers.swing_plan`: one periodic gait per grasp
spacing, one entry swing from the start pose, cached), tracked in real time by one real-time
iteration per tick of the swing OCP (:mod:`controllers.rti_tracker`): the plan's states and
torque as the reference of the stages, the measured target point and "at rest" at the end.

Per phase (between two grasps) the plan's time starts at the grasp; the angles theta1 and
theta3 of the plan are shifted by whole turns to the measured ones. A new plan from the
measured state (``replan``) is asked for when the state strays from the plan by more than
``replan_error`` (weighted |x - x_ref|), when a phase starts off the gait's start, or when the
catch is ``late_after`` past the plan's end: in a worker process by default (``async``; the
tick keeps tracking the old plan and takes the new one at the first tick after it is ready,
so when it lands depends on wall time), or blocking (``sync``: deterministic), or never.

Real-time mode (``real_time``, on): a tick whose RTI step took longer than ``budget`` (default
the control period) applies the plan's feed-forward plus the last QP's feedback gain instead,
as a robot would at its deadline; those ticks are counted (``extra_over_period``, metric
``ticks_over_period``).
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import time
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from cablesim.errors import SolverError
from cablesim.protocol import Status, StepResult
from cablesim.robots.brachiation.dynamics import BrachiationModel, free_hand_position
from cablesim.settings import setting
from controllers.nmpc_ocp import NX
from controllers.rti_tracker import RtiTracker, RtiWeights
from controllers.swing_plan import PlannerSettings, SwingPlan, plan_swing

TURN_MASK = np.array([1.0, 0.0, 1.0, 0.0, 0.0, 0.0])  # theta1 and theta3 wind; theta2 has stops


@dataclass(frozen=True)
class SwingRtiSettings:
    horizon: int = setting(25, "N, RTI stages of one control period", "", 2, 200)
    substeps: int = setting(2, "RK4 steps per stage", "", 1, 10)
    q_angle: float = setting(10.0, "on each joint angle's error to the plan", "1/rad^2", 0.0, 1e8)
    q_rate: float = setting(0.1, "on each joint rate's error to the plan", "s^2/rad^2", 0.0, 1e8)
    r: float = setting(0.01, "on the torque's difference to the plan's", "1/(N m)^2", 0.0, 1e8, lo_open=True)
    q_hand: float = setting(2000.0, "on the free hand's error to the target at the end", "1/m^2", 0.0, 1e8)
    q_hand_rate: float = setting(20.0, "on the free hand's velocity at the end", "s^2/m^2", 0.0, 1e8)
    iterations: int = setting(1, "Gauss-Newton steps per tick (1: the real-time iteration)", "", 1, 50)
    first_iterations: int = setting(1, "Gauss-Newton steps on a plan's first tick", "", 1, 100)
    min_catch_stages: int = setting(
        5, "a late catch is asked for no sooner than this many stages", "", 1, 200
    )
    w_line: float = setting(1e4, "on the free hand's height above the line (soft)", "1/m^2", 0.0, 1e10)
    damping: float = setting(
        1.0, "Levenberg-Marquardt weight on each tick's change of the torque guess", "1/(N m)^2", 0.0, 1e8
    )
    plan_stages: int = setting(60, "planner: shooting stages of a swing", "", 10, 400)
    plan_time_weight: float = setting(5.0, "planner: weight on the swing time", "N^2 m^2", 0.0, 1e6)
    plan_clearance: float = setting(0.05, "planner: mid-swing depth below the line", "m", 0.0, 0.5)
    plan_body_rate_weight: float = setting(1.0, "planner: on the body's rate", "", 0.0, 1e6)
    real_time: bool = setting(True, "a tick over its budget applies feed-forward + the last feedback")
    budget: float | None = setting(
        None,
        "real-time mode: RTI time allowed per tick (none: the control period)",
        "s",
        0.0,
        10.0,
        lo_open=True,
    )
    replan: Literal["async", "sync", "off"] = setting("async", "new plans: in a worker, blocking, or never")
    replan_error: float = setting(
        0.6, "weighted state error to the plan that asks for a new plan", "", 0.0, 1e6
    )
    late_after: float = setting(0.3, "past the plan's end without a catch: a new plan", "s", 0.0, 10.0)
    replan_interval: float = setting(0.3, "at least this long between two requests", "s", 0.0, 10.0)


def _plan_in_worker(args):
    """The planner call in the worker process (module level: it is pickled)."""
    return plan_swing(*args[:5], kind="replan", start=args[5], end_body=args[6], guess=args[7], cache=False)


class SwingRtiController:
    robot = "brachiation"
    Settings = SwingRtiSettings

    def __init__(self, model: BrachiationModel, settings: SwingRtiSettings, period: float):
        if not isinstance(model, BrachiationModel):
            raise SolverError("swing-rti needs the brachiation robot's model")
        self.model, self.settings, self.period = model, settings, period
        self.budget = settings.budget if settings.budget is not None else period
        self.planner = replace(
            PlannerSettings(),
            stages=settings.plan_stages,
            time_weight=settings.plan_time_weight,
            clearance=settings.plan_clearance,
            body_rate_weight=settings.plan_body_rate_weight,
        )
        weights = RtiWeights(
            settings.q_angle,
            settings.q_rate,
            settings.r,
            settings.q_hand,
            settings.q_hand_rate,
            settings.w_line,
            settings.damping,
        )
        self.trackers = {
            hand: RtiTracker(chain, settings.horizon, settings.substeps, model.torque_max, weights)
            for hand, chain in model.chains.items()
        }
        self.weights = np.array([settings.q_angle] * 3 + [settings.q_rate] * 3)
        self._executor: concurrent.futures.ProcessPoolExecutor | None = None
        self.gaits: dict[int, SwingPlan] = {}
        self.spacing: float | None = None
        self.reset(None)

    # -- plans -----------------------------------------------------------------------------
    def _plan_args(self, hand: int):
        m = self.model
        return (m.chains[hand], self.spacing, m.torque_max, m.theta_max, self.planner)

    def _prepare_plans(self, obs) -> None:
        """The gait for this spacing (per chain) and the entry swing from the start state."""
        spacing = round(float(obs.target_relative[0]), 6)
        hits = []
        if spacing != self.spacing:
            self.spacing = spacing
            self.gaits = {hand: plan_swing(*self._plan_args(hand), kind="gait") for hand in self.model.chains}
            hits += [g.cache_hit for g in self.gaits.values()]
        gait = self.gaits[obs.fixed_hand]
        start = np.concatenate([obs.theta, obs.theta_dot])
        self.entry = plan_swing(
            *self._plan_args(obs.fixed_hand),
            kind="entry",
            start=start,
            end_body=gait.states[-1][[2, 5]],
            guess=gait,
        )
        hits.append(self.entry.cache_hit)
        self.cache_hit = all(hits)

    def _executor_ready(self) -> concurrent.futures.ProcessPoolExecutor:
        if self._executor is None:
            context = multiprocessing.get_context("spawn")  # a fresh process: no locks inherited
            self._executor = concurrent.futures.ProcessPoolExecutor(1, mp_context=context)
        return self._executor

    def _request_replan(self, obs, x_meas: np.ndarray) -> None:
        if self.settings.replan == "off" or self.pending is not None:
            return
        if obs.t - self.last_request < self.settings.replan_interval:
            return
        self.last_request = obs.t
        self.replans += 1
        gait = self.gaits[obs.fixed_hand]
        shifted = replace(gait, states=gait.states + self.turns * TURN_MASK)  # in the measured turns
        args = (*self._plan_args(obs.fixed_hand), x_meas.copy(), shifted.states[-1][[2, 5]], shifted)
        if self.settings.replan == "sync":
            try:
                self._adopt(_plan_in_worker(args), obs.t)
            except SolverError:
                self.replan_failures += 1  # keep tracking the plan in hand
            return
        self.pending = (self._executor_ready().submit(_plan_in_worker, args), obs.t)

    def _adopt(self, plan: SwingPlan, t_request: float) -> None:
        self.plan, self.t_plan, self.turns = plan, t_request, np.zeros(NX)
        self.fresh = True  # the tracker starts from the new plan
        self.first_tick = True

    def _poll_replan(self) -> None:
        if self.pending is None or not self.pending[0].done():
            return
        future, t_request = self.pending
        self.pending = None
        try:
            self._adopt(future.result(), t_request)
        except SolverError:
            self.replan_failures += 1  # keep tracking the plan in hand

    def _reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The plan's states at the stage times t + k T (k = 0..N+1, in the plan's time), its
        torque averaged over each stage."""
        grid = (t - self.t_plan) + self.period * np.arange(self.settings.horizon + 2)
        xs, _ = self.plan.sample(grid)
        return xs + self.turns * TURN_MASK, self.plan.mean_input(grid)

    def _hand_goal(self, obs, end_time: float) -> np.ndarray:
        """The free hand on the plan at ``end_time``, moved by the measured target's offset
        from the planned one."""
        xs, _ = self.plan.sample(end_time)
        planned = np.asarray(free_hand_position(self.model.chains[obs.fixed_hand], xs[0, :3]), dtype=float)
        return planned + (np.asarray(obs.target_relative, float) - np.array([self.plan.spacing, 0.0]))

    # -- protocol --------------------------------------------------------------------------
    def reset(self, observation) -> None:
        self.phase_key = None
        self.plan: SwingPlan | None = None
        self.t_plan = 0.0
        self.turns = np.zeros(NX)
        self.pending = None
        self.last_request = -np.inf
        self.replans = 0
        self.replan_failures = 0
        self.over_period = 0
        self.failures = 0
        self.cache_hit = False
        self.fresh = True
        if observation is not None:
            self._prepare_plans(observation)

    def _start_phase(self, obs, x_meas: np.ndarray) -> None:
        first = self.phase_key is None
        self.phase_key = (obs.fixed_hand, obs.grasps)
        if first and self.plan is None and self.spacing is None:
            self._prepare_plans(obs)
        plan = self.entry if first else self.gaits[obs.fixed_hand]
        self.pending = None  # a plan asked for in the last phase is void
        self._adopt(plan, obs.t)
        self.turns = np.round((x_meas - plan.states[0]) / (2 * np.pi)) * 2 * np.pi * TURN_MASK
        if not first and self._error(x_meas, plan.states[0] + self.turns) > self.settings.replan_error:
            self._request_replan(obs, x_meas)

    def _error(self, x: np.ndarray, x_ref: np.ndarray) -> float:
        e = x - x_ref
        return float(np.sqrt(e @ (self.weights * e) / self.settings.q_angle))

    def step(self, obs) -> StepResult:
        x_meas = np.concatenate([obs.theta, obs.theta_dot])
        if (obs.fixed_hand, obs.grasps) != self.phase_key:
            self._start_phase(obs, x_meas)
        self._poll_replan()
        n = self.settings.horizon
        x_ref, u_ref = self._reference(obs.t)
        tracker = self.trackers[obs.fixed_hand]
        if self.fresh:  # a new plan: start from it
            tracker.warm_start(x_ref[: n + 1], u_ref[:n])
            self.fresh = False
        into = obs.t - self.t_plan
        catch = int(
            np.clip(round((self.plan.duration - into) / self.period), self.settings.min_catch_stages, n)
        )
        catch = catch if into + n * self.period >= self.plan.duration else 0
        goal = (
            self._hand_goal(obs, into + n * self.period)
            if catch == 0
            else np.asarray(obs.target_relative, float)
        )
        tracked = (np.arange(1, n + 1) <= (catch or n)).astype(float)
        feedback = tracker.feedback.copy()
        start = time.perf_counter()
        sqp = self.settings.first_iterations if self.first_tick else self.settings.iterations
        self.first_tick = False
        for _ in range(sqp):  # one (RTI) or a few Gauss-Newton steps, bounded
            u, iterations, cost = tracker.step(
                x_meas, x_ref[: n + 1], u_ref[:n], self.period, goal, catch, tracked
            )
        wall = time.perf_counter() - start
        diverged = not np.isfinite(u)
        if diverged:  # start again from the plan next tick
            self.fresh = True
            self.failures += 1
        tracker.shift(x_ref[n + 1], float(u_ref[n]))
        over = self.settings.real_time and wall > self.budget
        status, detail = Status.OK, "rti step"
        if over or diverged:  # no usable step in time: feed-forward + the last QP's feedback
            self.over_period += int(over)
            u = float(
                np.clip(
                    u_ref[0] + feedback @ (x_meas - x_ref[0]), -self.model.torque_max, self.model.torque_max
                )
            )
            status = Status.FALLBACK if diverged else Status.OK
            detail = "diverged step" if diverged else "over budget"
            detail += ": plan feed-forward + last feedback"
        error = self._error(x_meas, x_ref[0])
        late = obs.t - self.t_plan > self.plan.duration + self.settings.late_after
        if error > self.settings.replan_error or late:
            self._request_replan(obs, x_meas)
        chain = self.model.chains[obs.fixed_hand]
        hand_path = np.array([free_hand_position(chain, s[:3]) for s in tracker.x_bar])
        return StepResult(
            command=np.array([u]),
            cost=cost,
            status=status,
            detail=detail,
            solver_iterations=iterations,
            solver_time_s=wall,
            prediction=hand_path,
            extra={
                "over_period": float(over),
                "plan_error": error,
                "plan_time_s": obs.t - self.t_plan,
                "replans": float(self.replans),
                "plan_cache_hit": float(self.cache_hit),
            },
        )
