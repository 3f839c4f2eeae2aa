"""Controller registry: plugins found through the ``cablesim.controllers`` entry-point group,
and controllers registered in this process (:func:`register`)."""

from __future__ import annotations

from functools import cache
from importlib.metadata import entry_points
from typing import TYPE_CHECKING

from cablesim.errors import ControllerError

if TYPE_CHECKING:
    from cablesim.protocol import Controller

GROUP = "cablesim.controllers"

_registered: dict[str, type[Controller]] = {}


@cache
def _entry_points() -> dict[str, object]:
    return {ep.name: ep for ep in entry_points(group=GROUP)}


def available_controllers() -> dict[str, object]:
    """Name -> entry point (or registered class), for every controller (entry points read
    once per process)."""
    return {**_entry_points(), **_registered}


def register(name: str, cls: type[Controller]) -> None:
    """``cls`` as the controller ``name`` of this process. It needs ``robot`` (the robot's
    name), ``Settings`` (a dataclass), ``__init__(model, settings, period)``, ``reset`` and
    ``step``; a name an entry point already uses is refused."""
    if not name or not isinstance(name, str):
        raise ControllerError(f"a controller needs a name, got {name!r}")
    if name in _entry_points():
        raise ControllerError(f"controller '{name}' is an installed plugin; choose another name")
    missing = [a for a in ("robot", "Settings", "reset", "step") if a not in dir(cls)]
    if missing:
        raise ControllerError(f"controller '{name}' has no {missing[0]} (see cablesim.protocol.Controller)")
    _registered[name] = cls


def load_controller_class(name: str) -> type[Controller]:
    eps = available_controllers()
    if name not in eps:
        raise ControllerError(
            f"unknown controller '{name}'; choose one of: {', '.join(sorted(eps)) or '(none installed)'}"
        )
    if name in _registered:
        return _registered[name]
    try:
        return eps[name].load()  # type: ignore[attr-defined]
    except Exception as exc:  # a broken third-party plugin must not crash 'list'
        raise ControllerError(f"controller '{name}' failed to load: {exc}") from exc
