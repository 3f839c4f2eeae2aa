"""What the grasp search of ``swing-line`` (:mod:`controllers.brachiation.grasp_sequence`)
needs of the line and the library: the line's view (obstacles, no-grasp intervals, its end,
the clearance kept along a swing and the room about a grasp point), the exact clearance of a
swing, the link segments of every grid swing computed once (relative to the fixed hand), and
the check of a choice against the grasp as made (:func:`still_passes`).
"""

from __future__ import annotations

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
    line's end and height, the robot's capsules, the clearance kept along a swing, the room
    left about a grasp point, the catch rule's band and radius (where a catch can close
    before its point), and the least clearance a grasp takes rather than strand."""

    obstacles: tuple[Obstacle, ...]
    keep_out: np.ndarray
    line_end: float
    line_y: float
    capsules: LinkCapsules
    margin: float
    grasp_tolerance: float
    catch_band: float = 0.0
    catch_radius: float = 0.0
    clearance_floor: float | None = None  # a grasp with no swing keeping ``margin`` takes one
    # keeping this much rather than strand (None: ``margin``)

    @property
    def floor(self) -> float:
        return self.margin if self.clearance_floor is None else min(self.margin, self.clearance_floor)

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


@dataclass(frozen=True)
class Choice:
    """The chosen spacing and its swing's clearance (m)."""

    spacing: float
    clearance: float


def covers(library, spacing: float) -> bool:
    """The spacing is inside the library's range (to a nanometre)."""
    lo, hi = library.range
    return lo - 1e-9 <= spacing <= hi + 1e-9


def still_passes(grid: GridGeometry, choice: Choice, a: float, fixed: np.ndarray, view: LineView) -> bool:
    """A choice made ahead (for the grasp the swing was planned to make) checked against the
    grasp as made: its point free, its swing from spacing ``a`` usable and ``margin`` clear."""
    lib, b = grid.library, choice.spacing
    a = float(np.clip(a, *lib.range))
    if not covers(lib, b) or not view.point_free(fixed[0] + b) or not lib.usable(a, b):
        return False
    return swing_clearance(lib.swing(a, b), fixed, view) >= view.margin
