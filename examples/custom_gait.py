"""A brachiation controller of your own, composed from the parts of ``swing-rti``: a swing
source that keeps the gait schedule but at a grasp spacing of its own (0.6 m instead of the
task's 0.7 m), naming each grasp point to the robot, with swing-rti's replanner and RTI tracker
unchanged. Registered in this process and run on ``brachiation-traverse``."""

import dataclasses

import numpy as np

import cablesim
from controllers.brachiation.gait_schedule import GaitSchedule
from controllers.brachiation.swing_controller import SwingController
from controllers.brachiation.swing_rti import SwingRtiSettings

SPACING = 0.6  # m between grasps


class SpacedGaits:
    """The gait schedule planned for SPACING; the grasp point SPACING ahead of the fixed hand."""

    plans_ahead = True

    def __init__(self, model, settings, error):
        self.schedule = GaitSchedule(model, settings, error)
        self.fixed_x = 0.0

    def _aimed(self, obs):
        return dataclasses.replace(obs, target_relative=self.target_relative(obs))

    @property
    def cache_hit(self) -> bool:
        return self.schedule.cache_hit

    def reset(self) -> None:
        self.schedule.reset()

    def prepare(self, obs):
        return self.schedule.prepare(self._aimed(obs))

    def goal(self, hand):
        return self.schedule.goal(hand)

    def phase_plan(self, obs, x_meas, first):
        self.fixed_x = float(obs.fixed_hand_position[0])
        return self.schedule.phase_plan(obs, x_meas, first)

    def target_relative(self, obs) -> np.ndarray:
        return np.array([SPACING, obs.target_relative[1]])

    def accepts(self, plan) -> bool:
        return True

    def missed(self, obs, plan, t_plan):
        return None

    def tick(self) -> None:
        pass

    def grasp_x(self) -> float:
        return self.fixed_x + SPACING  # the catch rule's target: this grasp point

    def extra(self) -> dict:
        return {}


class SpacedRti(SwingController):
    Settings = SwingRtiSettings

    def __init__(self, model, settings, period):
        super().__init__(model, settings, period, SpacedGaits)


if __name__ == "__main__":  # swing-rti's planner worker is a spawned process
    cablesim.register_controller("spaced-rti", SpacedRti)
    run = cablesim.run("brachiation-traverse", controller="spaced-rti", duration=10.0).check()
    xs = [e["x"] for e in run.metrics["events"] if e["kind"] == "grasp" and e["t"] > 0]
    print(f"spaced-rti: {run.metrics['grasps']} grasps in 10 s, spacing {np.mean(np.diff([0.0, *xs])):.3f} m")
