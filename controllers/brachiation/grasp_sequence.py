"""A sequence of grasps to the line's end (``swing-line``): a dynamic program over what the robot
can reach, so that the next grasp is never one that leads into a stretch it cannot leave.

The line is discretised at x_n = x_a + n h from an anchor x_a (the first grasp searched from), h
the greatest common divisor of the library's grid spacings (5 cm for the shipped robot), so
every grid spacing is a whole number k_j of cells. A state is a grasp: its cell n, the grid
spacing i just made (the library swing's row) and the hand that holds. From it, spacing j leads
on when

  * the grasp point x_n + s_j, with ``grasp_tolerance`` + :data:`LOOK_AHEAD_EXTRA` either side,
    is on the line and outside every keep-out interval;
  * the library's swing i -> j lands within the tolerance (``landing[i, j]``);
  * along that swing every link capsule keeps ``margin`` + :data:`LOOK_AHEAD_EXTRA` from every
    obstacle (the exact distance of :mod:`cablesim.robots.brachiation.clearance`, on the plan
    sampled at twice its stages).

These tests are made once per cell and cached. A grasp is made within a few centimetres of its
planned point, and a swing's clearance changes by at most |dx| when the fixed hand moves by dx
(the whole robot moves with it): the extra room keeps the tests true for a grasp up to
LOOK_AHEAD_EXTRA off its cell. A grasp further off is taken at its nearest cell, or at the
other cell around it where the nearest has no sequence on (:func:`_start_cells`), and on a
rigid line its next swing aims at a cell's point (the grid spacing plus the grasp's offset from
its cell, interpolated), so that the offsets do not add up from grasp to grasp. The search
starts again from each grasp as made, its first swing tested exactly (a spacing off the grid,
with ``margin``; where none keeps it, the view's ``clearance_floor`` rather than strand), so a
sequence that no longer holds is replaced at the next grasp. A grasp whose cell's point plus
the shortest spacing (and the room about a point) is past the line's end is a last grasp. The
next grasp is the first swing that minimises its own cost plus the cost to go V of where it
lands (:mod:`controllers.brachiation.cost_to_go`: the early catches and fragile neighbours
counted; of two alike, the longer). The table of V does not depend on where a search starts: it
is built once (a cell a step, before the run) and every later search reads it, so the search
from a grasp is its first swing's exact tests and a look-up. :func:`search` yields after each
cell it builds, so a controller can spread a build over the ticks of a swing;
:func:`plan_to_end` runs it to the end. Where no sequence exists, :class:`Stranded` names the
furthest grasp any sequence reaches and the obstacles beyond it.
"""

from __future__ import annotations

import math
from collections.abc import Generator, Iterator
from dataclasses import dataclass
from functools import reduce

import numpy as np

from cablesim.robots.brachiation.clearance import segments_clearance
from controllers.brachiation.cost_to_go import CostToGo
from controllers.brachiation.grasp_choice import (
    LOOK_AHEAD_EXTRA,
    GridGeometry,
    LineView,
    covers,
    swing_clearance,
)

SKIM_SLACK = 0.01  # m: a planned hand this much outside the catch band may still enter it (tracking)
ANCHOR_BEHIND = 1.0  # m: the cells start this far behind the first grasp searched from
FRAGILE_WEIGHT = 0.3  # a grasp's cost where the cell past it (a catch 5 cm long) has no sequence on
FRAGILE_SHORT_WEIGHT = 0.3  # and where the cell short of it has none
CHANGE_WEIGHT = 1.0  # a grasp's cost per metre of change of spacing, beside its distance from the preferred


@dataclass(frozen=True)
class GraspSequence:
    """The grasps to the line's end: their x and spacings (the first is the next grasp), the
    first swing's clearance, and the cost."""

    points: tuple[float, ...]
    spacings: tuple[float, ...]
    clearance: float
    cost: float

    @property
    def first(self) -> float:
        return self.spacings[0]


@dataclass(frozen=True)
class Stranded:
    """No sequence: the furthest grasp a sequence reaches, the obstacles in reach beyond it."""

    furthest_x: float
    blocking: tuple[int, ...]
    spacing_range: tuple[float, float]

    def line(self, view: LineView) -> str:
        lo, hi = self.spacing_range
        if self.blocking:
            a, b = view.obstacles[self.blocking[0]], view.obstacles[self.blocking[-1]]
            names = ", ".join(str(k) for k in self.blocking)
            what = f"obstacle{'s' * (len(self.blocking) > 1)} {names} (x {a.start:g} to {b.end:g} m)"
        else:
            what = "the stretch ahead"
        return (
            f"no grasp sequence reaches the line's end ({view.line_end:g} m): from x = "
            f"{self.furthest_x:.3g} m, the furthest grasp reachable, no library swing of spacing "
            f"{lo:g} to {hi:g} m gets past {what}"
        )


def cell_size(spacings: np.ndarray) -> float:
    """The greatest common divisor of the grid spacings (to a micrometre)."""
    return reduce(math.gcd, (int(round(s * 1e6)) for s in spacings)) * 1e-6


class LineGraph:
    """Which library swings lead on from a grasp at each cell of the line, per hand (the module
    text), tested once per cell and cached: build it once per run."""

    def __init__(
        self,
        grids: dict[int, GridGeometry],
        view: LineView,
        change_weight: float = CHANGE_WEIGHT,
        fragile_weight: float = FRAGILE_WEIGHT,
        fragile_short_weight: float = FRAGILE_SHORT_WEIGHT,
        aim_at_cells: bool = True,
    ):
        self.grids, self.view, self.aim_at_cells = grids, view, aim_at_cells
        self.change_weight = change_weight
        self.fragile = {-1: fragile_short_weight, 1: fragile_weight}  # by the neighbour's side
        lib = next(iter(grids.values())).library
        self.spacings = lib.spacings
        self.cell = cell_size(lib.spacings)
        self.steps = np.round(lib.spacings / self.cell).astype(int)
        self.usable = {h: g.library.landing <= g.library.settings.landing_tolerance for h, g in grids.items()}
        # hands that share a library share its tests
        self._alias = {h: min(k for k in grids if grids[k].library is grids[h].library) for h in grids}
        self._stacked = {h: self._stack(grids[h]) for h in set(self._alias.values())}
        self.skims = {h: self._skims(grids[h]) for h in set(self._alias.values())}
        self.anchor: float | None = None
        self._cache: dict[tuple[int, int], np.ndarray] = {}
        self.tables: dict[float, CostToGo] = {}  # by preferred spacing, for the current anchor

    @staticmethod
    def _stack(grid: GridGeometry):
        m = len(grid.library.spacings)
        pairs = [(i, j) for i in range(m) for j in range(m) if (i, j) in grid.segments]
        start = np.stack([grid.segments[p][0] for p in pairs])
        end = np.stack([grid.segments[p][1] for p in pairs])
        return pairs, start, end, grid.radii

    def _skims(self, grid: GridGeometry) -> np.ndarray:
        """(m, m) cells: how far short of its point each grid swing's free hand is planned within
        the catch band (plus SKIM_SLACK) and the catch radius, where it may be caught early."""
        view, m = self.view, len(self.spacings)
        out = np.zeros((m, m), dtype=int)
        for (i, j), (_, end, _) in grid.segments.items():
            hand, point = end[:, 1, :], float(self.spacings[j])
            near = (np.abs(hand[:, 1]) <= view.catch_band + SKIM_SLACK) & (hand[:, 0] < point)
            near &= hand[:, 0] >= point - view.catch_radius
            if near.any():
                out[i, j] = int(math.ceil((point - hand[near, 0].min()) / self.cell - 1e-9))
        return out

    def skim(self, hand: int) -> np.ndarray:
        return self.skims[self._alias[hand]]

    def catchable(self, xs: np.ndarray) -> np.ndarray:
        """Where the catch rule lets a hand close: on the line, outside every keep-out interval."""
        ok = xs <= self.view.line_end
        zones = self.view.keep_out
        if len(zones):
            ok &= ~((zones[None, :, 0] <= xs[:, None]) & (xs[:, None] <= zones[None, :, 1])).any(axis=1)
        return ok

    def cell_of(self, x: float) -> int:
        """The cell nearest a grasp at ``x``: the cells are anchored ANCHOR_BEHIND behind the
        first grasp asked for (so a grasp made a little short of it has a cell too), and again
        behind one further back (the cache and the cost to go then start again)."""
        if self.anchor is None or x < self.anchor - self.cell / 2:
            self.anchor, self._cache = float(x) - ANCHOR_BEHIND, {}
        return int(round((x - self.anchor) / self.cell))

    def x_of(self, n: int) -> float:
        assert self.anchor is not None
        return self.anchor + n * self.cell

    def free(self, xs: np.ndarray) -> np.ndarray:
        """Grasp points ``xs`` with ``grasp_tolerance`` + LOOK_AHEAD_EXTRA either side on the
        line and clear."""
        view = self.view
        half = view.grasp_tolerance + LOOK_AHEAD_EXTRA
        ok = xs + half <= view.line_end
        zones = view.keep_out
        if len(zones):
            hit = (zones[None, :, 0] <= xs[:, None] + half) & (xs[:, None] - half <= zones[None, :, 1])
            ok &= ~hit.any(axis=1)
        return ok

    def moves(self, n: int, hand: int) -> np.ndarray:
        """(m, m) bool: from a grasp at cell ``n`` held by ``hand`` after grid spacing i, grid
        spacing j leads on."""
        key = (n, self._alias[hand])
        if key not in self._cache:
            self._cache[key] = self._moves(self.x_of(n), key[1])
        return self._cache[key]

    def _moves(self, x: float, hand: int) -> np.ndarray:
        ok = self.usable[hand] & self.free(x + self.spacings)[None, :]
        near = self.view.near(x)
        if near and ok.any():
            pairs, start, end, radii = self._stacked[hand]
            rows = [k for k, (i, j) in enumerate(pairs) if ok[i, j]]
            fixed = np.array([x, self.view.line_y])
            gaps = segments_clearance(start[rows], end[rows], radii, fixed, near, self.view.line_y)
            gaps = gaps.min(axis=tuple(range(1, gaps.ndim)))
            clear = np.zeros_like(ok)
            for k, gap in zip(rows, gaps, strict=True):
                clear[pairs[k]] = gap >= self.view.margin + LOOK_AHEAD_EXTRA
            ok &= clear
        return ok

    def last_grasp(self, x: float) -> bool:
        """No grasp point fits on the line from ``x`` (the shortest spacing's, with the room
        :meth:`free` asks about it, is past the line's end): the sequence ends here."""
        room = self.view.grasp_tolerance + LOOK_AHEAD_EXTRA
        return x + self.spacings[0] + room > self.view.line_end


def first_moves(
    graph: LineGraph,
    made: float,
    fixed: np.ndarray,
    hand: int,
    shift: float = 0.0,
    wanted: np.ndarray | None = None,
) -> Iterator[tuple[int, float, float]]:
    """(j, clearance, spacing) of the swings the grasp as made can take (exact, ``view.floor``
    clear), one at a time (only the grid spacings ``wanted``, where given). On a graph that aims
    at cells, a grasp more than LOOK_AHEAD_EXTRA short of its cell by ``shift`` (the cells' tests
    do not cover it) aims at the cell's point, grid spacing j plus ``shift`` ahead (interpolated
    off the grid), or where that swing is not usable, at grid spacing j."""
    lib, view = graph.grids[hand].library, graph.view
    off = graph.aim_at_cells and abs(shift) > LOOK_AHEAD_EXTRA
    for j, s in enumerate(lib.spacings):
        if wanted is not None and not wanted[j]:
            continue
        for b in [float(s) + shift, float(s)] if off else [float(s)]:
            if not covers(lib, b):
                continue
            b = float(np.clip(b, *lib.range))
            if not view.point_free(float(fixed[0]) + b) or not lib.usable(made, b):
                continue
            gap = swing_clearance(lib.swing(made, b), fixed, view)
            if gap >= view.floor:
                yield j, gap, b
                break


def search(
    graph: LineGraph, made: float, fixed: np.ndarray, hand: int, preferred: float
) -> Generator[None, None, GraspSequence | Stranded]:
    """The cheapest sequence from the grasp at ``fixed`` (world x, y) held by ``hand`` after a
    swing of spacing ``made``, in steps (the module text): the cost to go of the line's cells
    (built once, a cell a step, and kept by the graph), then the first swing from the grasp as
    made."""
    x0 = float(fixed[0])
    n0 = graph.cell_of(x0)
    table = graph.tables.get(preferred)
    if table is None or table.anchor != graph.anchor:
        table = yield from CostToGo.build(graph, preferred)
        graph.tables[preferred] = table
    spacings, steps = graph.spacings, graph.steps
    row = int(np.argmin(np.abs(spacings - made)))
    first: list[tuple[float, int, float, float]] = []  # (total, j, clearance, spacing)
    for start in _start_cells(graph, x0, n0):  # each swing aimed at a cell's point
        moves = []
        for move in first_moves(graph, made, fixed, hand, graph.x_of(start) - x0):
            moves.append(move)
            yield
        after = table.onward(start + steps, graph.skim(hand), 2 - hand)[row]
        kept = [move for move in moves if move[1] >= graph.view.margin]
        for allowed in (kept, moves) if len(kept) < len(moves) else (kept,):  # the margin, else the floor
            for j, gap, b in allowed:
                cost = abs(spacings[j] - preferred) + graph.change_weight * abs(spacings[j] - made)
                if np.isfinite(cost + after[j]):
                    first.append((cost + after[j], j, gap, b))
            if first:
                break
        if first:
            break
    if not first:
        return _stranded(graph, made, fixed, hand)
    total, j, gap, b = min(first, key=lambda f: (f[0], -spacings[f[1]]))
    points, chosen = [x0 + b], [b]
    n, h = start + int(steps[j]), 3 - hand
    while not graph.last_grasp(graph.x_of(n)):
        j = int(table.best[n, j, h - 1])
        n, h = n + int(steps[j]), 3 - h
        points.append(graph.x_of(n))
        chosen.append(float(spacings[j]))
    return GraspSequence(tuple(points), tuple(chosen), float(gap), float(total))


def leads_on(
    graph: LineGraph, made: float, fixed: np.ndarray, hand: int, preferred: float
) -> Generator[None, None, bool]:
    """Whether :func:`search` from a grasp at ``fixed`` held by ``hand`` after a swing of spacing
    ``made`` finds a sequence, on the cost to go already built for ``preferred`` (False where it
    is not built for these cells): its first swings tested exactly (those whose landing cell
    leads on), one a step, until one clears."""
    table = graph.tables.get(preferred)
    x0 = float(fixed[0])
    if table is None or table.anchor != graph.anchor or graph.anchor is None:
        return False
    if graph.last_grasp(x0):
        return True
    n0 = graph.cell_of(x0)
    if table.anchor != graph.anchor:
        return False  # the cells moved back behind the table
    row = int(np.argmin(np.abs(graph.spacings - made)))
    for start in _start_cells(graph, x0, n0):
        after = table.onward(start + graph.steps, graph.skim(hand), 2 - hand)[row]
        for j in np.nonzero(np.isfinite(after))[0]:
            only = np.arange(len(graph.spacings)) == j
            clear = next(first_moves(graph, made, fixed, hand, graph.x_of(start) - x0, only), None)
            yield
            if clear is not None:
                return True
    return False


def _start_cells(graph: LineGraph, x0: float, n0: int) -> list[int]:
    """The cells a search from a grasp at ``x0`` reads V at, in turn until one has a sequence
    on: its nearest cell ``n0``, and, where the grasp is more than LOOK_AHEAD_EXTRA off it (the
    cell's tests do not cover it), the other cell around it. A grasp about half a cell off (made
    2.5 cm past a point planned on a cell edge) is taken at the cell further on, whose sequences
    may all be blocked while the one behind it has one; rather than strand, the search reads
    that one. The first swing is tested exactly from where the grasp is either way, and the
    search starts again from the next grasp as made."""
    off = x0 - graph.x_of(n0)
    if abs(off) <= LOOK_AHEAD_EXTRA:
        return [n0]
    return [n0, n0 + (1 if off > 0 else -1)]


def _stranded(graph: LineGraph, made: float, fixed: np.ndarray, hand: int) -> Stranded:
    """The furthest grasp reachable from the start (forward over the same tests)."""
    x0, steps = float(fixed[0]), graph.steps
    n0 = graph.cell_of(x0)
    frontier = {(n0 + int(steps[j]), j, 3 - hand) for j, _, _ in first_moves(graph, made, fixed, hand)}
    seen, furthest = set(frontier), x0
    while frontier:
        n, i, h = frontier.pop()
        furthest = max(furthest, graph.x_of(n))
        for j in np.nonzero(graph.moves(n, h)[i])[0]:
            state = (n + int(steps[j]), int(j), 3 - h)
            if state not in seen:
                seen.add(state)
                frontier.add(state)
    view, lo, hi = graph.view, float(graph.spacings[0]), float(graph.spacings[-1])
    beyond = tuple(
        k
        for k, o in enumerate(view.obstacles)
        if o.end > furthest and o.start < furthest + hi + view.grasp_tolerance
    )
    return Stranded(furthest, beyond, (lo, hi))


def plan_to_end(graph: LineGraph, made: float, fixed: np.ndarray, hand: int, preferred: float):
    """:func:`search` run to its end: a :class:`GraspSequence` or :class:`Stranded`."""
    steps = search(graph, made, fixed, hand, preferred)
    while True:
        try:
            next(steps)
        except StopIteration as done:
            return done.value
