"""The cable robot's observation at t + delay (``controller.delay``, controllers/common/delay.py):
its pose and rate predicted under the tensions in flight with the model's output dynamics
y'' = P(X) + W(X) u (paper 000 eq. (4)), and the reference read at that time."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from cablesim.rotations import euler_rate_matrix, rotation_from_euler
from controllers.common.delay import InFlight

MAX_STEP = 1e-3  # s: RK4 steps of the prediction, the plant's timestep


def tension_in_flight(delay: float, period: float) -> InFlight:
    return InFlight(delay, period, MAX_STEP)


def observation_at(obs, t: float, pose: np.ndarray, rate: np.ndarray):
    """``obs`` with its time, pose and rate (and what follows from them) replaced."""
    return replace(
        obs,
        t=t,
        pose=pose,
        pose_rate=rate,
        position=pose[:3],
        rotation=rotation_from_euler(pose[3:]),
        velocity=rate[:3],
        omega=euler_rate_matrix(pose[3:]) @ rate[3:],
        pose_ref=obs.reference.sample(t)[0][0],
    )


def predicted_observation(dyn, in_flight: InFlight, obs):
    """``obs`` at t + delay under the tensions in flight (``obs`` itself without a delay or
    before the first command)."""
    if in_flight.delay <= 0 or not in_flight.sent:
        return obs

    def output_dynamics(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        drift, gain = dyn.output_affine(x[:6], x[6:])
        return np.concatenate([x[6:], drift + gain @ u])

    x = in_flight.predict(np.concatenate([obs.pose, obs.pose_rate]), obs.t, output_dynamics)
    return observation_at(obs, obs.t + in_flight.delay, x[:6], x[6:])
