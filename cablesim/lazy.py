"""Modules imported on first use, so that ``cablesim list`` and ``--help`` do not pay for
scipy, OSQP or CasADi (nor even look them up)."""

from __future__ import annotations

import importlib
from types import ModuleType


class LazyModule:
    """Stands for the module ``name``; imports it when one of its attributes is first read."""

    def __init__(self, name: str):
        self._name = name
        self._module: ModuleType | None = None

    def __getattr__(self, attr: str):
        if self._module is None:
            self._module = importlib.import_module(self._name)
        return getattr(self._module, attr)


def lazy_module(name: str) -> LazyModule:
    return LazyModule(name)


def lazy_attributes(package: str, where: dict[str, str]):
    """A package's module ``__getattr__`` (PEP 562): attribute ``name`` read from the module
    ``where[name]`` when first asked for, so that importing one light submodule of the package
    does not import the heavy ones."""

    def __getattr__(name: str):
        if name not in where:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(where[name]), name)

    return __getattr__
