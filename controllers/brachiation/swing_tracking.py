"""The tracker part of the travelling controllers: one real-time iteration per tick of the swing
OCP (:mod:`controllers.brachiation.rti_tracker`, one tracker per chain), and its deadline
fallback: a step that diverges, or (``real_time``) takes longer than ``wall_time_cap``, is
replaced by the plan's feed-forward plus the last QP's feedback gain, as a robot would at its
deadline; where that is not finite (a gain from a diverged QP), by the feed-forward alone, and
where that is not either, by no torque: the command is always finite."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from cablesim.protocol import Status
from controllers.brachiation.rti_tracker import RtiTracker, RtiWeights


@dataclass(frozen=True)
class TrackedStep:
    """One tick's torque on theta2 and how it came about."""

    u: float
    iterations: int
    cost: float
    wall_s: float  # the RTI step's own time
    over: bool  # over the wall-time cap (real-time mode)
    diverged: bool  # no usable step: the next tick starts again from the plan
    status: Status
    detail: str


class SwingTracker:
    """``SwingTracker(model, settings, period)``: ``warm_start`` on a new plan, ``step`` each tick
    (``settings``: a :class:`~controllers.brachiation.swing_rti.SwingRtiSettings`)."""

    def __init__(self, model, settings, period: float):
        weights = RtiWeights(
            settings.q_angle, settings.q_rate, settings.r, settings.q_hand, settings.w_line, settings.damping
        )
        self.model, self.settings, self.weights = model, settings, weights
        self.trackers = self._trackers(moving_pivot=False)
        self.torque_max = model.torque_max
        self.real_time = settings.real_time
        self.wall_time_cap = settings.wall_time_cap if settings.wall_time_cap is not None else period
        self.horizon, self.period = settings.horizon, period

    def _trackers(self, moving_pivot: bool) -> dict[int, RtiTracker]:
        s = self.settings
        return {
            hand: RtiTracker(
                chain, s.horizon, s.substeps, self.model.torque_max, self.weights, s.actuator_response,
                moving_pivot,
            )
            for hand, chain in self.model.chains.items()
        }  # fmt: skip

    def use_moving_pivot(self) -> None:
        """Trackers whose prediction has the fixed hand on the moving line's local spring
        (:func:`~cablesim.robots.brachiation.dynamics_symbolic.pivot_state_derivative`); built once."""
        if not next(iter(self.trackers.values())).moving_pivot:
            self.trackers = self._trackers(moving_pivot=True)

    def warm_start(self, hand: int, x_ref: np.ndarray, u_ref: np.ndarray) -> None:
        """Start the hand's tracker from a plan's states (N+1) and torques (N)."""
        self.trackers[hand].warm_start(x_ref[: self.horizon + 1], u_ref[: self.horizon])

    def step(
        self, hand: int, x_meas, x_ref, u_ref, goal, goal_stage: int, tracked, level, pivot=None, masses=None,
        catch=None,
    ) -> TrackedStep:  # fmt: skip
        """The RTI step towards the plan (x_ref (N+2, 6), u_ref (N+1,)), its guess shifted by a
        stage after it; the fallback where it fails or comes too late. ``pivot``: a moving
        line's (height, rate, stiffness, damping, mass) under the fixed hand (trackers with a moving
        pivot); ``masses``: the chain's link masses to predict with (the model's where None);
        ``catch``: the grasp point and the catch rule (:meth:`RtiTracker.step`)."""
        n, tracker = self.horizon, self.trackers[hand]
        x_full, line = x_meas, ()
        if tracker.moving_pivot and pivot is not None:
            x_full, line = np.concatenate([x_meas, pivot[:2]]), tuple(pivot[2:])
        feedback = tracker.feedback.copy()
        start = time.perf_counter()
        try:
            with np.errstate(all="ignore"):  # a diverging guess is caught below, not warned about
                u, iterations, cost = tracker.step(
                    x_full, x_ref[: n + 1], u_ref[:n], self.period, goal, goal_stage, tracked, level, line,
                    masses, catch,
                )  # fmt: skip
        except np.linalg.LinAlgError:  # a singular step (a non-finite guess): the fallback
            u, iterations, cost = float("nan"), 0, float("nan")
        wall = time.perf_counter() - start
        diverged = not np.isfinite(u)
        tracker.shift(x_ref[n + 1], float(u_ref[n]))
        over = self.real_time and wall > self.wall_time_cap
        status, detail = Status.OK, "rti step"
        if over or diverged:  # no usable step in time: feed-forward + the last QP's feedback
            u = self.fallback(float(u_ref[0]), feedback[: len(x_meas)], x_meas - x_ref[0])
            status = Status.FALLBACK
            detail = "diverged step" if diverged else "over the wall-time cap"
            detail += ": plan feed-forward + last feedback"
        return TrackedStep(u, iterations, cost, wall, over, diverged, status, detail)

    def fallback(self, feed_forward: float, feedback: np.ndarray, error: np.ndarray) -> float:
        """feed-forward + feedback . error, clipped; the feed-forward alone where the feedback
        term is not finite, and 0 where neither is."""
        u = feed_forward if np.isfinite(feed_forward) else 0.0
        with np.errstate(all="ignore"):
            correction = float(feedback @ error)
        if np.isfinite(correction):
            u += correction
        return float(np.clip(u, -self.torque_max, self.torque_max))
