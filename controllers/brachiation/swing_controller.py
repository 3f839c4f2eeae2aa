"""The travelling controllers as a composition of parts: a swing source (what to track: the
plan of each phase, its grasp point, retries), a replanner (the plans in flight,
:mod:`controllers.brachiation.replanner`) and a tracker (the RTI step with its deadline fallback,
:mod:`controllers.brachiation.swing_tracking`), with the loop delay's prediction and the motor
response's inverse around them. ``swing-rti`` and ``swing-line`` are two compositions of it.

Per phase (between two grasps) the plan's time starts at the grasp; the angles theta1 and
theta3 of the plan are shifted by whole turns to the measured ones. A new plan is asked for when
the state strays from the plan by more than ``replan_error`` (weighted |x - x_ref|), when a phase
starts off its plan, or when the catch is ``late_after`` past the plan's end."""

from __future__ import annotations

import time
from typing import Protocol

import numpy as np

from cablesim.errors import SolverError
from cablesim.protocol import Status, StepResult
from cablesim.robots.brachiation.command import BrachiationCommand, motor_torque
from cablesim.robots.brachiation.dynamics import BrachiationModel, free_hand_position, state_derivative
from cablesim.robots.brachiation.dynamics_symbolic import NX
from controllers.brachiation.mass_estimate import MassEstimator
from controllers.brachiation.replanner import Replanner
from controllers.brachiation.swing_plan import TURN_MASK, SwingPlan, whole_turns
from controllers.brachiation.swing_tracking import SwingTracker
from controllers.common.actuator import ActuatorInverse
from controllers.common.delay import InFlight

PREDICTION_STEP = 1e-3  # s: RK4 steps of the delay's prediction
DIVERGED_REPLAN = 2  # this many diverged RTI steps in a row ask for a plan from the measured state


class SwingSource(Protocol):
    """What to track: :class:`~controllers.brachiation.gait_schedule.GaitSchedule` (swing-rti),
    ``LineSource`` (swing-line, :mod:`controllers.brachiation.swing_line`). A source may also
    have ``catch_window() -> (lo, hi) | None``, the x where the gripper may close (LineSource's)."""

    plans_ahead: bool  # the replanner plans the next swing before a catch
    cache_hit: bool  # every offline plan came from the cache

    def reset(self) -> None: ...

    def prepare(self, obs) -> tuple[int, np.ndarray, float]: ...  # the replanner's warm-up request

    def goal(self, hand: int) -> tuple[SwingPlan, float]: ...  # replans' gait and spacing

    def phase_plan(self, obs, x_meas: np.ndarray, first: bool) -> SwingPlan | None: ...  # None: rest

    def target_relative(self, obs) -> np.ndarray: ...  # the grasp point aimed at, from the fixed hand

    def accepts(self, plan: SwingPlan) -> bool: ...  # a replan that landed is taken

    def missed(self, obs, plan: SwingPlan | None, t_plan: float) -> tuple[SwingPlan, float] | None: ...

    def tick(self) -> None: ...  # work spread over ticks (a choice ahead)

    def grasp_x(self) -> float | None: ...  # the grasp point named to the robot

    def extra(self) -> dict[str, float]: ...  # its figures for the trace

    def at_rest(self) -> tuple[Status, str]: ...  # why there is no plan (the line's end, stranded)


def state_error(weights: np.ndarray, q_angle: float):
    """The weighted state error sqrt(e' W e / q_angle) that replans and phases are judged by."""

    def error(x: np.ndarray, x_ref: np.ndarray) -> float:
        e = x - x_ref
        return float(np.sqrt(e @ (weights * e) / q_angle))

    return error


class SwingController:
    """``SwingController(model, settings, period, source)``: the controller protocol's reset and
    step over the parts; ``settings`` is a :class:`~controllers.brachiation.swing_rti.SwingRtiSettings`
    (or a subclass)."""

    robot = "brachiation"
    compensates = {"delay": "delay", "actuator_response": "actuator_response"}  # for the battery

    def __init__(self, model: BrachiationModel, settings, period: float, source_factory):
        if not isinstance(model, BrachiationModel):
            raise SolverError("the travelling controllers need the brachiation robot's model")
        self.model, self.settings, self.period = model, settings, period
        self.weights = np.array([settings.q_angle] * 3 + [settings.q_rate] * 3)
        self.error = state_error(self.weights, settings.q_angle)
        self.source: SwingSource = source_factory(model, settings, self.error)
        self.replanner = Replanner(model, settings, period, self.source.goal, self.error)
        self.tracker = SwingTracker(model, settings, period)
        self.masses = MassEstimator(model.chains, settings.substeps, period, settings.mass_estimate)
        self.in_flight = InFlight(settings.delay, period, PREDICTION_STEP)  # motor torques (data.ctrl's sign)
        self.actuator = ActuatorInverse(settings.actuator_response, -model.torque_max, model.torque_max)
        self.prepared = False  # the source's plans made (at the first reset with an observation)
        self.reset(None)

    # -- protocol --------------------------------------------------------------------------
    def reset(self, observation) -> None:
        self.phase_key: tuple[int, int] | None = None
        self.plan: SwingPlan = None  # type: ignore[assignment]  # set when the first phase starts
        self.t_plan = 0.0
        self.turns = np.zeros(NX)
        self.fresh = True
        self.resting = False
        self.phase_tilt = 0.0
        self.diverged_run = 0
        self.replanner.reset()
        self.masses.reset()
        self.source.reset()
        self.in_flight.reset()
        self.actuator.reset()
        if observation is not None:
            self._prepare(observation)

    def _prepare(self, obs) -> None:
        if obs.pivot is not None:  # a moving line: the pivot on its spring in the prediction
            self.tracker.use_moving_pivot()
        else:  # the mass estimate's stages (not on a moving line: :meth:`_estimate`)
            self.masses.prepare()
        self.replanner.warm_up(*self.source.prepare(obs))
        self.prepared = True

    def step(self, obs) -> StepResult:
        x_meas = np.concatenate([obs.theta, obs.theta_dot])
        self._estimate(obs, x_meas)
        if (obs.fixed_hand, obs.grasps) != self.phase_key:
            self._start_phase(obs, x_meas)
        if self.resting:
            result = self._rest(obs)
            result.extra.update(self._mass_extra())
            return result
        retry = self.source.missed(obs, self.plan, self.t_plan)
        if retry is not None:  # a missed catch: the source's retry, a replan in flight void
            self.replanner.void()
            self._adopt(*retry)
            self.turns = whole_turns(x_meas, retry[0].states[0])
        entered = time.perf_counter()
        self._take(self.replanner.poll(0.0))
        result = self._track(obs, x_meas, entered)
        self.source.tick()
        result.extra.update(self.source.extra())
        result.extra.update(self._mass_extra())
        return result

    # -- the masses ------------------------------------------------------------------------
    def _estimate(self, obs, x_meas: np.ndarray) -> None:
        """The mass estimate's step to this tick's measurement, under the torque that acted since
        the last (the delayed commands' mean where a delay is compensated). Not on a moving line:
        its pivot's spring model is too rough to tell the masses by (the model's are kept)."""
        if obs.pivot is not None:
            return
        if self.in_flight.delay > 0:
            acting = self.in_flight.mean_command(obs.t - self.period, obs.t)
            if acting is not None:
                self.masses.acted(motor_torque(float(acting[0]), obs.fixed_hand))
        self.masses.update((obs.fixed_hand, obs.grasps), x_meas)

    def _mass_extra(self) -> dict[str, float]:
        m = self.masses.masses
        return {"mass_arm_1": float(m[0]), "mass_arm_2": float(m[1]), "mass_body": float(m[2])}

    # -- phases and plans ------------------------------------------------------------------
    def _start_phase(self, obs, x_meas: np.ndarray) -> None:
        first = self.phase_key is None
        self.phase_key = (obs.fixed_hand, obs.grasps)
        if first and not self.prepared:
            self._prepare(obs)
        plan = self.source.phase_plan(obs, x_meas, first)
        self.replanner.void(upcoming=plan is None)
        if plan is None:  # nowhere to go: rest
            self.resting = True
            return
        self.resting = False
        # a moving line's slope to the target: a level plan is tracked turned by its angle (the
        # geometry exact, the gravity off by that angle, which the RTI corrects)
        self.phase_tilt = float(np.arctan(obs.line_slope)) if obs.pivot is not None else 0.0
        self._adopt(plan, obs.t)
        self.turns = whole_turns(x_meas, plan.states[0])
        if not self.replanner.enter_phase(self.phase_key, obs.t):
            if not first and self.error(x_meas, plan.states[0] + self.turns) > self.settings.replan_error:
                self.replanner.request(obs, x_meas)

    def _adopt(self, plan: SwingPlan, t_origin: float) -> None:
        self.plan, self.t_plan, self.turns = plan, t_origin, np.zeros(NX)
        self.fresh = True  # the tracker starts from the new plan

    def _tilt(self) -> float:
        """The angle by which a plan made for a level line is turned onto this phase's sloped
        one (0 on a level line, and for a plan made for the slope)."""
        return self.phase_tilt if self.plan.slope == 0.0 else 0.0

    def _take(self, landed: tuple[SwingPlan, float] | None) -> None:
        """A replan that landed, where the source accepts it."""
        if landed is not None and self.source.accepts(landed[0]):
            self._adopt(*landed)

    def _reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The plan's states at the stage times t + k T (k = 0..N+1, in the plan's time), its
        torque averaged over each stage."""
        grid = (t - self.t_plan) + self.period * np.arange(self.settings.horizon + 2)
        xs, _ = self.plan.sample(grid)
        tilt = self._tilt()
        if tilt != 0.0:
            xs[:, 0] += tilt  # theta1 absolute: the whole chain turned
        return xs + self.turns * TURN_MASK, self.plan.mean_input(grid)

    def _hand_goal(self, obs, time_into: float) -> np.ndarray:
        """The free hand on the plan ``time_into`` its start (its grasp point past its end),
        moved by the source's grasp point's offset from the planned one."""
        xs, _ = self.plan.sample(np.asarray(time_into))
        planned = np.asarray(free_hand_position(self.model.chains[obs.fixed_hand], xs[0, :3]), dtype=float)
        tilt = self._tilt()
        if tilt == 0.0:
            return planned + (self.source.target_relative(obs) - self.plan.target)
        turn = np.array([[np.cos(tilt), -np.sin(tilt)], [np.sin(tilt), np.cos(tilt)]])
        return turn @ planned + (self.source.target_relative(obs) - turn @ self.plan.target)

    # -- the motor and the delay -----------------------------------------------------------
    def _catch(self, obs) -> tuple[float, float, float] | None:
        """The grasp point (x from the fixed hand) and the catch rule, for the RTI's rows that keep
        the hand out of the catch band short of its point (``no_early_catch``); not on a moving
        line, whose band moves with it."""
        if not self.settings.no_early_catch or obs.pivot is not None:
            return None
        return float(self.source.target_relative(obs)[0]), float(obs.catch_band), float(obs.catch_radius)

    def _catch_window(self) -> tuple[float, float] | None:
        """Where the gripper may close: the source's ``catch_window()``, a member a source may
        leave out (then the catch rule's own, None)."""
        window = getattr(self.source, "catch_window", None)
        return None if window is None else window()

    def _predicted(self, obs, x: np.ndarray) -> tuple[float, np.ndarray]:
        """(t + delay, the state then) under the torques in flight, in this phase's chain (a
        motor torque m is m on theta2 while hand 1 holds, -m while hand 2 does)."""
        if self.in_flight.delay <= 0 or not self.in_flight.sent:
            return obs.t, x
        hand = obs.fixed_hand
        chain = self.model.chains[hand].with_masses(*self.masses.chain_masses(hand))

        def rate(q, m):
            return state_derivative(chain, q, motor_torque(float(m[0]), hand))

        x = self.in_flight.predict(x, obs.t, rate)
        return obs.t + self.in_flight.delay, x

    def _motor_level(self, obs) -> float | None:
        """The shoulder motor's level as a torque on theta2 (followed by the actuator inverse)."""
        level = self.actuator.level
        return None if level is None else motor_torque(float(level[0]), obs.fixed_hand)

    def _send(self, obs, u: float) -> float:
        """The torque to command for ``u`` on theta2: through the motor's frame and the response's
        inverse (the motor's level is followed in its own frame), recorded for the delay."""
        motor = motor_torque(u, obs.fixed_hand)
        self.in_flight.record(obs.t, [motor])
        return motor_torque(float(self.actuator.command([motor])[0]), obs.fixed_hand)

    # -- the tick --------------------------------------------------------------------------
    def _track(self, obs, x_meas: np.ndarray, entered: float) -> StepResult:
        t, x_meas = self._predicted(obs, x_meas)
        n = self.settings.horizon
        x_ref, u_ref = self._reference(t)
        hand = obs.fixed_hand
        if self.fresh:  # a new plan: start from it
            self.tracker.warm_start(hand, x_ref, u_ref)
            self.fresh = False
        into = t - self.t_plan
        goal_stage = int(
            np.clip(round((self.plan.duration - into) / self.period), self.settings.min_catch_stages, n)
        )
        goal = self._hand_goal(obs, into + goal_stage * self.period)
        # the plan's states up to its grasp; past its end only the grasp point counts
        tracked = (np.arange(1, n + 1) <= goal_stage).astype(float) * float(into <= self.plan.duration)
        done = self.tracker.step(
            hand, x_meas, x_ref, u_ref, goal, goal_stage, tracked, self._motor_level(obs), obs.pivot,
            self.masses.chain_masses(hand), self._catch(obs),
        )  # fmt: skip
        self.masses.acted(done.u)
        if done.diverged:  # start again from the plan next tick
            self.fresh = True
        self.diverged_run = self.diverged_run + 1 if done.diverged else 0
        tracker = self.tracker.trackers[hand]
        self._replan(obs, t, x_meas, x_ref, into, goal_stage, done, tracker)
        sent = self._send(obs, done.u)
        paced = time.perf_counter()
        self._take(self.replanner.pace(0.8 * self.period - (paced - entered)))
        paced = time.perf_counter() - paced
        chain = self.model.chains[hand]
        hand_path = np.array([free_hand_position(chain, s[:3]) for s in tracker.states])
        return StepResult(
            command=BrachiationCommand(sent, self.source.grasp_x(), self._catch_window()),
            cost=done.cost,
            status=done.status,
            detail=done.detail,
            solver_iterations=done.iterations,
            solver_time_s=done.wall_s,
            prediction=hand_path,
            extra={
                "over_period": float(done.over),
                "plan_error": self.error(x_meas, x_ref[0]),
                "plan_time_s": t - self.t_plan,
                "replans": float(self.replanner.replans),
                "plan_cache_hit": float(self.source.cache_hit),
                "paced_s": paced,
            },
            waited_s=paced,  # waiting for a plan in flight is not compute (plant.compute_latency)
        )

    def _replan(self, obs, t, x_meas, x_ref, into, goal_stage, done, tracker) -> None:
        """The replanner asked for a new plan (strayed, late, or a run of diverged steps) and
        for the next swing (soon before the catch, where the source plans ahead)."""
        late = t - self.t_plan > self.plan.duration + self.settings.late_after
        astray = self.error(x_meas, x_ref[0]) > self.settings.replan_error
        if astray or late or self.diverged_run >= DIVERGED_REPLAN:
            self.replanner.request(obs, x_meas, None if done.diverged else tracker)
        if (
            self.source.plans_ahead
            and self.plan.duration - into <= self.settings.plan_ahead
            and not done.diverged
        ):
            self.replanner.plan_next_phase(obs, tracker, goal_stage - 1)  # the guess was shifted by a stage

    def _rest(self, obs) -> StepResult:
        """Nowhere to go (the line's end, or stranded short of it): the shoulder's rate damped."""
        limit = self.model.torque_max
        torque = float(np.clip(-self.settings.rest_damping * obs.theta_dot[1], -limit, limit))
        self.masses.acted(torque)
        sent = motor_torque(
            float(self.actuator.command([motor_torque(torque, obs.fixed_hand)])[0]), obs.fixed_hand
        )
        extra = {
            "over_period": 0.0, "plan_error": np.nan, "plan_time_s": np.nan,
            "replans": float(self.replanner.replans), "plan_cache_hit": float(self.source.cache_hit),
            "paced_s": 0.0,
        }  # fmt: skip
        status, detail = self.source.at_rest()
        return StepResult(
            command=BrachiationCommand(sent), cost=np.nan, status=status, detail=detail,
            solver_iterations=0, solver_time_s=0.0, extra={**extra, **self.source.extra()},
        )  # fmt: skip
