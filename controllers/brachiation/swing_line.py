"""``swing-line``: ``swing-rti`` along a line with obstacles, choosing each grasp point.

The opening is swing-rti's: the entry swing from the start pose and its transitions onto the
gait of the task's ``grasp_step``. Where that opening does not fit the layout (one of its grasp
points in an obstacle's keep-out, or no sequence of grasps on from its last), the opening of
the library spacing nearest the task's that fits is planned before the run (cached) and its
grasp points are named to the robot; where none fits, the layout is refused. From then on, at
each grasp, the next spacing is chosen (searched during the swing before, a millisecond a tick,
for the grasp that swing plans, and checked against the grasp made) from the swing library
(:mod:`controllers.brachiation.swing_library`: a gait per grid spacing and a swing for every
pair, planned offline and cached; built before the run), and the library's swing from the
spacing just made to the chosen one is tracked by swing-rti's real-time iteration, its goal the
chosen grasp point, which the command names to the robot (its ``grasp_x``: the catch rule's
target, where the hand closes).

Each grasp is the first of a sequence of grasps to the line's end
(:mod:`controllers.brachiation.grasp_sequence`, a dynamic program over the reachable grasps,
their swings' clearances and landings). Before the run the sequence from the opening's last
grasp must exist, or the layout is refused with the stretch named (the task's opening's).
During each swing the sequence is searched again from the grasp that swing plans; at the catch
its first swing is checked against the grasp as made, and searched again from there when it no
longer fits.

On a rigid line, once the sequence from the planned grasp is found, the command names the
interval around the point where a catch still has a sequence on (its ``catch_window``: read off
the cost to go of the cells about it, :mod:`controllers.brachiation.catch_window`, then widened by exact
searches from points beyond them during the swing): the gripper closes only there. A hand that
reaches the line short of it (an early catch, the swing tracked off its plan) or past it is not
caught where it would be stranded; it is caught further on in the window, or it misses and the
retry follows.

A missed catch (the swing's time over and the free hand falling, or ``MISS_AFTER`` past it)
is followed by the library's retry for the spacing (a swing back and forth to the same grasp
point, planned offline from that swing's end), where it keeps ``retry_clearance``
(``extra_retries``); else, and before the opening's end, by swing-rti's late replan.
A replan from the measured state (swing-rti's, towards the chosen spacing's gait) knows no
obstacles: it is taken only when it keeps the clearance, else the library's swing stays
(``extra_replans_rejected``).
At the line's end (no spacing reaches the line) the robot rests: the shoulder's rate is damped
(``rest_damping``). A grasp from which no sequence reaches the end (a miss no retry recovered)
strands the robot: it rests too, with the status ``stranded`` and the point in its detail and in
``extra_stranded_at_x`` (the run's ``stranded_at_m``, health "failed").
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from cablesim.errors import SettingsError, SolverError
from cablesim.protocol import Status
from cablesim.robots.brachiation.dynamics import BrachiationModel
from cablesim.setting_fields import nested, setting
from controllers.brachiation import grasp_sequence
from controllers.brachiation.catch_window import CatchWindow
from controllers.brachiation.gait_schedule import GaitSchedule
from controllers.brachiation.grasp_choice import Choice, GridGeometry, LineView, still_passes, swing_clearance
from controllers.brachiation.grasp_sequence import (
    CHANGE_WEIGHT,
    FRAGILE_SHORT_WEIGHT,
    FRAGILE_WEIGHT,
    GraspSequence,
    LineGraph,
    Stranded,
)
from controllers.brachiation.swing_controller import SwingController
from controllers.brachiation.swing_library import LibrarySettings, SwingLibrary
from controllers.brachiation.swing_plan import SwingPlan
from controllers.brachiation.swing_rti import SwingRtiSettings

CHOICE_BUDGET_S = 1e-3  # per tick, for the next grasp's choice during a swing
MISS_AFTER = 0.1  # s past a swing's end without a catch: missed, even with the hand still rising
SNAP = 0.01  # m: a spacing made this near a grid spacing is taken as it (the grasp lands mm off)


def _progress(what: str, done: int, total: int) -> None:
    """One line when a library is first planned, and one per tenth of it (minutes; cached)."""
    if done == 1 or done == total or done % max(total // 10, 1) == 0:
        print(f"swing-line: planning the swing library: {done}/{total} {what}", file=sys.stderr, flush=True)


@dataclass(frozen=True)
class SwingLineSettings(SwingRtiSettings):
    preferred_spacing: float = setting(
        0.7, "the spacing chosen where the obstacles allow (the gait of swing-rti's default)", "m", 0.1, 2.0
    )
    clearance_margin: float = setting(
        0.04, "along a chosen swing every link capsule stays this far from every obstacle", "m", 0.0, 0.5
    )
    clearance_floor: float = setting(
        0.03,
        "a grasp from which no swing keeps clearance_margin takes the best that keeps this much rather "
        "than strand (its first swing only; the sequence on keeps the margin)",
        "m",
        0.0,
        0.5,
    )
    retry_clearance: float = setting(
        0.01,
        "after a missed catch the library's retry is taken where it keeps this much from every obstacle "
        "(what follows otherwise, the late replan, knows no obstacles)",
        "m",
        0.0,
        0.5,
    )
    catch_window: bool = setting(
        True,
        "on a rigid line the gripper closes only where a catch has a sequence of grasps on (read off "
        "the grasp search's cost to go about each chosen point); off: anywhere the catch rule allows",
    )
    grasp_tolerance: float = setting(
        0.03,
        "a chosen grasp point has this much free line either side (the catch lands near it)",
        "m",
        0.0,
        0.3,
    )
    change_weight: float = setting(
        CHANGE_WEIGHT,
        "grasp search: a grasp's cost per metre its spacing changes (beside its distance from the preferred)",
        "1",
        0.0,
        100.0,
    )
    fragile_weight: float = setting(
        FRAGILE_WEIGHT,
        "grasp search: a grasp's cost where a catch one cell (5 cm) past it would be stranded",
        "m",
        0.0,
        100.0,
    )
    fragile_short_weight: float = setting(
        FRAGILE_SHORT_WEIGHT,
        "grasp search: a grasp's cost where a catch one cell (5 cm) short of it would be stranded",
        "m",
        0.0,
        100.0,
    )
    rest_damping: float = setting(
        2.0, "at the line's end: the shoulder torque -k theta2_dot", "N m s/rad", 0.0, 100.0
    )
    library: LibrarySettings = nested(
        LibrarySettings, "the swing library (controllers/brachiation/swing_library.py)"
    )


class LineSource:
    """The swing source of ``swing-line`` (the module docstring): the gait schedule's opening,
    then each phase the library's swing to the grasp chosen around the obstacles, its retry
    after a miss, and no plan (rest) where no grasp is left."""

    plans_ahead = False  # the library serves the next swing: nothing is planned before the catch

    def __init__(self, model: BrachiationModel, settings: SwingLineSettings, error):
        if model.reachable_spacing is None:
            raise SettingsError(
                "swing-line needs the robot's measured reachable spacing (the MJCF's reachable_spacing)"
            )
        try:
            self.spacing_range = settings.library.spacing_range(model.reachable_spacing)
        except ValueError as exc:
            raise SettingsError(f"controller.{exc}") from None
        self.model, self.settings = model, settings
        self.opening = GaitSchedule(model, settings, error)
        self.libraries: dict[int, SwingLibrary] = {}
        self.told: tuple[float, str] | None = None  # the opening's change last said
        self.reset()

    @property
    def cache_hit(self) -> bool:
        return self.opening.cache_hit and self.libraries_cached

    def reset(self) -> None:
        self.target_x: float | None = None
        self.opening_step: float | None = None  # the opening's spacing, where not the task's
        self.opening_x: float | None = None  # and its grasp point
        self.fixed = np.zeros(2)
        self.fixed_hand = 1
        self.rejected = 0
        self.retries = 0
        self.hand_height = np.nan  # the free hand's height at the last tick
        self.no_retry: SwingPlan | None = None  # the plan whose miss has no retry
        self.ahead: Any = None  # the next grasp's sequence in progress (a generator), and its result
        self.ahead_result: GraspSequence | Stranded | None = None
        self.catch = CatchWindow()  # where the hand may close
        self.stranded: Stranded | None = None
        self.current: tuple[dict[int, SwingPlan], float] | None = None  # the library's gaits, spacing
        self.opening.reset()

    # -- plans -----------------------------------------------------------------------------
    def prepare(self, obs) -> tuple[int, np.ndarray, float]:
        """The opening, the view of the line and the libraries (planned once, cached)."""
        warm_up = self.opening.prepare(obs)
        m, s = self.model, self.settings
        assert m.capsules is not None  # a robot with a reachable spacing has its link capsules
        self.view = LineView(
            m.obstacles, np.asarray(obs.keep_out), float(obs.line_end),
            float(obs.fixed_hand_position[1] + obs.target_relative[1]), m.capsules, s.clearance_margin,
            s.grasp_tolerance, float(obs.catch_band), float(obs.catch_radius), s.clearance_floor,
        )  # fmt: skip
        built: dict = {}
        for hand, chain in m.chains.items():
            if chain not in built:
                built[chain] = SwingLibrary.build(
                    chain, m.torque_max, m.theta_max, s.planner, self.spacing_range, s.library, _progress
                )
            self.libraries[hand] = built[chain]
        geometry = {id(lib): GridGeometry(lib, m.capsules) for lib in built.values()}
        self.grids = {hand: geometry[id(lib)] for hand, lib in self.libraries.items()}
        self.libraries_cached = all(lib.cache_hit for lib in built.values())
        self.graph = LineGraph(  # a moving line's catches land 10 cm off: aimed at spacings
            self.grids, self.view, s.change_weight, s.fragile_weight, s.fragile_short_weight,
            aim_at_cells=obs.line_under_fixed is None,
        )  # fmt: skip
        return self._choose_opening(obs, warm_up)

    def _choose_opening(self, obs, warm_up: tuple[int, np.ndarray, float]) -> tuple[int, np.ndarray, float]:
        """Before the run: the task's opening where a sequence of grasps leads on from its last
        grasp; else the opening of the library spacing nearest the task's from which one does
        (planned now, cached); else the layout is refused with the task's stretch named."""
        refusal = self._refusal(obs, len(self.opening.opening))
        if refusal is None:
            return warm_up
        task_step = self.opening.goal(obs.fixed_hand)[1]
        for step in sorted(map(float, self.graph.spacings), key=lambda x: (abs(x - task_step), -x)):
            if abs(step - task_step) < 1e-9 or self._refusal(obs, len(self.opening.opening), step):
                continue  # screened with the task's opening's length before one is planned
            try:
                warm_up = self.opening.prepare(obs, step)
            except SolverError:
                continue
            if self._refusal(obs, len(self.opening.opening)) is None:
                self.opening_step = step
                if self.told != (step, refusal):  # once a layout, not at each reset
                    self.told = (step, refusal)
                    print(
                        f"swing-line: the opening grasps {step:g} m apart (from task.grasp_step's "
                        f"{task_step:g} m, {refusal})",
                        file=sys.stderr,
                        flush=True,
                    )
                return warm_up
        lo, hi = self.spacing_range
        raise SettingsError(
            f"swing-line: task.obstacles: {refusal}; no opening of another library spacing "
            f"({lo:g} to {hi:g} m) fits either"
        )

    def _refusal(self, obs, count: int, step: float | None = None) -> str | None:
        """Why an opening of ``count`` grasps ``step`` apart (None: the planned opening's) does
        not fit the layout: a grasp point of it on an obstacle's keep-out, or no sequence of
        grasps from its last grasp to the line's end (the same search the controller makes at
        every grasp); None where it fits."""
        step = self.opening.goal(obs.fixed_hand)[1] if step is None else step
        x0 = float(obs.fixed_hand_position[0])
        for k in range(1, count + 1):
            if not self.view.point_free(x0 + k * step):
                return (
                    f"the opening's grasp {k} at x = {x0 + k * step:.3g} m ({step:g} m apart) is on an "
                    "obstacle or its margin"
                )
        start = np.asarray(obs.fixed_hand_position, dtype=float) + np.array([count * step, 0.0])
        hand = obs.fixed_hand if count % 2 == 0 else 3 - obs.fixed_hand
        if self.graph.last_grasp(float(start[0])):
            return None
        found = grasp_sequence.plan_to_end(self.graph, step, start, hand, self.settings.preferred_spacing)
        return found.line(self.view) if isinstance(found, Stranded) else None

    def goal(self, hand: int) -> tuple[SwingPlan, float]:
        """The chosen spacing's gait after the opening (the opening's before)."""
        if self.current is None:
            return self.opening.goal(hand)
        gaits, spacing = self.current
        return gaits[hand], spacing

    def phase_plan(self, obs, x_meas: np.ndarray, first: bool) -> SwingPlan | None:
        """The opening's plan, then the library's swing from the spacing just made to the one
        chosen (None: no grasp left on the line, rest)."""
        self.fixed = np.asarray(obs.fixed_hand_position, dtype=float)
        self.fixed_hand = obs.fixed_hand
        if obs.line_under_fixed is not None:  # a moving line: the hand where it is on the line, the
            # line drawn at the view's height (the obstacles ride on it)
            self.fixed = np.array([self.fixed[0], self.view.line_y + self.fixed[1] - obs.line_under_fixed])
        if obs.grasps < len(self.opening.opening) or first:
            self.target_x = None
            if self.opening_step is not None:
                self.opening_x = float(self.fixed[0]) + self.opening_step
            return self.opening.phase_plan(obs, x_meas, first)
        made = self._on_grid(float(obs.fixed_hand_position[0] - obs.free_hand_position[0]))
        if self.graph.last_grasp(float(self.fixed[0])):
            return None  # the line's end
        choice = self._ahead_choice(obs.fixed_hand, made)
        if choice is None:  # none made ahead, or it no longer fits: search from the grasp as made
            found = grasp_sequence.plan_to_end(
                self.graph, made, self.fixed, obs.fixed_hand, self.settings.preferred_spacing
            )
            if isinstance(found, Stranded):
                self.stranded = found
                return None
            choice = Choice(found.first, found.clearance)
        spacing = choice.spacing
        self.made = made
        self.current = ({hand: lib.gait(spacing) for hand, lib in self.libraries.items()}, spacing)
        plan = self.libraries[obs.fixed_hand].swing(made, spacing)
        self.target_x = float(self.fixed[0] + spacing)
        ahead = np.array([self.target_x, self.fixed[1]])  # the grasp this swing will make
        self.ahead = grasp_sequence.search(
            self.graph, spacing, ahead, 3 - obs.fixed_hand, self.settings.preferred_spacing
        )
        self.ahead_result = None
        self.catch.clear()
        return plan

    def _on_grid(self, made: float) -> float:
        """The spacing just made, as the nearest grid spacing where it is within SNAP of one: the
        library's swing from that row (the one the grasp search planned with), which the tracker
        takes from the state a few mm off; else as made (interpolated)."""
        spacings = self.graph.spacings
        k = int(np.argmin(np.abs(spacings - made)))
        return float(spacings[k]) if abs(spacings[k] - made) <= SNAP else made

    def _ahead_choice(self, hand: int, made: float) -> Choice | None:
        """The first grasp of the sequence searched during the last swing (from the grasp it
        planned), if the search is complete and the swing to its point still passes from the
        grasp as made."""
        if self.ahead is not None or not isinstance(self.ahead_result, GraspSequence):
            return None  # none, its search did not finish, or it found none from the planned grasp
        found = self.ahead_result  # aimed at its first point (a cell's) from the grasp as made
        spacing = found.points[0] - float(self.fixed[0]) if self.graph.aim_at_cells else found.first
        choice = Choice(spacing, found.clearance)
        return choice if still_passes(self.grids[hand], choice, made, self.fixed, self.view) else None

    def at_rest(self) -> tuple[Status, str]:
        """Why there is no plan: the line's end, or stranded short of it."""
        if self.stranded is None:
            return Status.OK, "the line's end: resting"
        return (
            Status.STRANDED,
            f"stranded at x = {float(self.fixed[0]):.3g} m: {self.stranded.line(self.view)}",
        )

    def target_relative(self, obs) -> np.ndarray:
        """The chosen grasp point relative to the fixed hand (the opening's in the opening)."""
        if self.target_x is None:
            if self.opening_step is not None:
                return np.array([self.opening_step, obs.target_relative[1]])
            return self.opening.target_relative(obs)
        return np.array([self.target_x - obs.fixed_hand_position[0], obs.target_relative[1]])

    def accepts(self, plan: SwingPlan) -> bool:
        """A replan knows no obstacles: taken only where it keeps the clearance."""
        if plan.kind == "replan" and swing_clearance(plan, self.fixed, self.view) < self.view.margin:
            self.rejected += 1  # it would touch an obstacle: the library's swing stays
            return False
        return True

    def missed(self, obs, plan: SwingPlan | None, t_plan: float) -> tuple[SwingPlan, float] | None:
        """After a missed catch, the library's retry for this spacing, its time from the end of
        the swing that missed, where it keeps ``retry_clearance``."""
        height, self.hand_height = self.hand_height, float(obs.free_hand_position[1])
        if self.target_x is None or plan is None or plan is self.no_retry:
            return None
        late = obs.t - t_plan - plan.duration
        if late <= 0 or (self.hand_height >= height and late <= MISS_AFTER):
            return None
        retry = self.libraries[obs.fixed_hand].retry(self.made, self.goal(obs.fixed_hand)[1])
        if retry is None or swing_clearance(retry, self.fixed, self.view) < self.settings.retry_clearance:
            self.no_retry = plan  # not asked again for this plan: the late replan follows
            return None
        self.retries += 1
        return retry, t_plan + plan.duration

    def tick(self) -> None:
        """The next grasp's choice, a few steps a tick (CHOICE_BUDGET_S), then its catch window."""
        deadline = time.perf_counter() + CHOICE_BUDGET_S
        while self.ahead is not None and time.perf_counter() < deadline:
            try:
                next(self.ahead)
            except StopIteration as done:
                self.ahead, self.ahead_result = None, done.value
                if self.settings.catch_window and self.graph.aim_at_cells and self.target_x is not None:
                    self.catch.start(
                        self.graph, self.fixed, 3 - self.fixed_hand, self.target_x,
                        self.settings.preferred_spacing, self._on_grid,
                    )  # fmt: skip
        self.catch.advance(deadline)

    def catch_window(self) -> tuple[float, float] | None:
        """Where the hand may close: the chosen point's window once searched (None: anywhere)."""
        return self.catch.interval if self.target_x is not None else None

    def grasp_x(self) -> float | None:
        return self.opening_x if self.target_x is None else self.target_x

    def extra(self) -> dict[str, float]:
        window = self.catch_window()
        return {
            "grasp_target_x": np.nan if self.target_x is None else self.target_x,
            "catch_window_lo": np.nan if window is None else window[0],
            "catch_window_hi": np.nan if window is None else window[1],
            "replans_rejected": float(self.rejected),
            "retries": float(self.retries),
            "stranded_at_x": np.nan if self.stranded is None else float(self.fixed[0]),
        }


class SwingLineController(SwingController):
    """The line source tracked by RTI (the composition of the module docstring)."""

    Settings = SwingLineSettings

    def __init__(self, model: BrachiationModel, settings: SwingLineSettings, period: float):
        super().__init__(model, settings, period, LineSource)
