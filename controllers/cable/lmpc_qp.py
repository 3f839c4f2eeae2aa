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
from controllers.common.condensing import condense

NY = 6
linalg = lazy_module("scipy.linalg")
sp = lazy_module("scipy.sparse")


def double_integrator(period: float):
    """(Ad, Bd) of eq. (6): exact zero-order-hold discretization, state order [y; y_dot]."""
    a = np.block([[np.eye(NY), period * np.eye(NY)], [np.zeros((NY, NY)), np.eye(NY)]])
    b = np.vstack([0.5 * period**2 * np.eye(NY), period * np.eye(NY)])
    return a, b


def scalar_double_integrator(period: float):
    """(a, b) of one output's chain [y; y_dot]: the 12-state model of eq. (6) is six of them."""
    return np.array([[1.0, period], [0.0, 1.0]]), np.array([[0.5 * period**2], [period]])


class CondensedLmpc:
    """Matrices of the condensed problem for horizon ``n``.

    The six outputs are decoupled chains with the same weights (Q, R and S are multiples of
    the identity), so every matrix is a Kronecker product with I_6 of one output's matrix:
    with V = [v_0 .. v_{N-1}] stage-major, H = kron(H_1, I_6) and the linear term is H_1-sized
    products on (N, 6) arrays. The per-tick work is then O(N^2 x 6) on matrices of one output
    instead of O((6N)^2) on the whole problem (at N = 200: 0.3 MB instead of 23 MB a product)."""

    def __init__(self, period: float, n: int, q: float, r: float, s: float, terminal_weight: float):
        self.n = n
        self.a, self.b = double_integrator(period)
        a1, b1 = scalar_double_integrator(period)
        chain = condense(np.broadcast_to(a1, (n, 2, 2)), np.broadcast_to(b1, (n, 2, 1)))
        self.phi1 = chain.initial.reshape(2 * n, 2)  # row pair j: [y; y_dot] at stage j + 1
        self.gamma1 = gamma1 = chain.inputs.reshape(2 * n, n)
        q1 = np.diag([q, 0.0])  # H' Q H on one output: its position only
        self.terminal1 = np.zeros((2, 2))
        if terminal_weight > 0:
            riccati = linalg.solve_discrete_are(a1, b1, q1 + 1e-9 * np.eye(2), [[s + r]])
            self.terminal1 = terminal_weight * riccati
        self.terminal = np.kron(self.terminal1, np.eye(NY))  # the 12-state Riccati weight
        qbar1 = np.kron(np.eye(n), q1)
        qbar1[-2:, -2:] += self.terminal1
        self.qbar1 = qbar1
        self._q, self._s, self._r = q, s, r
        self.diff1 = np.eye(n) - np.eye(n, k=-1)
        h1 = gamma1.T @ qbar1 @ gamma1 + s * np.eye(n) + r * self.diff1.T @ self.diff1
        self.hessian1 = 2.0 * 0.5 * (h1 + h1.T)
        self.hessian1_inv = np.linalg.inv(self.hessian1)
        self.last_rows = np.kron(gamma1[-2:], np.eye(NY))  # xi_N = A^N xi_0 + last_rows V
        self.a_pow_n = np.linalg.matrix_power(self.a, n)
        self._lx1 = 2.0 * gamma1.T @ qbar1  # (n, 2n)

    @property
    def hessian(self) -> np.ndarray:
        """H of 0.5 V'HV + q'V: kron(H_1, I_6)."""
        return np.kron(self.hessian1, np.eye(NY))

    def unconstrained(self, q: np.ndarray) -> np.ndarray:
        """The unconstrained optimum -H^-1 q, through H_1^-1 on the (n, 6) array of q."""
        return -(self.hessian1_inv @ q.reshape(self.n, NY)).ravel()

    @property
    def weights(self) -> tuple[float, float, float]:
        """(q, r, s) of Q = q I, R = r I, S = s I."""
        return self._q, self._r, self._s

    # The whole problem's matrices, for the definition of eq. (11) (tests, benchmarks).
    @property
    def phi(self) -> np.ndarray:
        return np.kron(self.phi1, np.eye(NY))

    @property
    def gamma(self) -> np.ndarray:
        return np.kron(self.gamma1, np.eye(NY))

    @property
    def qbar(self) -> np.ndarray:
        return np.kron(self.qbar1, np.eye(NY))

    @property
    def diff(self) -> np.ndarray:
        return np.kron(self.diff1, np.eye(NY))

    @property
    def sbar(self) -> np.ndarray:
        return self._s * np.eye(self.n * NY)

    @property
    def rbar(self) -> np.ndarray:
        return self._r * np.eye(self.n * NY)

    def _per_output(self, xi0, xi_ref):
        """The initial state (2, 6) and the references (2n, 6) as rows [y; y_dot] per stage."""
        x0 = np.asarray(xi0, float).reshape(2, NY)
        ref = np.asarray(xi_ref, float).reshape(self.n * 2, NY)
        return x0, ref

    def objective_terms(self, xi0, xi_ref, v_ref, v_prev) -> tuple[np.ndarray, float]:
        """q of 0.5 V'HV + q'V, and the constant rest of eq. (11) (OSQP's objective leaves it
        out); xi_ref (n, 12) for j = 1..N, v_ref (n, 6)."""
        x0, ref = self._per_output(xi0, xi_ref)
        err = self.phi1 @ x0 - ref  # (2n, 6): the free response's error, [y; y_dot] per stage
        v_ref = np.asarray(v_ref, float).reshape(self.n, NY)
        q = self._lx1 @ err - (2.0 * self._s) * v_ref
        q[0] -= (2.0 * self._r) * v_prev  # the first increment v_0 - v_prev
        out = err[0::2]  # Q acts on the outputs only
        last = err[-2:]
        constant = self._q * float(np.vdot(out, out)) + float(np.vdot(last, self.terminal1 @ last))
        constant += self._s * float(np.vdot(v_ref, v_ref)) + self._r * float(v_prev @ v_prev)
        return q.ravel(), constant

    def predict(self, xi0, v):
        """[y; y_dot] at stages 1..n, (n, 12), for the inputs V."""
        x0 = np.asarray(xi0, float).reshape(2, NY)
        traj = self.phi1 @ x0 + self.gamma1 @ np.asarray(v, float).reshape(self.n, NY)  # (2n, 6)
        return traj.reshape(self.n, 2 * NY)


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


def block_diagonal_slots(
    n_blocks: int, size: int, extra_rows: np.ndarray | None = None, rows: int | None = None
):
    """Slots of blockdiag(G_0..G_{n-1}) (dense ``rows`` x size blocks, square by default),
    row-major per block, optionally followed by the dense rows ``extra_rows``."""
    k = size if rows is None else rows
    rr, cc = [], []
    for j in range(n_blocks):
        r, c = np.meshgrid(np.arange(k), np.arange(size), indexing="ij")
        rr.append(j * k + r.ravel())
        cc.append(j * size + c.ravel())
    rows_ = np.concatenate(rr)
    cols = np.concatenate(cc)
    n_rows = n_blocks * k
    if extra_rows is not None:
        er, ec = np.meshgrid(np.arange(extra_rows.shape[0]), np.arange(extra_rows.shape[1]), indexing="ij")
        rows_ = np.concatenate([rows_, n_rows + er.ravel()])
        cols = np.concatenate([cols, ec.ravel()])
        n_rows += extra_rows.shape[0]
    return SlotMatrix(rows_, cols, (n_rows, n_blocks * size))
