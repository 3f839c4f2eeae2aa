"""The grasp-sequence search of swing-line (controllers/brachiation/grasp_sequence.py) against
brute force over every sequence, on small layouts and a synthetic swing library: swings whose
free hand travels along an arc under the line from the released grasp to the next, with the
robot's own link capsules, and a landing table drawn at random per hand."""

from functools import cache

import numpy as np
import pytest

from cablesim.robots.brachiation.clearance import LinkCapsules
from cablesim.robots.brachiation.obstacles import Obstacle, keep_out
from controllers.brachiation.catch_window import cells_window
from controllers.brachiation.grasp_choice import LOOK_AHEAD_EXTRA, GridGeometry, LineView, swing_clearance
from controllers.brachiation.grasp_sequence import (
    CHANGE_WEIGHT,
    FRAGILE_SHORT_WEIGHT,
    FRAGILE_WEIGHT,
    SKIM_SLACK,
    GraspSequence,
    LineGraph,
    Stranded,
    leads_on,
    plan_to_end,
)

CAPSULES = LinkCapsules(l1=0.5, l2=0.5, arm_radius=0.02, body_length=0.5, body_radius=0.04)
SPACINGS = np.round(np.arange(0.4, 0.901, 0.1), 6)  # 0.4, 0.5, ..., 0.9 m
TOLERANCE = 0.1
CELL = 0.1  # the greatest common divisor of SPACINGS
PREFERRED = 0.7


class ArcSwing:
    """The free hand from (-a, 0) to (b, 0) along an arc 0.45 m under the line, steep at its ends (inverse
    kinematics of the two arms, the elbow-down branch), the body hanging."""

    def __init__(self, a: float, b: float, skim: float = 0.0):
        self.times = np.linspace(0.0, 1.0, 21)
        self.duration = 1.0
        self.a, self.b, self.skim = a, b, skim

    def sample(self, t):
        s = np.clip(np.asarray(t, dtype=float) / self.duration, 0.0, 1.0)
        x = -self.a + (self.a + self.b) * s
        y = -0.45 * np.sqrt(np.sin(np.pi * s))
        y = np.where(x >= self.b - self.skim, -0.005, y)  # skimming the line over its last ``skim``
        hand = np.stack([x, y], axis=1)
        d = np.linalg.norm(hand, axis=1)
        half = np.sqrt(np.maximum(0.25 - (d / 2) ** 2, 0.0))
        normal = np.stack([hand[:, 1], -hand[:, 0]], axis=1) / d[:, None]
        shoulder = hand / 2 + half[:, None] * np.where(normal[:, 1:2] < 0, normal, -normal)
        p1 = np.arctan2(shoulder[:, 1], shoulder[:, 0])
        p2 = np.arctan2(hand[:, 1] - shoulder[:, 1], hand[:, 0] - shoulder[:, 0])
        theta = np.stack([p1, p2 - p1, -np.pi / 2 - p1], axis=1)
        return np.concatenate([theta, np.zeros_like(theta)], axis=1), None


class ArcLibrary:
    """What the search reads of a swing library, with arc swings and a given landing table."""

    class settings:
        landing_tolerance = TOLERANCE

    def __init__(self, landing: np.ndarray, skim: np.ndarray | None = None):
        self.spacings, self.landing = SPACINGS, landing
        skim = np.zeros_like(landing) if skim is None else skim
        self.swings = {
            (i, j): ArcSwing(a, b, skim[i, j]) for i, a in enumerate(SPACINGS) for j, b in enumerate(SPACINGS)
        }

    @property
    def range(self):
        return float(SPACINGS[0]), float(SPACINGS[-1])

    def row(self, a: float) -> int:
        return int(np.argmin(np.abs(SPACINGS - a)))

    def usable(self, a: float, b: float) -> bool:
        return bool(self.landing[self.row(a), self.row(b)] <= TOLERANCE)

    def swing(self, a: float, b: float) -> ArcSwing:
        return self.swings[self.row(a), self.row(b)]


def layout(seed: int, count: int, catch: tuple[float, float] = (0.0, 0.0)):
    """``count`` obstacles from x = 1 m on, 0.45-0.8 m apart, the line ending 0.9 m past them;
    with a catch rule (band, radius), a quarter of the swings skim the line over their last 0.1 m
    (and nine pairs in ten land, not three in four)."""
    rng = np.random.default_rng(seed)
    obstacles, x = [], 1.0
    for _ in range(count):
        length = round(float(rng.uniform(0.08, 0.22)), 3)
        obstacles.append(Obstacle(round(x, 3), length, round(float(rng.uniform(0.03, 0.06)), 3)))
        x = obstacles[-1].end + float(rng.uniform(0.45, 0.8))
    line_end = round(obstacles[-1].end + 0.9, 3)
    view = LineView(
        tuple(obstacles), keep_out(tuple(obstacles), 0.05), line_end, 0.0, CAPSULES, 0.04, 0.03, *catch
    )
    m = len(SPACINGS)
    grids = {}
    for h in (1, 2):
        landing = (rng.random((m, m)) > (0.9 if catch[1] else 0.75)).astype(float)
        skim = rng.choice([0.0, 0.0, 0.0, 0.1], size=(m, m)) if catch[1] else None
        grids[h] = GridGeometry(ArcLibrary(landing, skim), CAPSULES)
    return view, grids


def brute_force(view: LineView, grids, made: float, x0: float, hand: int):
    """Every sequence from the grasp at x0, each swing tested directly, each early catch and
    neighbour followed on by recursion over exact positions (memoized, not discretised):
    (feasible, min cost, the first spacings of the cheapest sequences)."""

    @cache
    def leads_on(x: float, i: int, j: int, h: int) -> bool:  # the tests, not the search, memoized
        lib, b = grids[h].library, float(SPACINGS[j])
        pad = view.grasp_tolerance + LOOK_AHEAD_EXTRA
        point = x + b
        free = point + pad <= view.line_end and not any(
            za <= point + pad and point - pad <= zb for za, zb in view.keep_out
        )
        if not free or lib.landing[i, j] > TOLERANCE:
            return False
        return swing_clearance(lib.swings[i, j], np.array([x, 0.0]), view) >= view.margin + LOOK_AHEAD_EXTRA

    def early(x: float, i: int, j: int, h: int) -> list[float]:
        """The early catches of swing i -> j from x: where its planned hand is within the band
        (plus the slack) short of its point, each cell from the point back, where catchable."""
        swing, point = grids[h].library.swings[i, j], x + float(SPACINGS[j])
        states, _ = swing.sample(np.linspace(0.0, swing.duration, 2 * (len(swing.times) - 1) + 1))
        _, end, _ = CAPSULES.segments(states[:, :3])
        hand = end[:, 1, :] + [x, 0.0]
        near = (np.abs(hand[:, 1]) <= view.catch_band + SKIM_SLACK) & (hand[:, 0] < point)
        near &= hand[:, 0] >= point - view.catch_radius
        cells = int(np.ceil((point - hand[near, 0].min()) / CELL - 1e-9)) if near.any() else 0
        out = []
        for d in range(1, cells + 1):
            c = point - d * CELL
            if c <= view.line_end and not any(za <= c <= zb for za, zb in view.keep_out):
                out.append(c)
        return out

    def catchable(c: float) -> bool:
        return c <= view.line_end and not any(za <= c <= zb for za, zb in view.keep_out)

    def after(x: float, j: int, h: int, early_points: list[float]) -> float:
        """The worst cost on after a swing from x to x + s_j: its catch as planned (and a cost
        for each neighbour a cell off that would be stranded, more for the one short of it), and
        each early catch."""
        point = x + float(SPACINGS[j])
        worst = value(point, j, 3 - h)
        for c, weight in ((point - CELL, FRAGILE_SHORT_WEIGHT), (point + CELL, FRAGILE_WEIGHT)):
            made = int(np.argmin(np.abs(SPACINGS - (c - x))))
            if catchable(c) and not np.isfinite(value(c, made, 3 - h)):
                worst += weight
        for c in early_points:
            worst = max(worst, value(c, int(np.argmin(np.abs(SPACINGS - (c - x)))), 3 - h))
        return worst

    @cache
    def value(x: float, i: int, h: int) -> float:  # the least worst-case cost on from here
        x = round(x, 9)
        if x + SPACINGS[0] + view.grasp_tolerance + LOOK_AHEAD_EXTRA > view.line_end:  # no point fits
            return 0.0
        best = np.inf
        for j, b in enumerate(SPACINGS):
            if leads_on(x, i, j, h):
                cost = abs(b - PREFERRED) + CHANGE_WEIGHT * abs(b - SPACINGS[i])
                best = min(best, cost + after(x, j, h, early(x, i, j, h)))
        return best

    lib = grids[hand].library
    totals: dict[float, float] = {}
    row = int(np.argmin(np.abs(SPACINGS - made)))
    for j, b in enumerate(SPACINGS):
        b = float(b)
        point = x0 + b
        if not view.point_free(point) or not lib.usable(made, b):
            continue
        if swing_clearance(lib.swing(made, b), np.array([x0, 0.0]), view) < view.margin:
            continue
        worst = after(x0, j, hand, early(x0, row, j, hand))
        if np.isfinite(worst):
            totals[b] = abs(b - PREFERRED) + CHANGE_WEIGHT * abs(b - made) + worst
    if not totals:
        return False, np.inf, set()
    best = min(totals.values())
    return True, best, {b for b, c in totals.items() if c <= best + 1e-9}


@pytest.mark.parametrize("catch", [(0.0, 0.0), (0.02, 0.15)], ids=["at-the-point", "early-catches"])
@pytest.mark.parametrize("seed", range(12))
def test_the_search_finds_what_brute_force_finds(seed, catch):
    view, grids = layout(seed, count=3 + seed % 3, catch=catch)
    found = plan_to_end(LineGraph(grids, view), 0.7, np.array([0.0, 0.0]), 1, PREFERRED)
    feasible, cost, firsts = brute_force(view, grids, 0.7, 0.0, 1)
    assert isinstance(found, GraspSequence) == feasible
    if feasible:
        assert found.cost == pytest.approx(cost, abs=1e-9)
        assert found.first in firsts
        room = view.grasp_tolerance + LOOK_AHEAD_EXTRA
        assert found.points[-1] + SPACINGS[0] + room > view.line_end  # it ends at the line's end
        np.testing.assert_allclose(np.cumsum(found.spacings), found.points)
    else:
        assert isinstance(found, Stranded) and found.furthest_x < view.line_end


def test_both_outcomes_are_among_the_layouts():
    outcomes = set()
    for seed in range(16):
        view, grids = layout(seed, count=3 + seed % 3)
        outcomes.add(type(plan_to_end(LineGraph(grids, view), 0.7, np.array([0.0, 0.0]), 1, PREFERRED)))
    assert outcomes == {GraspSequence, Stranded}


def greedy_strands(view: LineView, grids, made: float, x0: float, hand: int) -> bool:
    """The one-grasp look-ahead swing-line used before: the spacing nearest the preferred whose
    swing is clear and from whose grasp some spacing is clear, then the same from there. True
    where it walks into a grasp with no way on short of the line's end."""
    x, i, h = x0, None, hand
    while x + SPACINGS[0] <= view.line_end:
        graph = LineGraph(grids, view)
        graph.cell_of(x)
        options = []
        for j, b in enumerate(SPACINGS):
            lib = grids[h].library
            if i is None:
                ok = view.point_free(x + b) and lib.usable(made, b)
                ok = ok and swing_clearance(lib.swing(made, b), np.array([x, 0.0]), view) >= view.margin
            else:
                ok = bool(graph.moves(graph.cell_of(x), h)[i, j])
            if ok:
                ahead = LineGraph(grids, view)
                n = ahead.cell_of(x + b)
                if x + b + SPACINGS[0] > view.line_end or ahead.moves(n, 3 - h)[j].any():
                    options.append((abs(b - PREFERRED), -b, j))
        if not options:
            return True
        _, negb, i = min(options)
        x, h = x - negb, 3 - h
    return False


def test_a_layout_that_strands_the_one_step_look_ahead_is_passed():
    for seed in range(200):
        view, grids = layout(seed, count=4)
        found = plan_to_end(LineGraph(grids, view), 0.7, np.array([0.0, 0.0]), 1, PREFERRED)
        if isinstance(found, GraspSequence) and greedy_strands(view, grids, 0.7, 0.0, 1):
            break
    else:
        pytest.fail("no layout among 200 strands the one-step look-ahead")
    graph, x, i, h = LineGraph(grids, view), found.points[0], 0, 2  # walk the sequence: each swing leads on
    i = int(np.argmin(np.abs(SPACINGS - found.spacings[0])))
    for b, nxt in zip(found.spacings[1:], found.points[1:], strict=True):
        j = int(np.argmin(np.abs(SPACINGS - b)))
        assert graph.moves(graph.cell_of(x), h)[i, j]
        x, i, h = nxt, j, 3 - h
    assert graph.last_grasp(x) and x + SPACINGS[0] + view.grasp_tolerance + LOOK_AHEAD_EXTRA > view.line_end


def test_the_stranded_line_names_the_stretch_and_the_range():
    view, grids = layout(0, count=3)
    wall = (Obstacle(1.2, 1.0, 0.05),)  # a metre with no grasp: past every spacing
    view = LineView(wall, keep_out(wall, 0.05), 3.0, 0.0, CAPSULES, 0.04, 0.03)
    found = plan_to_end(LineGraph(grids, view), 0.7, np.array([0.0, 0.0]), 1, PREFERRED)
    assert isinstance(found, Stranded) and found.blocking == (0,)
    text = found.line(view)
    assert "obstacle 0 (x 1.2 to 2.2 m)" in text and "spacing 0.4 to 0.9 m" in text
    assert f"from x = {found.furthest_x:.3g} m" in text and found.furthest_x < 1.2


def test_a_grasp_half_a_cell_off_reads_the_cell_behind_before_stranding(monkeypatch):
    """A grasp made about half a cell off (its nearest cell the one further on) whose nearest
    cell has no sequence on is searched from the cell behind it. Among the layouts there is one
    where that cell has one: the search finds it, its first swing clear from the grasp as made
    and its later swings each leading on in the graph from the cell behind."""
    from controllers.brachiation import grasp_sequence

    def search_from(view, grids, x0, nearest_only):
        graph = LineGraph(grids, view)
        plan_to_end(graph, 0.7, np.array([0.0, 0.0]), 1, PREFERRED)  # the cells: from -1 m, every 0.1 m
        if nearest_only:
            with monkeypatch.context() as patch:
                patch.setattr(grasp_sequence, "_start_cells", lambda graph, x0, n0: [n0])
                return graph, plan_to_end(graph, 0.7, np.array([x0, 0.0]), 1, PREFERRED)
        return graph, plan_to_end(graph, 0.7, np.array([x0, 0.0]), 1, PREFERRED)

    for seed in range(40):
        view, grids = layout(seed, count=4)
        for x0 in np.round(np.arange(0.06, 0.9, CELL), 6):  # 4 cm before a cell: nearest is ahead
            _, alone = search_from(view, grids, x0, nearest_only=True)
            graph, found = search_from(view, grids, x0, nearest_only=False)
            if isinstance(alone, Stranded) and isinstance(found, GraspSequence):
                break
        else:
            continue
        break
    else:
        pytest.fail("no layout among 40 has a grasp that only the cell behind it leads on from")
    first = float(found.spacings[0])
    lib = grids[1].library
    assert swing_clearance(lib.swing(0.7, first), np.array([x0, 0.0]), view) >= view.margin
    behind = graph.cell_of(x0) - 1
    # grid swing i, aimed at the cell's point (i plus the shift ahead), else at spacing i itself
    shift = graph.x_of(behind) - x0
    i = next(k for k, s in enumerate(SPACINGS) if min(abs(first - s - shift), abs(first - s)) < 1e-9)
    n, h = behind + int(round(SPACINGS[i] / CELL)), 2
    for b in found.spacings[1:]:
        j = int(np.argmin(np.abs(SPACINGS - b)))
        assert graph.moves(n, h)[i, j]
        n, i, h = n + int(round(b / CELL)), j, 3 - h
    assert graph.x_of(n) + SPACINGS[0] > view.line_end


def test_a_grasp_with_no_swing_at_the_margin_takes_one_at_the_floor():
    """A grasp made where no swing on keeps the clearance margin, but one keeps the floor: with
    a floor, the search takes that swing (its clearance between the floor and the margin, the
    sequence on from its point leading on in the graph); without one it is stranded there."""
    from dataclasses import replace

    for seed in range(40):
        view, grids = layout(seed, count=4)
        plain, graph = LineGraph(grids, view), LineGraph(grids, replace(view, clearance_floor=0.02))
        for x0 in np.round(np.arange(0.0, view.line_end - 1.0, 0.01), 6):  # the cells' tables kept
            fixed = np.array([x0, 0.0])
            if not isinstance(plan_to_end(plain, 0.7, fixed, 1, PREFERRED), Stranded):
                continue
            found = plan_to_end(graph, 0.7, fixed, 1, PREFERRED)
            if isinstance(found, GraspSequence):
                break
        else:
            continue
        break
    else:
        pytest.fail("no layout among 40 has a grasp that only the floor leads on from")
    assert 0.02 <= found.clearance < view.margin
    lib = grids[1].library
    assert swing_clearance(lib.swing(0.7, found.first), fixed, view) == pytest.approx(found.clearance)
    assert len(found.points) > 1  # the cells on, from the first swing's (its point's nearest)
    n = graph.cell_of(found.points[1] - found.spacings[1])
    i, h = int(np.argmin(np.abs(SPACINGS - found.first))), 2
    for b in found.spacings[1:]:
        j = int(np.argmin(np.abs(SPACINGS - b)))
        assert graph.moves(n, h)[i, j]
        n, i, h = n + int(round(b / CELL)), j, 3 - h


def test_every_catch_in_the_window_has_a_sequence_on():
    """The catch window about each layout's first grasp point: the point is in it, and a grasp
    anywhere in it (every centimetre) has a sequence on, searched from the grasp as made; the
    window stops short of the catch radius where a catch there would be stranded, on some layout
    (so the test is not vacuous)."""
    narrowed = checked = 0
    for seed in range(24):
        view, grids = layout(seed, count=3 + seed % 3, catch=(0.02, 0.3))
        graph = LineGraph(grids, view)
        found = plan_to_end(graph, 0.7, np.array([0.0, 0.0]), 1, PREFERRED)
        if not isinstance(found, GraspSequence) or len(found.points) < 2:
            continue
        target = found.points[0]
        window = cells_window(graph, 0.0, target, 2, view.catch_radius, PREFERRED)
        assert window is not None and window[0] <= target <= window[1]
        assert target - view.catch_radius - LOOK_AHEAD_EXTRA <= window[0]
        assert window[1] <= target + view.catch_radius + LOOK_AHEAD_EXTRA
        for x in np.arange(window[0], window[1] + 1e-9, 0.01):
            at = plan_to_end(graph, float(x), np.array([x, 0.0]), 2, PREFERRED)
            assert isinstance(at, GraspSequence), (seed, x)
            checked += 1
        short = graph.catchable(np.array([target - view.catch_radius]))[0]
        narrowed += bool(short and window[0] > target - view.catch_radius)
    assert checked > 50 and narrowed > 0


def test_leads_on_answers_as_the_search_does():
    """The exact test the catch window is widened with: True where the search from the grasp
    finds a sequence, False where it is stranded, at every 2 cm of the first metres of a layout."""
    answers = set()
    for seed in range(6):
        view, grids = layout(seed, count=4, catch=(0.02, 0.3))
        graph = LineGraph(grids, view)
        plan_to_end(graph, 0.7, np.array([0.0, 0.0]), 1, PREFERRED)  # the cost to go, from -1 m
        for x in np.arange(0.4, 2.5, 0.02):
            fixed = np.array([x, 0.0])
            steps = leads_on(graph, 0.7, fixed, 2, PREFERRED)
            while True:
                try:
                    next(steps)
                except StopIteration as done:
                    quick = done.value
                    break
            found = plan_to_end(graph, 0.7, fixed, 2, PREFERRED)
            assert quick == isinstance(found, GraspSequence), (seed, x)
            answers.add(quick)
    assert answers == {True, False}
