"""The LMPC's QP in stage-wise (sparse, multiple-shooting) form, solved by HPIPM's Riccati-based
interior-point method through CasADi's ``conic`` interface: the same problem as the condensed
one of ``lmpc_qp.CondensedLmpc`` (paper 000 eq. (10)-(14)), with a cost per iteration that grows
as O(N) instead of the condensed form's O(N^2) to O(N^3).

Stage k = 0..N holds the state x_k = [xi_k; p_k] (xi the 12 double-integrator states, p_k =
v_{k-1} the previous input, so that the increment cost of eq. (11) is a stage cost) and, for
k < N, the input u_k = v_k:

  x_{k+1} = [A 0; 0 0] x_k + [B; I] u_k                            (eq. 6, p_{k+1} = v_k)
  stage k: (xi_k - xi_d,k)' H'QH (xi_k - xi_d,k)   (k >= 1)
           + s |v_k - v_d,k|^2 + r |v_k - p_k|^2    (k < N)
  stage N: + (xi_N - xi_d,N)' P_N (xi_N - xi_d,N)
  lo_k <= G_k v_k <= hi_k                                          (the mapped bounds, eq. 7-9)
  [xi_N = xi_d,N]                                                  (the hard terminal, eq. 14)
  x_0 = [xi_0; v_prev]

HPIPM wants the variables ordered x_0, u_0, x_1, u_1, ..., x_N and, per stage, the N gap rows
followed by that stage's general rows; CasADi's interface is told the sizes (N, nx, nu, ng).
"""

from __future__ import annotations

import numpy as np

from cablesim.lazy import lazy_module
from controllers.cable.lmpc_qp import NY, CondensedLmpc, SlotMatrix
from controllers.common.qp import HpipmOptions, QpSolver

sp = lazy_module("scipy.sparse")

NXI = 2 * NY  # double-integrator states
NX = NXI + NY  # stage state [xi; p]
NU = NY


def _dense_block(rows, cols, r0: int, c0: int, block: np.ndarray) -> None:
    """Append the entries of a dense block (all of them: its values change) at (r0, c0)."""
    r, c = np.meshgrid(np.arange(block.shape[0]), np.arange(block.shape[1]), indexing="ij")
    rows.append(r0 + r.ravel())
    cols.append(c0 + c.ravel())


class StagewiseLmpc:
    """The stage-wise QP of the LMPC with the weights of ``condensed`` (its horizon, Q, R, S and
    terminal weight), built once on the QP layer's HPIPM backend; each tick gives it
    the linear term, the bound rows G_k and their bounds."""

    def __init__(
        self,
        condensed: CondensedLmpc,
        hard: bool,
        eps: float = 1e-6,
        max_iter: int = 200,
        rows_per_stage: int = NY,
    ):
        n = condensed.n
        self.n, self.hard = n, hard
        self.k = k = rows_per_stage  # the mapping's rows G_k per stage (k x 6)
        self.q, self.r, self.s = condensed.weights
        self.terminal = condensed.terminal
        self.x_at = np.arange(n + 1) * (NX + NU)
        self.u_index = (self.x_at[:n, None] + NX + np.arange(NU)[None, :]).ravel()
        nz = n * (NX + NU) + NX
        ng = [k] * n + [NXI if hard else 0]
        self.hessian = self._hessian(nz)
        # constraint rows: per stage the gap rows [A 0; 0 0] x_k + [B; I] u_k - x_{k+1} = 0,
        # then G_k u_k; the hard terminal's rows xi_N = xi_d last
        a_aug = np.zeros((NX, NX))
        a_aug[:NXI, :NXI] = condensed.a
        b_aug = np.vstack([condensed.b, np.eye(NY)])
        rows: list[np.ndarray] = []
        cols: list[np.ndarray] = []
        values: list[np.ndarray] = []
        self.bound_rows = np.zeros((n, k), dtype=int)
        row = 0
        for stage in range(n):
            x, u = self.x_at[stage], self.x_at[stage] + NX
            for c0, block in ((x, a_aug), (u, b_aug)):
                _dense_block(rows, cols, row, c0, block)
                values.append(block.ravel())
            rows.append(row + np.arange(NX))  # -x_{k+1}: a diagonal, as HPIPM's interface wants
            cols.append(self.x_at[stage + 1] + np.arange(NX))
            values.append(-np.ones(NX))
            row += NX
            self.bound_rows[stage] = row + np.arange(k)
            _dense_block(rows, cols, row, u, np.eye(k, NY))
            values.append(np.eye(k, NY).ravel())
            row += k
        if hard:
            _dense_block(rows, cols, row, self.x_at[n], np.eye(NXI))
            values.append(np.eye(NXI).ravel())
            row += NXI
        self.slots = SlotMatrix(np.concatenate(rows), np.concatenate(cols), (row, nz))
        self.values = np.concatenate(values)
        self.g_slots = np.concatenate([self._g_slot_range(j) for j in range(n)])
        self.l, self.u = np.zeros(row), np.zeros(row)
        self.lin = np.zeros(nz)
        options = HpipmOptions(stages=(n, [NX] * (n + 1), [NU] * n + [0], ng), eps=eps, max_iter=max_iter)
        self.solver = QpSolver(options, self.hessian, self.slots.with_values(self.values))
        self.lbx = np.full(nz, -np.inf)
        self.ubx = np.full(nz, np.inf)

    def forget(self) -> None:
        """Its QP solver's warm start dropped (:meth:`QpSolver.forget`)."""
        self.solver.forget()

    def _g_slot_range(self, k: int) -> np.ndarray:
        """Where G_k's 6 x k values sit in ``self.values`` (the blocks are appended per stage:
        A (NX*NX), B (NX*NU), -I (NX), G (k*NY))."""
        per_stage = NX * NX + NX * NU + NX + self.k * NY
        start = k * per_stage + NX * NX + NX * NU + NX
        return np.arange(start, start + self.k * NY)

    def _hessian(self, nz: int):
        """2 x the weights of eq. (11) per stage (0.5 z'Hz + g'z is the cost)."""
        n, q, r, s = self.n, self.q, self.r, self.s
        h = sp.lil_matrix((nz, nz))
        eye = np.eye(NY)
        for k in range(n + 1):
            x = self.x_at[k]
            if k >= 1:
                h[x : x + NY, x : x + NY] = q * eye
            if k == n:
                h[x : x + NXI, x : x + NXI] = h[x : x + NXI, x : x + NXI].toarray() + self.terminal
                h[x + NXI : x + NX, x + NXI : x + NX] = 1e-9 * eye  # p_N has no cost of its own
                continue
            u = x + NX
            h[u : u + NU, u : u + NU] = (s + r) * eye
            h[x + NXI : x + NX, x + NXI : x + NX] = r * eye
            h[u : u + NU, x + NXI : x + NX] = -r * eye
            h[x + NXI : x + NX, u : u + NU] = -r * eye
        return sp.csc_matrix(2.0 * h)

    def update(self, xi0, xi_ref, v_ref, v_prev, rows, lo, hi, target=None) -> None:
        """One tick: the measured state and last input, the references (n, 12) for j = 1..n
        and (n, 6), the bound rows G_k (n, k, 6) with their bounds (n, k), the hard terminal's
        target xi_d,N."""
        n, lin = self.n, self.lin
        lin[:] = 0.0
        ref_out = np.asarray(xi_ref)[:, :NY]
        out_index = (self.x_at[1:, None] + np.arange(NY)[None, :]).ravel()
        lin[out_index] = (-2.0 * self.q) * ref_out.ravel()
        last = self.x_at[n]
        lin[last : last + NXI] -= 2.0 * (self.terminal @ xi_ref[n - 1])
        lin[self.u_index] = (-2.0 * self.s) * np.asarray(v_ref, float).ravel()
        self.values[self.g_slots] = np.asarray(rows, float).reshape(-1)
        self.l[:] = 0.0
        self.u[:] = 0.0
        self.l[self.bound_rows.ravel()] = np.asarray(lo).ravel()
        self.u[self.bound_rows.ravel()] = np.asarray(hi).ravel()
        if self.hard:
            self.l[-NXI:] = target
            self.u[-NXI:] = target
        x0 = np.concatenate([xi0, v_prev])
        self.solver.update(q=lin, l=self.l, u=self.u, a_values=self.slots.csc_values(self.values))
        self.lbx[:NX] = x0
        self.ubx[:NX] = x0
        self.solver.bound_variables(self.lbx, self.ubx)

    def warm_start(self, v_plan: np.ndarray, xi_plan: np.ndarray) -> None:
        """The last plan shifted by one stage as the primal guess."""
        guess = np.zeros(self.hessian.shape[0])
        shifted_v = np.vstack([v_plan[1:], v_plan[-1:]])
        shifted_xi = np.vstack([xi_plan[1:], xi_plan[-1:]])
        for k in range(self.n + 1):
            x = self.x_at[k]
            guess[x : x + NXI] = shifted_xi[k - 1] if k >= 1 else xi_plan[0]
            guess[x + NXI : x + NX] = shifted_v[k - 1] if k >= 1 else v_plan[0]
        guess[self.u_index] = shifted_v.ravel()
        self.solver.warm_start(guess)

    def solve(self):
        """The seam's result with ``x`` the inputs V = [v_0 .. v_{n-1}]."""
        result = self.solver.solve()
        if result.x is not None:
            result.x = result.x[self.u_index]
        return result
