"""The snapped-cable recovery as a supervisor around any cable controller: it watches the
observation's ``failed_cables`` (the robot's detection), runs the five-cable recovery
(:mod:`controllers.cable.five_cable_recovery`) from the first tick that reports a slack cable,
and hands control back, the wrapped controller reset on that tick's observation, once no cable
is reported slack. The wrapped controller knows nothing of cable failures.

:func:`supervised` makes the plugin: a controller class whose settings are the wrapped one's
plus the group ``recovery`` (``--set controller.recovery.KEY``)."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from cablesim.errors import SolverError
from cablesim.protocol import StepResult
from cablesim.setting_fields import nested
from controllers.cable.five_cable_recovery import FiveCableRecovery
from controllers.cable.recovery_settings import RecoverySettings


def failed_cables(obs) -> np.ndarray | None:
    """The cables the robot reports slack (None: it does not watch for failures)."""
    failed = getattr(obs, "failed_cables", None)
    return None if failed is None else np.asarray(failed, bool)


class RecoverySupervisor:
    """``RecoverySupervisor(inner, dyn, settings, period)``: ``inner`` drives until a cable is
    reported slack, then the recovery does (a new one when another cable fails), until none is.
    The RK4 step's compiled code and the path planner (its NLP compiled, or loaded from the
    cache) are built on the first observation that carries ``failed_cables`` at all: the run's
    warm-up tick when the robot watches for failures."""

    def __init__(self, inner, dyn, settings: RecoverySettings, period: float):
        self.inner, self.dyn, self.period = inner, dyn, period
        self.recovery_settings = settings  # ``settings`` is the wrapped controller's (all of them)
        self.recovery: FiveCableRecovery | None = None
        self.step_function: Any = None  # Rk4Step and RecoveryPlanner, built when first needed
        self.planner: Any = None

    def __getattr__(self, name: str):
        """What the supervisor does not have is the wrapped controller's (its QP, its settings):
        the composition reads as the controller it wraps."""
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    def reset(self, observation) -> None:
        self.recovery = None
        self.inner.reset(observation)

    def _prepare(self) -> None:
        from controllers.cable.five_cable_step import Rk4Step
        from controllers.cable.recovery_plan import RecoveryPlanner

        self.step_function = Rk4Step(self.dyn, self.recovery_settings.horizon, self.recovery_settings.stage)
        self.planner = RecoveryPlanner(self.dyn, self.recovery_settings)

    def step(self, obs) -> StepResult:
        failed = failed_cables(obs)
        if failed is not None and self.planner is None:
            self._prepare()
        if failed is None or not failed.any():
            if self.recovery is not None:  # hand back: the slack cable is reported taut again
                self.recovery = None
                self.inner.reset(obs)
            return self.inner.step(obs)
        if self.recovery is None or not np.array_equal(failed, self.recovery.failed):
            if failed.sum() > 1:
                raise SolverError(
                    f"cables {', '.join(str(i + 1) for i in np.flatnonzero(failed))} failed: "
                    "the five-cable recovery handles one"
                )
            self.recovery = FiveCableRecovery(
                self.dyn, self.period, failed, obs, self.step_function, self.planner, self.recovery_settings
            )
        return self.recovery.step(obs)


def supervised(inner_cls: Any) -> type:
    """``inner_cls`` (a cable controller plugin) wrapped by :class:`RecoverySupervisor`: same
    robot, its settings plus ``recovery``, its name and docstring."""
    settings_cls = dataclasses.make_dataclass(
        inner_cls.Settings.__name__,
        [("recovery", RecoverySettings, nested(RecoverySettings, "the snapped-cable recovery's tuning"))],
        bases=(inner_cls.Settings,),
        frozen=True,
    )
    settings_cls.__module__ = inner_cls.__module__

    def __init__(self, model, settings, period: float):
        RecoverySupervisor.__init__(
            self, inner_cls(model, settings, period), model, settings.recovery, period
        )

    namespace = {
        "robot": inner_cls.robot,
        "Settings": settings_cls,
        "__init__": __init__,
        "__doc__": inner_cls.__doc__,
        "__module__": inner_cls.__module__,
        "compensates": getattr(inner_cls, "compensates", {}),
        "wrapped": inner_cls,
    }
    return type(inner_cls.__name__, (RecoverySupervisor,), namespace)
