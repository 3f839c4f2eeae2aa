"""``cablesim/Brachiation-v0``: travel along the line with the shoulder torque.

Observation (10, float32): the chain state in the fixed hand's coordinates (paper eq. 1: theta1..3
and their rates), the free hand relative to the next grasp point (m) and that point relative to
the fixed hand (x along the line, y up: where the line is). Reward per tick: the body's forward
progress (m) + ``GRASP_BONUS`` per grasp (the scenario's catch rule: strict forward grasps on
``brachiation-traverse``) - ``W_EFFORT`` tau^2. Terminated on a stall (no grasp for ``STALL_S``)
or a state that is not finite; truncated at the duration. The grasp supervisor, the impact and
the joint re-assignment are the robot adapter's own.
"""

from __future__ import annotations

import numpy as np

GRASP_BONUS = 1.0
W_EFFORT = 1e-4  # 1 / (N m)^2
STALL_S = 4.0


class BrachiationTravelTask:
    robot = "brachiation"
    default_scenario = "brachiation-traverse"

    def observation_bounds(self, env) -> tuple[np.ndarray, np.ndarray]:
        """theta1 and theta3 wind (whole turns): angles within 1000 rad, rates within 1000 rad/s,
        positions within 5 m."""
        high = np.r_[np.full(6, 1000.0), np.full(4, 5.0)]
        return -high, high

    def reset(self, env) -> None:
        self.body = env.model.body("body").id
        self.last_grasp_t = env.observation.t
        self.x = float(env.data.xipos[self.body][0])

    def observe(self, env) -> np.ndarray:
        obs = env.observation
        to_target = obs.free_hand_position - obs.fixed_hand_position - obs.target_relative
        return np.concatenate([obs.theta, obs.theta_dot, to_target, obs.target_relative]).astype(np.float32)

    def reward(self, env, before, tick) -> float:
        x = float(env.data.xipos[self.body][0])
        progress, self.x = x - self.x, x
        grasps = env.observation.grasps - before.grasps
        if grasps > 0:
            self.last_grasp_t = env.observation.t
        torque = float(np.ravel(tick.result.command)[0])
        return progress + GRASP_BONUS * grasps - W_EFFORT * torque * torque

    def terminated(self, env) -> bool:
        if not (np.all(np.isfinite(env.data.qpos)) and np.all(np.isfinite(env.data.qvel))):
            return True
        return env.observation.t - self.last_grasp_t > STALL_S
