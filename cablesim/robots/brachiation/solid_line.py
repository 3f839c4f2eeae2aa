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


class SolidLine:
    """The hands' spheres of a compiled model, switched as the grasps change."""

    def __init__(self, model: mujoco.MjModel, catch_line_tolerance: float):
        self.model = model
        self.contact = contact_distance(model)
        if self.contact >= catch_line_tolerance:  # a rising hand must be caught before it touches
            raise SettingsError(
                f"task.solid_line: a hand meets the line {self.contact:g} m below its axis, outside "
                f"the catch band (task.catch_line_tolerance={catch_line_tolerance:g} m): no catch "
                "could happen"
            )
        self.spheres = {hand: model.geom(f"hand_{hand}_contact").id for hand in (1, 2)}

    def disarm(self) -> None:
        """Both spheres off: at a grasp (the fixed hand holds the line, the other lets it go)."""
        self.model.geom_contype[list(self.spheres.values())] = 0

    def arm_when_clear(self, free_hand: int, height_below: float) -> None:
        """The free hand's sphere on once it is clear below the line (``height_below``: the
        line's height above the hand's centre)."""
        sphere = self.spheres[free_hand]
        if self.model.geom_contype[sphere] == 0 and height_below > self.contact:
            self.model.geom_contype[sphere] = LINE_BIT
