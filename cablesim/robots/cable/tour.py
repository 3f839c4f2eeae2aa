"""``task.reference=tour``: a closed tour of a robot's own wrench-feasible workspace, for any
cable robot. From the start (level), four waypoints are visited in turn and the platform comes
back to rest at the start after :data:`TOUR_S`: the path is the periodic quintic spline through
the start and the waypoints (C4: no jumps in jerk along it), and the time along it a quintic
rest-to-rest law (zero rate and acceleration at both ends).

The waypoints are chosen from the workspace the robot's own analysis computes: along four
directions (+x up, +y down, -x up, -y down: a tilted diamond around the start), each as far as
the level platform stays held with every tension at least :data:`TENSION_MARGIN` of its range
(or half the share the start allows, if less) inside its bounds
(:func:`~cablesim.robots.cable.wrench_zonotope.margins`), then :data:`REACH` of that; the whole
path is checked the same way and shrunk towards the start until it passes.
"""

from __future__ import annotations

import numpy as np

from cablesim.errors import SettingsError
from cablesim.robots.cable.dynamics import CableRobotDynamics, CableRobotParameters, structure_matrix_batch
from cablesim.robots.cable.wrench_zonotope import margins

TOUR_S = 10.0  # s
DIRECTIONS = np.array([[1.0, 0.0, 0.4], [0.0, 1.0, -0.4], [-1.0, 0.0, 0.4], [0.0, -1.0, -0.4]])
TENSION_MARGIN = 0.1  # share of each cable's tension range kept from its bounds along the tour, at
# most (at most half of what the start itself allows: a suspended robot's tensions are set by its weight)
REACH = 0.5  # share of the feasible reach along each direction that the tour goes
MAX_REACH = 0.2  # share of the anchors' smallest horizontal span: the tour's size at most
PATH_SAMPLES = 400


class TourReference:
    """The closed tour through ``waypoints`` (k, 6), the first and last the start, over
    [0, TOUR_S]."""

    t_start = 0.0
    t_end = TOUR_S

    def __init__(self, waypoints: np.ndarray):
        from scipy.interpolate import make_interp_spline

        self.waypoints = np.asarray(waypoints, dtype=float)
        knots = np.linspace(0.0, 1.0, len(self.waypoints))
        self._path = make_interp_spline(knots, self.waypoints, k=5, bc_type="periodic")
        self._d = [self._path.derivative(i) for i in (1, 2)]

    def sample(self, t):
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.t_end)
        s = t / self.t_end
        u = s**3 * (10 - 15 * s + 6 * s**2)
        du = 30 * s**2 * (1 - s) ** 2 / self.t_end
        ddu = 60 * s * (1 - s) * (1 - 2 * s) / self.t_end**2
        p, p1, p2 = self._path(u), self._d[0](u), self._d[1](u)
        return p, p1 * du[:, None], p2 * du[:, None] ** 2 + p1 * ddu[:, None]

    def pose_at(self, t: float) -> np.ndarray:
        return self.sample(t)[0][0]


def workspace_tour(
    params: CableRobotParameters, start: np.ndarray, without: tuple[int, ...] = ()
) -> TourReference:
    """The tour from the level pose at ``start`` (3,), :class:`SettingsError` where the robot's
    workspace holds no tour there. With ``without`` (cables from 1) it stays in the workspace of
    the robot without each of them too (a tour that survives that cable's failure)."""
    start = np.asarray(start, dtype=float)
    bad = [c for c in without if not 1 <= c <= params.n_cables]
    if bad:
        raise SettingsError(f"task.tour_without: cable {bad[0]} is not one of 1..{params.n_cables}")
    robots = [params] + [CableRobotDynamics(params).without([c - 1]).params for c in without]
    if any(p.n_cables < 6 for p in robots):
        raise SettingsError("task.tour_without: fewer than six cables left hold the platform in no workspace")
    weight = np.concatenate([-params.mass * params.gravity, np.zeros(3)])

    def held(share: float) -> bool:  # the level start, each tension this share of its range inside
        return bool(_inside(robots, start[None], weight, share)[0])

    if not held(0.0):
        raise SettingsError(
            "task.reference=tour: no tensions within the bounds hold the platform at its start"
        )
    low_share, high_share = 0.0, 0.5
    for _ in range(20):  # the largest share the start allows, by bisection
        mid = 0.5 * (low_share + high_share)
        low_share, high_share = (mid, high_share) if held(mid) else (low_share, mid)
    share = min(TENSION_MARGIN, 0.5 * low_share)
    box = np.ptp(params.anchors[:, :2], axis=0).min()
    longest = MAX_REACH * box
    steps = np.linspace(0.0, 1.0, 61)[1:]
    times = np.linspace(0.0, TOUR_S, PATH_SAMPLES)

    def inside(points: np.ndarray) -> np.ndarray:
        return _inside(robots, points, weight, share)

    corners = []
    for d in DIRECTIONS:
        unit = d / np.linalg.norm(d)
        ok = np.concatenate([[True], inside(start + longest * steps[:, None] * unit)])
        last_inside = (
            int(np.argmin(ok)) - 1 if not ok.all() else len(steps)
        )  # the step before the first outside
        reach = longest * (steps[last_inside - 1] if last_inside > 0 else 0.0)
        corners.append(start + REACH * reach * unit)
    points = np.array([start, *corners, start])
    for _ in range(10):
        tour = TourReference(np.hstack([points, np.zeros((len(points), 3))]))
        if inside(tour.sample(times)[0][:, :3]).all():
            break
        points = start + 0.8 * (points - start)
    else:
        raise SettingsError("task.reference=tour: no tour around the start stays in the workspace")
    if np.linalg.norm(points - start, axis=1).max() < 1e-3:
        raise SettingsError("task.reference=tour: the workspace around the start is too small for a tour")
    return tour


def _inside(robots, points: np.ndarray, weight: np.ndarray, share: float) -> np.ndarray:
    """Level poses at ``points`` held by every robot of ``robots``, each tension ``share`` of
    its range inside its bounds."""
    ok = np.ones(len(points), dtype=bool)
    for p in robots:
        kept = share * (p.tension_max - p.tension_min)
        jac = structure_matrix_batch(p, points, np.eye(3))
        w = np.broadcast_to(weight, (len(points), 6))
        ok &= margins(jac, w, p.tension_min + kept, p.tension_max - kept) >= 0
    return ok
