"""Where to grasp next on a line with obstacles (``swing-line``): the spacing of the next grasp,
picked from the swing library before each swing.

A spacing b (a library grid value) passes when
  * the grasp point, b ahead of the fixed hand, is on the line and, with ``grasp_tolerance``
    either side, outside every obstacle's keep-out interval (the obstacle and the catch rule's
    margin, as the supervisor refuses it);
  * the library's swing from the spacing just made, a, to b is usable (it lands near b's gait);
  * along that swing every link capsule stays ``margin`` clear of every obstacle (the exact
    distance of :mod:`cablesim.robots.brachiation.clearance`, on the plan sampled at twice its
    stages, the fixed hand where it is);
  * and one grasp ahead, from b, some spacing c passes the same three tests with
    :data:`LOOK_AHEAD_EXTRA` more clearance (that grasp will be made a few mm off the plan),
    unless the line ends within reach (b is then the last grasp).
Of the spacings that pass, the one nearest the preferred spacing is taken (the longer of two
equally near: a change of spacing is a swing the gait does not make, and large ones are the
hardest to track; ranking by clearance instead, which picks 0.35-0.45 m and 0.9 m swings,
made 4 of 8 benchmark runs fail). Where none passes, the clearest swing to a free grasp point
is taken, and said so (``strict`` false).

The link segments of every grid swing are computed once (relative to the fixed hand), so a
choice costs distance evaluations only: the look-ahead's are one vectorized call per obstacle.
:func:`search` makes the same choice in steps, to be spread over the ticks of the swing before
(for the grasp that swing will make); :func:`still_passes` checks it against the grasp made.
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass

import numpy as np

from cablesim.robots.brachiation.clearance import LinkCapsules, segments_clearance
from cablesim.robots.brachiation.obstacles import Obstacle
from controllers.brachiation.swing_library import SwingLibrary
from controllers.brachiation.swing_plan import SwingPlan

REACH = 1.2  # m: no link reaches further than this from the fixed hand (arms 0.5 m, body 0.5 m)
LOOK_AHEAD_EXTRA = 0.01  # m: kept more by the swing looked ahead to (its grasp lands mm off plan)


@dataclass(frozen=True)
class LineView:
    """What the choice needs of the line: the obstacles (world x), the no-grasp intervals, the
    line's end and height, the robot's capsules, the clearance kept along a swing and the room
    left about a grasp point."""

    obstacles: tuple[Obstacle, ...]
    keep_out: np.ndarray
    line_end: float
    line_y: float
    capsules: LinkCapsules
    margin: float
    grasp_tolerance: float

    def point_free(self, x: float) -> bool:
        """A grasp point with ``grasp_tolerance`` either side outside every keep-out interval
        (the catch is made within a few centimetres of it) and on the line."""
        pad = self.grasp_tolerance
        if x + pad > self.line_end:
            return False
        zones = self.keep_out
        return not np.any((zones[:, 0] <= x + pad) & (x - pad <= zones[:, 1]))

    def near(self, x: float) -> tuple[Obstacle, ...]:
        """The obstacles a link can reach with the fixed hand at ``x``."""
        return tuple(o for o in self.obstacles if o.end > x - REACH and o.start < x + REACH)


def plan_segments(plan: SwingPlan, capsules: LinkCapsules) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The link segments (relative to the fixed hand) along ``plan`` sampled at twice its stages."""
    states, _ = plan.sample(np.linspace(0.0, plan.duration, 2 * (len(plan.times) - 1) + 1))
    return capsules.segments(states[:, :3])


def swing_clearance(plan: SwingPlan, fixed: np.ndarray, view: LineView) -> float:
    """The least distance of a link capsule to an obstacle along ``plan`` with the fixed hand
    at ``fixed`` (world x, y); inf when no obstacle is within reach."""
    near = view.near(fixed[0])
    if not near:
        return np.inf
    return float(segments_clearance(*plan_segments(plan, view.capsules), fixed, near, view.line_y).min())


class GridGeometry:
    """The link segments of every grid swing of a library, computed once."""

    def __init__(self, library: SwingLibrary, capsules: LinkCapsules):
        self.library = library
        self.segments = {ij: plan_segments(plan, capsules) for ij, plan in library.swings.items()}
        self.radii = next(iter(self.segments.values()))[2]

    def look_ahead(self, i: int, fixed: np.ndarray, view: LineView, margin: float) -> bool:
        """From a grasp at grid spacing i, with the fixed hand at ``fixed``: does some grid
        spacing c pass (free point, usable, ``margin`` clear)?"""
        lib = self.library
        js = [
            j
            for j, c in enumerate(lib.spacings)
            if lib.landing[i, j] <= lib.settings.landing_tolerance and view.point_free(fixed[0] + c)
        ]
        if not js:
            return False
        near = view.near(fixed[0])
        if not near:
            return True
        start = np.stack([self.segments[i, j][0] for j in js])
        end = np.stack([self.segments[i, j][1] for j in js])
        gaps = segments_clearance(start, end, self.radii, fixed, near, view.line_y)
        return bool(np.any(gaps.min(axis=(1, 2)) >= margin))


@dataclass(frozen=True)
class Choice:
    """The chosen spacing, its swing's clearance (m), and whether it passed every test (else it
    is the clearest of the swings that reach a free grasp point)."""

    spacing: float
    clearance: float
    strict: bool


def search(
    grid: GridGeometry, a: float, fixed: np.ndarray, view: LineView, preferred: float
) -> Generator[None, None, Choice | None]:
    """:func:`choose_spacing` in steps: it yields after each swing it evaluates, so that a
    controller can spread a choice over the ticks of the swing before it."""
    library = grid.library
    a = float(np.clip(a, *library.range))
    scored = []
    for i, b in enumerate(library.spacings):
        b = float(b)
        if not view.point_free(fixed[0] + b) or not library.usable(a, b):
            continue
        gap = swing_clearance(library.swing(a, b), fixed, view)
        scored.append(((-abs(b - preferred), b), i, b, gap))
        yield
    if not scored:
        return None
    scored.sort(reverse=True)
    for _, i, b, gap in scored:
        if gap < view.margin:
            continue
        ahead = fixed + np.array([b, 0.0])
        if ahead[0] + library.range[0] > view.line_end:
            return Choice(b, gap, strict=True)  # the line ends within reach: the last grasp
        if grid.look_ahead(i, ahead, view, view.margin + LOOK_AHEAD_EXTRA):
            return Choice(b, gap, strict=True)
        yield
    _, _, b, gap = max(scored, key=lambda s: s[3])
    return Choice(b, gap, strict=False)


def choose_spacing(
    grid: GridGeometry, a: float, fixed: np.ndarray, view: LineView, preferred: float
) -> Choice | None:
    """The next grasp's spacing from the fixed hand at ``fixed`` (world x, y) after a grasp at
    spacing ``a`` (see the module text); None when no usable swing reaches a free grasp point
    (the line's end)."""
    steps = search(grid, a, fixed, view, preferred)
    while True:
        try:
            next(steps)
        except StopIteration as done:
            return done.value


def still_passes(grid: GridGeometry, choice: Choice, a: float, fixed: np.ndarray, view: LineView) -> bool:
    """A choice made ahead (for the grasp the swing was planned to make) checked against the
    grasp as made: its point free, its swing from spacing ``a`` usable and ``margin`` clear."""
    lib, b = grid.library, choice.spacing
    a = float(np.clip(a, *lib.range))
    if not view.point_free(fixed[0] + b) or not lib.usable(a, b):
        return False
    return swing_clearance(lib.swing(a, b), fixed, view) >= view.margin
