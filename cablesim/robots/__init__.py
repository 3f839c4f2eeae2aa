"""Robot plugins, found through the ``cablesim.robots`` entry-point group.

Each robot is a package of its own, in this folder or in another distribution; nothing
outside a robot's package names it. A robot may also name its scenarios in the
``cablesim.scenarios`` group (by the robot's name), so that listing them does not load the
robot.
"""

from __future__ import annotations

from functools import cache
from importlib.metadata import EntryPoint
from typing import TYPE_CHECKING

from cablesim.errors import ScenarioError
from cablesim.registry import installed_entry_points

if TYPE_CHECKING:
    from cablesim.protocol import Robot, Scenario

GROUP = "cablesim.robots"
SCENARIO_GROUP = "cablesim.scenarios"


@cache
def available_robots() -> dict[str, EntryPoint]:
    """Name -> entry point, for every installed robot plugin (read once per process)."""
    return installed_entry_points(GROUP)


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


def robot_scenarios(name: str) -> tuple[Scenario, ...]:
    """Robot ``name``'s scenarios: from its ``cablesim.scenarios`` entry point where it has one
    (the robot itself not loaded), else from its class."""
    ep = installed_entry_points(SCENARIO_GROUP).get(name)
    if ep is None:
        return tuple(load_robot(name).scenarios)
    try:
        return tuple(ep.load())
    except Exception as exc:  # a broken third-party plugin must not crash the others
        raise ScenarioError(f"robot '{name}' scenarios failed to load: {exc}") from exc


@cache
def all_scenarios() -> dict[str, Scenario]:
    """Every installed robot's scenarios, by name (read once per process)."""
    out: dict[str, Scenario] = {}
    for name in available_robots():
        for scenario in robot_scenarios(name):
            if scenario.name in out:
                raise ScenarioError(f"scenario '{scenario.name}' is defined twice")
            out[scenario.name] = scenario
    return out
