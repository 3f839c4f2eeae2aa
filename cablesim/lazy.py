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
