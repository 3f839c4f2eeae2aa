"""Condensed QP of the linear MPC on the chain of double integrators (paper 000 eq. 5-6, 10-14).

Decision vector V = [v_0 .. v_{N-1}] (6N). Prediction xi_j = A^j xi_0 + sum A^(j-1-i) B v_i,
xi = [y; y_dot] per output (12 states). Cost, eq. (11):

  sum_{j=1..N} (xi_j - xi_d,j)' H'QH (xi_j - xi_d,j) + sum_j (v_j - v_d,j)' S (v_j - v_d,j)
  + sum_j (v_j - v_{j-1})' R (v_j - v_{j-1})  [+ (xi_N - xi_d,N)' P_N (xi_N - xi_d,N)]

The Hessian is constant; only the linear term, the bounds and (exact mapping) the values of a
fixed-sparsity constraint matrix change per tick.
"""

from __future__ import annotations

import numpy as np

from cablesim.lazy import lazy_module

NY = 6
linalg = lazy_module("scipy.linalg")
sp = lazy_module("scipy.sparse")


def double_integrator(period: float):
    """(Ad, Bd) of eq. (6): exact zero-order-hold discretization, state order [y; y_dot]."""
    a = np.block([[np.eye(NY), period * np.eye(NY)], [np.zeros((NY, NY)), np.eye(NY)]])
    b = np.vstack([0.5 * period**2 * np.eye(NY), period * np.eye(NY)])
    return a, b


class CondensedLmpc:
    """Matrices of the condensed problem for horizon ``n``."""

    def __init__(self, period: float, n: int, q: float, r: float, s: float, terminal_weight: float):
        self.n = n
        a, b = double_integrator(period)
        nx = 2 * NY
        self.a, self.b = a, b
        self.phi = np.vstack([np.linalg.matrix_power(a, j) for j in range(1, n + 1)])
        gamma = np.zeros((n * nx, n * NY))
        for j in range(n):  # row block j: xi_{j+1}
            for i in range(j + 1):
                gamma[j * nx : (j + 1) * nx, i * NY : (i + 1) * NY] = np.linalg.matrix_power(a, j - i) @ b
        self.gamma = gamma
        qx = np.zeros((nx, nx))
        qx[:NY, :NY] = q * np.eye(NY)  # H' Q H: outputs only
        self.terminal = np.zeros((nx, nx))
        if terminal_weight > 0:
            self.terminal = terminal_weight * linalg.solve_discrete_are(
                a, b, qx + 1e-9 * np.eye(nx), (s + r) * np.eye(NY)
            )
        qbar = np.kron(np.eye(n), qx)
        qbar[-nx:, -nx:] += self.terminal
        self.qbar = qbar
        self.sbar = s * np.eye(n * NY)
        self._q, self._s, self._r = q, s, r
        diff = np.eye(n * NY) - np.eye(n * NY, k=-NY)
        self.diff = diff
        self.rbar = r * np.eye(n * NY)
        hess = gamma.T @ qbar @ gamma + self.sbar + diff.T @ self.rbar @ diff
        self.hessian = 2.0 * 0.5 * (hess + hess.T)
        self.last_rows = gamma[-nx:]  # xi_N = A^N xi_0 + last_rows V
        self.a_pow_n = np.linalg.matrix_power(a, n)
        # linear term q = Lx err0 - 2 s v_ref + Lp v_prev, err0 = Phi xi0 - xi_ref
        self._lx = 2.0 * gamma.T @ qbar
        self._lx_phi = self._lx @ self.phi
        self._lp = -2.0 * (diff.T @ self.rbar)[:, :NY]

    def objective_terms(self, xi0, xi_ref, v_ref, v_prev) -> tuple[np.ndarray, float]:
        """q of 0.5 V'HV + q'V, and the constant rest of eq. (11) (OSQP's objective leaves it
        out); xi_ref (n, 12) for j = 1..N, v_ref (n, 6). Qbar is block diagonal (Q on the
        outputs, the terminal block last) and S, R are multiples of the identity."""
        ref, v_ref = xi_ref.ravel(), v_ref.ravel()
        err = (self.phi @ xi0 - ref).reshape(self.n, 2 * NY)
        q = self._lx_phi @ xi0 - self._lx @ ref - (2.0 * self._s) * v_ref + self._lp @ v_prev
        out = err[:, :NY]  # Q acts on the outputs only
        constant = self._q * float(np.vdot(out, out)) + float(err[-1] @ self.terminal @ err[-1])
        constant += self._s * float(v_ref @ v_ref) + self._r * float(v_prev @ v_prev)
        return q, constant

    def predict(self, xi0, v):
        return (self.phi @ xi0 + self.gamma @ v.ravel()).reshape(self.n, 2 * NY)


def steady_state_target(a, b, y_sp, u_des=None, qs: float = 1.0):
    """Eq. (15): min (v_d - U)' Qs (v_d - U) s.t. (I - A) xi_d = B v_d, H xi_d = y_sp.

    Solved through its KKT system (equality-constrained least squares)."""
    nx, nu = b.shape
    u_des = np.zeros(nu) if u_des is None else u_des
    h = np.hstack([np.eye(NY), np.zeros((NY, NY))])
    eq = np.block([[np.eye(nx) - a, -b], [h, np.zeros((NY, nu))]])
    rhs_eq = np.concatenate([np.zeros(nx), y_sp])
    hess = np.zeros((nx + nu, nx + nu))
    hess[nx:, nx:] = qs * np.eye(nu)
    grad = np.concatenate([np.zeros(nx), qs * u_des])
    kkt = np.block([[hess, eq.T], [eq, np.zeros((eq.shape[0], eq.shape[0]))]])
    sol = np.linalg.lstsq(kkt, np.concatenate([grad, rhs_eq]), rcond=None)[0]
    return sol[:nx], sol[nx : nx + nu]


class SlotMatrix:
    """A sparse matrix of fixed sparsity whose values are set through a slot order of ours.

    OSQP's ``update(Ax=...)`` wants the values in CSC order; ``csc_values`` reorders them."""

    def __init__(self, rows, cols, shape):
        ids = np.arange(1, len(rows) + 1, dtype=float)
        mat = sp.csc_matrix((ids, (rows, cols)), shape=shape)
        mat.sort_indices()
        self.perm = mat.data.astype(int) - 1
        self.matrix = mat

    def with_values(self, values):
        m = self.matrix.copy()
        m.data = np.asarray(values, dtype=float)[self.perm]
        return m

    def csc_values(self, values):
        return np.asarray(values, dtype=float)[self.perm]


def block_diagonal_slots(n_blocks: int, size: int, extra_rows: np.ndarray | None = None):
    """Slots of blockdiag(G_0..G_{n-1}) (dense size x size blocks), row-major per block,
    optionally followed by the dense rows ``extra_rows``."""
    rr, cc = [], []
    for j in range(n_blocks):
        r, c = np.meshgrid(np.arange(size), np.arange(size), indexing="ij")
        rr.append(j * size + r.ravel())
        cc.append(j * size + c.ravel())
    rows = np.concatenate(rr)
    cols = np.concatenate(cc)
    n_rows = n_blocks * size
    if extra_rows is not None:
        er, ec = np.meshgrid(np.arange(extra_rows.shape[0]), np.arange(extra_rows.shape[1]), indexing="ij")
        rows = np.concatenate([rows, n_rows + er.ravel()])
        cols = np.concatenate([cols, ec.ravel()])
        n_rows += extra_rows.shape[0]
    return SlotMatrix(rows, cols, (n_rows, n_blocks * size))
