"""cablesim: MuJoCo simulation and model predictive control of tendon-actuated and
constraint-switched robots; the robots and controllers are plugins.

The Python API (:mod:`cablesim.api`), imported on first use so that ``import cablesim`` stays
light (numpy's BLAS threads are chosen before numpy loads)::

    import cablesim
    r = cablesim.run("cable-seed", duration=2)
    r.metrics["position_rms_settled_m"], r.trace["t"].shape
"""

from __future__ import annotations

from typing import TYPE_CHECKING

__version__ = "0.1.0"

__all__ = [
    "Run",
    "SweepResult",
    "__version__",
    "analyses",
    "analyze",
    "controllers",
    "load_run",
    "plot",
    "prepare",
    "register_controller",
    "robustness",
    "run",
    "scenarios",
    "settings",
    "sweep",
]

if TYPE_CHECKING:
    from cablesim.api import (
        Run,
        SweepResult,
        analyses,
        analyze,
        controllers,
        load_run,
        plot,
        prepare,
        register_controller,
        robustness,
        run,
        scenarios,
        settings,
        sweep,
    )


def __getattr__(name: str):
    """The API's functions, and each installed robot's own analyses by name (``cablesim.workspace``
    for ``cablesim workspace``): ``cablesim.analyze`` with that analysis."""
    import importlib
    import importlib.util
    from functools import partial

    if name in __all__:
        return getattr(importlib.import_module("cablesim.api"), name)
    if not name.startswith("_") and importlib.util.find_spec(f"cablesim.{name}") is None:  # not a submodule
        api = importlib.import_module("cablesim.api")
        offered = {a.replace("-", "_"): a for a in api.analyses()}
        if name in offered:
            return partial(api.analyze, offered[name])
    raise AttributeError(f"module 'cablesim' has no attribute {name!r}")
