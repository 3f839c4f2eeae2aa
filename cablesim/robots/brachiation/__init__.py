"""The underactuated 3-link brachiation robot of paper 001.

Its classes are imported when first used, so that its light modules (its settings and
scenarios, which ``cablesim list`` reads) load without its MuJoCo binding."""

from importlib import import_module

_WHERE = {
    "BrachiationObservation": "cablesim.robots.brachiation.adapter",
    "BrachiationRobot": "cablesim.robots.brachiation.adapter",
    "BrachiationPlant": "cablesim.robots.brachiation.settings",
    "BrachiationTask": "cablesim.robots.brachiation.settings",
}

__all__ = ["BrachiationObservation", "BrachiationPlant", "BrachiationRobot", "BrachiationTask"]


def __getattr__(name: str):
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(import_module(_WHERE[name]), name)
