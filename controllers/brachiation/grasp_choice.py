"""Where to grasp next on a line with obstacles (``swing-line``): the spacing of the next grasp,
picked from the swing library before each swing.

A spacing b (a library grid value) is taken when
  * the grasp point, b ahead of the fixed hand, is on the line and outside every obstacle's
    keep-out interval (the obstacle and the catch rule's margin, as the supervisor refuses it);
  * the library's swing from the spacing just made, a, to b is usable (it lands near b's gait);
  * along that swing every link capsule stays ``margin`` clear of every obstacle (the exact
    distance of :mod:`cablesim.robots.brachiation.clearance`, on the plan sampled at twice its
    stages, the fixed hand where it is);
  * and one grasp ahead, from b, some spacing c passes the same three tests, unless the line
    ends within reach (b is then the last grasp).
Spacings are tried nearest the preferred one first (the longer of two equally near).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cablesim.robots.brachiation.clearance import LinkCapsules, clearance
from cablesim.robots.brachiation.obstacles import Obstacle
from controllers.brachiation.swing_library import SwingLibrary
from controllers.brachiation.swing_plan import SwingPlan

REACH = 1.2  # m: no link reaches further than this from the fixed hand (checked at build)


@dataclass(frozen=True)
class LineView:
    """What the choice needs of the line: the obstacles (world x), the no-grasp intervals, the
    line's end and height, the robot's capsules and the clearance kept along a swing."""

    obstacles: tuple[Obstacle, ...]
    keep_out: np.ndarray
    line_end: float
    line_y: float
    capsules: LinkCapsules
    margin: float

    def point_free(self, x: float) -> bool:
        if x > self.line_end:
            return False
        zones = self.keep_out
        return not np.any((zones[:, 0] <= x) & (x <= zones[:, 1]))

    def near(self, lo: float, hi: float) -> tuple[Obstacle, ...]:
        return tuple(o for o in self.obstacles if o.end > lo and o.start < hi)


def swing_clearance(plan: SwingPlan, fixed: np.ndarray, view: LineView) -> float:
    """The least distance of a link capsule to an obstacle along ``plan`` with the fixed hand
    at ``fixed`` (world x, y); inf when no obstacle is within reach."""
    near = view.near(fixed[0] - REACH, fixed[0] + REACH)
    if not near:
        return np.inf
    times = np.linspace(0.0, plan.duration, 2 * (len(plan.times) - 1) + 1)
    states, _ = plan.sample(times)
    return float(clearance(view.capsules, states[:, :3], fixed, near, view.line_y).min())


def _candidates(library: SwingLibrary, preferred: float) -> list[float]:
    return sorted((float(s) for s in library.spacings), key=lambda s: (abs(s - preferred), -s))


def _passes(library: SwingLibrary, a: float, b: float, fixed: np.ndarray, view: LineView) -> bool:
    if not view.point_free(fixed[0] + b) or not library.usable(a, b):
        return False
    return swing_clearance(library.swing(a, b), fixed, view) >= view.margin


def choose_spacing(
    library: SwingLibrary, a: float, fixed: np.ndarray, view: LineView, preferred: float
) -> float | None:
    """The next grasp's spacing from the fixed hand at ``fixed`` (world x, y) after a grasp at
    spacing ``a``, or None when none passes (see the module text)."""
    a = float(np.clip(a, *library.range))
    order = _candidates(library, preferred)
    for b in order:
        if not _passes(library, a, b, fixed, view):
            continue
        ahead = fixed + np.array([b, 0.0])
        if ahead[0] + library.range[0] > view.line_end:
            return b  # the line ends within reach: the last grasp
        if any(_passes(library, b, c, ahead, view) for c in order):
            return b
    return None
