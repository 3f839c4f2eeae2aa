"""Controller registry: plugins found through the ``cablesim.controllers`` entry-point group."""

from __future__ import annotations

from functools import cache
from importlib.metadata import entry_points

from cablesim.errors import ControllerError

GROUP = "cablesim.controllers"


@cache
def available_controllers() -> dict[str, object]:
    """Name -> entry point, for every installed controller plugin (read once per process)."""
    return {ep.name: ep for ep in entry_points(group=GROUP)}


def load_controller_class(name: str) -> type:
    eps = available_controllers()
    if name not in eps:
        raise ControllerError(
            f"unknown controller '{name}'; choose one of: {', '.join(sorted(eps)) or '(none installed)'}"
        )
    try:
        return eps[name].load()
    except Exception as exc:  # a broken third-party plugin must not crash 'list'
        raise ControllerError(f"controller '{name}' failed to load: {exc}") from exc
