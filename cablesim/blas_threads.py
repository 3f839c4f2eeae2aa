"""BLAS threads for simulation runs. A controller's linear algebra is small and latency-bound:
BLAS worker threads only add stalls (ticks of 4 ms in a 0.2 ms LMPC tick were measured with
OpenBLAS's default of one thread per core). The variables act only if set before numpy loads."""

from __future__ import annotations

import os

BLAS_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS")


def prefer_one_blas_thread() -> None:
    """One BLAS thread unless the user set a number."""
    for name in BLAS_THREAD_VARIABLES:
        os.environ.setdefault(name, "1")
