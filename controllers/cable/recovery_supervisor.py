"""The snapped-cable recovery as a supervisor around any cable controller: it watches the
observation's ``failed_cables`` (the robot's detection). From the first tick that reports a
slack cable it drives with

* the same controller built on the robot that is left (its m - 1 cables), where six or more
  are left: it goes on tracking the reference, its tensions distributed over the intact cables
  and the snapped one commanded 0 (built for each single failure before the run); where those
  cables cannot hold the reference over the next seconds, it tracks a move to the nearest
  position they hold instead (:mod:`controllers.cable.rest_target`);
* the five-cable recovery (:mod:`controllers.cable.five_cable_recovery`), where five are left:
  the platform brought to rest at an orientation the five can hold;

and hands control back, the wrapped controller reset on that tick's observation, once no cable
is reported slack. The wrapped controller knows nothing of cable failures.

:func:`supervised` makes the plugin: a controller class whose settings are the wrapped one's
plus the group ``recovery`` (``--set controller.recovery.KEY``)."""

from __future__ import annotations

import concurrent.futures
import dataclasses
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from cablesim.compute import INSTANT, ComputeModel
from cablesim.errors import SolverError
from cablesim.lazy import lazy_module
from cablesim.protocol import StepResult
from cablesim.setting_fields import nested
from controllers.cable.recovery_settings import RecoverySettings

DOF = 6  # a platform needs this many cables to be held in every direction

if TYPE_CHECKING:
    from controllers.cable.five_cable_recovery import FiveCableRecovery

# imported when a failure is first watched for, not when the controller is named (cablesim list)
five_cable = lazy_module("controllers.cable.five_cable_recovery")
recovery_worker = lazy_module("controllers.cable.recovery_worker")
rest_target = lazy_module("controllers.cable.rest_target")


@dataclass
class PathInFlight:
    """What the worker was asked on detection: the path's future, the simulated and wall times
    it was sent."""

    path: concurrent.futures.Future
    t_sent: float
    wall_sent: float


def template_starts(obs, every: float) -> tuple[np.ndarray, np.ndarray]:
    """(times, states [pose; rate]) the templates start from: the reference's every ``every`` s
    from its start to where it comes to rest, or the observed pose at rest where it has no
    ``sample``."""
    reference = getattr(obs, "reference", None)
    if reference is None or not hasattr(reference, "sample"):
        return np.array([obs.t]), np.concatenate([obs.pose, np.zeros(6)])[None]
    t_end = getattr(reference, "rest_time", reference.t_end)
    times = np.arange(reference.t_start, t_end + every / 2, every)
    pose, rate, _ = reference.sample(times)
    return times, np.hstack([pose, rate])


def failed_cables(obs) -> np.ndarray | None:
    """The cables the robot reports slack (None: it does not watch for failures)."""
    failed = getattr(obs, "failed_cables", None)
    return None if failed is None else np.asarray(failed, bool)


class RecoverySupervisor:
    """``RecoverySupervisor(inner, dyn, settings, period)``: ``inner`` drives until a cable is
    reported slack, then the recovery does (a new one when another cable fails), until none is.
    The RK4 step's compiled code and the path planner (its NLP compiled, or loaded from the
    cache) are built on the first observation that carries ``failed_cables`` at all: the run's
    warm-up tick when the robot watches for failures. Where compute takes simulated time
    (``plant.compute_latency``), the path is planned in a worker (its planner built then too,
    and the templates: per cable, the paths to rest from the reference's states every
    ``template_every`` s) and lands after its compute time in simulated time; until then the
    recovery follows the failed cable's template of the nearest time, moved to where it
    snapped, one real-time iteration a tick."""

    def __init__(self, inner, dyn, settings: RecoverySettings, period: float, build=None):
        self.inner, self.dyn, self.period = inner, dyn, period
        self.build = build  # dyn -> the wrapped controller on that robot (None: no redundancy used)
        self.reduced: dict[tuple[int, ...], Any] = {}  # failed cables -> (the robot left, its controller)
        self.active: Any = None  # the reduced controller driving, or None
        self.rest: Any = None  # its move to rest, where the cables left cannot hold the reference
        self.recovery_settings = settings  # ``settings`` is the wrapped controller's (all of them)
        self.recovery: FiveCableRecovery | None = None
        self.step_function: Any = None  # Rk4Step and RecoveryPlanner, built when first needed
        self.planner: Any = None
        self.bind_compute(INSTANT)  # how compute time maps onto simulated time (the loop binds it)
        self.in_flight: PathInFlight | None = None
        self.templates: dict = {}  # cable -> its templates (RecoveryPaths), where compute takes time

    def bind_compute(self, model: ComputeModel) -> None:
        """The loop's compute model (cablesim/compute.py): where compute takes no simulated time
        the detection tick plans the path itself; elsewhere a worker plans it, and it lands
        after its own compute time in simulated time, the recovery holding until then
        (``recovery.plan_latency`` SECONDS: that long after the detection, whatever the model)."""
        delay = self.recovery_settings.plan_delay()
        self.compute = model if delay is None else ComputeModel(delay, 1.0, 0.0)

    def __getattr__(self, name: str):
        """What the supervisor does not have is the wrapped controller's (its QP, its settings):
        the composition reads as the controller it wraps."""
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    def reset(self, observation) -> None:
        self.recovery = None
        self.in_flight = None
        self.active = self.rest = None
        self.inner.reset(observation)

    def _prepare(self, obs) -> None:
        m = self.dyn.params.n_cables
        if self.build is not None and m - 1 >= DOF:  # redundant: a controller for each single failure
            for cable in range(m):
                self._reduced((cable,))
            self.planner = False  # prepared: no five-cable recovery on this robot
            return
        from controllers.cable.five_cable_step import Rk4Step
        from controllers.cable.recovery_plan import RecoveryPlanner

        settings = self.recovery_settings
        self.step_function = Rk4Step(self.dyn, settings.horizon, settings.stage)
        if self.compute.instant:
            self.planner = RecoveryPlanner(self.dyn, settings)  # compiled (or loaded) before the run
        else:  # the worker's planner and the templates, before the run
            times, states = template_starts(obs, settings.template_every)
            self.templates = recovery_worker.templates(self.dyn, settings, times, states).result()
            self.planner = True  # prepared: the planner is the worker's
            self._warm_up(obs)

    def _warm_up(self, obs) -> None:
        """One recovery tick on a template, discarded: the first calls of the RK4 step's compiled
        code, the condensing and the QP are paid here, not by the detection tick."""
        cable = next((c for c, paths in self.templates.items() if paths), None)
        if cable is not None:
            self._follow_template(np.arange(self.dyn.params.n_cables) == cable, obs).step(obs)

    def _follow_template(self, failed: np.ndarray, obs) -> FiveCableRecovery:
        """The recovery following the failed cable's template planned from the reference's
        state nearest in time, moved to where it snapped."""
        cable = int(np.flatnonzero(failed)[0])
        paths = self.templates[cable]
        if not paths:
            raise SolverError(
                f"cable {cable + 1} failed, and five cables bring the platform to rest from none of "
                f"the reference's states within {max(self.recovery_settings.path_times):g} s: no "
                "template to follow"
            )
        recovery = five_cable.FiveCableRecovery
        template = min(paths, key=lambda path: abs(path.t0 - obs.t))
        moved, step, settings = (
            template.moved(obs.t, obs.pose[:3]),
            self.step_function,
            self.recovery_settings,
        )
        return recovery(self.dyn, self.period, failed, obs, step, moved, settings, False, False)

    def step(self, obs) -> StepResult:
        failed = failed_cables(obs)
        if failed is not None and self.planner is None:
            self._prepare(obs)
        if failed is None or not failed.any():
            if self.recovery is not None or self.active is not None:  # hand back: reported taut again
                self.recovery = self.active = None
                self.inner.reset(obs)
            return self.inner.step(obs)
        if self.build is not None and self.dyn.params.n_cables - failed.sum() >= DOF:
            return self._step_reduced(failed, obs)
        if self.recovery is None or not np.array_equal(failed, self.recovery.failed):
            if failed.sum() > 1:
                raise SolverError(
                    f"cables {', '.join(str(i + 1) for i in np.flatnonzero(failed))} failed: "
                    "the five-cable recovery handles one"
                )
            self.recovery = self._start(failed, obs)
        waited = self._land(obs)
        result = self.recovery.step(obs)
        return dataclasses.replace(result, waited_s=waited) if waited else result

    def _reduced(self, cables: tuple[int, ...]):
        if cables not in self.reduced:
            left = self.dyn.without(cables)
            self.reduced[cables] = (left, self.build(left))
        return self.reduced[cables]

    def _step_reduced(self, failed: np.ndarray, obs) -> StepResult:
        """The controller of the cables left drives; the snapped ones are commanded 0."""
        cables = tuple(int(i) for i in np.flatnonzero(failed))
        left, controller = self._reduced(cables)
        if self.active is not controller:
            self.rest = rest_target.rest_reference(left.params, obs)
        seen = obs
        if self.rest is not None:
            seen = dataclasses.replace(obs, reference=self.rest, pose_ref=self.rest.pose_at(obs.t))
        if self.active is not controller:
            controller.reset(seen)
            self.active = controller
        result = controller.step(seen)
        command = np.zeros(self.dyn.params.n_cables)
        command[~failed] = result.command
        extra = {**result.extra, "recovery_on_reference": float(self.rest is None)}
        return dataclasses.replace(result, command=command, extra=extra)

    def _start(self, failed: np.ndarray, obs) -> FiveCableRecovery:
        """The recovery of a new failure: its path planned now; or, where compute takes time, the
        failed cable's template followed at once and the worker asked for the rest."""
        settings, x0 = self.recovery_settings, np.concatenate([obs.pose, obs.pose_rate])
        if self.compute.instant:
            path = self.planner(obs.t, x0, obs.pose[:3], failed)
            recovery = five_cable.FiveCableRecovery
            return recovery(self.dyn, self.period, failed, obs, self.step_function, path, settings)
        request = recovery_worker.PlanRequest(self.dyn, settings, obs.t, x0, obs.pose[:3].copy(), failed)
        recovery = self._follow_template(failed, obs)
        self.in_flight = PathInFlight(recovery_worker.submit(request), obs.t, time.perf_counter())
        return recovery

    def _land(self, obs) -> float:
        """Follow the path once its compute time has passed in simulated time; return the wall
        time this tick waited for the worker (where the simulation runs ahead of it)."""
        flight, recovery = self.in_flight, self.recovery
        if flight is None or recovery is None:
            return 0.0
        waited, answer = self._landed(flight.path, flight, obs.t)
        if answer is not None:
            self.in_flight = None
            recovery.landed(answer.path, obs)
        return waited

    def _landed(self, future, flight: PathInFlight, t: float):
        """(wall time waited, the answer if it has landed by now in simulated time, else None)."""
        elapsed = t - flight.t_sent + 1e-9
        waited = 0.0
        if not future.done():
            if elapsed < self.compute.latency(time.perf_counter() - flight.wall_sent):
                return 0.0, None  # still computing, in simulated time too
            start = time.perf_counter()  # the simulation has caught up with the worker: wait for it
            future.result()
            waited = time.perf_counter() - start
        answer = future.result()
        return waited, (answer if elapsed >= self.compute.latency(answer.wall_s) else None)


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
            self, inner_cls(model, settings, period), model, settings.recovery, period,
            build=lambda dyn: inner_cls(dyn, settings, period),
        )  # fmt: skip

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
