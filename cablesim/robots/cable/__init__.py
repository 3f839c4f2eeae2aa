"""The spatial 6-cable robot of paper 000.

Its classes are imported when first used, so that its light modules (its settings and
scenarios, which ``cablesim list`` reads) load without its MuJoCo binding."""

from importlib import import_module

_WHERE = {
    "CableObservation": "cablesim.robots.cable.adapter",
    "CableRobot": "cablesim.robots.cable.adapter",
    "CablePlant": "cablesim.robots.cable.settings",
    "CableTask": "cablesim.robots.cable.settings",
}

__all__ = ["CableObservation", "CablePlant", "CableRobot", "CableTask"]


def __getattr__(name: str):
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(import_module(_WHERE[name]), name)
