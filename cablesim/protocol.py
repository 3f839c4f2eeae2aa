"""The controller protocol: as small as a MuJoCo MPC planner.

A controller is built from the robot's analytic model, its settings dataclass and its control
period; it never sees ``MjData``. Each tick it receives an observation from the robot adapter
and returns a :class:`StepResult`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np


@dataclass
class StepResult:
    """What one controller tick returns."""

    command: np.ndarray
    cost: float = float("nan")
    status: str = "ok"
    solver_iterations: int = 0
    solver_time_s: float = float("nan")
    failed: bool = False
    prediction: np.ndarray | None = None
    extra: dict[str, float] = field(default_factory=dict)


@runtime_checkable
class Controller(Protocol):
    """Controller plugin interface.

    Class attributes: ``robot`` (the robot kind it drives: ``"cable"`` or ``"brachiation"``)
    and ``Settings`` (a dataclass of its settings, each reachable as ``--set controller.KEY``).
    Constructor: ``Controller(model, settings, period)`` where ``model`` is the robot's
    analytic model (:mod:`cablesim.robots`).
    """

    robot: ClassVar[str]
    Settings: ClassVar[type]

    def reset(self, observation: Any) -> None: ...

    def step(self, observation: Any) -> StepResult: ...
