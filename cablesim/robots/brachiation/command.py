"""What a brachiation controller commands, and the motor's frame.

A command is the shoulder torque on the paper's theta2 (N m), in the fixed hand's chain, and
optionally the x of the grasp point the free hand aims at: the catch rule's target (within
``catch_target_radius``) instead of ``grasp_step`` ahead of the fixed hand, and the interval of
x where the hand may close (``catch_window``: the gripper closes only there; none: anywhere the
catch rule allows). A plain array of one
torque is a command without a grasp point. The motor's own frame is hand 1's chain: with hand 2
fixed its torque has the other sign (:func:`motor_torque`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BrachiationCommand:
    torque: float  # N m on theta2 of the fixed hand's chain
    grasp_x: float | None = None  # the grasp point aimed at (m, world x); None: the task's
    catch_window: tuple[float, float] | None = None  # (lo, hi) world x where the hand may close

    def __array__(self, dtype=None, copy=None) -> np.ndarray:
        """The torque, as the trace's ``command`` column records it."""
        return np.array([self.torque], dtype=dtype)


def motor_sign(fixed_hand: int) -> float:
    """+1 with hand 1 fixed, -1 with hand 2: the motor's frame against the fixed hand's chain."""
    return 1.0 if fixed_hand == 1 else -1.0


def motor_torque(torque: float, fixed_hand: int) -> float:
    """A torque of the fixed hand's chain in the motor's frame, and back (its own inverse)."""
    return torque * motor_sign(fixed_hand)
