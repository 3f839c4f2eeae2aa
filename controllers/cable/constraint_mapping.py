"""Mapping the tension limits onto the linearized input v (paper 000, section 5.1), the box form.

With y'' = P(X) + W(X) u and umin <= u <= umax, ``box_bounds`` is the paper's interval mapping,
eq. (7)-(9): per output i, v_min,i = P_i + sum_j min(W_ij umin_j, W_ij umax_j), v_max,i likewise
with max. An outer bound of the reachable set {P + W u}; a v inside it may still need tensions
outside their bounds. The exact set is the zonotope of
:mod:`cablesim.robots.cable.wrench_zonotope` (with six cables: umin <= W^-1 (v - P) <= umax).
"""

from __future__ import annotations

import numpy as np


def box_bounds(drift: np.ndarray, gain: np.ndarray, u_lo: np.ndarray, u_hi: np.ndarray):
    """Eq. (9) for a batch: drift (n, 6), gain (n, 6, m) -> (v_min, v_max), each (n, 6)."""
    a = gain * u_lo[None, None, :]
    b = gain * u_hi[None, None, :]
    return drift + np.minimum(a, b).sum(axis=2), drift + np.maximum(a, b).sum(axis=2)
