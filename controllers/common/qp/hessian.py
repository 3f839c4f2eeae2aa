"""Hessians a backend can use through their structure: :class:`KroneckerHessian` (identical,
decoupled channels) and :class:`CholeskyFactor` (R^-1 of H = R'R as an operator)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cablesim.lazy import lazy_module

linalg = lazy_module("scipy.linalg")


@dataclass(frozen=True)
class KroneckerHessian:
    """H = kron(base, I_block): ``block`` identical, decoupled channels (variables ordered
    stage-major, the channel index inner). Its inverse, Cholesky factor and the products with
    them cost O(n^2 / b) instead of O(n^2)."""

    base: np.ndarray
    block: int
    inverse: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "inverse", np.linalg.inv(self.base))

    @property
    def shape(self) -> tuple[int, int]:
        n = self.base.shape[0] * self.block
        return n, n

    def dense(self) -> np.ndarray:
        return np.kron(self.base, np.eye(self.block))


def as_hessian(hessian):
    """A KroneckerHessian or sparse matrix as given; anything else as a dense float array."""
    if isinstance(hessian, KroneckerHessian) or hasattr(hessian, "tocsc"):
        return hessian
    return np.asarray(hessian, dtype=float)


def inverse_operator(hessian):
    """q -> -H^-1 q, the unconstrained optimum (H^-1 formed once; a KroneckerHessian's through
    its base)."""
    if isinstance(hessian, KroneckerHessian):
        inverse, block = hessian.inverse, hessian.block
        return lambda q: -(inverse @ q.reshape(-1, block)).ravel()
    inverse = np.linalg.inv(hessian.toarray() if hasattr(hessian, "toarray") else hessian)
    return lambda q: -(inverse @ q)


class CholeskyFactor:
    """R^-1 of H = R'R (upper Cholesky factor R) as an operator; for a KroneckerHessian,
    kron(R_1^-1, I_b) through the base's factor R_1."""

    def __init__(self, hessian):
        kron = isinstance(hessian, KroneckerHessian)
        base, block = (hessian.base, hessian.block) if kron else (hessian, 1)
        self.block: int = block
        upper = np.linalg.cholesky(base).T
        self.r_inv = np.ascontiguousarray(linalg.solve_triangular(upper, np.eye(base.shape[0])))
        self.r_inv_t = np.ascontiguousarray(self.r_inv.T)
        self.r_inv_full = (
            np.ascontiguousarray(np.kron(self.r_inv, np.eye(self.block))) if kron else self.r_inv
        )

    def apply(self, w: np.ndarray) -> np.ndarray:
        """R^-1 w."""
        return (self.r_inv @ w.reshape(-1, self.block)).ravel()

    def apply_t(self, q: np.ndarray) -> np.ndarray:
        """R^-T q."""
        return (self.r_inv_t @ q.reshape(-1, self.block)).ravel()

    def rows(self, a, rows: np.ndarray | None = None) -> np.ndarray:
        """(A R^-1)[rows] (every row: None) for a sparse A: a sparse-dense product that reads
        R^-1 only where the rows have nonzeros."""
        return np.asarray((a if rows is None else a[rows]) @ self.r_inv_full)
