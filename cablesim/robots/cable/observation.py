"""What a cable controller sees each tick."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from cablesim.robots.cable.sensing import Estimate


@dataclass
class CableObservation:
    """State the controller may see (world frame), with the reference to track."""

    t: float
    pose: np.ndarray  # [x, y, z, roll, pitch, yaw]
    pose_rate: np.ndarray  # time derivative of pose
    position: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray  # linear velocity of the centre of mass
    omega: np.ndarray  # angular velocity, world frame
    reference: object  # has .sample(times) -> (pose, rate, acc), for a preview
    pose_ref: np.ndarray  # the reference pose at t (sampled once, read by the trace too)
    true_pose: np.ndarray  # MuJoCo's pose (equal to ``pose`` with task.sensing=state)
    lengths: np.ndarray | None  # the measured cable lengths (when sensed or faulted)
    estimate: Estimate | None = None  # the sensing chain's tick, with task.sensing=lengths
    failed_cables: np.ndarray | None = None  # cables detected slack (bool per cable)
    # the stated standard deviations of ``pose`` and ``pose_rate`` (None: exact, the true state)
    pose_std: np.ndarray | None = None
    rate_std: np.ndarray | None = None
