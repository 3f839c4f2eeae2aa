"""Worker processes that leave Ctrl+C to their parent and never outlive it.

:func:`spawn_pool` starts a spawned ``ProcessPoolExecutor`` whose workers are born with SIGINT
ignored (the disposition is inherited through exec, so even a worker still importing cannot
print a KeyboardInterrupt traceback: a Ctrl+C on a terminal reaches the whole process group,
and the parent decides what stops) and, on Linux, ask the kernel for SIGTERM when their parent
dies (``PR_SET_PDEATHSIG``), so a parent killed outright leaves no idle worker behind.
:func:`terminate_pool` stops the workers at once, runs in flight included. A
:class:`WorkerSlot` is one such worker, shared by everything in a process that plans off the
tick (the swing replans, the cable recovery's path).
"""

from __future__ import annotations

import concurrent.futures
import ctypes
import multiprocessing
import multiprocessing.util
import os
import signal
import sys
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor

PR_SET_PDEATHSIG = 1


def _die_with_parent(parent_pid: int) -> None:
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM))
        except (OSError, AttributeError):
            return
    if os.getppid() != parent_pid:  # the parent died before the request took effect
        os._exit(1)


def _start_worker(parent_pid: int, initializer: Callable[[], None] | None) -> None:
    _die_with_parent(parent_pid)
    if initializer is not None:
        initializer()


def spawn_pool(workers: int, initializer: Callable[[], None] | None = None) -> ProcessPoolExecutor:
    """A pool of ``workers`` spawned processes, all started before it is returned."""
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        pool = ProcessPoolExecutor(
            workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_start_worker,
            initargs=(os.getpid(), initializer),
        )
        for _ in range(workers):  # one process is spawned per submission while none is idle
            pool.submit(int)
    finally:
        signal.signal(signal.SIGINT, previous)
    return pool


def pool_processes(pool: ProcessPoolExecutor) -> list[multiprocessing.process.BaseProcess]:
    """The pool's live worker processes."""
    return [p for p in dict(getattr(pool, "_processes", None) or {}).values() if p.is_alive()]


def terminate_pool(pool: ProcessPoolExecutor, grace_s: float = 2.0) -> None:
    """Stop every worker now (SIGTERM, then SIGKILL after ``grace_s``) and drop queued work."""
    processes = pool_processes(pool)
    for process in processes:
        process.terminate()
    for process in processes:
        process.join(grace_s)
        if process.is_alive():
            process.kill()
            process.join()
    pool.shutdown(wait=True, cancel_futures=True)


class WorkerSlot:
    """One spawned worker, started on the first submission and shut down before the process
    that owns it exits (before a process joins its children: a sweep's worker process would
    wait for it for ever, its atexit hooks never run; and before the queues' own finalizers,
    priority 10, close the pipe the stop goes through). A broken worker is replaced once."""

    def __init__(self, initializer: Callable[[], None] | None = None) -> None:
        self.pool: ProcessPoolExecutor | None = None
        self.initializer = initializer

    def submit(self, fn: Callable, *args) -> concurrent.futures.Future:
        from concurrent.futures.process import BrokenProcessPool

        for _ in range(2):
            if self.pool is None:
                self.pool = spawn_pool(1, self.initializer)
                multiprocessing.util.Finalize(
                    None, self.pool.shutdown, kwargs={"cancel_futures": True}, exitpriority=100
                )
            try:
                return self.pool.submit(fn, *args)
            except BrokenProcessPool:
                self.pool = None
        raise BrokenProcessPool("the planner's worker could not be started")
