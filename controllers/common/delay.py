"""Loop-delay compensation (``controller.delay``): a command computed at tick time t_j reaches
the actuators at t_j + delay and stays there until the next one arrives (the first is held
until then, as ``plant.delay`` applies it). Before it solves, a controller predicts its state at
t + delay, when its new command will start to act, by integrating its own model under the
commands still in flight; then it solves from the predicted state and the references of that
time. The controller assumes ``delay`` (it never reads the plant's settings): a user who knows
the loop's delay sets ``--set controller.delay=D`` to it (``plant.delay`` in simulation).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable

import numpy as np

from cablesim.integrators import rk4_step

Dynamics = Callable[[np.ndarray, np.ndarray], np.ndarray]  # (state, command) -> d state / dt


class InFlight:
    """The commands on their way to the actuators, and the state they will bring the plant to."""

    def __init__(self, delay: float, period: float, max_step: float):
        self.delay, self.period, self.max_step = float(delay), float(period), float(max_step)
        keep = math.ceil(self.delay / self.period) + 2 if self.delay > 0 else 0
        self.sent: deque[tuple[float, np.ndarray]] = deque(maxlen=keep)  # (tick time, command)

    def reset(self) -> None:
        self.sent.clear()

    def record(self, t: float, command) -> None:
        """The command computed at tick time ``t`` (it acts from t + delay)."""
        if self.delay > 0:
            self.sent.append((float(t), np.array(command, dtype=float)))

    def segments(self, t0: float, t1: float) -> list[tuple[float, np.ndarray]]:
        """(duration, command) pieces of what acts over [t0, t1), from the commands sent; empty
        when nothing has been sent (the first tick: its own command will act)."""
        if not self.sent:
            return []
        eps = 1e-9 * self.period
        arrivals = [(t + self.delay, u) for t, u in self.sent]
        pieces, start = [], t0
        while start < t1 - eps:
            acting = arrivals[0][1]  # held until the first arrives
            end = t1
            for arrive, u in arrivals:
                if arrive <= start + eps:
                    acting = u
                elif arrive < end:
                    end = arrive
                    break
            pieces.append((end - start, acting))
            start = end
        return pieces

    def predict(self, state: np.ndarray, t: float, dynamics: Dynamics) -> np.ndarray:
        """The state at t + delay: ``dynamics`` integrated by RK4 (steps of at most
        ``max_step``) under the commands that act over [t, t + delay). The state at t when
        nothing is in flight (no delay, or the first tick)."""
        x = np.array(state, dtype=float)
        for duration, u in self.segments(t, t + self.delay):
            n = max(1, math.ceil(duration / self.max_step - 1e-9))
            h = duration / n
            for _ in range(n):
                x = rk4_step(dynamics, x, u, h)
        return x

    def mean_command(self, t0: float, t1: float) -> np.ndarray | None:
        """The time-average of what acted over [t0, t1) (None before any command)."""
        pieces = self.segments(t0, t1)
        if not pieces:
            return None
        return np.asarray(sum(h * u for h, u in pieces) / (t1 - t0))
