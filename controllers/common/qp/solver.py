"""The QP solver every controller builds: a QP of fixed sparsity is built once, its vectors and
constraint values updated each tick, and solved; every backend returns the same
:class:`~controllers.common.qp.types.QpResult`.

``H`` is constant. ``A`` keeps the sparsity pattern it was built with: values are updated in
the pattern's CSC order (:meth:`QpSolver.update`), and values of another length (a different
sparsity) are refused with a :class:`~controllers.common.qp.types.QpError`. The backend is
chosen by the type of its options; the working set and the unconstrained-first shortcut wrap
it."""

from __future__ import annotations

import numpy as np

from cablesim.lazy import lazy_module
from controllers.common.qp.daqp_backend import DaqpBackend, DaqpOptions
from controllers.common.qp.hessian import as_hessian
from controllers.common.qp.hpipm_backend import HpipmBackend, HpipmOptions
from controllers.common.qp.osqp_backend import OsqpBackend, OsqpOptions
from controllers.common.qp.types import BIG, QpError, QpResult
from controllers.common.qp.unconstrained_first import UnconstrainedFirst
from controllers.common.qp.working_set import WorkingSet

sp = lazy_module("scipy.sparse")

BackendOptions = OsqpOptions | DaqpOptions | HpipmOptions
BACKENDS: dict[str, type] = {"osqp": OsqpOptions, "daqp": DaqpOptions, "hpipm": HpipmOptions}
_IMPLEMENTATIONS = {OsqpOptions: OsqpBackend, DaqpOptions: DaqpBackend, HpipmOptions: HpipmBackend}


def backend_options(name: str, eps: float, max_iter: int) -> OsqpOptions | DaqpOptions:
    """The options of a general backend named by a setting (``controller.qp_solver``); ``eps``
    where the backend has a tolerance (DAQP solves to its own)."""
    if name == "osqp":
        return OsqpOptions(eps=eps, max_iter=max_iter)
    if name == "daqp":
        return DaqpOptions(max_iter=max_iter)
    general = ", ".join(b for b in BACKENDS if b != "hpipm")
    raise QpError(f"unknown QP solver '{name}'; choose one of: {general} (hpipm takes stage-wise QPs)")


class QpSolver:
    """``QpSolver(options, H, A_pattern, unconstrained_first=False, working_set=0)``; then
    ``update``, ``warm_start``, ``solve``. ``A_pattern`` is a scipy CSC matrix whose pattern is
    kept for good; ``working_set`` > 0 solves on at most that many rows at once (DAQP)."""

    def __init__(
        self,
        options: BackendOptions,
        hessian,
        a_pattern,
        unconstrained_first: bool = False,
        working_set: int = 0,
    ):
        implementation = _IMPLEMENTATIONS.get(type(options))
        if implementation is None:
            raise QpError(f"not the options of a QP backend: {options!r}")
        if unconstrained_first and isinstance(options, HpipmOptions):
            raise QpError("unconstrained_first needs H^-1, which the stage-wise form does not form")
        if working_set and not isinstance(options, DaqpOptions):
            raise QpError("a working set wraps a backend that solves a block of rows: daqp")
        self.name = next(name for name, cls in BACKENDS.items() if cls is type(options))
        a = sp.csc_matrix(a_pattern)
        a.sort_indices()
        self.shape = a.shape
        self.nnz = a.nnz
        hessian = as_hessian(hessian)
        self.backend = implementation(hessian, a, options)
        impl = WorkingSet(self.backend, working_set) if working_set else self.backend
        self.impl = UnconstrainedFirst(impl, hessian, a) if unconstrained_first else impl
        self.q = np.zeros(a.shape[1])
        self.l = -np.full(a.shape[0], BIG)
        self.u = np.full(a.shape[0], BIG)
        self.solved_since_forget = False  # nothing to forget before a solve

    def update(self, q=None, l=None, u=None, a_values=None) -> None:  # noqa: E741 (the QP's l)
        """New vectors, and new values of A in its pattern's CSC order."""
        if a_values is not None and np.shape(a_values) != (self.nnz,):
            raise QpError(
                f"A has {self.nnz} stored values in its fixed pattern; {np.size(a_values)} given "
                "would change the sparsity"
            )
        for name, value, size in (("q", q, self.shape[1]), ("l", l, self.shape[0]), ("u", u, self.shape[0])):
            if value is not None and np.shape(value) != (size,):
                raise QpError(f"{name} needs {size} values, got {np.size(value)}")
        self.q = self.q if q is None else np.asarray(q, dtype=float)
        self.l = self.l if l is None else np.asarray(l, dtype=float)
        self.u = self.u if u is None else np.asarray(u, dtype=float)
        values = None if a_values is None else np.asarray(a_values, float)
        self.impl.update(self.q, self.l, self.u, values)

    def bound_variables(self, lower: np.ndarray, upper: np.ndarray) -> None:
        """Bounds on the variables themselves (hpipm only: they fix a stage-wise QP's x_0)."""
        if not hasattr(self.backend, "bound_variables"):
            raise QpError(f"the {self.name} backend takes no variable bounds; write them as rows of A")
        self.backend.bound_variables(np.asarray(lower, float), np.asarray(upper, float))

    def warm_start(self, x: np.ndarray) -> None:
        self.impl.warm_start(np.asarray(x, dtype=float))

    def forget(self) -> None:
        """Drop what the solves so far left for the next one (a warm start, an active set, a
        working set): the next solve is the same as a new solver's. A controller's ``reset``
        calls it, so that a run does not depend on the ticks before it (the warm-up's). A
        solver that has not solved since its last ``forget`` (or since it was built) is left
        as it is: there is nothing to set up again."""
        if self.solved_since_forget:
            self.impl.forget()
            self.solved_since_forget = False

    def solve(self) -> QpResult:
        self.solved_since_forget = True
        return self.impl.solve()
