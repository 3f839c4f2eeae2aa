"""The replanner part of the travelling controllers: it owns the plans in flight. A new plan from
the measured state (or from where the RTI predicts the robot ``replan_lead`` ahead), back onto
the gait its swing source names, is asked for in a worker process (``async``; the tick keeps
tracking and takes the plan at the first tick after it is ready, so when it lands depends on
wall time), or at once (``sync``: deterministic), or never (``off``); before a catch, the next
swing from the grasp the RTI predicts (``plan_ahead``). ``pace`` lets a tick wait for a plan in
flight for the rest of its period: the simulation, faster than real time, then never runs ahead
of the worker, and it sees plans land as a robot in real time would."""

from __future__ import annotations

import concurrent.futures
from collections.abc import Callable
from concurrent.futures.process import BrokenProcessPool

import numpy as np

from cablesim.errors import SolverError
from cablesim.robots.brachiation.dynamics import free_hand_position
from controllers.brachiation import planner_worker
from controllers.brachiation.planner_worker import ReplanRequest
from controllers.brachiation.swing_plan import SwingPlan, post_grasp_state, whole_turns

Goal = Callable[[int], tuple[SwingPlan, float]]  # hand -> (the gait replans return to, its spacing)


class Replanner:
    """``Replanner(model, settings, period, goal, error)``: ``goal(hand)`` is the swing source's
    gait and spacing, ``error(x, x_ref)`` the weighted state error. ``poll`` and ``pace``
    return a plan that has landed, with the time its plan starts, for the controller to adopt."""

    def __init__(self, model, settings, period: float, goal: Goal, error: Callable[..., float]):
        self.model, self.settings, self.period = model, settings, period
        self.goal, self.error = goal, error
        self.reset()

    def reset(self) -> None:
        self.pending: tuple[concurrent.futures.Future, float] | None = None  # (plan, its start time)
        self.upcoming: tuple[tuple[int, int], concurrent.futures.Future | None] | None = None  # next phase's
        self.last_request = -np.inf
        self.replans = 0

    def submit(
        self, hand: int, start: np.ndarray, line: float, slope: float = 0.0
    ) -> concurrent.futures.Future:
        """A plan from ``start`` back onto the goal's gait (``line``: the line's height above the
        fixed hand at the grasp point, ``slope`` its rise per metre), in the worker (async) or at
        once (sync)."""
        gait, spacing = self.goal(hand)
        shifted = gait.in_turns_of(start)
        m = self.model
        request = ReplanRequest(
            m.chains[hand], spacing, m.torque_max, m.theta_max, self.settings.planner,
            start.copy(), shifted.states[0][[2, 5]], shifted, line, slope,
        )  # fmt: skip
        if self.settings.replan == "async":
            return planner_worker.submit(request)
        done: concurrent.futures.Future = concurrent.futures.Future()
        try:
            done.set_result(request.plan())
        except SolverError as exc:
            done.set_exception(exc)
        return done

    def warm_up(self, hand: int, start: np.ndarray, line: float) -> None:
        """The worker started and its planner built, before the run (async only)."""
        if self.settings.replan == "async":
            try:
                self.submit(hand, start, line).result()
            except (SolverError, BrokenProcessPool):  # no worker: the run tracks its plans
                pass

    def void(self, upcoming: bool = False) -> None:
        """A plan asked for in the last phase is void (and, with ``upcoming``, the next phase's)."""
        self.pending = None
        if upcoming:
            self.upcoming = None

    def request(self, obs, x_meas: np.ndarray, tracker=None) -> None:
        """A new plan from where the RTI predicts the robot ``replan_lead`` from now (the
        measured state without a ``tracker``), its time starting then."""
        s = self.settings
        if s.replan == "off" or self.pending is not None or obs.t - self.last_request < s.replan_interval:
            return
        self.last_request = obs.t
        self.replans += 1
        lead = 0 if tracker is None else min(round(s.replan_lead / self.period), s.horizon)
        start = x_meas if lead == 0 else tracker.states[lead - 1]  # the guess is already shifted
        line = float(obs.target_relative[1])
        self.pending = (self.submit(obs.fixed_hand, start, line, obs.line_slope), obs.t + lead * self.period)

    def plan_next_phase(self, obs, tracker, stage: int) -> None:
        """Before the catch: the next swing planned from the grasp the RTI predicts (its state
        at ``stage``, the catch, through the impact and the switch of coordinates)."""
        key = (3 - obs.fixed_hand, obs.grasps + 1)
        if self.settings.replan == "off" or self.upcoming is not None and self.upcoming[0] == key:
            return
        chain = self.model.chains[obs.fixed_hand]
        try:
            start = post_grasp_state(chain, tracker.states[stage])
        except np.linalg.LinAlgError:  # arms straight at the predicted grasp: no prediction
            return
        gait_start = self.goal(key[0])[0].states[0]
        if self.error(start, gait_start + whole_turns(start, gait_start)) <= self.settings.replan_error / 2:
            self.upcoming = (key, None)  # the grasp lands on the gait: no plan needed
            return
        grasp_height = free_hand_position(chain, tracker.states[stage][:3])[1]
        line = float(obs.target_relative[1] - grasp_height)  # above the hand that will grasp
        self.replans += 1
        self.upcoming = (key, self.submit(key[0], start, line, obs.line_slope))

    def enter_phase(self, key: tuple[int, int], t: float) -> bool:
        """A new phase: the plan asked for before its catch is the one in flight, its time from
        ``t`` (True); none, or none was needed (False). The next phase's slot is freed."""
        upcoming, self.upcoming = self.upcoming, None
        if upcoming is not None and upcoming[0] == key and upcoming[1] is not None:
            self.pending = (upcoming[1], t)
            return True
        return False

    def poll(self, wait_s: float) -> tuple[SwingPlan, float] | None:
        """A plan in flight once it is ready (waiting at most ``wait_s``: the tick's budget, so
        no tick waits longer than its period), with the time it starts."""
        if self.pending is None:
            return None
        future, t_origin = self.pending
        try:
            plan = future.result(timeout=max(wait_s, 0.0))
        except concurrent.futures.TimeoutError:
            return None
        except (SolverError, BrokenProcessPool):  # keep tracking the plan in hand
            self.pending = None
            return None
        self.pending = None
        return plan, t_origin

    def pace(self, wait_s: float) -> tuple[SwingPlan, float] | None:
        """With a plan in flight, wait for it up to ``wait_s`` (the rest of this tick's period)."""
        if self.pending is not None:
            return self.poll(wait_s)
        if self.upcoming is not None and self.upcoming[1] is not None and wait_s > 0:
            concurrent.futures.wait([self.upcoming[1]], timeout=wait_s)
        return None
