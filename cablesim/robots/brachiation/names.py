"""The names in the brachiation robot's MJCF (models/brachiation*.xml) that the code reads: one
place, so that a renamed element is one edit. Hands are numbered 1 and 2."""

from __future__ import annotations

THETA_JOINTS = ("theta1", "theta2", "theta3")  # hand 1's chain: the paper's theta1..3
SHOULDER = "shoulder"  # the one motor, on theta2
LINE = "line"  # the line's body (its height: the body's z)
ARM_1 = "arm_1"  # the root link (its subtree: the whole robot)
BODY = "body"  # the body link (pushed by plant.push_*)
LINK_GEOMS = ("arm_1", "arm_2", "body")  # the links' capsules (obstacle contacts and clearance)
CAMERA = "track"  # the video's camera
OBSTACLE_PREFIX = "obstacle_"  # geoms obstacle_0, obstacle_1, ... (cablesim/robots/brachiation/obstacles.py)
FRICTION_TENDONS = ("pivot_2", "body_2")  # hand 2's chain: its pivot and body-joint friction


def grasp(hand: int) -> str:
    """The equality constraint holding ``hand`` to the line."""
    return f"grasp_{hand}"


def hand(hand: int) -> str:
    """The site at ``hand``."""
    return f"hand_{hand}"
