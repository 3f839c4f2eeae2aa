"""A working set over a backend that solves a block of rows (:class:`DaqpBackend`): it solves
with at most ``capacity`` constraint rows (the rows active at the last solve and those the
current candidate violates), checks every row at its answer and adds the violated ones until
none is: the answer of the full problem (convex: the rows left out are inactive at it), at the
cost of the rows it needed instead of all of them. A working set that outgrows its capacity
doubles it. Each row keeps its slot while it stays in the set, so that DAQP's warm-start
indices still name the same rows; empty slots hold an inactive copy of the first unit row."""

from __future__ import annotations

import time

import numpy as np

from controllers.common.qp.daqp_backend import DaqpBackend, daqp_status
from controllers.common.qp.types import BIG, QpResult, QpStatus


class WorkingSet:
    def __init__(self, backend: DaqpBackend, capacity: int):
        self.backend = backend
        self.capacity = capacity
        self.forget()

    def forget(self) -> None:
        """An empty set in a new model of the first size (DAQP keeps its active set)."""
        size = min(self.capacity, self.backend.rows)
        self.model = self.backend.new_model(size)
        self.slots: list[int | None] = [None] * size  # the row in each slot
        self.block, self.upper, self.lower = self._empty(size)

    def update(self, q, l, u, a_values) -> None:  # noqa: E741 (the QP's l)
        self.backend.update(q, l, u, a_values)

    def warm_start(self, x) -> None:
        self.backend.warm_start(x)

    def _empty(self, size: int):
        """A block of ``size`` inactive slots: the first unit row, no bounds."""
        block = np.zeros((size, self.backend.n))
        block[:, 0] = 1.0
        return block, np.full(size, BIG), -np.full(size, BIG)

    def _place(self, slot_rows: list[tuple[int, int]]) -> None:
        """Put these (slot, row) pairs' rows of A R^-1 and bounds into the block."""
        if slot_rows:
            slots, rows = (list(t) for t in zip(*slot_rows, strict=True))
            self.block[slots] = self.backend.block_rows(np.asarray(rows))
            self.upper[slots], self.lower[slots] = self.backend.u[rows], self.backend.l[rows]

    def _grow(self, needed: int) -> None:
        """A model twice as large (at least ``needed`` more slots), the set's rows kept."""
        slots, free = self.slots, sum(r is None for r in self.slots)
        size = min(self.backend.rows, max(2 * len(slots), len(slots) - free + needed))
        self.model = self.backend.new_model(size)
        block, upper, lower = self._empty(size - len(slots))
        self.block = np.vstack([self.block, block])
        self.upper, self.lower = np.concatenate([self.upper, upper]), np.concatenate([self.lower, lower])
        self.slots = slots + [None] * (size - len(slots))

    def solve(self) -> QpResult:
        backend = self.backend
        start = time.perf_counter()
        f = backend.linear()
        self.block, self.upper, self.lower = self._empty(len(self.slots))
        self._place([(k, r) for k, r in enumerate(self.slots) if r is not None])  # kept from the last tick
        x = backend.factor.apply(-f)  # the unconstrained optimum
        answer, iterations = None, 0
        while True:
            present = {r for r in self.slots if r is not None}
            violated = backend.violated(x)
            new = [int(r) for r in violated if r not in present]
            if not len(violated) or (answer is not None and not new):  # the rows in the set: DAQP's
                break
            if len(new) > sum(r is None for r in self.slots):
                self._grow(len(new))
            placed = list(zip([k for k, r in enumerate(self.slots) if r is None], new, strict=False))
            for k, r in placed:
                self.slots[k] = r
            self._place(placed)
            answer = backend.solve_block(self.model, f, self.block, self.upper, self.lower)
            iterations += int(answer[3].get("iterations", 0))
            if daqp_status(answer[2]) != QpStatus.SOLVED:
                break
            x = backend.factor.apply(np.asarray(answer[0], dtype=float))
        if answer is None:  # the unconstrained optimum met every row
            return QpResult(QpStatus.SOLVED, "unconstrained optimum meets every row", 0,
                            time.perf_counter() - start, backend.update_time, x, np.zeros(backend.rows),
                            -0.5 * float(f @ f))  # fmt: skip
        result = backend.result(answer, self.slots, start, iterations)
        y = result.y  # keep the rows that bound the answer in their slots
        self.slots = [r if y is not None and r is not None and y[r] != 0.0 else None for r in self.slots]
        return result
