"""The horizon's tension mapping (paper 000 section 5.1) from generated C code: P(X_j), W(X_j)
and the mapped bounds at all N predicted states in one compiled call, built from the CasADi form
of eq. (4) (:mod:`cablesim.robots.cable.dynamics_symbolic`) and cached (:mod:`cablesim.codegen`).

``HorizonMap(dyn, n, mapping, u_lo, u_hi)(states, d)`` -> :class:`HorizonData`: ``drift (n, 6)``
= P + d, ``gain (n, 6, m)`` = W, ``inverse (n, 6, 6)`` = W_B^-1 of the base cables B
(:func:`~cablesim.robots.cable.wrench_zonotope.base_cables`; W^-1 with six cables),
``rows (n, k, 6)``, ``lo, hi (n, k)``:

* ``exact``: the zonotope {P + d + W u, u_lo <= u <= u_hi} in H-representation, one row per
  5-subset of the cables (k = C(m, 5)), from one inverse W_B^-1 per stage
  (:func:`cablesim.robots.cable.wrench_zonotope.tableau_facets`): v is
  reachable by bounded tensions iff lo <= rows v <= hi. With six cables the rows are W^-1 and
  the bounds u_lo + W^-1 (P + d) .. u_hi + W^-1 (P + d), the paper's mapping.
* ``box``: the bounds of eq. (7)-(9) on v itself (rows I, k = 6), an outer bound.

Without a C compiler the same figures come from numpy (``output_affine_batch``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from cablesim.codegen import compile_function
from cablesim.lazy import lazy_module
from cablesim.robots.cable.dynamics import output_affine_batch
from cablesim.robots.cable.dynamics_symbolic import output_map
from cablesim.robots.cable.wrench_zonotope import base_cables, subsets, tableau_facets, tableau_plan
from controllers.cable.constraint_mapping import box_bounds

ca = lazy_module("casadi")


class HorizonData(NamedTuple):
    drift: np.ndarray
    gain: np.ndarray
    inverse: np.ndarray
    rows: np.ndarray
    lo: np.ndarray
    hi: np.ndarray


def _exact_facets(gain, inverse, drift, base: tuple[int, ...], u_lo: np.ndarray, u_hi: np.ndarray):
    """:func:`~cablesim.robots.cable.wrench_zonotope.tableau_facets` as CasADi expressions."""
    m = gain.shape[1]
    tab = inverse @ gain  # (6, m): the identity on the base
    base_off = inverse @ drift
    rows, lows, highs = [], [], []
    for f, cols, other in tableau_plan(m, base):
        if len(f) == 1:
            coef = [ca.SX(1.0)]
        else:
            block = tab[f, cols]
            coef = [(-1) ** r * ca.det(block[[i for i in range(len(f)) if i != r], :]) for r in range(len(f))]
            scale = coef[0] * 0 + ca.fabs(coef[0])
            for c in coef[1:]:
                scale = ca.fmax(scale, ca.fabs(c))
            coef = [c / scale for c in coef]
        row = sum(
            (c * inverse[r, :] for c, r in zip(coef[1:], f[1:], strict=True)), coef[0] * inverse[f[0], :]
        )
        lo = hi = sum(
            (c * base_off[r] for c, r in zip(coef[1:], f[1:], strict=True)), coef[0] * base_off[f[0]]
        )
        terms = [(c, base[r]) for c, r in zip(coef, f, strict=True)]
        for j in other:
            terms.append(
                (
                    sum(
                        (c * tab[r, j] for c, r in zip(coef[1:], f[1:], strict=True)), coef[0] * tab[f[0], j]
                    ),
                    j,
                )
            )
        for c, cable in terms:
            lo = lo + ca.fmin(c * u_lo[cable], c * u_hi[cable])
            hi = hi + ca.fmax(c * u_lo[cable], c * u_hi[cable])
        rows.append(row)
        lows.append(lo)
        highs.append(hi)
    return ca.vertcat(*rows), ca.vertcat(*lows), ca.vertcat(*highs)


def _symbolic(dyn, n: int, mapping: str, u_lo: np.ndarray, u_hi: np.ndarray):
    m = dyn.params.n_cables
    base = base_cables(dyn.params)
    one = output_map(dyn, base)
    state, d = ca.SX.sym("state", 12), ca.SX.sym("d", 6)
    drift, gain, inverse = one(state[:6], state[6:])
    drift = drift + d
    if mapping == "exact":
        rows, lo, hi = _exact_facets(gain, inverse, drift, base, u_lo, u_hi)
    else:
        lo_terms, hi_terms = gain @ ca.diag(ca.DM(u_lo)), gain @ ca.diag(ca.DM(u_hi))
        ones = ca.DM.ones(m)
        lo = drift + ca.fmin(lo_terms, hi_terms) @ ones
        hi = drift + ca.fmax(lo_terms, hi_terms) @ ones
        rows = ca.DM.eye(6)
    outputs = [drift, ca.vec(gain), ca.vec(inverse.T), ca.vec(ca.SX(rows).T), lo, hi]
    stage = ca.Function("stage", [state, d], outputs)
    states, dist = ca.MX.sym("states", 12, n), ca.MX.sym("d", 6)
    outs = stage.map(n, "serial")(states, ca.repmat(dist, 1, n))  # MX: one stage function, a loop
    return ca.Function(f"cable_horizon_{mapping}_{m}", [states, dist], outs)


class HorizonMap:
    def __init__(self, dyn, n: int, mapping: str, u_lo: np.ndarray, u_hi: np.ndarray, codegen: bool = True):
        self.dyn, self.n, self.mapping = dyn, n, mapping
        self.u_lo, self.u_hi = u_lo, u_hi
        self.m = m = dyn.params.n_cables
        self.base = base_cables(dyn.params)
        self.base_index = np.array(self.base)
        self.k = len(subsets(m)[1]) if mapping == "exact" else 6  # rows per stage
        self.compiled = compile_function(_symbolic(dyn, n, mapping, u_lo, u_hi)) if codegen else None

    def __call__(self, states: np.ndarray, d: np.ndarray):
        """``states`` (n, 12) = [pose, rate] per stage, C order; the compiled outputs are views
        of its buffers, valid until the next call."""
        n, m, k = self.n, self.m, self.k
        if self.compiled is not None:  # column-major (12, n) is the C-order (n, 12) buffer
            drift, gain, inverse, rows, lo, hi = self.compiled.call_flat(states.reshape(-1), d)
            gain = np.swapaxes(gain.reshape(n, m, 6), 1, 2)  # each stage's W column-major
            return HorizonData(drift.reshape(n, 6), gain, inverse.reshape(n, 6, 6), rows.reshape(n, k, 6),
                               lo.reshape(n, k), hi.reshape(n, k))  # fmt: skip
        drift, gain = output_affine_batch(self.dyn, states[:, :6], states[:, 6:])
        drift = drift + d
        inverse = np.linalg.inv(gain[:, :, list(self.base)])
        if self.mapping == "exact":
            rows, lo, hi = tableau_facets(gain, inverse, drift, self.u_lo, self.u_hi, self.base)
            return HorizonData(drift, gain, inverse, rows, lo, hi)
        lo, hi = box_bounds(drift, gain, self.u_lo, self.u_hi)
        return HorizonData(drift, gain, inverse, np.broadcast_to(np.eye(6), (n, 6, 6)), lo, hi)
