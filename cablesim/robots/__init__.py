"""Robot plugins, found through the ``cablesim.robots`` entry-point group.

Each robot is a package of its own, in this folder or in another distribution; nothing
outside a robot's package names it.
"""

from __future__ import annotations

from functools import cache
from importlib.metadata import EntryPoint, entry_points
from typing import TYPE_CHECKING

from cablesim.errors import ScenarioError

if TYPE_CHECKING:
    from cablesim.protocol import Robot

GROUP = "cablesim.robots"


@cache
def available_robots() -> dict[str, EntryPoint]:
    """Name -> entry point, for every installed robot plugin (read once per process)."""
    return {ep.name: ep for ep in entry_points(group=GROUP)}


@cache
def load_robot(name: str) -> type[Robot]:
    """The robot class registered as ``name``."""
    eps = available_robots()
    if name not in eps:
        raise ScenarioError(f"unknown robot '{name}'; installed: {', '.join(sorted(eps)) or 'none'}")
    try:
        cls = eps[name].load()
    except Exception as exc:  # a broken third-party plugin must not crash the others
        raise ScenarioError(f"robot '{name}' failed to load: {exc}") from exc
    if getattr(cls, "name", None) != name:
        raise ScenarioError(f"robot entry point '{name}' loads a class named '{cls.name}'")
    return cls
