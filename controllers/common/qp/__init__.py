"""One QP layer for every controller: a backend per module (``osqp_backend``, ``daqp_backend``,
``hpipm_backend``), each with its typed options; the working set and the unconstrained-first
shortcut as wrappers; :class:`QpSolver` for a QP of fixed sparsity solved tick after tick and
:func:`solve_dense` for a small dense QP solved once."""

from controllers.common.qp.daqp_backend import DaqpOptions
from controllers.common.qp.dense import solve_dense
from controllers.common.qp.hessian import KroneckerHessian
from controllers.common.qp.hpipm_backend import HpipmOptions
from controllers.common.qp.osqp_backend import OsqpOptions
from controllers.common.qp.solver import BACKENDS, QpSolver, backend_options
from controllers.common.qp.types import QpError, QpResult, QpStatus

__all__ = [
    "BACKENDS",
    "DaqpOptions",
    "HpipmOptions",
    "KroneckerHessian",
    "OsqpOptions",
    "QpError",
    "QpResult",
    "QpSolver",
    "QpStatus",
    "backend_options",
    "solve_dense",
]
