"""Offline planning of one brachiation swing by trajectory optimization (paper 001's robot; the
AcroMonk / RicMonk route: solve the hard problem once, track it in real time).

Multiple shooting over N stages of RK4 (eq. 3) with a free swing time T, in the fixed hand's
chain coordinates, with the line at height h above the fixed hand:

    minimize    sum_k (u_k^2 + w_b body_rate_k^2) T/N + w_t T + w_i |d/dt hand(x_N)|^2
    subject to  x_{k+1} = F(x_k, u_k, T/N)                          (eq. 3, RK4)
                hand(x_N) = (d, h - depth)                          (the grasp point)
                |u_k| <= u_max, |theta2_k| <= theta_max - margin    (motor, shoulder stop)
                hand_y(x_k) <= l(x_k) - clearance sin(pi k / N)     (never above the line)
                hand_y(x_k) <= l(x_k) - approach_depth, k >= N / 2  (no catch before the end)
                T_min <= T <= T_max

where l(x) = h + slope (hand_x(x) - d) is the line through the grasp point: level (slope 0)
on a rigid line, the chord of a sagging one (cablesim/robots/brachiation/flexible_line.py).
The swing ends where the hand enters the catch band (``depth`` below the line, inside the
robot's 2 cm band, at the target's x; until then, over the second half, it stays
``approach_depth`` below): the catch rule grasps the hand there, with the velocity it has; the impact (both
hands held, :func:`post_grasp_state`) and the switch of coordinates give the next swing's
start. Starts: ``gait``, the periodic swing, x_0 = post_grasp_state(x_N) up to whole turns,
with h = depth (the last grasp was made ``depth`` below the line), so the same plan serves
every swing of that spacing; ``entry`` from a given state (a paper start pose at rest, h = 0),
``transition`` from one gait's start to another spacing's catch (the swing library of
:mod:`controllers.brachiation.swing_library`: the gait's own bounds and times) and ``replan``
from a measured state, all three steered towards the (next) gait's catch state by
``end_weight |(theta3, theta3_dot) after the grasp - the gait's start's|^2`` (a penalty, not an
equality: from rest the gait's body swing is not always reachable in one swing). Plans are
cached (the user cache folder, ``swing-plans/``) keyed by the chain's parameters, the start,
the spacing, the line height and these settings.
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass, replace

import numpy as np

from cablesim.cache import cache_key, cache_path, load_arrays, save_arrays
from cablesim.errors import SolverError
from cablesim.lazy import lazy_module
from cablesim.robots.brachiation.dynamics import LinkChain, free_hand_position, mass_matrix
from cablesim.robots.brachiation.dynamics_symbolic import NX, hand_velocity, step_function
from cablesim.setting_fields import setting

ca = lazy_module("casadi")

FORMAT_VERSION = 6
SWING_KINDS = ("gait", "entry", "transition", "replan")
TURN_MASK = np.array([1.0, 0.0, 1.0, 0.0, 0.0, 0.0])  # theta1 and theta3 wind; theta2 has stops


def whole_turns(x: np.ndarray, x_ref: np.ndarray) -> np.ndarray:
    """The whole turns of theta1 and theta3 that bring ``x_ref`` nearest to ``x``."""
    return np.round((x - x_ref) / (2 * np.pi)) * 2 * np.pi * TURN_MASK


SLACK_WEIGHT = 1e5  # replan: on the squared violation of the line bound (m^-2)


@dataclass(frozen=True)
class PlannerSettings:
    stages: int = setting(60, "N, shooting stages of one swing", "", 10, 400)
    substeps: int = setting(2, "RK4 steps per stage", "", 1, 10)
    time_weight: float = setting(5.0, "weight on the swing time against the effort", "N^2 m^2", 0.0, 1e6)
    t_min: float = setting(0.6, "shortest swing", "s", 0.1, 10.0)
    t_max: float = setting(3.0, "longest swing", "s", 0.2, 20.0)
    limit_margin: float = setting(0.1, "kept from the shoulder stop", "rad", 0.0, 1.0)
    clearance: float = setting(
        0.05, "mid-swing depth of the free hand below the line (a sine from end to end)", "m", 0.0, 0.5
    )
    end_weight: float = setting(1e4, "entry / replan: pull towards the gait's catch state", "", 0.0, 1e8)
    depth: float = setting(0.012, "the grasp point below the line (inside a 2 cm catch band)", "m", 0.0, 0.5)
    entry_approach_depth: float = setting(
        0.03, "the same for the opening's swings (larger motions, larger tracking errors)", "m", 0.0, 0.5
    )
    approach_depth: float = setting(
        0.022, "over the swing's second half the free hand stays this far below the line", "m", 0.0, 0.5
    )
    impact_weight: float = setting(10.0, "on the free hand's speed at the grasp", "N^2 s^2", 0.0, 1e6)
    body_rate_weight: float = setting(
        1.0, "on the body's absolute rate along the swing (no whipping or winding)", "N^2 m^2 s^2", 0.0, 1e6
    )
    entry_t_max: float = setting(6.0, "longest entry swing (from rest it may have to pump)", "s", 0.2, 30.0)
    tol: float = setting(1e-8, "IPOPT tolerance", "", 1e-12, 1e-2)
    max_iter: int = setting(3000, "IPOPT iterations", "", 10, 100000)
    wall_time_cap: float = setting(0.3, "wall-time cap of a replan's IPOPT run", "s", 0.01, 600.0)
    replan_max_iter: int = setting(
        150, "IPOPT iterations of a replan (it must land within a swing)", "", 5, 100000
    )


@dataclass
class SwingPlan:
    """A planned swing: node times from the swing's start, states (N+1, 6), inputs (N,)."""

    times: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    spacing: float
    kind: str
    line: float = 0.0  # the line's height above the fixed hand (m)
    cache_hit: bool = False
    slope: float = 0.0  # the line's rise per metre it was planned for (0: level)

    @property
    def target(self) -> np.ndarray:
        """The target grasp point relative to the fixed hand: on the line, ``spacing`` ahead."""
        return np.array([self.spacing, self.line])

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def in_turns_of(self, x: np.ndarray) -> SwingPlan:
        """This plan shifted by the whole turns that bring its start nearest ``x``."""
        return replace(self, states=self.states + whole_turns(x, self.states[0]))

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """States (linear between nodes) and inputs (held per stage) at times ``t`` from the
        swing's start; past the end, the end state and the last input."""
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.times[-1])
        xs = np.column_stack([np.interp(t, self.times, self.states[:, i]) for i in range(NX)])
        idx = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, self.inputs.size - 1)
        return xs, self.inputs[idx]

    def mean_input(self, edges: np.ndarray) -> np.ndarray:
        """The input averaged over each interval between consecutive ``edges`` (times from the
        swing's start; past the end, the last input)."""
        steps = np.diff(self.times)
        area = np.concatenate([[0.0], np.cumsum(self.inputs * steps)])

        def integral(t):
            t = np.clip(t, 0.0, None)
            inside = np.interp(np.minimum(t, self.times[-1]), self.times, area)
            return inside + self.inputs[-1] * np.maximum(t - self.times[-1], 0.0)

        edges = np.asarray(edges, dtype=float)
        return (integral(edges[1:]) - integral(edges[:-1])) / np.diff(edges)


def switch_state(x):
    """S of a grasp in the chain's coordinates (before wrapping): the caught hand becomes the
    fixed one (cablesim.robots.brachiation.dynamics.switch_map, written for CasADi too)."""
    t1, t2, t3, d1, d2, d3 = (x[i] for i in range(NX))
    return [t1 + t2 + np.pi, -t2, t3 - t2 - np.pi, d1 + d2, -d2, d3 - d2]


def post_grasp_state(chain: LinkChain, x: np.ndarray) -> np.ndarray:
    """The state just after the free hand grasps at ``x``, in the new fixed hand's coordinates:
    the plastic impact (both hands held: the M-orthogonal projection of the rates onto
    J_hand theta_dot = 0, as the robot adapter does in MuJoCo), then the switch S, theta1 and
    theta3 wrapped to (-pi, pi]."""
    theta, rate = np.asarray(x[:3], float), np.asarray(x[3:], float)
    p1, p2 = theta[0], theta[0] + theta[1]
    s1, c1, s2, c2 = np.sin(p1), np.cos(p1), np.sin(p2), np.cos(p2)
    jac = np.array(
        [
            [-chain.l1 * s1 - chain.l2 * s2, -chain.l2 * s2, 0.0],
            [chain.l1 * c1 + chain.l2 * c2, chain.l2 * c2, 0.0],
        ]
    )
    m_inv_jt = np.linalg.solve(mass_matrix(chain, theta), jac.T)
    rate = rate - m_inv_jt @ np.linalg.solve(jac @ m_inv_jt, jac @ rate)
    new = np.array(switch_state(np.concatenate([theta, rate])), dtype=float)
    new[[0, 2]] = np.pi - np.mod(np.pi - new[[0, 2]], 2 * np.pi)
    return new


def _post_grasp_symbolic(chain: LinkChain, x):
    """:func:`post_grasp_state` before wrapping, as a CasADi expression."""
    theta, rate = x[:3], x[3:]
    hand = free_hand_position(chain, theta, ca)
    jac = ca.jacobian(hand, theta)
    m_inv_jt = ca.solve(mass_matrix(chain, theta, ca), jac.T)
    rate = rate - m_inv_jt @ ca.solve(jac @ m_inv_jt, jac @ rate)
    return ca.vertcat(*switch_state(ca.vertcat(theta, rate)))


def catch_guess(chain: LinkChain, spacing: float, theta_near: np.ndarray) -> np.ndarray:
    """Joint angles with the free hand at (spacing, 0), shoulder below the line, body hanging."""
    from controllers.brachiation.nmpc import catch_pose  # the NMPC's swing guess, one definition

    return catch_pose(chain, np.array([spacing, 0.0]), theta_near)


def plan_swing(
    chain: LinkChain,
    spacing: float,
    u_max: float,
    theta_max: float,
    settings: PlannerSettings,
    kind: str = "gait",
    start: np.ndarray | None = None,
    end_body: np.ndarray | None = None,
    guess: SwingPlan | None = None,
    cache: bool = True,
    line: float | None = None,
    slope: float = 0.0,
) -> SwingPlan:
    """Plan (or read from the cache) one swing; see the module text for ``kind``. ``line``: the
    line's height above the fixed hand at the grasp point (default: ``settings.depth`` for the
    gait, else 0), ``slope`` its rise per metre there. A replan from a measured state is one of a
    kind: ``cache=False`` keeps it out of the cache."""
    line = (settings.depth if kind == "gait" else 0.0) if line is None else float(line)
    if kind not in SWING_KINDS:
        raise ValueError(f"unknown swing kind {kind!r}")
    if kind != "gait" and start is None:
        raise ValueError(f"a {kind} swing needs a start state")
    key = cache_key(
        "swing",
        FORMAT_VERSION,
        asdict(chain),
        spacing,
        u_max,
        theta_max,
        asdict(settings),
        kind,
        None if start is None else np.round(np.asarray(start, float), 9).tolist(),
        None if end_body is None else np.round(np.asarray(end_body, float), 9).tolist(),
        round(line, 9),
        None if guess is None else np.round(guess.states, 9).tolist(),  # IPOPT finds the optimum near it
        *(() if slope == 0.0 else (round(slope, 9),)),  # a level line's plans keep their keys
    )
    path = cache_path("swing-plans", key, ".npz")
    saved = load_arrays(path, ("times", "states", "inputs")) if cache else None
    if saved is not None:
        times, states, inputs = saved["times"], saved["states"], saved["inputs"]
        return SwingPlan(times, states, inputs, spacing, kind, line, cache_hit=True, slope=slope)
    try:  # from the given guess (e.g. the gait), else from an interpolated one
        plan = _solve(chain, spacing, (line, slope), u_max, theta_max, settings, kind, start, end_body, guess)
    except SolverError:
        if guess is None:
            raise
        plan = _solve(chain, spacing, (line, slope), u_max, theta_max, settings, kind, start, end_body, None)
    if cache:
        save_arrays(path, {"times": plan.times, "states": plan.states, "inputs": plan.inputs})
    return plan


def _initial_guess(chain, spacing, settings, kind, start, guess):
    n = settings.stages
    if guess is not None:
        times = np.linspace(0.0, guess.duration, n + 1)
        xs, us = guess.sample(times)
        if start is not None:
            xs[0] = start
        return guess.duration, xs, us[:n]
    duration = 0.5 * (settings.t_min + settings.t_max)
    if start is None:  # gait: start from the switch of a catch pose at rest
        at_catch = np.concatenate([catch_guess(chain, spacing, np.array([-2.4, -1.6, 0.8])), np.zeros(3)])
        x0 = np.array(switch_state(at_catch), dtype=float)
        x0[[0, 2]] = np.mod(x0[[0, 2]] + np.pi, 2 * np.pi) - np.pi
    else:
        x0 = np.asarray(start, dtype=float)
    goal = catch_guess(chain, spacing, x0[:3])
    frac = np.linspace(0.0, 1.0, n + 1)[:, None]
    xs = np.zeros((n + 1, NX))
    xs[:, :3] = x0[:3] + frac * (goal - x0[:3])
    xs[:, 3:] = (goal - x0[:3]) / duration
    xs[0, 3:], xs[-1, 3:] = x0[3:], 0.0
    return duration, xs, np.zeros(n)


@functools.lru_cache(maxsize=8)
def _swing_nlp(chain: LinkChain, u_max: float, theta_max: float, settings: PlannerSettings, kind: str):
    """The NLP of one swing kind, built once per process. Parameters: the spacing, then for
    ``gait`` the whole turns added to theta1 and theta3 by the switch, else the start state (6)
    and the gait's catch body state (2) with its weight. ``replan`` starts from a measured
    state whose free hand may be moving up: its line bound is soft (a penalized slack)."""
    n = settings.stages
    step = step_function(chain, "rk4", settings.substeps)
    duration = ca.SX.sym("T")
    xs = [ca.SX.sym(f"x{k}", NX) for k in range(n + 1)]
    us = [ca.SX.sym(f"u{k}") for k in range(n)]
    slack = ca.SX.sym("s", n - 1) if kind == "replan" else None
    params = ca.SX.sym("p", 5 if kind == "gait" else 12)
    spacing, line, slope = params[0], params[-2], params[-1]
    dt = duration / n
    g, lbg, ubg = [], [], []

    def equal(expr):
        g.append(expr)
        lbg.extend([0.0] * expr.shape[0])
        ubg.extend([0.0] * expr.shape[0])

    for k in range(n):
        equal(xs[k + 1] - step(xs[k], us[k], dt))
        if k > 0:
            below = settings.clearance * np.sin(np.pi * k / n)
            if 2 * k >= n:  # the second half: below the catch band
                approach = settings.entry_approach_depth if kind == "entry" else settings.approach_depth
                below = max(below, approach)
            hand = free_hand_position(chain, xs[k][:3], ca)
            height = hand[1] - (line + slope * (hand[0] - spacing)) + below
            g.append(height if slack is None else height - slack[k - 1])
            lbg.append(-np.inf)
            ubg.append(0.0)
    equal(free_hand_position(chain, xs[n][:3], ca) - ca.vertcat(spacing, line - settings.depth))
    body_rates = ca.vertcat(*[x[3] + x[5] for x in xs[1:]])
    cost = (ca.sumsqr(ca.vertcat(*us)) + settings.body_rate_weight * ca.sumsqr(body_rates)) * dt
    cost += settings.time_weight * duration
    cost += settings.impact_weight * ca.sumsqr(hand_velocity(chain, xs[n][:3], xs[n][3:]))
    if kind == "gait":  # periodic: x_0 = the grasp's impact and switch of x_N, up to whole turns
        offset = ca.vertcat(2 * np.pi * params[1], 0.0, 2 * np.pi * params[2], 0.0, 0.0, 0.0)
        equal(xs[0] - (_post_grasp_symbolic(chain, xs[n]) - offset))
    else:
        equal(xs[0] - params[1:7])
        after = _post_grasp_symbolic(chain, xs[n])  # the next swing's start: its body angle and rate
        miss = ca.vertcat(after[2], after[5]) - params[7:9]
        cost += params[9] * ca.sumsqr(miss)  # towards the gait's catch: its body angle and rate
    if slack is not None:
        cost += SLACK_WEIGHT * ca.sumsqr(slack) + 1e2 * ca.sum1(slack)
    variables = [duration, *[ca.vertcat(xs[k], us[k]) for k in range(n)], xs[n]]
    if slack is not None:
        variables.append(slack)
    w = ca.vertcat(*variables)
    solver = ca.nlpsol(
        "swing",
        "ipopt",
        {"x": w, "f": cost, "g": ca.vertcat(*g), "p": params},
        {
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "print_time": False,
            "show_eval_warnings": False,  # a diverged iterate fails the solve, which is reported
            "ipopt.tol": settings.tol,
            "ipopt.max_iter": settings.replan_max_iter if kind == "replan" else settings.max_iter,
            **({"ipopt.max_wall_time": settings.wall_time_cap} if kind == "replan" else {}),
            "expand": True,
        },
    )
    inf, lim = np.inf, theta_max - settings.limit_margin
    x_lo, x_hi = [-inf, -lim, -inf, -inf, -inf, -inf], [inf, lim, inf, inf, inf, inf]
    t_max = settings.entry_t_max if kind == "entry" else settings.t_max
    lbw = [settings.t_min] + (x_lo + [-u_max]) * n + x_lo + ([0.0] * (n - 1) if slack is not None else [])
    ubw = [t_max] + (x_hi + [u_max]) * n + x_hi + ([inf] * (n - 1) if slack is not None else [])
    bounds = {"lbx": np.array(lbw), "ubx": np.array(ubw), "lbg": np.array(lbg), "ubg": np.array(ubg)}
    return solver, bounds


def _solve(chain, spacing, sloped, u_max, theta_max, settings, kind, start, end_body, guess) -> SwingPlan:
    n = settings.stages
    line, slope = sloped
    solver, bounds = _swing_nlp(chain, u_max, theta_max, settings, kind)
    t0, x_guess, u_guess = _initial_guess(chain, spacing, settings, kind, start, guess)
    if kind == "gait":
        switched = switch_state(x_guess[-1])
        turns = np.round((np.array(switched[:3]) - x_guess[0, :3]) / (2 * np.pi))
        params = [spacing, turns[0], turns[2], line, slope]
    else:
        body, weight = (end_body, settings.end_weight) if end_body is not None else (np.zeros(2), 0.0)
        body = np.array(body, dtype=float)  # in the turns the switch gives from the guess's end
        body[0] += 2 * np.pi * np.round((switch_state(x_guess[-1])[2] - body[0]) / (2 * np.pi))
        params = [spacing, *np.asarray(start, float), *np.asarray(body, float), weight, line, slope]
    w0: list[np.ndarray] = [
        np.array([t0]),
        *[np.append(x_guess[k], u_guess[k]) for k in range(n)],
        x_guess[n],
    ]
    if kind == "replan":
        w0.append(np.zeros(n - 1))
    sol = solver(x0=np.concatenate(w0), p=params, **bounds)
    stats = solver.stats()
    if not stats["success"]:
        raise SolverError(f"swing planner ({kind}, spacing {spacing} m) failed: {stats['return_status']}")
    z = np.asarray(sol["x"], dtype=float).ravel()
    total, body = z[0], z[1:]
    stride = NX + 1
    states = np.array([body[k * stride : k * stride + NX] for k in range(n + 1)])
    inputs = np.array([body[k * stride + NX] for k in range(n)])
    return SwingPlan(np.linspace(0.0, total, n + 1), states, inputs, spacing, kind, line, slope=slope)
