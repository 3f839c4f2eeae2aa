"""The spatial 6-cable robot of paper 000.

Its classes are imported when first used, so that its light modules (its settings and
scenarios, which ``cablesim list`` reads) load without its MuJoCo binding."""

from cablesim.lazy import lazy_attributes

_WHERE = {
    "CableObservation": "cablesim.robots.cable.adapter",
    "CableRobot": "cablesim.robots.cable.adapter",
    "CablePlant": "cablesim.robots.cable.settings",
    "CableTask": "cablesim.robots.cable.settings",
}
__all__ = sorted(_WHERE)
__getattr__ = lazy_attributes(__name__, _WHERE)
