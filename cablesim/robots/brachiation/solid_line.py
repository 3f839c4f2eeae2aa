"""A solid line (``task.solid_line``): the free hand cannot pass the line, as on a real cable.

Each hand gets a small contact sphere (``hand_<k>_contact``, radius :data:`HAND_RADIUS`, no
mass) at its site, colliding with the line's geom only (contype bit :data:`LINE_BIT`). The
catch band (2 cm) is wider than the contact distance (line radius + hand radius), so a hand
rising to the line ahead is caught before it touches; elsewhere (behind the fixed hand, or
too soon after a switch) it bumps into the line from below. The fixed hand's sphere is off
(its contype cleared at each grasp): it holds the line, a few millimetres from its axis. A
hand that lets go (or starts on the line, as in sim 2's stretched pose) is armed only once it
is clear below the line, so it is never pushed out above it.
"""

from __future__ import annotations

import mujoco

from cablesim.errors import SettingsError

HAND_RADIUS = 0.006  # m
LINE_BIT = 4  # contype of the hands' spheres, conaffinity of the line
SOLREF = [0.002, 1.0]  # a stiff contact, as the grasps and joint stops (the MJCF's defaults)
SOLIMP = [0.9999, 0.9999, 0.001, 0.5, 2.0]


def add_solid_line(spec: mujoco.MjSpec) -> None:
    """The hands' contact spheres, and the line's geom made to collide with them."""
    for hand, body in ((1, "arm_1"), (2, "arm_2")):
        site = spec.site(f"hand_{hand}")
        geom = spec.body(body).add_geom()
        geom.name = f"hand_{hand}_contact"
        geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
        geom.size = [HAND_RADIUS, 0, 0]
        geom.pos = list(site.pos)
        geom.mass = 0.0
        geom.contype, geom.conaffinity = LINE_BIT, 0
        geom.solref, geom.solimp = SOLREF, SOLIMP
        geom.rgba = [0.1, 0.1, 0.1, 0.0]
    line = spec.geom("line")
    line.conaffinity = line.conaffinity | LINE_BIT
    line.solref, line.solimp = SOLREF, SOLIMP


def contact_distance(model: mujoco.MjModel) -> float:
    """How far below the line's axis a free hand's centre meets the line."""
    return HAND_RADIUS + float(model.geom("line").size[0])


def check_catch_band(model: mujoco.MjModel, catch_line_tolerance: float) -> None:
    """A hand rising to the line must enter the catch band before it touches the line."""
    if contact_distance(model) >= catch_line_tolerance:
        raise SettingsError(
            f"task.solid_line: a hand meets the line {contact_distance(model):g} m below its axis, "
            f"outside the catch band (task.catch_line_tolerance={catch_line_tolerance:g} m): no catch "
            "could happen"
        )


def disarm(model: mujoco.MjModel) -> None:
    """Both spheres off: at a grasp (the fixed hand holds the line, the other lets it go)."""
    for hand in (1, 2):
        model.geom(f"hand_{hand}_contact").contype = 0


def arm_when_clear(model: mujoco.MjModel, free_hand: int, height_below: float) -> None:
    """The free hand's sphere on once it is clear below the line (``height_below``: the line's
    height above the hand's centre)."""
    geom = model.geom(f"hand_{free_hand}_contact")
    if geom.contype == 0 and height_below > contact_distance(model):
        geom.contype = LINE_BIT
