"""The swing source of ``swing-rti``: the periodic gait of the task's grasp spacing (one per
chain), and the opening that leads onto it: the entry swing from the start state, then
transition swings (each from the grasp the last one ends in) until a grasp lands on the gait's
start, at most ``max_transitions``; all planned offline by trajectory optimization
(:mod:`controllers.brachiation.swing_plan`) and cached. Phase k of the run tracks the opening's
swing k, then the gait; the task names the grasp point."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from cablesim.protocol import Status
from cablesim.robots.brachiation.dynamics import free_hand_position
from controllers.brachiation.swing_plan import SwingPlan, plan_swing, post_grasp_state, whole_turns


class GaitSchedule:
    """``GaitSchedule(model, settings, error)``: ``prepare(obs)`` plans (or reads) the gaits and
    the opening; ``phase_plan(obs, x_meas, first)`` is the plan of a phase."""

    plans_ahead = True  # the replanner plans the next swing before each catch
    extra_keys: tuple[str, ...] = ()

    def __init__(self, model, settings, error):
        self.model, self.settings, self.error = model, settings, error
        self.gaits: dict[int, SwingPlan] = {}
        self.spacing: float | None = None
        self.opening: list[SwingPlan] = []
        self.cache_hit = False

    def reset(self) -> None:
        """Nothing of a run is kept but the plans (the next ``prepare`` reuses them)."""

    def _plan_args(self, hand: int) -> tuple[Any, float, float, float, Any]:
        m = self.model
        return (m.chains[hand], float(self.spacing or 0.0), m.torque_max, m.theta_max, self.settings.planner)

    def prepare(self, obs, spacing: float | None = None) -> tuple[int, np.ndarray, float]:
        """The gaits for ``spacing`` (None: the task's) and the opening from the start state; the
        replanner's warm-up request (hand, start, line)."""
        spacing = round(float(obs.target_relative[0] if spacing is None else spacing), 6)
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
        hand, start = obs.fixed_hand, np.concatenate([obs.theta, obs.theta_dot])
        line = float(obs.target_relative[1])
        self.opening = []
        for _ in range(1 + self.settings.max_transitions):
            gait = self.gaits[hand]
            turns = whole_turns(start, gait.states[0])
            if self.opening and self.error(start, gait.states[0] + turns) <= self.settings.replan_error / 2:
                break  # on the gait
            plan = plan_swing(
                *self._plan_args(hand),
                kind="entry",
                start=start,
                end_body=(gait.states[0] + turns)[[2, 5]],
                guess=replace(gait, states=gait.states + turns),
                line=line,
                slope=obs.line_slope,
            )
            hits.append(plan.cache_hit)
            self.opening.append(plan)
            chain, end = self.model.chains[hand], plan.states[-1]
            line -= float(free_hand_position(chain, end[:3])[1])  # the line above the next fixed hand
            start, hand = post_grasp_state(chain, end), 3 - hand
        self.cache_hit = all(hits)
        return obs.fixed_hand, gait.states[0], self.settings.planner.depth

    def goal(self, hand: int) -> tuple[SwingPlan, float]:
        """The gait replans return to, and its spacing."""
        return self.gaits[hand], float(self.spacing or 0.0)

    def phase_plan(self, obs, x_meas: np.ndarray, first: bool) -> SwingPlan:
        return self.opening[obs.grasps] if obs.grasps < len(self.opening) else self.gaits[obs.fixed_hand]

    def target_relative(self, obs) -> np.ndarray:
        """The grasp point this swing aims at, relative to the fixed hand: the task's target."""
        return np.asarray(obs.target_relative, dtype=float)

    def accepts(self, plan: SwingPlan) -> bool:
        """Every plan that lands is taken."""
        return True

    def missed(self, obs, plan: SwingPlan, t_plan: float) -> tuple[SwingPlan, float] | None:
        """No retry of a missed catch: the replanner's late replan follows."""
        return None

    def tick(self) -> None:
        """Nothing to advance between ticks."""

    def grasp_x(self) -> float | None:
        """The task's grasp point: none named."""
        return None

    def at_rest(self) -> tuple[Status, str]:
        return Status.OK, "the line's end: resting"  # a gait always has a plan: never asked

    def extra(self) -> dict[str, float]:
        return {}
