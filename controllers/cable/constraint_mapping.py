"""Mapping the tension limits onto the linearized input v (paper 000, section 5.1).

With y'' = P(X) + W(X) u and 0 <= u <= umax:

* ``box_bounds``: the paper's interval mapping, eq. (7)-(9): per output i,
  v_min,i = P_i + sum_j min(W_ij umin_j, W_ij umax_j), v_max,i likewise with max. An outer
  bound of the reachable set {P + W u}; a v inside it may still need a negative tension.
* ``exact_rows``: u = W^-1 (v - P) in [lo, hi] as coupled linear constraints on v:
  lo + W^-1 P <= W^-1 v <= hi + W^-1 P (W is square and invertible for this robot).
"""

from __future__ import annotations

import numpy as np


def box_bounds(drift: np.ndarray, gain: np.ndarray, u_lo: np.ndarray, u_hi: np.ndarray):
    """Eq. (9) for a batch: drift (n, 6), gain (n, 6, 6) -> (v_min, v_max), each (n, 6)."""
    a = gain * u_lo[None, None, :]
    b = gain * u_hi[None, None, :]
    return drift + np.minimum(a, b).sum(axis=2), drift + np.maximum(a, b).sum(axis=2)


def exact_rows(drift: np.ndarray, gain: np.ndarray, u_lo: np.ndarray, u_hi: np.ndarray):
    """Rows G_j = W_j^-1 and bounds l_j = lo + G_j P_j, h_j = hi + G_j P_j, for a batch."""
    g = np.linalg.inv(gain)
    offset = np.einsum("nij,nj->ni", g, drift)
    return g, u_lo[None, :] + offset, u_hi[None, :] + offset


def tensions(drift: np.ndarray, gain: np.ndarray, v: np.ndarray) -> np.ndarray:
    """u = W^-1 (v - P) (section 4; W^+ = W^-1 for six cables and six outputs)."""
    return np.linalg.solve(gain, v - drift)
