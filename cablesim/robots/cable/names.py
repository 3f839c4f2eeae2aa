"""The names in a cable robot's MJCF (generated from its description by
:mod:`cablesim.robots.cable.model_builder`) that the code reads: one place, so that a renamed
element is one edit. Cables are numbered from 1."""

from __future__ import annotations

PLATFORM = "platform"  # the free body
CAMERA = "workspace"  # the video's camera


def anchor(i: int) -> str:
    """The frame site of cable ``i``'s anchor (1-based)."""
    return f"anchor_{i}"


def attachment(i: int) -> str:
    """The platform site cable ``i`` is attached to."""
    return f"attach_{i}"


def cable(i: int) -> str:
    """The spatial tendon of cable ``i``."""
    return f"cable_{i}"


def motor(i: int) -> str:
    """The actuator pulling cable ``i`` (its ctrlrange is [0, umax])."""
    return f"tension_{i}"


def spring(i: int) -> str:
    """The actuator that is cable ``i``'s elastic force."""
    return f"elastic_{i}"


def drum(i: int) -> str:
    """The slide joint (and body) of cable ``i``'s drum."""
    return f"drum_{i}"


def winch_motor(i: int) -> str:
    """The motor of cable ``i``'s drum (control: its torque, N m)."""
    return f"winch_{i}"


TENSION_SENSORS = "tension"  # the tendon force sensors tension_1 .. tension_m
LENGTH_SENSORS = "length"  # the tendon length sensors length_1 .. length_m
