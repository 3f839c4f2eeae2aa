"""A library of planned swings over a grid of grasp spacings, for travelling with a different
spacing at each grasp (``swing-line``): the hard problem solved offline, picked or interpolated
at run time.

Over the grid s_0 < ... < s_m (the robot's reachable spacing, ``step`` apart) it holds each
spacing's periodic gait (:func:`controllers.brachiation.swing_plan.plan_swing`, ``gait``;
planned by continuation from the middle of the grid outwards, each from its neighbour, so the
family is one smooth branch of optima) and a ``transition`` swing for every ordered pair
(a, b): from the start of a's gait (the state a grasp at spacing a leaves) to a catch at spacing
b, pulled towards b's gait start. Where it lands (the plastic impact and switch of its end,
:func:`post_grasp_state`) is measured against b's gait start: the ``landing`` error, the weighted
state distance of ``swing-rti``. A pair is usable when its landing error is at most
``landing_tolerance``, so the state after each grasp stays near the start of a gait (the "start
states the gait reaches") and the next swing, planned from there, fits.

For a missed catch it holds a ``retry`` of every usable swing (a, b): an entry swing (free
time up to ``entry_t_max``, so it swings back and pumps) from that swing's end (the hand at the
grasp point, just short of the catch band) back to a catch at b, pulled towards b's gait start;
the gaits' retries planned first by continuation from the middle of the grid, each pair's from
its gait's. They are cached beside the library (``swing-retries/``, keyed by its key).

Off the grid (the spacing a grasp was actually made at, a spacing between two nodes) a swing is
the bilinear interpolation, node by node (every plan has the same stages, their times scaled),
of the four swings around it: :data:`INTERPOLATION_TOLERANCE` states its accuracy against a
direct plan (tested). The library is cached on disk as one entry (``swing-library/``, keyed by
the chain, the limits, the planner's and the library's settings), each plan in it also by
``plan_swing``; a pair whose plan fails is recorded as missing and not planned again.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, replace

import numpy as np

from cablesim.cache import cache_key, cache_path, load_arrays, save_arrays
from cablesim.errors import SolverError
from cablesim.robots.brachiation.dynamics import LinkChain
from cablesim.setting_fields import require, setting
from controllers.brachiation.swing_plan import (
    FORMAT_VERSION,
    PlannerSettings,
    SwingPlan,
    plan_swing,
    post_grasp_state,
    whole_turns,
)

RATE_WEIGHT = 0.01  # the weighted state error: angles (rad) and 0.1 x rates (rad/s), as swing-rti's
INTERPOLATION_TOLERANCE = 0.05  # rad: an interpolated swing's joint angles from a direct plan's


@dataclass(frozen=True)
class LibrarySettings:
    step: float = setting(0.05, "grid step of the library's spacings", "m", 0.01, 0.5)
    span: tuple[float, ...] = setting(
        (),
        "LO,HI: the spacings it covers, inside the robot's reachable range (empty: all of it)",
        "m",
        0.0,
        5.0,
    )
    landing_tolerance: float = setting(
        0.1, "a swing a -> b is used when its grasp lands this near b's gait start (weighted)", "", 0.0, 10.0
    )

    def __post_init__(self):
        require(
            len(self.span) in (0, 2) and (not self.span or self.span[0] < self.span[1]),
            "library.span is LO,HI with LO < HI (or empty)",
        )

    def spacing_range(self, reachable: tuple[float, float]) -> tuple[float, float]:
        """The spacings the library covers: ``span`` (inside ``reachable``) or all of ``reachable``."""
        if not self.span:
            return reachable
        lo, hi = self.span
        if lo < reachable[0] - 1e-9 or hi > reachable[1] + 1e-9:
            raise ValueError(
                f"library.span {lo:g},{hi:g} m leaves the robot's reachable spacing "
                f"{reachable[0]:g}-{reachable[1]:g} m"
            )
        return lo, hi


def _stack(plans: dict[tuple[int, int], SwingPlan], count: int, nodes: int) -> dict[str, np.ndarray]:
    """Plans by grid pair (i, j) as arrays (count, count, ...), a missing pair NaN."""
    times, states = np.full((count, count, nodes), np.nan), np.full((count, count, nodes, 6), np.nan)
    inputs = np.full((count, count, nodes - 1), np.nan)
    for (i, j), plan in plans.items():
        times[i, j], states[i, j], inputs[i, j] = plan.times, plan.states, plan.inputs
    return {"times": times, "states": states, "inputs": inputs}


def _unstack(saved, spacings: np.ndarray, line: float, kind_of) -> dict[tuple[int, int], SwingPlan]:
    """The plans :func:`_stack` wrote (the pairs whose times are finite), cache hits."""
    plans = {}
    for i, j in zip(*np.nonzero(np.isfinite(saved["times"][:, :, -1])), strict=True):
        i, j = int(i), int(j)
        plans[i, j] = SwingPlan(
            saved["times"][i, j], saved["states"][i, j], saved["inputs"][i, j], float(spacings[j]),
            kind_of(i, j), line, cache_hit=True,
        )  # fmt: skip
    return plans


def state_error(x: np.ndarray, x_ref: np.ndarray) -> float:
    """sqrt(|angles|^2 + 0.01 |rates|^2) of ``x - x_ref``, theta1 and theta3 up to whole turns."""
    e = x - x_ref - whole_turns(x, x_ref)
    return float(np.sqrt(np.sum(e[:3] ** 2) + RATE_WEIGHT * np.sum(e[3:] ** 2)))


class SwingLibrary:
    """Gaits and transition swings of one chain over a spacing grid (see the module text).
    :meth:`build` plans it or reads it from the cache."""

    def __init__(
        self, spacings: np.ndarray, gaits: list[SwingPlan], swings: dict, landing: np.ndarray, settings
    ):
        self.spacings, self.gaits, self.swings, self.landing = spacings, gaits, swings, landing
        self.settings = settings
        self.retries: dict[tuple[int, int], SwingPlan] = {}
        self.cache_hit = False

    @classmethod
    def build(
        cls,
        chain: LinkChain,
        u_max: float,
        theta_max: float,
        planner: PlannerSettings,
        spacing_range: tuple[float, float],
        settings: LibrarySettings,
        progress: Callable[[str, int, int], None] | None = None,
    ) -> SwingLibrary:
        lo, hi = spacing_range
        count = int(np.floor((hi - lo) / settings.step + 1e-9)) + 1
        spacings = np.round(lo + settings.step * np.arange(count), 6)
        key = cache_key(
            "swing-library",
            FORMAT_VERSION,
            asdict(chain),
            u_max,
            theta_max,
            asdict(planner),
            spacings.tolist(),
        )  # the spacings are what the settings shape; the tolerance applies at look-up
        path = cache_path("swing-library", key, ".npz")
        saved = load_arrays(path, ("times", "states", "inputs", "landing"))
        if saved is not None:
            library = cls._from_arrays(spacings, saved, planner, settings)
            library.cache_hit = True
        else:
            library = cls._plan(chain, u_max, theta_max, planner, spacings, settings, progress)
            save_arrays(path, library._arrays())
        library._add_retries(chain, u_max, theta_max, planner, key, progress)
        return library

    def _add_retries(self, chain, u_max, theta_max, planner, key: str, progress) -> None:
        """The retry of every usable swing, read from the cache or planned (about a minute)."""
        path = cache_path("swing-retries", key, ".npz")
        saved = load_arrays(path, ("times", "states", "inputs"))
        if saved is not None:
            self.retries = _unstack(saved, self.spacings, planner.depth, lambda i, j: "entry")
            return
        self.cache_hit = False

        def plan(i: int, j: int, guess: SwingPlan | None) -> SwingPlan | None:
            gait = self.gaits[j]
            try:
                return plan_swing(
                    chain, float(self.spacings[j]), u_max, theta_max, planner, kind="entry",
                    start=self.swings[i, j].states[-1], end_body=gait.states[0][[2, 5]],
                    guess=guess, line=planner.depth, cache=False,
                )  # fmt: skip
            except SolverError:
                return None  # no retry for this swing: a miss there is left to swing-rti's replan

        count, middle = len(self.spacings), len(self.spacings) // 2
        pairs = [
            ij for ij in self.swings if ij[0] != ij[1] and self.landing[ij] <= self.settings.landing_tolerance
        ]
        total, done = count + len(pairs), 0
        for order in (range(middle, count), range(middle - 1, -1, -1)):  # the gaits' first
            guess = self.retries.get((middle, middle)) if order.start != middle else None
            for j in order:
                if (found := plan(j, j, guess)) is not None:
                    self.retries[j, j] = guess = found
                done += 1
                if progress:
                    progress("retries", done, total)
        for i, j in pairs:
            if (found := plan(i, j, self.retries.get((j, j)))) is not None:
                self.retries[i, j] = found
            done += 1
            if progress:
                progress("retries", done, total)
        save_arrays(path, _stack(self.retries, count, self.gaits[0].states.shape[0]))

    @classmethod
    def _plan(cls, chain, u_max, theta_max, planner, spacings, settings, progress) -> SwingLibrary:
        count = len(spacings)
        args = (u_max, theta_max, planner)
        total, done = count * count, 0
        planned: dict[int, SwingPlan] = {}
        middle = count // 2
        for order in (range(middle, count), range(middle - 1, -1, -1)):  # continuation outwards
            guess = planned.get(middle) if order.start != middle else None
            for i in order:
                planned[i] = plan_swing(chain, float(spacings[i]), *args, kind="gait", guess=guess)
                guess = planned[i]
                done += 1
                if progress:
                    progress("swings", done, total)
        gaits = [planned[i] for i in range(count)]
        swings: dict[tuple[int, int], SwingPlan] = {}
        landing = np.full((count, count), np.inf)
        for i, a in enumerate(gaits):
            for j, b in enumerate(gaits):
                swing = a if i == j else None
                if i != j:
                    try:
                        swing = plan_swing(
                            chain, float(spacings[j]), *args, kind="transition",
                            start=a.states[0], end_body=b.states[0][[2, 5]],
                            guess=b.in_turns_of(a.states[0]), line=planner.depth,
                        )  # fmt: skip
                    except SolverError:
                        pass  # no swing for this pair: never chosen
                    done += 1
                    if progress:
                        progress("swings", done, total)
                if swing is not None:
                    swings[i, j] = swing
                    landing[i, j] = state_error(post_grasp_state(chain, swing.states[-1]), b.states[0])
        return cls(spacings, gaits, swings, landing, settings)

    def _arrays(self) -> dict[str, np.ndarray]:
        """Every swing stacked (a missing pair: NaN), the gaits on the diagonal."""
        stacked = _stack(self.swings, len(self.spacings), self.gaits[0].states.shape[0])
        return {**stacked, "landing": self.landing}

    @classmethod
    def _from_arrays(cls, spacings, saved, planner, settings) -> SwingLibrary:
        swings = _unstack(saved, spacings, planner.depth, lambda i, j: "gait" if i == j else "transition")
        gaits = [swings[i, i] for i in range(len(spacings))]
        return cls(spacings, gaits, swings, saved["landing"], settings)

    # -- look-up ---------------------------------------------------------------------------
    @property
    def range(self) -> tuple[float, float]:
        return float(self.spacings[0]), float(self.spacings[-1])

    def _bracket(self, s: float) -> tuple[int, int, float]:
        """Grid nodes i, i + 1 around ``s`` (clipped to the grid) and the weight of i + 1."""
        s = float(np.clip(s, self.spacings[0], self.spacings[-1]))
        i = int(np.clip(np.searchsorted(self.spacings, s, side="right") - 1, 0, len(self.spacings) - 2))
        w = (s - self.spacings[i]) / (self.spacings[i + 1] - self.spacings[i])
        if w < 1e-9:
            return i, i, 0.0
        if w > 1 - 1e-9:
            return i + 1, i + 1, 0.0
        return i, i + 1, float(w)

    def _corners(self, a: float, b: float) -> list[tuple[float, int, int]]:
        (i0, i1, wa), (j0, j1, wb) = self._bracket(a), self._bracket(b)
        corners = [
            ((1 - wa) * (1 - wb), i0, j0),
            ((1 - wa) * wb, i0, j1),
            (wa * (1 - wb), i1, j0),
            (wa * wb, i1, j1),
        ]
        return [c for c in corners if c[0] > 0]

    def usable(self, a: float, b: float) -> bool:
        """Every swing around (a, b) exists and lands within the tolerance."""
        return all(self.landing[i, j] <= self.settings.landing_tolerance for _, i, j in self._corners(a, b))

    def gait(self, s: float) -> SwingPlan:
        """The gait of spacing ``s`` (interpolated between grid nodes)."""
        i0, i1, w = self._bracket(s)
        return self._blend([(1 - w, self.gaits[i0])] + ([(w, self.gaits[i1])] if w else []), s, "gait")

    def retry(self, a: float, b: float) -> SwingPlan | None:
        """The retry after the swing from spacing ``a`` to ``b`` missed its catch (interpolated;
        None: one around it is not planned)."""
        corners = self._corners(a, b)
        if not all((i, j) in self.retries for _, i, j in corners):
            return None
        return self._blend([(w, self.retries[i, j]) for w, i, j in corners], b, "entry")

    def swing(self, a: float, b: float) -> SwingPlan:
        """The swing from a grasp at spacing ``a`` to a catch at spacing ``b``."""
        corners = self._corners(a, b)
        if not self.usable(a, b):
            raise KeyError(f"no usable library swing from spacing {a:.3f} m to {b:.3f} m")
        return self._blend([(w, self.swings[i, j]) for w, i, j in corners], b, "transition")

    def _blend(self, weighted: list[tuple[float, SwingPlan]], spacing: float, kind: str) -> SwingPlan:
        if len(weighted) == 1:
            plan = weighted[0][1]
            return replace(plan, spacing=spacing, kind=kind) if plan.spacing != spacing else plan
        first = weighted[0][1]
        states = _weighted_sum([(w, p.in_turns_of(first.states[0]).states) for w, p in weighted])
        inputs = _weighted_sum([(w, p.inputs) for w, p in weighted])
        duration = sum(w * p.duration for w, p in weighted)
        times = np.linspace(0.0, duration, states.shape[0])
        return SwingPlan(times, states, inputs, spacing, kind, first.line, cache_hit=True)


def _weighted_sum(terms: list[tuple[float, np.ndarray]]) -> np.ndarray:
    """sum(w * x) over the terms, in their order."""
    total = terms[0][0] * terms[0][1]
    for w, x in terms[1:]:
        total = total + w * x
    return total
