"""Stopping a run cleanly on SIGINT or SIGTERM.

While :func:`handle_signals` is active, the first signal only records itself: the loop stops
after the tick in progress (:func:`check`), and the run keeps its trace. A signal that arrives
inside a native solver call marked with :func:`solver_section` interrupts the solve as well
(CasADi turns the KeyboardInterrupt into an aborted solve; its own warning about it is not
shown), so no solver can swallow it. A second signal raises KeyboardInterrupt at once.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from cablesim.errors import RunInterrupted

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class _State:
    signum: int | None = None
    depth: int = 0  # nesting of handle_signals
    in_solver: bool = False
    saved_stderr: int | None = None  # fd 2 while an interrupted solver's own warning is hidden


_state = _State()


def _handler(signum, frame) -> None:
    if _state.signum is not None:
        raise KeyboardInterrupt
    _state.signum = signum
    if _state.in_solver:
        _hide_native_stderr()  # CasADi reports the aborted solve on stderr; the CLI says it once
        raise KeyboardInterrupt


def _hide_native_stderr() -> None:
    sys.stderr.flush()
    _state.saved_stderr = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 2)
    os.close(devnull)


def _restore_native_stderr() -> None:
    if _state.saved_stderr is not None:
        os.dup2(_state.saved_stderr, 2)
        os.close(_state.saved_stderr)
        _state.saved_stderr = None


@contextmanager
def handle_signals() -> Iterator[None]:
    """Record SIGINT / SIGTERM instead of dying on them (restored on exit). Nested uses (a
    battery's sweeps) share the outermost one's record."""
    if threading.current_thread() is not threading.main_thread():
        yield  # signals reach only the main thread: nothing to handle here
        return
    if _state.depth:
        _state.depth += 1
        try:
            yield
        finally:
            _state.depth -= 1
        return
    previous = {s: signal.signal(s, _handler) for s in SIGNALS}
    _state.signum = None
    _state.depth = 1
    try:
        yield
    finally:
        _state.depth = 0
        for s, handler in previous.items():
            signal.signal(s, handler)


def reclaim() -> None:
    """Install the handlers again inside :func:`handle_signals`, after a library replaced them
    (``ray.init`` sets its own SIGTERM handler, which ends the process with a crash report)."""
    if _state.depth:
        for s in SIGNALS:
            signal.signal(s, _handler)


def nested() -> bool:
    """Whether an outer :func:`handle_signals` decides what a stop request does."""
    return _state.depth > 1


def requested() -> int | None:
    """The signal that asked the run to stop, if any."""
    return _state.signum


def check(t: float) -> None:
    """Raise RunInterrupted if a stop was requested (called between ticks)."""
    if _state.signum is not None:
        name = signal.Signals(_state.signum).name
        raise RunInterrupted(f"interrupted at t = {t:.3f} s by {name}", _state.signum)


@contextmanager
def solver_section(t: float = float("nan")) -> Iterator[None]:
    """Mark a native solver call: a stop request interrupts it (RunInterrupted)."""
    _state.in_solver = True
    try:
        if _state.signum is not None:
            check(t)
        yield
    except KeyboardInterrupt:
        if _state.signum is None:
            raise
        check(t)
    finally:
        _state.in_solver = False
        _restore_native_stderr()
