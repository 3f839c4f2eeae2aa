"""Controller registry: plugins found through the ``cablesim.controllers`` entry-point group,
and controllers registered in this process (:func:`register`).

An entry point names a controller class, or a :class:`LazyController`: the robot it drives and
where its class is, so that naming it (``cablesim list``) does not import its solver stack."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from importlib import import_module
from importlib.metadata import EntryPoint, entry_points
from typing import TYPE_CHECKING

from cablesim.errors import ControllerError

if TYPE_CHECKING:
    from cablesim.protocol import Controller

GROUP = "cablesim.controllers"

_registered: dict[str, type[Controller]] = {}


@dataclass(frozen=True)
class LazyController:
    """A controller plugin by reference: ``robot`` (the robot it drives) and ``target``
    (``"module:attribute"``, its class), imported when it is built."""

    robot: str
    target: str

    def load(self) -> type[Controller]:
        module, _, attribute = self.target.partition(":")
        cls = getattr(import_module(module), attribute)
        if getattr(cls, "robot", None) != self.robot:
            raise ControllerError(
                f"{self.target} drives robot {getattr(cls, 'robot', None)!r}, not {self.robot!r}"
            )
        return cls


@cache
def _installed() -> object:
    return entry_points()  # one scan of the installed distributions, for every group


def installed_entry_points(group: str) -> dict[str, EntryPoint]:
    """Name -> entry point of ``group`` (the distributions scanned once per process)."""
    return {ep.name: ep for ep in _installed().select(group=group)}  # type: ignore[attr-defined]


@cache
def _entry_points() -> dict[str, object]:
    return dict(installed_entry_points(GROUP))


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
        found = eps[name].load()  # type: ignore[attr-defined]
        return found.load() if isinstance(found, LazyController) else found
    except ControllerError:
        raise
    except Exception as exc:  # a broken third-party plugin must not crash 'list'
        raise ControllerError(f"controller '{name}' failed to load: {exc}") from exc


def controller_robot(name: str) -> str:
    """The robot controller ``name`` drives, its class imported only where its entry point is
    not a :class:`LazyController` (which names the robot itself)."""
    if name in _registered or name not in available_controllers():
        return load_controller_class(name).robot  # a registered class, or the unknown name's error
    try:
        return available_controllers()[name].load().robot  # type: ignore[attr-defined]
    except Exception as exc:  # a broken third-party plugin must not crash 'list'
        raise ControllerError(f"controller '{name}' failed to load: {exc}") from exc
