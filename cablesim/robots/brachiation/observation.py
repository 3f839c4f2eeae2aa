"""What a brachiation controller sees each tick: paper coordinates of the fixed hand's chain."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class BrachiationObservation:
    """Paper coordinates of the fixed hand's chain, and the task."""

    t: float
    theta: np.ndarray
    theta_dot: np.ndarray
    fixed_hand: int
    fixed_hand_position: np.ndarray  # (x, z) world
    free_hand_position: np.ndarray  # (x, z) world
    target: np.ndarray  # target grasp point (x, z) world
    target_relative: np.ndarray  # target - fixed hand, (x along the line, y up)
    grasps: int
    keep_out: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # no-grasp x intervals
    line_end: float = np.inf  # no grasp beyond this x
    catch_band: float = np.inf  # the catch rule: the free hand this near the line's height ...
    catch_radius: float = np.inf  # ... and this near the grasp point closes it
    line_slope: float = 0.0  # the line's rise per metre from the fixed hand to the target (0: level)
    line_under_fixed: float | None = None  # a moving line's height under the fixed hand (None: rigid)
    # a moving line under the fixed hand as a mass on a spring: (height above its equilibrium
    # under the robot's weight (m), upward rate (m/s), stiffness (N/m), damping (N s/m), mass
    # (kg)); None: rigid
    pivot: tuple[float, ...] | None = None
