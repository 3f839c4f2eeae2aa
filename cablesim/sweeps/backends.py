"""Where a sweep's runs execute: in this process, a local process pool, or Ray tasks on a
cluster. Each yields every finished row as it arrives and stops yielding at a stop request
(SIGINT / SIGTERM recorded by :func:`cablesim.interrupt.handle_signals`), cancelling the runs in
flight, so the caller keeps exactly the finished rows."""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator

from cablesim import interrupt
from cablesim.errors import RunInterrupted, SettingsError
from cablesim.processes import spawn_pool, terminate_pool
from cablesim.sweeps.runner import BLAS_THREAD_VARIABLES, RunRequest, execute, limit_blas_threads

POLL_S = 0.1  # how often a waiting backend looks for a stop request


def run_serial(requests: list[RunRequest]) -> Iterator[dict]:
    """In this process; a stop request ends the run in progress (its row is not kept)."""
    for request in requests:
        try:
            yield execute(request)
        except RunInterrupted:
            return
        if interrupt.requested() is not None:
            return


def run_local(requests: list[RunRequest], workers: int) -> Iterator[dict]:
    """A pool of ``workers`` spawned processes, one BLAS thread each. A worker process lives for
    the whole sweep, so what a controller builds once per process (CasADi's NLP) is reused. A
    stop request (:mod:`cablesim.interrupt`) ends the iteration at once: the workers are
    terminated with the runs in flight."""
    if workers == 1:
        limit_blas_threads()
        yield from run_serial(requests)
        return
    from concurrent.futures import FIRST_COMPLETED, wait

    saved = {name: os.environ.get(name) for name in BLAS_THREAD_VARIABLES}
    for name in BLAS_THREAD_VARIABLES:  # inherited by the spawned workers before numpy loads
        os.environ[name] = "1"
    pool = spawn_pool(workers, limit_blas_threads)
    pending: set = set()
    try:
        pending = {pool.submit(execute, r) for r in requests}
        while pending and interrupt.requested() is None:
            done, pending = wait(pending, timeout=POLL_S, return_when=FIRST_COMPLETED)
            for future in done:
                yield future.result()
    finally:
        if pending:
            terminate_pool(pool)
        else:
            pool.shutdown(wait=True)
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _check_reachable(address: str, timeout_s: float = 5.0) -> None:
    """A HOST:PORT that nothing answers on fails at once (Ray itself would retry for minutes)."""
    import socket

    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not port.isdigit():
        return  # "auto" and other forms Ray resolves itself
    try:
        socket.create_connection((host or "127.0.0.1", int(port)), timeout=timeout_s).close()
    except OSError as exc:
        raise SettingsError(f"no Ray cluster answers at {address}: {exc}") from None


def run_ray(requests: list[RunRequest], workers: int, address: str | None) -> Iterator[dict]:
    """Ray tasks, one CPU each. ``address`` connects to a running cluster (``ray start
    --head``); without it Ray starts a local one of ``workers`` CPUs on 127.0.0.1 for the sweep."""
    try:
        import ray
    except ImportError:
        raise SettingsError("--backend ray needs Ray: pip install 'cablesim[ray]'") from None
    env = {"env_vars": {name: "1" for name in BLAS_THREAD_VARIABLES}}
    started_here = not ray.is_initialized()
    if started_here:
        if address:
            _check_reachable(address)
            try:
                ray.init(address=address, runtime_env=env, log_to_driver=False, logging_level=logging.ERROR)
            except (ConnectionError, RuntimeError, ValueError) as exc:
                raise SettingsError(f"cannot connect to the Ray cluster at {address}: {exc}") from None
        else:
            ray.init(
                num_cpus=workers,
                include_dashboard=False,
                runtime_env=env,
                log_to_driver=False,
                logging_level=logging.ERROR,
                _node_ip_address="127.0.0.1",
            )
    interrupt.reclaim()
    pending: list = []
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(execute)
        pending = [task.remote(r) for r in requests]
        while pending and interrupt.requested() is None:
            done, pending = ray.wait(pending, num_returns=1, timeout=POLL_S)
            for ref in done:
                yield ray.get(ref)
    finally:
        for ref in pending:  # a stop request: the tasks in flight are killed
            try:
                ray.cancel(ref, force=True)
            except Exception:  # noqa: BLE001 - a task that ended meanwhile, or a cluster already down
                pass
        if started_here:
            ray.shutdown()
