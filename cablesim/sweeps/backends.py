"""Where a sweep's runs execute: a local process pool, or Ray tasks on a cluster. Both yield
each finished row as it arrives."""

from __future__ import annotations

import os
from collections.abc import Iterator

from cablesim.errors import SettingsError
from cablesim.sweeps.runner import BLAS_THREAD_VARIABLES, RunRequest, execute, limit_blas_threads


def run_serial(requests: list[RunRequest]) -> Iterator[dict]:
    for request in requests:
        yield execute(request)


def run_local(requests: list[RunRequest], workers: int) -> Iterator[dict]:
    """A pool of ``workers`` spawned processes, one BLAS thread each. A worker process lives for
    the whole sweep, so what a controller builds once per process (CasADi's NLP) is reused."""
    if workers == 1:
        limit_blas_threads()
        yield from run_serial(requests)
        return
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    saved = {name: os.environ.get(name) for name in BLAS_THREAD_VARIABLES}
    for name in BLAS_THREAD_VARIABLES:  # inherited by the spawned workers before numpy loads
        os.environ[name] = "1"
    pool = ProcessPoolExecutor(
        workers, mp_context=multiprocessing.get_context("spawn"), initializer=limit_blas_threads
    )
    try:
        pending = {pool.submit(execute, r) for r in requests}
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                yield future.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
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
                ray.init(address=address, runtime_env=env, log_to_driver=False, logging_level="ERROR")
            except (ConnectionError, RuntimeError, ValueError) as exc:
                raise SettingsError(f"cannot connect to the Ray cluster at {address}: {exc}") from None
        else:
            ray.init(
                num_cpus=workers,
                include_dashboard=False,
                runtime_env=env,
                log_to_driver=False,
                logging_level="ERROR",
                _node_ip_address="127.0.0.1",
            )
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(execute)
        pending = [task.remote(r) for r in requests]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                yield ray.get(ref)
    finally:
        if started_here:
            ray.shutdown()
