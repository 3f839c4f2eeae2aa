"""Progress bar on a terminal: simulated time, real-time factor and ETA, redrawn at most every
0.2 s of wall time, shown only once a run has taken longer than ``delay_s``."""

from __future__ import annotations

import sys
import time

from cablesim.loop import RunOutcome, Tick

WIDTH = 28


def bar(fraction: float) -> str:
    """``[#####-----]``: the progress bar every long command draws."""
    filled = int(WIDTH * min(max(fraction, 0.0), 1.0))
    return "[" + "#" * filled + "-" * (WIDTH - filled) + "]"


class ProgressSink:
    def __init__(self, stream=None, delay_s: float = 1.0, every_s: float = 0.2):
        self.stream = stream or sys.stderr
        self.delay_s = delay_s
        self.every_s = every_s
        self.shown = False

    @staticmethod
    def wanted(stream=None) -> bool:
        stream = stream or sys.stderr
        return hasattr(stream, "isatty") and stream.isatty()

    def open(self, model, data, robot, n_ticks, period):
        self.n_ticks = n_ticks
        self.period = period
        self.start = time.perf_counter()
        self.last = self.start

    def line(self, done_ticks: int, now: float) -> str:
        elapsed = now - self.start
        sim = done_ticks * self.period
        total = self.n_ticks * self.period
        frac = done_ticks / max(self.n_ticks, 1)
        rtf = sim / elapsed if elapsed > 0 else 0.0
        eta = (total - sim) / rtf if rtf > 0 else float("inf")
        return f"\r{bar(frac)} t {sim:7.2f}/{total:.2f} s  {rtf:6.2f}x real time  ETA {eta:6.1f} s "

    def on_tick(self, tick: Tick, data) -> None:
        now = time.perf_counter()
        if now - self.start < self.delay_s or now - self.last < self.every_s:
            return
        self.last = now
        self.shown = True
        self.stream.write(self.line(tick.index + 1, now))
        self.stream.flush()

    def close(self, outcome: RunOutcome) -> None:
        if self.shown:
            self.stream.write(self.line(outcome.ticks, time.perf_counter()) + "\n")
            self.stream.flush()
