"""What every QP backend returns, and its errors: the problem is

minimize 0.5 x' H x + q' x   subject to   l <= A x <= u
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from cablesim.errors import SolverError

BIG = 1e6  # |bound| used for "no bound" at setup


class QpError(SolverError):
    """A QP that does not fit the solver as built (a different sparsity, a wrong size), or an
    option that does not fit its backend."""


class QpStatus(StrEnum):
    SOLVED = "solved"
    INACCURATE = "inaccurate"  # solved to a looser tolerance
    INFEASIBLE = "infeasible"
    MAX_ITER = "max_iter"
    FAILED = "failed"


@dataclass
class QpResult:
    status: QpStatus
    detail: str  # the backend's own words
    iterations: int
    solve_time_s: float  # the backend's own solve time
    update_time_s: float  # its time to take the new data (OSQP: the KKT refactorization)
    x: np.ndarray | None
    y: np.ndarray | None  # constraint multipliers
    objective: float  # 0.5 x'Hx + q'x

    @property
    def solved(self) -> bool:
        return self.status == QpStatus.SOLVED
