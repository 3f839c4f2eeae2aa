"""The cost to go of the grasp search (:mod:`controllers.brachiation.grasp_sequence`) at every
cell of the line. With a grasp costing its spacing's distance from the preferred one and
``change_weight`` times its change from the last (large changes are the hardest swings to
track),

    V(n, i, hand) = min_j  |s_j - preferred| + change_weight |s_j - s_i| + V(n + k_j, j, other hand)

(+ the early catches and the fragile neighbours below),

V = 0 at a last grasp and inf where no spacing leads on. The catch rule closes the hand where it
first comes within its band of the line and its radius of the point, so a swing whose hand is
planned near the line short of its point (within the band plus the graph's ``SKIM_SLACK``) may
be caught there: the V of such a move is the worst over its catch as planned and each early
catch the rule allows (with the spacing it makes, as its nearest grid row). A catch is also made
a few centimetres off its point by the tracking alone, so a grasp costs the fragile weight more
for each neighbouring cell (5 cm off) where a catch would have no sequence on: of two ways, the
search takes the one that a small miss does not strand. V is computed backwards from the line's
end, one cell at a time.
"""

from __future__ import annotations

import math
from collections.abc import Generator
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from controllers.brachiation.grasp_sequence import LineGraph


class CostToGo:
    """V and the best next spacing at every cell from the anchor to the line's end (the module
    text): they do not depend on where a search starts, so one table serves every grasp along
    the line. :meth:`build` makes it a cell at a time."""

    def __init__(self, graph: LineGraph, preferred: float):
        self.graph, self.preferred, self.anchor = graph, preferred, graph.anchor
        spacings, steps, cell = graph.spacings, graph.steps, graph.cell
        m = len(spacings)
        self.last = int(math.ceil((graph.view.line_end - graph.x_of(0)) / cell)) + 1
        size = self.last + steps.max() + 2
        self.cost = np.abs(spacings - preferred)[None, :] + graph.change_weight * np.abs(
            spacings[None, :] - spacings[:, None]
        )
        self.V = np.full((size, m, 2), np.inf)  # the hand index: 0 for hand 1, 1 for hand 2
        self.best = np.full((self.last + 1, m, 2), -1, dtype=int)
        self.caught = graph.catchable(graph.x_of(0) + np.arange(size) * cell)
        self.short = [
            np.abs((steps[:, None] - d) * cell - spacings[None, :]).argmin(axis=1) for d in range(9)
        ]
        self.longer = np.abs((steps[:, None] + 1) * cell - spacings[None, :]).argmin(axis=1)

    @classmethod
    def build(cls, graph: LineGraph, preferred: float) -> Generator[None, None, CostToGo]:
        table = cls(graph, preferred)
        m = len(graph.spacings)
        for n in range(table.last, -1, -1):
            if graph.last_grasp(graph.x_of(n)):
                table.V[n] = 0.0
                continue
            for h in (1, 2):
                ahead = table.cost + table.onward(n + graph.steps, graph.skim(h), 2 - h)
                total = np.where(graph.moves(n, h), ahead, np.inf)
                table.best[n, :, h - 1] = np.argmin(total, axis=1)
                table.V[n, :, h - 1] = total[np.arange(m), table.best[n, :, h - 1]]
            yield
        return table

    def onward(self, targets: np.ndarray, skim: np.ndarray, held: int) -> np.ndarray:
        """(m, m): V after the swing i -> j, the worst of its catch as planned and the early
        catches its skim allows (each with the spacing it makes, as its nearest grid row), plus
        the fragile weight of each neighbouring cell of its point where a catch would be stranded
        (FRAGILE_SHORT_WEIGHT short of it, FRAGILE_WEIGHT past it)."""
        V, caught, m = self.V, self.caught, len(self.graph.spacings)
        planned = V[targets, np.arange(m), held]
        for d in (-1, 1):
            cells = targets + d
            rows = self.short[1] if d < 0 else self.longer
            planned = planned + self.graph.fragile[d] * (caught[cells] & ~np.isfinite(V[cells, rows, held]))
        worst = np.repeat(planned[None, :], m, axis=0)
        for d in range(1, min(int(skim.max()), len(self.short) - 1) + 1):
            cells = targets - d
            early = np.where(caught[cells], V[cells, self.short[d], held], -np.inf)
            worst = np.where(skim >= d, np.maximum(worst, early[None, :]), worst)
        return worst
