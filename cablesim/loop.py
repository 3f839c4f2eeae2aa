"""The stepping loop: physics at model.opt.timestep, the controller at its own period,
zero-order hold of the command between ticks, sinks called on every tick (and, for a sink
with an ``on_physics_step`` method such as the video, on every physics step).

Order within tick k: observe, controller step, apply, sinks' ``on_tick`` (the state at t_k),
then the tick's physics interval. With ``plant.compute_latency``, a tick whose command lands
after the period leaves the next ticks *busy* (cablesim/disturbances.py): they observe nothing
and hold the command in effect. Events raised during that interval (a grasp) are appended to
tick k's ``events``. Without a robot hook or a per-step sink the interval is one bulk
``mj_step(..., nstep)`` call.
"""

from __future__ import annotations

import gc
import math
import time
from dataclasses import dataclass, field, replace

import mujoco
import numpy as np

from cablesim import interrupt
from cablesim.compute import INSTANT
from cablesim.disturbances import DisturbanceDriver
from cablesim.errors import CablesimError, ControllerError, ScenarioError, SimulationDiverged
from cablesim.protocol import Controller, Robot, Sink, Status, StepResult


@dataclass
class Tick:
    """Everything known about one controller tick; sinks read it."""

    index: int
    t: float
    observation: object
    result: StepResult
    applied: np.ndarray
    wall_s: float  # the controller's own wall time this tick (its step call)
    robot_row: dict
    events: list[dict] = field(default_factory=list)  # complete after the tick's physics

    def column(self, key: str):
        """A per-tick value by trace name: the robot's row, or the loop's command columns."""
        if key in self.robot_row:
            return self.robot_row[key]
        if key == "ctrl":
            return self.applied
        if key == "command":
            return self.result.command
        raise KeyError(key)


@dataclass
class RunOutcome:
    ticks: int
    sim_time: float
    wall_time: float
    error: CablesimError | None = None

    @property
    def real_time_factor(self) -> float:
        return self.sim_time / self.wall_time if self.wall_time > 0 else float("inf")


def steps_per_tick(model: mujoco.MjModel, period: float) -> int:
    n = round(period / model.opt.timestep)
    if n < 1 or abs(n * model.opt.timestep - period) > 1e-9 * max(period, 1.0):
        raise ScenarioError(
            f"control period {period} s is not a whole multiple of the timestep {model.opt.timestep} s"
        )
    return n


_W = mujoco.mjtWarning
# BADQPOS, BADQVEL, BADQACC and BADCTRL (MuJoCo zeroes a non-finite or huge control and goes on)
_BAD_STATE = slice(int(_W.mjWARN_BADQPOS), int(_W.mjWARN_BADCTRL) + 1)
assert int(_W.mjWARN_BADCTRL) == int(_W.mjWARN_BADQPOS) + 3


def _bad_state_count(counts: np.ndarray) -> int:
    """MuJoCo resets a non-finite or huge state, and zeroes such a control, itself and only
    counts a warning: read the counters (``counts`` is the live view ``data.warning.number``)."""
    return sum(counts[_BAD_STATE].tolist())


def _step_controller(controller: Controller, obs, t: float) -> tuple[StepResult, float]:
    t0 = time.perf_counter()
    try:
        result = controller.step(obs)
    except CablesimError:
        raise
    except Exception as exc:  # a plugin's own bug: stop cleanly, keep the trace
        raise ControllerError(f"controller raised {type(exc).__name__} at t = {t:.4f} s: {exc}") from exc
    return result, time.perf_counter() - t0


def bind_compute(controller: Controller, disturbances: DisturbanceDriver | None) -> None:
    """Tell a controller that computes beside its ticks (``bind_compute``) the plant's compute
    model, so it lands that work in simulated time (cablesim/compute.py)."""
    bind = getattr(controller, "bind_compute", None)
    if bind is not None:
        bind(disturbances.compute if disturbances is not None else INSTANT)


def busy_result(result: StepResult, k: int) -> StepResult:
    """What a busy tick records: tick ``k``'s command, still in effect; no solve of its own."""
    return replace(
        result, status=Status.OK, detail=f"busy: computing tick {k}", solver_iterations=0, solver_time_s=0.0
    )


def _reset_controller(controller: Controller, obs) -> None:
    try:
        controller.reset(obs)
    except CablesimError:
        raise
    except Exception as exc:  # a plugin's own bug: stop cleanly, keep the (empty) trace
        raise ControllerError(f"controller raised {type(exc).__name__} in reset: {exc}") from exc


class Stepper:
    """One tick of the loop after the controller has answered: apply its command, hand the
    tick to the sinks, run the tick's physics interval (with the robot's per-step hook and the
    disturbances), and check the state. ``simulate`` and the Gymnasium environments share it,
    so an environment's step is exactly a tick of ``cablesim run``."""

    def __init__(self, model, data, robot: Robot, period: float, sinks: list[Sink], disturbances=None):
        self.model, self.data, self.robot, self.sinks = model, data, robot, sinks
        self.n_sub = steps_per_tick(model, period)
        self.period = self.n_sub * model.opt.timestep
        self.driver = disturbances
        self.hook = robot.after_physics_step if robot.per_physics_step else None
        self.pre_hook = robot.before_physics_step if robot.per_physics_step else None
        self.step_sinks = [s.on_physics_step for s in sinks if hasattr(s, "on_physics_step")]
        self.bulk = self.hook is None and not self.step_sinks and self.driver is None
        self.warnings = data.warning.number  # a live view of MuJoCo's warning counters
        self.bad_before = _bad_state_count(self.warnings)

    def busy_ticks(self) -> int:
        """After a tick: the ticks its compute latency keeps the controller busy, the tick itself
        included (1: the next tick observes and computes; ``plant.compute_latency``)."""
        if self.driver is None or self.driver.latency <= self.period:
            return 1
        return math.ceil(self.driver.latency / self.period - 1e-9)

    def advance(self, k: int, obs, result: StepResult, wall: float, busy: bool = False) -> Tick:
        """Tick ``k``: ``result`` (the controller's answer to ``obs``, computed in ``wall`` s)
        applied, the interval run. ``busy``: the controller is still computing an earlier
        tick, so no new command reaches the actuators (``result`` is that tick's)."""
        model, data, driver = self.model, self.data, self.driver
        applied = self.robot.apply(data, result.command)
        if driver is not None:
            if busy:
                driver.held(data)
            else:
                driver.commanded(data, float(data.time), max(wall - result.waited_s, 0.0))
            driver.before_step(data)
        row = self.robot.trace_row(data, obs) if self.sinks else {}  # nobody records: no row
        if driver is not None and self.sinks:
            row.update(driver.row(data))
        tick = Tick(k, float(data.time), obs, result, applied, wall, row)
        tick.events.extend(self.robot.tick_events())
        for sink in self.sinks:
            sink.on_tick(tick, data)
        if self.bulk:
            mujoco.mj_step(model, data, self.n_sub)
        else:
            for i in range(self.n_sub):
                if driver is not None and i > 0:
                    driver.before_step(data)
                if self.pre_hook is not None:
                    self.pre_hook(data)
                mujoco.mj_step(model, data)
                if self.hook is not None:
                    tick.events.extend(self.hook(data))
                for on_step in self.step_sinks:
                    on_step(data)
        if _bad_state_count(self.warnings) > self.bad_before:
            raise SimulationDiverged(
                f"simulation diverged at t = {data.time:.4f} s "
                "(non-finite or huge state or control; MuJoCo reset it)"
            )
        return tick


def simulate(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    robot: Robot,
    controller: Controller,
    period: float,
    duration: float,
    sinks: list[Sink],
    disturbances: DisturbanceDriver | None = None,
) -> RunOutcome:
    """Run ``duration`` seconds; ``disturbances`` applies the plant's delay and pushes (None:
    neither). A CablesimError mid-run stops the loop; the sinks are closed with what they have
    and the error is returned in the outcome (not raised). The heap the controller's reset left
    is frozen for the ticks (``gc.freeze``): a full collection would otherwise scan it, tens of
    milliseconds inside one tick. It is not collected first (that cost 30-50 ms a run); what of
    it is garbage is collected after the run, once unfrozen."""
    n_ticks = int(round(duration / period))
    robot.reset(data)
    for sink in sinks:
        sink.open(model, data, robot, n_ticks, period)
    stepper = Stepper(model, data, robot, period, sinks, disturbances)
    bind_compute(controller, disturbances)
    outcome = RunOutcome(0, 0.0, 0.0)
    start = time.perf_counter()
    try:
        _reset_controller(controller, robot.observe(data))  # a stop or an error here: 0 ticks, kept
        gc.freeze()  # what the reset built (plans, libraries) is never scanned by a tick's collection
        start = time.perf_counter()
        free_at = 0  # the tick at which the controller can observe again (plant.compute_latency)
        for k in range(n_ticks):
            if k >= free_at:
                obs = robot.observe(data)
                result, wall = _step_controller(controller, obs, data.time)
                stepper.advance(k, obs, result, wall)
                if stepper.driver is not None:  # (no driver: never busy, nothing to hold)
                    free_at = k + stepper.busy_ticks()
                    if free_at > k + 1:
                        held = busy_result(result, k)
            else:
                stepper.advance(k, obs, held, 0.0, busy=True)
            outcome.ticks = k + 1
            interrupt.check(data.time)  # SIGINT / SIGTERM: stop after this tick
    except CablesimError as exc:
        outcome.error = exc
    finally:
        gc.unfreeze()
    outcome.wall_time = time.perf_counter() - start
    outcome.sim_time = outcome.ticks * period
    for sink in sinks:
        sink.close(outcome)
    return outcome
