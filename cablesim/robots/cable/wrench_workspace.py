"""Wrench-feasible workspace of a cable-driven parallel robot (the analysis CASPR calls WFW).

A platform position is wrench feasible, at a fixed orientation, when tensions
``0 <= u <= umax`` balance the static wrench: ``J(x) u = w`` with ``J`` the structure matrix
(paper 000 eq. 2) and ``w = -(D + w_ext)`` the wrench the cables must supply against gravity
and an extra wrench. For as many cables as degrees of freedom ``J`` is square and ``u = J^-1 w``
is the only candidate, so the test is one batched linear solve over the whole grid. The margin
of a point is ``min_i min(u_i, umax_i - u_i)`` (N): how far its tensions are from the bounds,
negative outside. :func:`lp_feasible` is the independent check: a linear program (scipy's HiGHS)
that asks for any ``u`` in the box with ``J u = w``, for any number of cables.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cablesim.errors import SettingsError

SINGULAR_COND = 1e10  # a structure matrix this ill-conditioned holds no wrench


@dataclass
class Workspace:
    axes: tuple[np.ndarray, np.ndarray, np.ndarray]  # cell centres along x, y, z (m)
    cell_volume: float  # m^3
    tensions: np.ndarray  # (nx, ny, nz, n_cables), NaN where J is singular
    margin: np.ndarray  # (nx, ny, nz), N; -inf where J is singular
    feasible: np.ndarray  # (nx, ny, nz) bool

    @property
    def volume(self) -> float:
        return float(self.feasible.sum() * self.cell_volume)

    def points(self) -> np.ndarray:
        """(nx, ny, nz, 3) cell centres."""
        return np.stack(np.meshgrid(*self.axes, indexing="ij"), axis=-1)


def cell_axes(
    low: np.ndarray, high: np.ndarray, resolution: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``resolution`` cell centres per axis of the box [low, high]."""
    if resolution < 2:
        raise SettingsError(f"--resolution must be at least 2, got {resolution}")
    x, y, z = (low[i] + (np.arange(resolution) + 0.5) * (high[i] - low[i]) / resolution for i in range(3))
    return x, y, z


def static_tensions(
    structure: Callable[[np.ndarray], np.ndarray], points: np.ndarray, wrench: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Tensions (n, m) solving ``J u = wrench`` at each of the (n, 3) points, NaN where ``J`` is
    singular; and the (n,) singular mask. ``structure(points)`` gives the (n, 6, m) matrices."""
    jac = structure(points)
    n, dof, m = jac.shape
    if m != dof:
        raise SettingsError(
            f"the closed-form workspace needs as many cables as degrees of freedom ({m} vs {dof}); "
            "use lp_feasible"
        )
    singular = np.linalg.cond(jac) > SINGULAR_COND
    safe = jac.copy()
    safe[singular] = np.eye(dof)
    u = np.linalg.solve(safe, np.broadcast_to(wrench, (n, dof))[..., None])[..., 0]
    u[singular] = np.nan
    return u, singular


def closed_form_batch(jac: np.ndarray, wrench: np.ndarray, umin: np.ndarray, umax: np.ndarray) -> np.ndarray:
    """Pott's closed form for a batch, (n, 6, m) and (n, 6) -> (n, m): u_m + J^+ (w - J u_m)."""
    mid = 0.5 * (umin + umax)
    rest = wrench - jac @ mid
    gram = jac @ np.swapaxes(jac, 1, 2)
    ok = np.linalg.cond(gram) < 1e20
    u = np.full((len(jac), jac.shape[2]), np.nan)
    sol = np.linalg.solve(gram[ok], rest[ok][..., None])
    u[ok] = mid + (np.swapaxes(jac[ok], 1, 2) @ sol)[..., 0]
    return u


def tension_margin(u: np.ndarray, umax: np.ndarray) -> np.ndarray:
    """min over cables of min(u_i, umax_i - u_i), -inf for a NaN row."""
    margin = np.minimum(u, umax - u).min(axis=1)
    return np.where(np.isnan(margin), -np.inf, margin)


def wrench_feasible_workspace(
    structure: Callable[[np.ndarray], np.ndarray],
    wrench: np.ndarray,
    umin: np.ndarray,
    umax: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
    resolution: int,
) -> Workspace:
    """The grid of ``resolution``^3 cells over [low, high], each tested at its centre, for any
    number of cables: the margin is the exact one of the reachable wrenches' zonotope
    (:func:`cablesim.robots.cable.wrench_zonotope.margins`), the tensions Pott's closed form."""
    from cablesim.robots.cable.wrench_zonotope import margins

    axes = cell_axes(np.asarray(low, float), np.asarray(high, float), resolution)
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    jac = structure(grid)
    target = np.broadcast_to(wrench, (len(grid), 6))
    margin = margins(jac, target, umin, umax)
    u = closed_form_batch(jac, target, umin, umax)
    u[~np.isfinite(margin)] = np.nan
    shape = (resolution,) * 3
    cell = float(np.prod((np.asarray(high, float) - np.asarray(low, float)) / resolution))
    return Workspace(axes, cell, u.reshape(*shape, -1), margin.reshape(shape), margin.reshape(shape) >= 0)


def lp_feasible(
    jac: np.ndarray, wrench: np.ndarray, umax: np.ndarray, umin: np.ndarray | None = None
) -> bool:
    """Is there a ``u`` with ``umin <= u <= umax`` (``umin`` None: 0) and ``J u = wrench``?"""
    return feasible_tensions(jac, wrench, np.zeros(jac.shape[1]) if umin is None else umin, umax) is not None


def feasible_tensions(
    jac: np.ndarray, wrench: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray | None:
    """Tensions ``lo <= u <= hi`` with ``J u = wrench`` from a linear program (scipy's HiGHS, zero
    objective), or None where none exist: the oracle the other methods are tested against."""
    from scipy.optimize import linprog

    m = jac.shape[1]
    result = linprog(
        np.zeros(m), A_eq=jac, b_eq=wrench, bounds=list(zip(lo, hi, strict=True)), method="highs"
    )
    return result.x if result.status == 0 else None
