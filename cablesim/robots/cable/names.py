"""The names in the cable robot's MJCF (models/cable_robot.xml) that the code reads: one place,
so that a renamed element is one edit. Cables are numbered from 1."""

from __future__ import annotations

PLATFORM = "platform"  # the free body
CAMERA = "workspace"  # the video's camera


def anchor(i: int) -> str:
    """The frame site of cable ``i``'s anchor (1-based)."""
    return f"anchor_{i}"


def attachment(i: int) -> str:
    """The platform site cable ``i`` is attached to."""
    return f"attach_{i}"


def motor(i: int) -> str:
    """The actuator pulling cable ``i`` (its ctrlrange is [0, umax])."""
    return f"tension_{i}"


TENSION_SENSORS = "tension"  # the tendon force sensors tension_1 .. tension_6
LENGTH_SENSORS = "length"  # the tendon length sensors length_1 .. length_6
