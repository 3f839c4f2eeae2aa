"""The catch window of ``swing-line``: the interval of x about a chosen grasp point where a catch
still has a sequence of grasps on (:mod:`controllers.brachiation.grasp_sequence`), which the
command names to the robot so that its gripper closes only there. It is made in two steps: the
cells about the point whose cost to go is finite (:func:`cells_window`, a look-up), then each
edge widened by exact searches from points beyond them (:class:`CatchWindow`, spread over the
ticks of the swing).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Generator
from typing import Any

import numpy as np

from controllers.brachiation.grasp_choice import LOOK_AHEAD_EXTRA
from controllers.brachiation.grasp_sequence import LineGraph, leads_on

WINDOW_STEP = 0.01  # m: the catch window's edges are widened this much at a time
WINDOW_BISECTIONS = 3  # then halved between the last point that leads on and the first that does not


def cells_window(
    graph: LineGraph, fixed_x: float, target_x: float, hand: int, radius: float, preferred: float
) -> tuple[float, float] | None:
    """Where a catch about the chosen point ``target_x`` still has a sequence on, the fixed hand
    at ``fixed_x`` and ``hand`` to hold: the run of cells about the point's cell, out to
    ``radius``, where the catch rule lets the hand close and the cost to go (for ``preferred``,
    already built) is finite for the spacing such a catch makes (its nearest grid row). A grasp
    within LOOK_AHEAD_EXTRA of such a cell is covered by the cell's tests, one between two of them
    is searched from either (``grasp_sequence._start_cells``): the window runs from the first cell
    less that much to the last plus it (:class:`CatchWindow` widens it further). None where the
    table is not built for these cells or the point's own cell has no sequence on."""
    table = graph.tables.get(preferred)
    if table is None or table.anchor != graph.anchor or graph.anchor is None:
        return None
    n0 = int(round((target_x - graph.anchor) / graph.cell))
    reach = int(radius / graph.cell + 1e-9)

    def leads_on(n: int) -> bool:
        if n < 0 or n >= len(table.caught) or not table.caught[n]:
            return False
        x = graph.x_of(n)
        if graph.last_grasp(x):
            return True
        row = int(np.argmin(np.abs(graph.spacings - (x - fixed_x))))
        return bool(np.isfinite(table.V[n, row, hand - 1]))

    if not leads_on(n0):
        return None
    lo = hi = n0
    while n0 - lo < reach and leads_on(lo - 1):
        lo -= 1
    while hi - n0 < reach and leads_on(hi + 1):
        hi += 1
    return graph.x_of(lo) - LOOK_AHEAD_EXTRA, graph.x_of(hi) + LOOK_AHEAD_EXTRA


class CatchWindow:
    """The window about the chosen point: :meth:`start` once the point's sequence is found (the
    cells' window, then its widening), :meth:`advance` a few steps a tick, :meth:`clear` at
    the next plan; :attr:`interval` is the window in force (None: none yet, anywhere)."""

    def __init__(self):
        self.interval: tuple[float, float] | None = None
        self._widening: Any = None  # the edges' exact search in progress (a generator)

    def clear(self) -> None:
        self.interval, self._widening = None, None

    def start(
        self,
        graph: LineGraph,
        fixed: np.ndarray,
        hand: int,
        target_x: float,
        preferred: float,
        on_grid: Callable[[float], float],
    ) -> None:
        """The cells' window about ``target_x`` (the fixed hand at ``fixed``, ``hand`` to hold),
        and its widening begun; ``on_grid`` is the controller's reading of a spacing made."""
        view = graph.view
        self.interval = cells_window(graph, float(fixed[0]), target_x, hand, view.catch_radius, preferred)
        if self.interval is not None:
            self._widening = self._widen(graph, fixed.copy(), hand, target_x, preferred, on_grid)

    def advance(self, deadline: float) -> None:
        """Widening steps until ``deadline`` (perf_counter) or its end."""
        while self._widening is not None and time.perf_counter() < deadline:
            try:
                next(self._widening)
            except StopIteration:
                self._widening = None

    def _widen(
        self,
        graph: LineGraph,
        fixed: np.ndarray,
        hand: int,
        target_x: float,
        preferred: float,
        on_grid: Callable[[float], float],
    ) -> Generator[None, None, None]:
        """The catch window beyond its cells (:func:`cells_window`): each edge moved
        out WINDOW_STEP at a time, up to a cell further (within the catch radius), while a catch
        there has a sequence on, searched exactly from it (:func:`grasp_sequence.leads_on`) with
        the hand at the catch band's lower edge and on the line (a hand declined goes on within
        the band, and is caught wherever it is in it), then WINDOW_BISECTIONS halvings between
        the last point that has one and the first that has not. A cell's tests keep a centimetre
        more than the margin and the exact search only the floor, so a catch a few centimetres
        off a good cell often leads on where its nearest cell does not. A generator, a swing
        tested a step; the window in force is widened as each point passes."""
        view, cells = graph.view, self.interval
        assert cells is not None
        heights = (view.line_y - view.catch_band, view.line_y)  # the band's lower half
        radius, cell = view.catch_radius, graph.cell
        reach = (max(target_x - radius, cells[0] - cell), min(target_x + radius, cells[1] + cell))

        def passes(x: float):
            made = on_grid(x - float(fixed[0]))
            for height in heights:
                point = np.array([x, height])
                if not (yield from leads_on(graph, made, point, hand, preferred)):
                    return False
            return True

        def edge(side: int):
            sign = -1.0 if side == 0 else 1.0
            good, bad = cells[side], None
            while sign * (good + sign * WINDOW_STEP - reach[side]) <= 1e-9:
                x = good + sign * WINDOW_STEP
                if not (yield from passes(x)):
                    bad = x
                    break
                good = x
                self._set_edge(side, good)
            for _ in range(WINDOW_BISECTIONS if bad is not None else 0):
                assert bad is not None
                x = (good + bad) / 2
                if (yield from passes(x)):
                    good = x
                    self._set_edge(side, good)
                else:
                    bad = x

        edges = [edge(0), edge(1)]  # a step of each in turn, the short side first
        while edges:
            for side in list(edges):
                try:
                    next(side)
                    yield
                except StopIteration:
                    edges.remove(side)

    def _set_edge(self, side: int, x: float) -> None:
        assert self.interval is not None
        lo, hi = self.interval
        self.interval = (x, hi) if side == 0 else (lo, x)
