r"""The set of wrenches (or output accelerations) that bounded tensions can make, in
H-representation: for $A$ (6 x m, rank 6) and $lo \le t \le hi$ the set $\{A t\}$ is a
zonotope, and its facets are the hyperplanes through 5 of its generators.

For each 5-subset $S$ of the cables the facet normal $c_S$ is orthogonal to the columns
$a_i, i \in S$. It is read as a row of $A_Q^{-1}$ for a 6-subset $Q = S \cup \{e\}$ (the row of
$e$: $c \cdot a_e = 1$, $c \cdot a_i = 0$ on $S$); of the $m - 5$ choices of $e$ the shortest row is
kept (the best conditioned). Then $w$ is reachable iff for every $S$

$$ c_S w \in \sum_{i \notin S} [\min, \max](c_S a_i\, lo_i,\ c_S a_i\, hi_i). $$

It is exact wherever $A$ has rank 6 (a 5-subset spanning less than 5 dimensions defines no
facet, and its rows are dropped as degenerate: see :data:`DEGENERATE`). With $m = 6$ there is
one $Q$ and the rows are $A^{-1}$: the constraint mapping of paper 000 section 5.1.

A controller, which needs the facets at every stage of its horizon, takes them from one inverse
instead (:func:`tableau_facets`): with a base B of six cables and the tableau $T = A_B^{-1} A$
(the identity on B), the normal of $S$ in tableau coordinates lives on the base cables that $S$
leaves out, $F = B \setminus S$, and is orthogonal to $T_{F,j}$ for the cables $j \in S \setminus B$:
the cofactors of that small $|F| \times (|F| - 1)$ block, $c = c_F A_B^{-1}[F]$. With six cables
$F$ is one cable and the rows are $A^{-1}$'s.
"""

from __future__ import annotations

import itertools
from functools import cache

import numpy as np

DOF = 6
DEGENERATE = 1e8  # a facet row longer than this (a near-singular A_Q) is dropped
INVERSE_RESIDUAL = 1e-8  # a row of A_Q^-1 with |r A_Q - e_r| above this is no inverse's row
COFACTOR_FLOOR = 1e-9  # tableau cofactors all below this: the 5-subset spans 4 dimensions, no facet
NO_BOUND = 1e20  # the bounds of a dropped row (finite: the QP backends take it as none)
SINGULAR_COND = 1e20  # cond(A A^T) beyond this: A has rank below 6 (cond(A) beyond 1e10)


@cache
def subsets(m: int):
    """(six, five, candidates, eye_col): the 6-subsets (s, 6); the 5-subsets (k, 5); for each
    5-subset its m - 5 candidates as flat indices q * 6 + row into the stacked A_Q^-1 rows; and
    for each candidate the cable e it stands for (k, m - 5)."""
    six = np.array(list(itertools.combinations(range(m), DOF)), dtype=int)
    # ordered by the cables each leaves out: with six cables, row k is cable k's (W^-1's row k)
    five = np.array(
        [sorted(set(range(m)) - set(out)) for out in itertools.combinations(range(m), m - DOF + 1)], dtype=int
    )
    index = {tuple(q): k for k, q in enumerate(six)}
    cands, cables = [], []
    for s in five:
        row_c, row_e = [], []
        for e in sorted(set(range(m)) - set(s)):
            q = tuple(sorted((*s, e)))
            row_c.append(index[q] * DOF + q.index(e))
            row_e.append(e)
        cands.append(row_c)
        cables.append(row_e)
    return six, five, np.array(cands, dtype=int), np.array(cables, dtype=int)


def subset_inverses(a: np.ndarray) -> np.ndarray:
    """A_Q^-1 for every 6-subset Q of the columns of ``a`` (n, 6, m) -> (n, s, 6, 6); the rows
    of a singular A_Q (whose product with A_Q misses the identity by more than
    :data:`INVERSE_RESIDUAL`) are inf."""
    six = subsets(a.shape[-1])[0]
    blocks = np.moveaxis(a[:, :, six], 2, 1)  # (n, s, 6, 6)
    out = np.full(blocks.shape, np.inf)
    ok = np.abs(np.linalg.det(blocks)) > 1e-300
    out[ok] = np.linalg.inv(blocks[ok])
    with np.errstate(invalid="ignore"):
        residual = np.abs(out @ blocks - np.eye(DOF)).max(axis=3)  # per row: r A_Q = e_r?
    out[~(residual <= INVERSE_RESIDUAL)] = np.inf
    return out


def facets(a: np.ndarray, inverses: np.ndarray, offset: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """The zonotope ``offset + A [lo, hi]`` as rows (n, k, 6) and bounds (n, k) each:
    ``lo_f <= rows @ w <= hi_f``; ``inverses`` from :func:`subset_inverses` (or the same
    from generated code). Degenerate rows are zero with infinite bounds."""
    n, _, m = a.shape
    _, five, cands, cables = subsets(m)
    rows_all = inverses.reshape(n, -1, DOF)  # (n, s*6, 6)
    norms = np.einsum("nij,nij->ni", rows_all, rows_all)  # squared
    pick = np.argmin(norms[:, cands], axis=2)  # (n, k)
    chosen = np.take_along_axis(cands[None], pick[..., None], axis=2)[..., 0]
    rows = np.take_along_axis(rows_all, chosen[..., None], axis=1)  # (n, k, 6)
    with np.errstate(invalid="ignore"):  # a dropped facet's inf row (handled below)
        coef = rows @ a  # (n, k, m): c_S a_i
    mask = np.ones((len(five), m), dtype=bool)
    mask[np.arange(len(five))[:, None], five] = False
    coef = np.where(mask[None], coef, 0.0)
    e = np.take_along_axis(cables[None], pick[..., None], axis=2)[..., 0]  # (n, k) the cable of c a_e = 1
    np.put_along_axis(coef, e[..., None], 1.0, axis=2)
    low_terms, high_terms = coef * lo, coef * hi
    base = np.einsum("nkj,nj->nk", rows, offset)
    f_lo = base + np.minimum(low_terms, high_terms).sum(axis=2)
    f_hi = base + np.maximum(low_terms, high_terms).sum(axis=2)
    bad = ~np.isfinite(rows).all(axis=2) | (np.take_along_axis(norms, chosen, axis=1) > DEGENERATE**2)
    if bad.any():
        rows = np.where(bad[..., None], 0.0, rows)
        f_lo, f_hi = np.where(bad, -np.inf, f_lo), np.where(bad, np.inf, f_hi)
    return rows, f_lo, f_hi


def margins(a: np.ndarray, w: np.ndarray, lo: np.ndarray, hi: np.ndarray, chunk: int = 2048) -> np.ndarray:
    """How far each wrench ``w`` (n, 6) is inside ``A [lo, hi]`` (``a`` (n, 6, m)): min over
    the facets of the distance to its bounds, in tensions (each row scaled so that one of its
    cables has coefficient 1). With m = 6 it is min_i min(t_i - lo_i, hi_i - t_i). Negative
    outside; -inf where A has rank below 6 (no wrench is held in every direction)."""
    out = np.empty(len(w))
    for start in range(0, len(w), chunk):
        part = slice(start, start + chunk)
        rows, f_lo, f_hi = facets(a[part], subset_inverses(a[part]), np.zeros(w[part].shape), lo, hi)
        value = np.einsum("nkj,nj->nk", rows, w[part])
        out[part] = np.minimum(value - f_lo, f_hi - value).min(axis=1)
    singular = np.linalg.cond(a @ np.swapaxes(a, 1, 2)) > SINGULAR_COND
    out[singular] = -np.inf
    return out


def base_cables(params) -> tuple[int, ...]:
    """The base B of :func:`tableau_facets`: the six cables whose structure matrix at the
    robot's home pose (level) is the best conditioned (the columns scaled to unit length: the
    largest |det|)."""
    from cablesim.robots.cable.dynamics import structure_matrix_batch

    jac = structure_matrix_batch(params, params.home[None], np.eye(3))[0]
    jac = jac / np.linalg.norm(jac, axis=0)
    six = subsets(params.n_cables)[0]
    dets = np.abs(np.linalg.det(np.moveaxis(jac[:, six], 1, 0)))
    return tuple(int(c) for c in six[int(np.argmax(dets))])


@cache
def tableau_plan(m: int, base: tuple[int, ...]):
    """Per 5-subset S: (F as positions in ``base``, S minus B as cables, the cables neither in S
    nor in B)."""
    five = subsets(m)[1]
    in_base = set(base)
    plan = []
    for s in five.tolist():
        f = [r for r, c in enumerate(base) if c not in s]
        n = [c for c in s if c not in in_base]
        other = [c for c in range(m) if c not in s and c not in in_base]
        plan.append((f, n, other))
    return plan


def tableau_facets(a: np.ndarray, base_inverse: np.ndarray, offset: np.ndarray, lo, hi, base):
    """:func:`facets` from one inverse per state: ``a`` (n, 6, m), ``base_inverse`` (n, 6, 6)
    = A_B^-1, -> rows (n, k, 6), bounds (n, k) each; each row scaled so that its largest
    coefficient on a base cable is 1 in magnitude."""
    n, _, m = a.shape
    tab = base_inverse @ a  # (n, 6, m)
    plan = tableau_plan(m, tuple(base))
    k = len(plan)
    rows, f_lo, f_hi = np.empty((n, k, 6)), np.empty((n, k)), np.empty((n, k))
    base_off = np.einsum("nij,nj->ni", base_inverse, offset)
    for s, (f, cols, other) in enumerate(plan):
        block = tab[:, f][:, :, cols]  # (n, |F|, |F| - 1)
        degenerate = np.zeros(n, dtype=bool)
        if len(f) == 1:
            coef_f = np.ones((n, 1))
        else:
            coef_f = np.stack(
                [
                    (-1) ** r * np.linalg.det(block[:, [i for i in range(len(f)) if i != r]])
                    for r in range(len(f))
                ],
                axis=1,
            )
            scale = np.abs(coef_f).max(axis=1, keepdims=True)
            degenerate = scale[:, 0] <= COFACTOR_FLOOR
            coef_f = coef_f / np.where(degenerate[:, None], 1.0, scale)
        rows[:, s] = np.einsum("nf,nfj->nj", coef_f, base_inverse[:, f])
        value = np.einsum("nf,nf->n", coef_f, base_off[:, f])
        coefs = [coef_f] + ([np.einsum("nf,nfj->nj", coef_f, tab[:, f][:, :, other])] if other else [])
        cables = [np.array([base[r] for r in f])] + ([np.array(other)] if other else [])
        low, high = value.copy(), value.copy()
        for coef, idx in zip(coefs, cables, strict=True):
            a_lo, a_hi = coef * lo[idx], coef * hi[idx]
            low += np.minimum(a_lo, a_hi).sum(axis=1)
            high += np.maximum(a_lo, a_hi).sum(axis=1)
        f_lo[:, s] = np.where(degenerate, -NO_BOUND, low)
        f_hi[:, s] = np.where(degenerate, NO_BOUND, high)
        rows[degenerate, s] = 0.0
    return rows, f_lo, f_hi
