"""Tension distribution: tensions lo <= t <= hi with A t = w for m >= 6 cables
(``controller.tension_distribution``), A the structure matrix J or the output gain W.

* ``closed-form``: Pott's closed form (Pott, Bruckmann and Mikelsons 2009),
  t = t_m + A^+ (w - A t_m), t_m the mid tensions: the least-norm deviation from the middle;
  one pseudo-inverse, no iteration, and no guarantee inside the bounds.
* ``improved-closed-form``: Pott's improved closed form (Pott 2013): where the closed form
  leaves the bounds, the cable furthest outside is fixed at that bound, its share taken from w,
  and the closed form solved again on the rest, until the tensions fit or fewer than six cables
  are left.
* ``qp``: min |t - t_m|^2 subject to A t = w and the bounds, on the null space of A
  (t = t_p + N z, N orthonormal): a least-distance QP in m - 6 variables (DAQP). It finds
  tensions wherever any exist.

With m = 6 all three give t = A^-1 w, the only candidate.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from cablesim.lazy import lazy_module
from cablesim.robots.cable.dynamics import solve_small
from cablesim.setting_fields import setting

daqp = lazy_module("daqp")

Method = Literal["closed-form", "improved-closed-form", "qp"]
METHODS: tuple[str, ...] = ("closed-form", "improved-closed-form", "qp")
TOL = 1e-7  # N: a tension this far outside its bounds still counts as inside


def distribution_setting():
    """The ``controller.tension_distribution`` setting every cable controller takes."""
    return setting(
        "qp", "tensions for a wrench with more cables than degrees of freedom (all agree with six)"
    )


@dataclass(frozen=True)
class Distribution:
    tensions: np.ndarray  # within [lo, hi] when ``feasible``; the method's best effort otherwise
    feasible: bool
    iterations: int = 0


def distribute(method: str, a: np.ndarray, w: np.ndarray, lo: np.ndarray, hi: np.ndarray, particular=None):
    """Tensions for the wrench ``w`` by ``method`` (one of :data:`METHODS`), a
    :class:`Distribution`; ``particular``, a solution of A t = w the caller has (None: A^+ w),
    saves a solve."""
    if a.shape[0] == a.shape[1] and particular is not None:  # six cables: the one candidate
        return Distribution(particular, _inside(particular, lo, hi))
    if method == "closed-form":
        return closed_form(a, w, lo, hi)
    if method == "improved-closed-form":
        return improved_closed_form(a, w, lo, hi)
    if method == "qp":
        return least_distance_qp(a, w, lo, hi, particular)
    raise ValueError(f"unknown tension distribution {method!r}; choose one of {', '.join(METHODS)}")


def _inside(t: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    """Every tension within its bounds (to TOL); in Python floats, a fifth of the time of the
    array comparisons for a few cables (every tick asks)."""
    for x, low, high in zip(t.tolist(), lo.tolist(), hi.tolist(), strict=True):
        if not low - TOL <= x <= high + TOL:  # a NaN is outside too
            return False
    return True


def _least_norm(a: np.ndarray, r: np.ndarray) -> np.ndarray:
    """A^+ r for a full-row-rank A (6, k): A' (A A')^-1 r; A^-1 r for a square A."""
    if a.shape[0] == a.shape[1]:
        return solve_small(a, r)
    return a.T @ solve_small(a @ a.T, r)


def closed_form(a, w, lo, hi) -> Distribution:
    if a.shape[0] == a.shape[1]:  # t_m + A^-1 (w - A t_m) = A^-1 w
        t = _least_norm(a, w)
        return Distribution(t, _inside(t, lo, hi))
    mid = 0.5 * (lo + hi)
    t = mid + _least_norm(a, w - a @ mid)
    return Distribution(t, _inside(t, lo, hi))


def improved_closed_form(a, w, lo, hi) -> Distribution:
    m = a.shape[1]
    t = np.empty(m)
    free = np.ones(m, dtype=bool)
    rest = np.asarray(w, dtype=float).copy()
    for iteration in range(1, m - a.shape[0] + 2):
        mid = 0.5 * (lo[free] + hi[free])
        sub = a[:, free]
        try:
            t_free = mid + _least_norm(sub, rest - sub @ mid)
        except np.linalg.LinAlgError:
            break
        t[free] = t_free
        low, high = lo[free] - t_free, t_free - hi[free]
        excess = np.maximum(low, high)
        worst = int(np.argmax(excess))
        if excess[worst] <= TOL:
            return Distribution(t, True, iteration)
        index = np.flatnonzero(free)[worst]
        t[index] = lo[index] if low[worst] > high[worst] else hi[index]
        rest = rest - a[:, index] * t[index]
        free[index] = False
        if free.sum() < a.shape[0]:
            break
    return Distribution(np.clip(t, lo, hi), False, iteration)


def least_distance_qp(a, w, lo, hi, particular=None) -> Distribution:
    particular = _least_norm(a, w) if particular is None else particular
    if a.shape[0] == a.shape[1]:  # a square A: the one candidate
        return Distribution(particular, _inside(particular, lo, hi))
    mid = 0.5 * (lo + hi)
    null = null_space(a)
    k = null.shape[1]
    z, _, exitflag, info = daqp.solve(
        np.eye(k),
        null.T @ (particular - mid),
        np.ascontiguousarray(null),
        hi - particular,
        lo - particular,
        np.zeros(len(lo), dtype=np.intc),
    )
    if exitflag < 1:
        return Distribution(closed_form(a, w, lo, hi).tensions.clip(lo, hi), False, int(info["iterations"]))
    t = particular + null @ z
    return Distribution(t, _inside(t, lo, hi), int(info["iterations"]))


def null_space(a: np.ndarray) -> np.ndarray:
    """An orthonormal basis (m, m - rank) of A's null space (SVD)."""
    _, s, vt = np.linalg.svd(a)
    rank = int((s > s[0] * 1e-12).sum())
    return vt[rank:].T
