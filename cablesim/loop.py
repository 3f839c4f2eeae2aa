"""The stepping loop: physics at model.opt.timestep, the controller at its own period,
zero-order hold of the command between ticks, sinks called on every tick (and, for a sink
with an ``on_physics_step`` method such as the video, on every physics step)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from cablesim.errors import CablesimError, ControllerError, ScenarioError, SimulationDiverged
from cablesim.protocol import StepResult


@dataclass
class Tick:
    """Everything known about one controller tick; sinks read it."""

    index: int
    t: float
    observation: object
    result: StepResult
    applied: np.ndarray
    wall_s: float  # controller's own wall time this tick
    robot_row: dict
    events: list[dict] = field(default_factory=list)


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
            f"control period {period} s is not a whole multiple of the timestep "
            f"{model.opt.timestep} s"
        )
    return n


_BAD_STATE = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
)


def _bad_state_count(data: mujoco.MjData) -> int:
    """MuJoCo resets a non-finite state itself and only counts a warning: read the counters."""
    return sum(int(data.warning[w].number) for w in _BAD_STATE)


def simulate(model, data, robot, controller, period: float, duration: float, sinks) -> RunOutcome:
    """Run ``duration`` seconds. A CablesimError mid-run stops the loop; the sinks are closed
    with what they have and the error is returned in the outcome (not raised)."""
    n_sub = steps_per_tick(model, period)
    n_ticks = int(round(duration / period))
    robot.reset(data)
    for sink in sinks:
        sink.open(model, data, robot, n_ticks, period)
    controller.reset(robot.observe(data))
    start = time.perf_counter()
    outcome = RunOutcome(0, 0.0, 0.0)
    pending_events: list[dict] = []
    bad_before = _bad_state_count(data)
    step_sinks = [s for s in sinks if hasattr(s, "on_physics_step")]
    try:
        for k in range(n_ticks):
            obs = robot.observe(data)
            t0 = time.perf_counter()
            try:
                result = controller.step(obs)
            except CablesimError:
                raise
            except Exception as exc:  # a plugin's own bug: stop cleanly, keep the trace
                raise ControllerError(f"controller raised {type(exc).__name__} at "
                                      f"t = {data.time:.4f} s: {exc}") from exc
            wall = time.perf_counter() - t0
            applied = robot.apply(data, result.command)
            tick = Tick(k, float(data.time), obs, result, applied, wall,
                        robot.trace_row(data, obs), pending_events)
            for sink in sinks:
                sink.on_tick(tick, data)
            pending_events = []
            for _ in range(n_sub):
                mujoco.mj_step(model, data)
                pending_events.extend(robot.after_physics_step(data))
                for sink in step_sinks:
                    sink.on_physics_step(data)
            if _bad_state_count(data) > bad_before or not np.all(np.isfinite(data.qvel)):
                raise SimulationDiverged(
                    f"simulation diverged at t = {data.time:.4f} s (non-finite or huge state; "
                    "MuJoCo reset it)"
                )
            outcome.ticks = k + 1
    except CablesimError as exc:
        outcome.error = exc
    outcome.wall_time = time.perf_counter() - start
    outcome.sim_time = outcome.ticks * period
    for sink in sinks:
        sink.close(outcome)
    return outcome
