"""The brachiation NMPC (paper 001 §III-V): solvers against each other, presets, fallbacks,
the grasp supervisor's catch rule and impact projection, and closed-loop runs."""

import sys
import time
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest

from cablesim.api import assignments
from cablesim.errors import ControllerError, SettingsError, SolverError
from cablesim.protocol import Status
from cablesim.robots.brachiation import BrachiationRobot, BrachiationTask
from cablesim.robots.brachiation.settings import PAPER_AS_WRITTEN
from cablesim.runs import prepare
from cablesim.sinks.trace import TraceSink
from controllers.brachiation.nmpc_settings import NmpcSettings
from controllers.common.solver_guard import GuardedSolver

sys.path.insert(0, str(Path(__file__).parent))
from brachiation_variants import switchable_model  # noqa: E402

SIM1 = (-3 * np.pi / 4, -np.pi / 2, np.pi / 4)
MIRRORED_SIM1 = (-np.pi / 4, np.pi / 2, -np.pi / 4)  # hand 2 on the line 0.707 m ahead


# The paper's problem as written on the default robot (the paper scenarios' defaults moved to
# the paper-like robot, T = 0.4 s and RK4): the machinery tests below keep measuring it.
AS_WRITTEN = tuple(assignments(PAPER_AS_WRITTEN))


def as_written(scenario, sets=()):
    return [*AS_WRITTEN, *sets] if scenario in ("brachiation-sim1", "brachiation-sim2") else list(sets)


def first_tick(scenario, *sets):
    run = prepare(scenario, controller="nmpc", sets=as_written(scenario, sets))
    run.robot.reset(run.data)
    obs = run.robot.observe(run.data)
    run.controller.reset(obs)
    return run, obs, run.controller.step(obs)


def test_paper_preset_is_the_paper_problem():
    cfg = NmpcSettings(preset="paper").resolved()
    assert (cfg.horizon, cfg.integrator, cfg.q, cfg.r) == (4, "euler", 30.0, 0.15)
    assert cfg.terminal_weight == 0 and cfg.terminal_velocity_weight == 0 and cfg.limit_margin == 0
    # an explicit setting wins over the preset
    assert NmpcSettings(preset="paper", horizon=8).resolved().horizon == 8


@pytest.mark.parametrize("scenario", ["brachiation-sim1", "brachiation-traverse"])
def test_ipopt_fatrop_and_sqpmethod_agree_on_the_first_control(scenario):
    """The same OCP (paper preset on sim-1; the swing problem on traverse) solved by three NLP
    solvers: IPOPT and fatrop to 1e-5 relative (measured 1e-9), sqpmethod + qrqp to 1e-3
    (measured 1.3e-5 and 3.2e-5; its eigen-clip convexification stops on a slightly different
    iterate, and from a cold start on the swing problem it needs about 470 iterations)."""
    u = {}
    for solver in ("ipopt", "fatrop", "sqpmethod"):
        _, _, result = first_tick(scenario, f"controller.solver={solver}", "controller.max_iter=600")
        assert not result.failed, (solver, result.status)
        u[solver] = float(result.command[0])
    scale = max(1.0, abs(u["ipopt"]))
    assert abs(u["fatrop"] - u["ipopt"]) <= 1e-5 * scale
    assert abs(u["sqpmethod"] - u["ipopt"]) <= 1e-3 * scale


def test_gauss_newton_hessian_reaches_the_exact_solution():
    """On the paper's problem the Gauss-Newton Hessian (2 J'J of the cost residuals) converges
    to the exact-Hessian optimum (measured: equal first control to 1e-13, 12 vs 20 iterations)."""
    u = {}
    for hessian in ("exact", "gauss-newton"):
        _, _, result = first_tick(
            "brachiation-sim1",
            f"controller.hessian={hessian}",
            "controller.max_iter=500",
            "controller.tol=1e-9",
        )
        assert not result.failed
        u[hessian] = float(result.command[0])
    assert abs(u["gauss-newton"] - u["exact"]) <= 1e-6 * abs(u["exact"])


def test_prediction_honours_torque_bound():
    run, _, result = first_tick("brachiation-traverse")
    planned_torques = run.controller.plan[2]
    assert np.max(np.abs(planned_torques)) <= run.controller.model.torque_max + 1e-6
    assert abs(result.command[0]) <= run.controller.model.torque_max + 1e-6


def test_unconverged_solve_falls_back_to_the_last_plan():
    """max_iter = 1 cannot converge: the first tick applies its iterate, later ticks the last
    feasible plan, each counted as failed with the fallback in the status."""
    run, obs, first = first_tick("brachiation-sim1", "controller.max_iter=1")
    assert first.failed and first.status == Status.UNCONVERGED
    second = run.controller.step(replace(obs, t=obs.t + run.period))
    assert second.failed and second.status == Status.FALLBACK and "last plan" in second.detail
    assert run.controller.fallbacks == 1


def test_wall_time_cap_is_counted():
    run, obs, _ = first_tick("brachiation-sim1", "controller.wall_time_cap=1e-9")
    result = run.controller.step(replace(obs, t=obs.t + run.period))
    assert result.failed and result.status == Status.FALLBACK and "wall-time cap" in result.detail
    assert result.extra["fallback"] == 1.0


def test_sample_time_holds_the_torque_and_a_grasp_starts_a_new_sample():
    """controller.sample_time = 4 periods: ticks between samples repeat the last solve's torque
    (status ok, "held", no iterations); a switch solves at once; a non-multiple is refused."""
    run, obs, first = first_tick("brachiation-sim1", "run.period=0.1", "controller.sample_time=0.4")
    assert first.detail != "held" and first.solver_iterations > 0
    for k in (1, 2, 3):
        held = run.controller.step(replace(obs, t=obs.t + 0.1 * k))
        assert held.detail == "held" and held.solver_iterations == 0 and held.status == Status.OK
        assert held.command[0] == first.command[0]
    assert run.controller.step(replace(obs, t=obs.t + 0.4)).detail != "held"
    switched = run.controller.step(replace(obs, t=obs.t + 0.5, grasps=1))
    assert switched.detail != "held"
    with pytest.raises(SettingsError, match="not a multiple of the run period"):
        first_tick("brachiation-sim1", "run.period=0.1", "controller.sample_time=0.25")


# A state of brachiation-sim1 with the warm start only on its way into the fold: 0.36 s after
# its second grasp (t = 8.8 s, hand 1 fixed, 1.3 cm below the line, the target 1.44 m ahead).
FOLD_ENTRY = {
    "theta": np.array([-1.288251520314633, -2.756160349828511, 0.3059370461923381]),
    "theta_dot": np.array([1.40343162305163, 0.3972851267364728, -3.7977287861465836]),
    "target_relative": np.array([2.5102777257547206 - 1.070277725754721, 2.0 - 1.9866199274900564]),
}


def paper_sample(cold_starts: str):
    """brachiation-sim1's NMPC (its defaults but ``cold_starts``) solving at FOLD_ENTRY."""
    run = prepare("brachiation-sim1", controller="nmpc", sets=[f"controller.cold_starts={cold_starts}"])
    run.robot.reset(run.data)
    obs = replace(run.robot.observe(run.data), t=8.8, grasps=2, **FOLD_ENTRY)
    run.controller.reset(None)
    return run.controller, run.controller.step(obs)


def test_cold_starts_find_the_lower_cost_plan_where_the_warm_start_folds():
    """At FOLD_ENTRY the solve from the measured state held still (the phase's first guess)
    converges to a plan that costs 35 % more than the best of the three cold starts (torque
    held at -u_max, 0, +u_max; measured 385.9 against 285.5). The plan applied is the lowest of
    the solves run one start at a time, and it is a trajectory of the prediction model: a numpy
    RK4 of eq. (3) in 4 steps a stage, with its held torques, reaches each planned node (1e-6),
    and an adaptive integration (scipy) within RK4's truncation at T = 0.4 s while the body
    whips at 7 rad/s (measured 0.17 rad/s, 0.05 rad)."""
    from scipy.integrate import solve_ivp

    from cablesim.robots.brachiation.dynamics import state_derivative

    _, warm = paper_sample("")
    controller, best = paper_sample("-1,0,1")
    alone = [paper_sample(fraction)[1].cost for fraction in ("-1", "0", "1")]
    assert best.cost < 0.8 * warm.cost
    assert best.cost == pytest.approx(min(alone), rel=1e-6)
    assert best.extra["start"] == 1 + int(np.argmin(alone))
    times, xs, us, _ = controller.plan
    chain = controller.model.chains[1]
    for k, u in enumerate(us):
        dt = times[k + 1] - times[k]
        x, h = xs[k].copy(), dt / 4
        for _ in range(4):
            k1 = state_derivative(chain, x, u)
            k2 = state_derivative(chain, x + h / 2 * k1, u)
            k3 = state_derivative(chain, x + h / 2 * k2, u)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + state_derivative(chain, x + h * k3, u))
        assert np.max(np.abs(x - xs[k + 1])) < 1e-6, k
        exact = solve_ivp(
            lambda t, q, u=u: state_derivative(chain, q, u), (0.0, dt), xs[k], rtol=1e-10, atol=1e-10
        ).y[:, -1]
        assert np.max(np.abs(exact - xs[k + 1])) < 0.3, k


def test_cold_starts_are_fractions_of_the_torque_bound():
    with pytest.raises(SettingsError, match="cold_starts"):
        first_tick("brachiation-sim1", "controller.cold_starts=0,1.5")


def robot_at(theta, task: BrachiationTask, time=1.0, model=None):
    model = model or switchable_model()
    robot = BrachiationRobot(model, task)
    data = mujoco.MjData(model)
    robot.task = task
    robot.reset(data)
    robot.set_joints(data, theta)
    data.time = time
    mujoco.mj_forward(model, data)
    return robot, data


def test_catch_rule():
    strict = BrachiationTask(catch_target_radius=0.05)
    robot, data = robot_at(MIRRORED_SIM1, strict)
    assert robot.supervisor.catch_ready(data)  # 0.707 ahead, on the line, 7 mm from the 0.7 m target
    robot, data = robot_at(SIM1, strict)
    assert not robot.supervisor.catch_ready(data)  # on the line but behind the fixed hand
    robot, data = robot_at(MIRRORED_SIM1, BrachiationTask(catch_target_radius=0.05, grasp_step=0.6))
    assert not robot.supervisor.catch_ready(data)  # 10.7 cm from the target point
    robot, data = robot_at(MIRRORED_SIM1, BrachiationTask(catch_min_interval=2.0), time=1.0)
    assert not robot.supervisor.catch_ready(data)  # too soon after the last switch
    robot, data = robot_at(MIRRORED_SIM1, BrachiationTask(catch_min_advance=0.8))
    assert not robot.supervisor.catch_ready(data)
    lowered = (MIRRORED_SIM1[0] - 0.1, MIRRORED_SIM1[1], MIRRORED_SIM1[2])
    robot, data = robot_at(lowered, BrachiationTask())
    assert not robot.supervisor.catch_ready(data)  # hand below the line's tolerance band


def test_projected_impact_leaves_the_new_hand_at_rest():
    """Grasp hand 2 while it moves: after the projection its velocity is 0 to 1e-6 and over
    the next second (both pivots swapped, hand 1 released) it drifts less than 1 mm."""
    model = switchable_model()
    robot, data = robot_at(MIRRORED_SIM1, BrachiationTask(), time=0.0, model=model)
    robot.set_joints(data, dq=[1.5, -2.0, 3.0])
    mujoco.mj_forward(model, data)
    site = model.site("hand_2").id
    jac = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jac, None, site)
    assert np.linalg.norm(jac @ data.qvel) > 0.5
    robot.supervisor.grasp(data, 2, release=1, project=True)
    mujoco.mj_jacSite(model, data, jac, None, site)
    assert np.linalg.norm(jac @ data.qvel) < 1e-6
    grasp_point = data.site_xpos[site].copy()
    drift = 0.0
    while data.time < 1.0:
        mujoco.mj_step(model, data)
        drift = max(drift, np.linalg.norm(data.site_xpos[site] - grasp_point))
    assert drift < 1e-3


def closed_loop(scenario, *sets, duration=None):
    run = prepare(scenario, controller="nmpc", sets=as_written(scenario, sets), duration=duration)
    sink = TraceSink(None, run.info())
    outcome = run.simulate([sink])
    assert outcome.error is None, outcome.error
    return sink.metrics, sink.arrays


def assert_plant_limits(metrics):
    assert metrics["torque_max_abs_Nm"] <= 30.0 + 1e-9
    assert metrics["joint_limit_excess_max_rad"] <= 1e-3  # the MJCF stop's own compliance


@pytest.mark.slow
@pytest.mark.parametrize(("scenario", "grasps"), [("brachiation-sim1", 1), ("brachiation-sim2", 3)])
def test_paper_preset_makes_its_measured_grasps(scenario, grasps):
    """The paper as written on the default robot, deterministic 20 s runs: exactly their
    measured grasps (1 and 3)."""
    metrics, trace = closed_loop(scenario, duration=20.0)
    # the paper preset ran: N = 4 Euler stages of one control period (T = 0.1 s) each
    np.testing.assert_allclose(trace["extra_horizon_time_s"], 4 * 0.1, rtol=1e-12)
    assert metrics["grasps"] == grasps
    grasp_z = trace["event_z"][trace["event_kind"] == "grasp"]
    assert np.all(np.abs(grasp_z - float(trace["const_line_height"])) <= 0.02 + 1e-9)
    assert_plant_limits(metrics)


@pytest.mark.slow
def test_traverse_makes_its_strict_forward_grasps():
    """nmpc (swing preset, IPOPT) on the 60 s traverse: its 26 strict forward grasps, as measured
    with MuJoCo 4.2.0 and CasADi 3.8.2 (deterministic for one set of releases, not across them:
    27 is measured on MuJoCo 4.2.0 with the newer releases of the rest a fresh install gets)."""
    metrics, _ = closed_loop("brachiation-traverse")
    assert metrics["catch_rule"]["catch_target_radius"] == 0.05
    assert metrics["grasps"] in (26, 27)
    grasps = [e for e in metrics["events"] if e["kind"] == "grasp" and e["t"] > 0]
    xs = [e["x"] for e in grasps]
    assert all(b > a for a, b in zip(xs, xs[1:], strict=False))  # every grasp forward
    assert grasps[4]["t"] <= 60.0
    assert_plant_limits(metrics)


class SlowSolver:
    """Stands in for an NLP solver: sleeps ``x0`` seconds, then answers."""

    def __call__(self, **args):
        time.sleep(args["x0"])
        return {"x": np.array([args["x0"]])}

    def stats(self):
        return {"return_status": "ok", "success": True}


def test_solver_guard_kills_a_hanging_call_and_recovers():
    guard = GuardedSolver(SlowSolver(), timeout_s=0.5)
    try:
        start = time.perf_counter()
        sol, stats = guard(x0=30.0)
        assert sol is None and stats["return_status"] == "guard_timeout"
        assert time.perf_counter() - start < 5.0
        sol, stats = guard(x0=0.0)  # a fresh worker answers the next call
        assert stats["success"] and sol["x"][0] == 0.0
        assert guard.timeouts == 1
    finally:
        guard.close()


def test_a_controller_exception_stops_the_run_and_keeps_the_trace():
    run = prepare("brachiation-sim1", sets=as_written("brachiation-sim1"), duration=1.0)
    original = run.controller.step
    calls = {"n": 0}

    def failing(obs):
        calls["n"] += 1
        if calls["n"] == 4:
            raise ValueError("boom")
        return original(obs)

    run.controller.step = failing
    sink = TraceSink(None, run.info())
    outcome = run.simulate([sink])
    assert isinstance(outcome.error, ControllerError) and "ValueError" in str(outcome.error)
    assert sink.arrays["t"].size == 3


def test_grasp_events_are_in_the_trace_with_time_and_position():
    """brachiation-sim2 grasps with hand 2 at 0.61 s: the trace holds the grasp and the
    release, with the same times and positions as metrics.json's events."""
    run = prepare("brachiation-sim2", sets=as_written("brachiation-sim2"), duration=1.0)
    sink = TraceSink(None, run.info())
    run.simulate([sink])
    a = sink.arrays
    assert list(a["event_kind"]) == ["grasp", "release"]
    assert list(a["event_hand"]) == [2, 1]
    events = sink.metrics["events"]
    np.testing.assert_allclose(a["event_t"], [e["t"] for e in events])
    np.testing.assert_allclose(a["event_x"], [e["x"] for e in events])
    assert abs(a["event_z"][0] - 2.0) <= 0.02  # on the line, within the catch band


def test_generated_sqpmethod_gives_ipopts_first_control():
    """The paper preset's whole sqpmethod + qrqp solver as generated C (controller.codegen):
    its first control (a cold start, eigen-clip) equals IPOPT's to 1e-6 relative (measured
    7e-10)."""
    _, _, ipopt = first_tick("brachiation-sim1")
    run, _, generated = first_tick(
        "brachiation-sim1", "controller.solver=sqpmethod", "controller.codegen=true"
    )
    assert run.controller.ocps[1].compiled is not None
    assert not generated.failed and generated.detail == "generated sqpmethod"
    u, reference = float(generated.command[0]), float(ipopt.command[0])
    assert abs(u - reference) <= 1e-6 * max(1.0, abs(reference))


def test_warm_started_generated_sqpmethod_follows_ipopts_closed_loop():
    """The paper preset's warm-started ticks (the exact Hessian, not convexified) reach IPOPT's
    optima: over the first second of brachiation-sim1 (10 ticks) the generated solver's torques
    equal IPOPT's to 1e-5 N m (measured 1.6e-8), each tick converged."""
    torques = {}
    for solver, sets in (
        ("ipopt", []),
        ("generated", ["controller.solver=sqpmethod", "controller.codegen=true"]),
    ):
        run = prepare(
            "brachiation-sim1", controller="nmpc", sets=as_written("brachiation-sim1", sets), duration=1.0
        )
        sink = TraceSink(None, run.info())
        run.simulate([sink])
        assert sink.metrics["solver_failures"] == 0
        torques[solver] = sink.arrays["command"][:, 0]
    assert torques["generated"].size == 10
    np.testing.assert_allclose(torques["generated"], torques["ipopt"], rtol=0, atol=1e-5)


def test_sqpmethod_warm_starts_skip_the_convexification():
    """convexify=cold-start (the paper preset's): a warm start goes to the second solver, built
    without convexification; the swing preset convexifies every solve (one solver)."""
    paper = prepare(
        "brachiation-sim1",
        controller="nmpc",
        sets=as_written("brachiation-sim1", ["controller.solver=sqpmethod"]),
    )
    ocp = paper.controller.ocps[1]
    assert paper.controller.cfg.convexify == "cold-start"
    assert ocp.warm_solver is not None and ocp.warm_solver.name() == "nmpc_warm"
    swing = prepare("brachiation-traverse", controller="nmpc", sets=["controller.solver=sqpmethod"])
    assert swing.controller.cfg.convexify == "always" and swing.controller.ocps[1].warm_solver is None


def test_a_failed_warm_solve_is_solved_again_convexified():
    """A warm-started solve whose unconvexified solver fails (forced: it raises, as a failed
    generated solver does) is solved again by the eigen-clip solver in the same call: it counts
    as converged, with the warm solver's answer to 1e-6."""
    _, obs, _ = first_tick("brachiation-sim1")
    run = prepare(
        "brachiation-sim1",
        controller="nmpc",
        sets=as_written("brachiation-sim1", ["controller.solver=sqpmethod", "controller.codegen=true"]),
    )
    ctrl = run.controller
    ocp = ctrl.ocps[1]
    x = np.concatenate([obs.theta, obs.theta_dot])
    p = np.concatenate([x, obs.target_relative, [run.period]])
    w0 = ocp.pack(np.tile(x, (ocp.n + 1, 1)), np.zeros(ocp.n))
    cold, _ = ocp.solve(w0, p)
    warm_args = (cold["x"], p, cold["lam_g"])
    expected, _ = ocp.solve(*warm_args)

    class Failing:
        def call_flat(self, *args):
            raise SolverError("forced failure")

    ocp.warm_compiled, kept = Failing(), ocp.warm_compiled
    try:
        sol, stats = ocp.solve(*warm_args)
    finally:
        ocp.warm_compiled = kept
    assert stats["success"]
    np.testing.assert_allclose(sol["x"], expected["x"], atol=1e-6)
