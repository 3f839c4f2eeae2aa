"""``cablesim/CableRobot-v0``: track the scenario's reference with the m cable tensions (the action).

Observation (36, float32): the pose error (reference - pose: x, y, z, roll, pitch, yaw; the pose
the controllers see, so ``task.sensing`` applies), the twist (linear velocity, angular velocity,
world frame), a preview (the reference 0.1, 0.2 and 0.3 s ahead minus the pose) and the pose
itself (the tensions that hold the platform depend on where it is, through the structure matrix). Reward per
tick: ``ALIVE - (W_POSITION |e_p|^2 + W_ORIENTATION |e_o|^2 + W_EFFORT |u / umax|^2)``: positive
while the platform tracks within about 1 cm, so that leaving the box early (terminated) never
pays better than staying. Terminated when
the platform leaves the anchors' box (or the state is not finite); truncated at the duration.
"""

from __future__ import annotations

import math

import numpy as np

from cablesim.robots.cable.dynamics import CableRobotParameters

PREVIEW_S = (0.1, 0.2, 0.3)
ALIVE = 1.0  # a tick inside the anchors' box
W_POSITION = 1e4  # 1 / m^2: 1 cm of error costs 1 a tick
W_ORIENTATION = 1e3  # 1 / rad^2
W_EFFORT = 1e-2  # on the tensions as fractions of umax


class CableTrackingTask:
    robot = "cable"
    default_scenario = "cable-seed"

    def observation_bounds(self, env) -> tuple[np.ndarray, np.ndarray]:
        """Pose errors within 10 m and 4 pi rad, rates within 100 m/s and 100 rad/s."""
        pose = np.r_[np.full(3, 10.0), np.full(3, 4 * np.pi)]
        high = np.concatenate([pose, np.full(6, 100.0), np.tile(pose, len(PREVIEW_S)), pose])
        return -high, high

    def reset(self, env) -> None:
        params = CableRobotParameters.from_model(env.model)
        self.low = [*params.anchors[:, :2].min(axis=0).tolist(), 0.0]
        self.high = params.anchors.max(axis=0).tolist()
        self.umax = params.tension_max.tolist()
        obs = env.observation  # the preview of every tick of the episode, sampled once
        times = obs.t + np.arange(env.n_ticks + 1)[:, None] * env.plant.period + np.array(PREVIEW_S)
        self.previews = obs.reference.sample(times.ravel())[0].reshape(len(times), len(PREVIEW_S), 6)

    def observe(self, env) -> np.ndarray:
        obs = env.observation
        ahead = self.previews[min(env.k, len(self.previews) - 1)]
        return np.concatenate(
            [obs.pose_ref - obs.pose, obs.velocity, obs.omega, (ahead - obs.pose).ravel(), obs.pose]
        ).astype(np.float32)

    def reward(self, env, before, tick) -> float:
        e = (before.pose_ref - before.true_pose).tolist()  # scalar math: a few microseconds
        position = e[0] * e[0] + e[1] * e[1] + e[2] * e[2]
        orientation = e[3] * e[3] + e[4] * e[4] + e[5] * e[5]
        effort = sum((u / m) ** 2 for u, m in zip(tick.applied.tolist(), self.umax, strict=True))
        return ALIVE - (W_POSITION * position + W_ORIENTATION * orientation + W_EFFORT * effort)

    def terminated(self, env) -> bool:
        if not math.isfinite(env.data.qpos.sum()):
            return True
        position = env.observation.true_pose[:3].tolist()
        return any(p < lo or p > hi for p, lo, hi in zip(position, self.low, self.high, strict=True))

    # -- the same for many environments at once (cablesim.envs.vector): the same arithmetic,
    # column by column, so each row equals the single environment's to the bit
    @staticmethod
    def observe_many(envs) -> np.ndarray:
        obs = [env.observation for env in envs]
        pose = np.array([o.pose for o in obs])
        ahead = np.array([env.task.previews[min(env.k, len(env.task.previews) - 1)] for env in envs])
        columns = [
            np.array([o.pose_ref for o in obs]) - pose,
            np.array([o.velocity for o in obs]),
            np.array([o.omega for o in obs]),
            (ahead - pose[:, None, :]).reshape(len(envs), -1),
            pose,
        ]
        return np.concatenate(columns, axis=1).astype(np.float32)

    @staticmethod
    def reward_many(envs, befores, ticks) -> np.ndarray:
        e = np.array([b.pose_ref - b.true_pose for b in befores])
        position = e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1] + e[:, 2] * e[:, 2]
        orientation = e[:, 3] * e[:, 3] + e[:, 4] * e[:, 4] + e[:, 5] * e[:, 5]
        share = np.array([t.applied for t in ticks]) / np.array([env.task.umax for env in envs])
        effort = np.zeros(len(envs))
        for column in share.T:  # left to right, as the scalar sum
            effort = effort + column * column
        return ALIVE - (W_POSITION * position + W_ORIENTATION * orientation + W_EFFORT * effort)

    @staticmethod
    def terminated_many(envs) -> np.ndarray:
        finite = np.isfinite([env.data.qpos.sum() for env in envs])
        position = np.array([env.observation.true_pose[:3] for env in envs])
        low, high = np.array([env.task.low for env in envs]), np.array([env.task.high for env in envs])
        return ~finite | np.any((position < low) | (position > high), axis=1)
