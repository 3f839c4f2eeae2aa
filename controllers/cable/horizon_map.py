"""The horizon's tension mapping (paper 000 section 5.1) from generated C code: P(X_j), W(X_j)^-1
and the mapped bounds at all N predicted states in one compiled call, built from the CasADi form
of eq. (4) (:mod:`cablesim.robots.cable.dynamics_symbolic`) and cached (:mod:`cablesim.codegen`).

``HorizonMap(dyn, n, mapping, u_lo, u_hi)(states, d)`` -> ``drift (n, 6)`` = P + d,
``rows (n, 6, 6)`` = W^-1, ``lo, hi (n, 6)``: with ``exact`` the bounds on W^-1 v,
``u_lo + W^-1 (P + d)`` .. ``u_hi + W^-1 (P + d)``; with ``box`` the bounds of eq. (7)-(9) on v.
Without a C compiler the same figures come from numpy (``output_affine_batch``).
"""

from __future__ import annotations

import numpy as np

from cablesim.codegen import compile_function
from cablesim.lazy import lazy_module
from cablesim.robots.cable.dynamics import output_affine_batch
from cablesim.robots.cable.dynamics_symbolic import output_map
from controllers.cable.constraint_mapping import box_bounds, exact_rows

ca = lazy_module("casadi")


def _symbolic(dyn, n: int, mapping: str, u_lo: np.ndarray, u_hi: np.ndarray):
    one = output_map(dyn)
    state, d = ca.SX.sym("state", 12), ca.SX.sym("d", 6)
    drift, gain, rows = one(state[:6], state[6:])
    drift = drift + d
    if mapping == "exact":
        offset = rows @ drift
        lo, hi = ca.DM(u_lo) + offset, ca.DM(u_hi) + offset
    else:
        lo_terms, hi_terms = gain @ ca.diag(ca.DM(u_lo)), gain @ ca.diag(ca.DM(u_hi))
        ones = ca.DM.ones(6)
        lo = drift + ca.fmin(lo_terms, hi_terms) @ ones
        hi = drift + ca.fmax(lo_terms, hi_terms) @ ones
    stage = ca.Function("stage", [state, d], [drift, ca.vec(rows.T), lo, hi])
    states, dist = ca.MX.sym("states", 12, n), ca.MX.sym("d", 6)
    outs = stage.map(n, "serial")(states, ca.repmat(dist, 1, n))  # MX: one stage function, a loop
    return ca.Function(f"cable_horizon_{mapping}", [states, dist], outs)


class HorizonMap:
    def __init__(self, dyn, n: int, mapping: str, u_lo: np.ndarray, u_hi: np.ndarray, codegen: bool = True):
        self.dyn, self.n, self.mapping = dyn, n, mapping
        self.u_lo, self.u_hi = u_lo, u_hi
        self.compiled = compile_function(_symbolic(dyn, n, mapping, u_lo, u_hi)) if codegen else None

    def __call__(self, states: np.ndarray, d: np.ndarray):
        """``states`` (n, 12) = [pose, rate] per stage, C order; the compiled outputs are views
        of its buffers, valid until the next call."""
        n = self.n
        if self.compiled is not None:  # column-major (12, n) is the C-order (n, 12) buffer
            drift, rows, lo, hi = self.compiled.call_flat(states.reshape(-1), d)
            return drift.reshape(n, 6), rows.reshape(n, 6, 6), lo.reshape(n, 6), hi.reshape(n, 6)
        drift, gain = output_affine_batch(self.dyn, states[:, :6], states[:, 6:])
        drift = drift + d
        if self.mapping == "exact":
            rows, lo, hi = exact_rows(drift, gain, self.u_lo, self.u_hi)
            return drift, rows, lo, hi
        lo, hi = box_bounds(drift, gain, self.u_lo, self.u_hi)
        return drift, np.linalg.inv(gain), lo, hi
