"""``swing-rti``: the brachiation robot's travelling controller. Each swing follows a plan made
offline by trajectory optimization (:mod:`controllers.brachiation.swing_plan`: one periodic gait per grasp
spacing, one entry swing from the start pose, cached), tracked in real time by one real-time
iteration per tick of the swing OCP (:mod:`controllers.brachiation.rti_tracker`): the plan's states and
torque as the reference of the stages, the measured target point and "at rest" at the end.

Per phase (between two grasps) the plan's time starts at the grasp; the angles theta1 and
theta3 of the plan are shifted by whole turns to the measured ones. A new plan from the
measured state (``replan``) is asked for when the state strays from the plan by more than
``replan_error`` (weighted |x - x_ref|), when a phase starts off the gait's start, or when the
catch is ``late_after`` past the plan's end: in a worker process by default (``async``; the
tick keeps tracking the old plan and takes the new one at the first tick after it is ready,
so when it lands depends on wall time), or blocking (``sync``: deterministic), or never.

Real-time mode (``real_time``, on): a tick whose RTI step took longer than ``wall_time_cap`` (default
the control period) applies the plan's feed-forward plus the last QP's feedback gain instead,
as a robot would at its deadline; those ticks are counted (``extra_over_period``, metric
``ticks_over_period``). The time a tick waits for a plan in flight (``_pace``) is recorded
(``extra_paced_s``): it is part of its wall time but not of its work.
"""

from __future__ import annotations

import concurrent.futures
import time
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from cablesim.errors import SolverError
from cablesim.protocol import Status, StepResult
from cablesim.robots.brachiation.dynamics import BrachiationModel, free_hand_position, state_derivative
from cablesim.robots.brachiation.dynamics_symbolic import NX
from cablesim.setting_fields import nested, setting
from controllers.brachiation import planner_worker
from controllers.brachiation.planner_worker import ReplanRequest
from controllers.brachiation.rti_tracker import RtiTracker, RtiWeights
from controllers.brachiation.swing_plan import (
    TURN_MASK,
    PlannerSettings,
    SwingPlan,
    plan_swing,
    post_grasp_state,
    whole_turns,
)
from controllers.common.actuator import ActuatorInverse
from controllers.common.delay import InFlight

PREDICTION_STEP = 1e-3  # s: RK4 steps of the delay's prediction


@dataclass(frozen=True)
class SwingRtiSettings:
    horizon: int = setting(25, "N, RTI stages of one control period", "", 2, 200)
    substeps: int = setting(2, "RK4 steps per stage", "", 1, 10)
    q_angle: float = setting(10.0, "on each joint angle's error to the plan", "1/rad^2", 0.0, 1e8)
    q_rate: float = setting(0.1, "on each joint rate's error to the plan", "s^2/rad^2", 0.0, 1e8)
    r: float = setting(0.01, "on the torque's difference to the plan's", "1/(N m)^2", 0.0, 1e8, lo_open=True)
    q_hand: float = setting(
        2e4, "on the free hand's error to the plan's at the goal stage", "1/m^2", 0.0, 1e8
    )
    min_catch_stages: int = setting(
        5, "a late catch is asked for no sooner than this many stages", "", 1, 200
    )
    w_line: float = setting(1e4, "on the free hand's height above the line (soft)", "1/m^2", 0.0, 1e10)
    damping: float = setting(
        1.0, "Levenberg-Marquardt weight on each tick's change of the torque guess", "1/(N m)^2", 0.0, 1e8
    )
    real_time: bool = setting(True, "a tick over its wall-time cap applies feed-forward + the last feedback")
    wall_time_cap: float | None = setting(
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
    replan_lead: float = setting(
        0.2, "a replan starts from the state predicted this far ahead, its time then", "s", 0.0, 5.0
    )
    max_transitions: int = setting(
        3, "offline swings from the entry's grasp onto the gait, at most", "", 0, 20
    )
    plan_ahead: float = setting(
        0.35, "the next swing is planned this long before the catch, from the predicted grasp", "s", 0.0, 5.0
    )
    replan_interval: float = setting(0.3, "at least this long between two requests", "s", 0.0, 10.0)
    delay: float = setting(
        0.0, "loop delay to compensate: the state is predicted this far ahead (controllers/common/delay.py)",
        "s", 0.0, 1.0,
    )  # fmt: skip
    actuator_response: float = setting(
        1.0, "the shoulder motor's response k to compensate (controllers/common/actuator.py); 1: ideal",
        "", 0.0, 2.0, lo_open=True,
    )  # fmt: skip
    planner: PlannerSettings = nested(
        PlannerSettings, "the swing planner (controllers/brachiation/swing_plan.py)"
    )


class SwingRtiController:
    robot = "brachiation"
    Settings = SwingRtiSettings

    def __init__(self, model: BrachiationModel, settings: SwingRtiSettings, period: float):
        if not isinstance(model, BrachiationModel):
            raise SolverError("swing-rti needs the brachiation robot's model")
        self.model, self.settings, self.period = model, settings, period
        self.wall_time_cap = settings.wall_time_cap if settings.wall_time_cap is not None else period
        self.planner = settings.planner
        weights = RtiWeights(
            settings.q_angle,
            settings.q_rate,
            settings.r,
            settings.q_hand,
            settings.w_line,
            settings.damping,
        )
        self.trackers = {
            hand: RtiTracker(
                chain,
                settings.horizon,
                settings.substeps,
                model.torque_max,
                weights,
                settings.actuator_response,
            )
            for hand, chain in model.chains.items()
        }
        self.weights = np.array([settings.q_angle] * 3 + [settings.q_rate] * 3)
        self.in_flight = InFlight(settings.delay, period, PREDICTION_STEP)  # motor torques (data.ctrl's sign)
        self.actuator = ActuatorInverse(settings.actuator_response, -model.torque_max, model.torque_max)
        self.gaits: dict[int, SwingPlan] = {}
        self.spacing: float | None = None
        self.reset(None)

    # -- plans -----------------------------------------------------------------------------
    def _plan_args(self, hand: int):
        m = self.model
        return (m.chains[hand], self.spacing, m.torque_max, m.theta_max, self.planner)

    def _prepare_plans(self, obs) -> None:
        """The gait for this spacing (per chain) and the start: the entry swing from the start
        state, then transition swings (each from the grasp the last one ends in) until a grasp
        lands on the gait's start, at most ``max_transitions``; all planned offline, cached."""
        spacing = round(float(obs.target_relative[0]), 6)
        hits = []
        if spacing != self.spacing:
            self.spacing = spacing
            try:
                self.gaits = {
                    hand: plan_swing(*self._plan_args(hand), kind="gait") for hand in self.model.chains
                }
            except BaseException:
                self.spacing = None  # no gaits for it: the next reset plans them again
                raise
            hits += [g.cache_hit for g in self.gaits.values()]
        hand, start, line = (
            obs.fixed_hand,
            np.concatenate([obs.theta, obs.theta_dot]),
            float(obs.target_relative[1]),
        )
        self.opening: list[SwingPlan] = []
        for _ in range(1 + self.settings.max_transitions):
            gait = self.gaits[hand]
            turns = whole_turns(start, gait.states[0])
            if self.opening and self._error(start, gait.states[0] + turns) <= self.settings.replan_error / 2:
                break  # on the gait
            plan = plan_swing(
                *self._plan_args(hand),
                kind="entry",
                start=start,
                end_body=(gait.states[0] + turns)[[2, 5]],
                guess=replace(gait, states=gait.states + turns),
                line=line,
            )
            hits.append(plan.cache_hit)
            self.opening.append(plan)
            chain, end = self.model.chains[hand], plan.states[-1]
            line -= float(free_hand_position(chain, end[:3])[1])  # the line above the next fixed hand
            start, hand = post_grasp_state(chain, end), 3 - hand
        self.cache_hit = all(hits)
        if self.settings.replan == "async":  # the worker started, its planner built, before the run
            try:
                self._submit(obs.fixed_hand, gait.states[0], self.planner.depth).result()
            except (SolverError, BrokenProcessPool):  # no worker: the run tracks its plans
                pass

    def _submit(self, hand: int, start: np.ndarray, line: float) -> concurrent.futures.Future:
        """A plan from ``start`` back onto the gait (``line``: the line's height above the fixed
        hand), in the worker (async) or at once (sync)."""
        gait = self.gaits[hand]
        shifted = gait.in_turns_of(start)
        m = self.model
        request = ReplanRequest(
            m.chains[hand], self.spacing, m.torque_max, m.theta_max, self.planner,
            start.copy(), shifted.states[0][[2, 5]], shifted, line,
        )  # fmt: skip
        if self.settings.replan == "async":
            return planner_worker.submit(request)
        done: concurrent.futures.Future = concurrent.futures.Future()
        try:
            done.set_result(request.plan())
        except SolverError as exc:
            done.set_exception(exc)
        return done

    def _request_replan(self, obs, x_meas: np.ndarray, tracker: RtiTracker | None = None) -> None:
        """A new plan from where the RTI predicts the robot ``replan_lead`` from now (the
        measured state without a prediction), its time starting then."""
        if self.settings.replan == "off" or self.pending is not None:
            return
        if obs.t - self.last_request < self.settings.replan_interval:
            return
        self.last_request = obs.t
        self.replans += 1
        lead = (
            0
            if tracker is None
            else min(round(self.settings.replan_lead / self.period), self.settings.horizon)
        )
        start = x_meas if lead == 0 else tracker.x_bar[lead - 1]  # the guess is already shifted
        line = float(obs.target_relative[1])
        self.pending = (self._submit(obs.fixed_hand, start, line), obs.t + lead * self.period)

    def _plan_next_phase(self, obs, tracker: RtiTracker, stage: int) -> None:
        """Before the catch: the next swing planned from the grasp the RTI predicts (its state
        at ``stage``, the catch, through the impact and the switch of coordinates)."""
        key = (3 - obs.fixed_hand, obs.grasps + 1)
        if self.settings.replan == "off" or self.upcoming is not None and self.upcoming[0] == key:
            return
        chain = self.model.chains[obs.fixed_hand]
        try:
            start = post_grasp_state(chain, tracker.x_bar[stage])
        except np.linalg.LinAlgError:  # arms straight at the predicted grasp: no prediction
            return
        gait_start = self.gaits[key[0]].states[0]
        if self._error(start, gait_start + whole_turns(start, gait_start)) <= self.settings.replan_error / 2:
            self.upcoming = (key, None)  # the grasp lands on the gait: no plan needed
            return
        grasp_height = free_hand_position(chain, tracker.x_bar[stage][:3])[1]
        line = float(obs.target_relative[1] - grasp_height)  # above the hand that will grasp
        self.replans += 1
        self.upcoming = (key, self._submit(key[0], start, line))

    def _pace(self, wait_s: float) -> None:
        """With a plan in flight, wait for it up to ``wait_s`` (the rest of this tick's
        period): the simulation, faster than real time, then never runs ahead of the worker,
        and it sees plans land as a robot in real time would."""
        if self.pending is not None:
            self._poll_replan(wait_s)
        elif self.upcoming is not None and self.upcoming[1] is not None and wait_s > 0:
            concurrent.futures.wait([self.upcoming[1]], timeout=wait_s)

    def _adopt(self, plan: SwingPlan, t_origin: float) -> None:
        self.plan, self.t_plan, self.turns = plan, t_origin, np.zeros(NX)
        self.fresh = True  # the tracker starts from the new plan

    def _poll_replan(self, wait_s: float) -> None:
        """Take a plan in flight once it is ready; waits at most ``wait_s`` for it (the tick's
        budget: so the simulation, faster than real time, never runs ahead of the worker by
        more than a tick, and no tick waits longer than its period)."""
        if self.pending is None:
            return
        future, t_origin = self.pending
        try:
            plan = future.result(timeout=max(wait_s, 0.0))
        except concurrent.futures.TimeoutError:
            return
        except (SolverError, BrokenProcessPool):  # keep tracking the plan in hand
            self.pending = None
            return
        self.pending = None
        self._adopt(plan, t_origin)

    def _reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The plan's states at the stage times t + k T (k = 0..N+1, in the plan's time), its
        torque averaged over each stage."""
        grid = (t - self.t_plan) + self.period * np.arange(self.settings.horizon + 2)
        xs, _ = self.plan.sample(grid)
        return xs + self.turns * TURN_MASK, self.plan.mean_input(grid)

    def _hand_goal(self, obs, time_into: float) -> np.ndarray:
        """The free hand on the plan ``time_into`` its start (its grasp point past its end),
        moved by the measured target's offset from the planned one."""
        xs, _ = self.plan.sample(time_into)
        planned = np.asarray(free_hand_position(self.model.chains[obs.fixed_hand], xs[0, :3]), dtype=float)
        return planned + (self._target_relative(obs) - self.plan.target)

    def _target_relative(self, obs) -> np.ndarray:
        """The grasp point this swing aims at, relative to the fixed hand: the task's target."""
        return np.asarray(obs.target_relative, dtype=float)

    # -- protocol --------------------------------------------------------------------------
    def reset(self, observation) -> None:
        self.phase_key = None
        self.plan: SwingPlan | None = None
        self.t_plan = 0.0
        self.turns = np.zeros(NX)
        self.pending = None
        self.upcoming = None  # (phase key, plan in flight) for the next swing
        self.last_request = -np.inf
        self.replans = 0
        self.cache_hit = False
        self.fresh = True
        self.in_flight.reset()
        self.actuator.reset()
        if observation is not None:
            self._prepare_plans(observation)

    def _start_phase(self, obs, x_meas: np.ndarray) -> None:
        first = self.phase_key is None
        self.phase_key = (obs.fixed_hand, obs.grasps)
        if first and self.spacing is None:
            self._prepare_plans(obs)
        plan = self.opening[obs.grasps] if obs.grasps < len(self.opening) else self.gaits[obs.fixed_hand]
        self.pending = None  # a plan asked for in the last phase is void
        self._adopt(plan, obs.t)
        self.turns = whole_turns(x_meas, plan.states[0])
        if self.upcoming is not None and self.upcoming[0] == self.phase_key and self.upcoming[1] is not None:
            self.pending = (self.upcoming[1], obs.t)  # planned before the catch: its time starts now
        elif not first and self._error(x_meas, plan.states[0] + self.turns) > self.settings.replan_error:
            self._request_replan(obs, x_meas)
        self.upcoming = None

    def _error(self, x: np.ndarray, x_ref: np.ndarray) -> float:
        e = x - x_ref
        return float(np.sqrt(e @ (self.weights * e) / self.settings.q_angle))

    def _predicted(self, obs, x: np.ndarray) -> tuple[float, np.ndarray]:
        """(t + delay, the state then) under the torques in flight, in this phase's chain (a
        motor torque m is m on theta2 while hand 1 holds, -m while hand 2 does)."""
        if self.in_flight.delay <= 0 or not self.in_flight.sent:
            return obs.t, x
        chain, sign = self.model.chains[obs.fixed_hand], 1.0 if obs.fixed_hand == 1 else -1.0
        x = self.in_flight.predict(x, obs.t, lambda q, m: state_derivative(chain, q, sign * float(m[0])))
        return obs.t + self.in_flight.delay, x

    def _motor_level(self, obs) -> float | None:
        """The shoulder motor's level as a torque on theta2 (followed by the actuator inverse)."""
        level = self.actuator.level
        return None if level is None else float(level[0]) * (1.0 if obs.fixed_hand == 1 else -1.0)

    def step(self, obs) -> StepResult:
        x_meas = np.concatenate([obs.theta, obs.theta_dot])
        if (obs.fixed_hand, obs.grasps) != self.phase_key:
            self._start_phase(obs, x_meas)
        entered = time.perf_counter()
        self._poll_replan(0.0)
        t, x_meas = self._predicted(obs, x_meas)
        n = self.settings.horizon
        x_ref, u_ref = self._reference(t)
        tracker = self.trackers[obs.fixed_hand]
        if self.fresh:  # a new plan: start from it
            tracker.warm_start(x_ref[: n + 1], u_ref[:n])
            self.fresh = False
        into = t - self.t_plan
        goal_stage = int(
            np.clip(round((self.plan.duration - into) / self.period), self.settings.min_catch_stages, n)
        )
        goal = self._hand_goal(obs, into + goal_stage * self.period)
        # the plan's states up to its grasp; past its end only the grasp point counts
        tracked = (np.arange(1, n + 1) <= goal_stage).astype(float) * float(into <= self.plan.duration)
        feedback = tracker.feedback.copy()
        start = time.perf_counter()
        try:
            with np.errstate(all="ignore"):  # a diverging guess is caught below, not warned about
                u, iterations, cost = tracker.step(
                    x_meas,
                    x_ref[: n + 1],
                    u_ref[:n],
                    self.period,
                    goal,
                    goal_stage,
                    tracked,
                    self._motor_level(obs),
                )
        except np.linalg.LinAlgError:  # a singular step (a non-finite guess): the fallback
            u, iterations, cost = float("nan"), 0, float("nan")
        wall = time.perf_counter() - start
        diverged = not np.isfinite(u)
        if diverged:  # start again from the plan next tick
            self.fresh = True
        tracker.shift(x_ref[n + 1], float(u_ref[n]))
        over = self.settings.real_time and wall > self.wall_time_cap
        status, detail = Status.OK, "rti step"
        if over or diverged:  # no usable step in time: feed-forward + the last QP's feedback
            u = float(
                np.clip(
                    u_ref[0] + feedback @ (x_meas - x_ref[0]), -self.model.torque_max, self.model.torque_max
                )
            )
            status = Status.FALLBACK
            detail = "diverged step" if diverged else "over the wall-time cap"
            detail += ": plan feed-forward + last feedback"
        error = self._error(x_meas, x_ref[0])
        late = t - self.t_plan > self.plan.duration + self.settings.late_after
        if error > self.settings.replan_error or late:
            self._request_replan(obs, x_meas, None if diverged else tracker)
        if self.plan.duration - into <= self.settings.plan_ahead and not diverged:
            self._plan_next_phase(obs, tracker, goal_stage - 1)  # the guess was shifted by a stage
        self.in_flight.record(obs.t, [u if obs.fixed_hand == 1 else -u])
        sign = 1.0 if obs.fixed_hand == 1 else -1.0  # the motor's level is followed in its own sign
        sent = sign * float(self.actuator.command([sign * u])[0])
        paced = time.perf_counter()
        self._pace(0.8 * self.period - (paced - entered))
        paced = time.perf_counter() - paced
        chain = self.model.chains[obs.fixed_hand]
        hand_path = np.array([free_hand_position(chain, s[:3]) for s in tracker.x_bar])
        return StepResult(
            command=np.array([sent]),
            cost=cost,
            status=status,
            detail=detail,
            solver_iterations=iterations,
            solver_time_s=wall,
            prediction=hand_path,
            extra={
                "over_period": float(over),
                "plan_error": error,
                "plan_time_s": t - self.t_plan,
                "replans": float(self.replans),
                "plan_cache_hit": float(self.cache_hit),
                "paced_s": paced,
            },
        )
