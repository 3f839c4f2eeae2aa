"""The underactuated 3-link brachiation robot of paper 001.

Its classes are imported when first used, so that its light modules (its settings and
scenarios, which ``cablesim list`` reads) load without its MuJoCo binding."""

from cablesim.lazy import lazy_attributes

_WHERE = {
    "BrachiationObservation": "cablesim.robots.brachiation.adapter",
    "BrachiationRobot": "cablesim.robots.brachiation.adapter",
    "BrachiationPlant": "cablesim.robots.brachiation.settings",
    "BrachiationTask": "cablesim.robots.brachiation.settings",
}
__all__ = sorted(_WHERE)
__getattr__ = lazy_attributes(__name__, _WHERE)
