"""How a controller's compute time maps onto simulated time (``plant.compute_latency``,
``plant.compute_speed``; cablesim/disturbances.py).

The loop applies the model to every tick. A controller that computes beside its ticks (a plan
in a worker process) can be told the model with an optional ``bind_compute(model)`` method,
which the loop calls before ``reset``: the controller then lands that work in simulated time as
the robot's computer would, and reports the wall time a tick spent only waiting for it in
``StepResult.waited_s`` (not compute: the loop leaves it out of the tick's latency)."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class ComputeModel:
    """``mode``: None (compute takes no simulated time), ``"measured"`` (wall time / ``speed``)
    or a fixed latency in seconds; ``timestep``: latencies are whole physics steps of it."""

    mode: float | str | None = None
    speed: float = 1.0
    timestep: float = 0.0

    @property
    def instant(self) -> bool:
        """True where compute takes no simulated time (``compute_latency=none``)."""
        return self.mode is None

    def latency(self, wall: float) -> float:
        """The simulated time that ``wall`` seconds of this computer's work take, rounded up to
        physics steps."""
        if self.mode is None:
            return 0.0
        seconds = wall / self.speed if self.mode == "measured" else float(self.mode)
        if self.timestep <= 0:
            return seconds
        return math.ceil(seconds / self.timestep - 1e-9) * self.timestep


INSTANT = ComputeModel()


def compute_model(plant, timestep: float) -> ComputeModel:
    """The model of a plant's settings (INSTANT for a plant without them)."""
    latency = getattr(plant, "latency", None)
    if latency is None:
        return INSTANT
    return ComputeModel(latency(), float(plant.compute_speed), timestep)
