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
    "train_fk",
    "workspace",
]

if TYPE_CHECKING:
    from cablesim.api import (
        Run,
        SweepResult,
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
        train_fk,
        workspace,
    )


def __getattr__(name: str):
    if name in __all__:
        from cablesim import api

        return getattr(api, name)
    raise AttributeError(f"module 'cablesim' has no attribute {name!r}")
