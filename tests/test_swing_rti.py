"""The brachiation swing planner and its real-time tracker (swing-rti)."""

import json
from dataclasses import replace

import casadi as ca
import mujoco
import numpy as np
import pytest

from cablesim.robots.brachiation.dynamics import free_hand_position
from cablesim.runs import prepare
from cablesim.sweeps.runner import RunRequest, execute
from controllers.brachiation.rti_tracker import RtiTracker, RtiWeights, tracking_nlp
from controllers.brachiation.swing_plan import plan_swing, post_grasp_state
from controllers.brachiation.swing_rti import SwingRtiSettings

SIM1 = np.array([-3 * np.pi / 4, -np.pi / 2, np.pi / 4, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def traverse():
    return prepare("brachiation-traverse", controller="swing-rti", sets=["controller.replan=off"])


@pytest.fixture(scope="module")
def plans(traverse):
    m = traverse.controller.model
    args = (m.chains[1], 0.7, m.torque_max, m.theta_max, SwingRtiSettings().planner)  # the controller's own
    gait = plan_swing(*args, kind="gait")
    entry = plan_swing(*args, kind="entry", start=SIM1, end_body=gait.states[0][[2, 5]], guess=gait, line=0.0)
    return args, gait, entry


def test_plans_meet_their_constraints(traverse, plans):
    """Both plans: torque and shoulder bounds, the hand never above the line, the grasp point
    reached; the gait is periodic through the impact and the switch of coordinates."""
    (chain, spacing, u_max, theta_max, settings), gait, entry = plans
    relax = 1e-8  # IPOPT's bound_relax_factor: a bound b is met to 1e-8 max(1, |b|)
    for plan in (gait, entry):
        assert np.all(np.abs(plan.inputs) <= u_max + relax * u_max + 1e-12)
        assert np.all(np.abs(plan.states[:, 1]) <= theta_max - settings.limit_margin + relax + 1e-12)
        heights = np.array([free_hand_position(chain, x[:3])[1] for x in plan.states])
        assert np.all(heights <= plan.line + 1e-7)
        np.testing.assert_allclose(heights[-1], plan.line - settings.depth, atol=1e-7)
        assert np.all(heights[len(heights) // 2 : -1] <= plan.line - settings.approach_depth + 1e-7)
        np.testing.assert_allclose(free_hand_position(chain, plan.states[-1][:3])[0], spacing, atol=1e-7)
    after = post_grasp_state(chain, gait.states[-1])
    turns = np.round((after - gait.states[0]) / (2 * np.pi)) * 2 * np.pi * np.array([1, 0, 1, 0, 0, 0])
    np.testing.assert_allclose(after, gait.states[0] + turns, atol=1e-6)
    assert np.allclose(entry.states[0], SIM1)


def test_entry_replayed_open_loop_in_mujoco_reaches_its_grasp(traverse, plans):
    """The entry plan's torques, held per stage, on the MuJoCo plant from the sim-1 pose: the
    state at the plan's end is within 0.02 rad (angles) and 0.2 rad/s (rates) of the plan's
    (RK4 on 13 ms stages against MuJoCo's 0.5 ms steps), the hand within 1 cm of the grasp point
    (measured 6.2 mm with the controller's own planner settings) and never above the line on the
    way."""
    _, _, entry = plans
    run = prepare("brachiation-traverse", controller="zero", sets=[])
    model, data, robot = run.model, run.data, run.robot
    robot.reset(data)
    line = robot.line_height
    highest = -np.inf
    for k, u in enumerate(entry.inputs):
        data.ctrl[0] = u
        while data.time < entry.times[k + 1] - 0.5 * model.opt.timestep:
            mujoco.mj_step(model, data)
            highest = max(highest, data.site_xpos[model.site("hand_2").id][2] - line)
    theta, rate = robot.theta(data)
    np.testing.assert_allclose(theta, entry.states[-1][:3], atol=0.02)
    np.testing.assert_allclose(rate, entry.states[-1][3:], atol=0.2)
    hand = data.site_xpos[model.site("hand_2").id]
    grasp = robot.hand_position(data, 1) + free_hand_position(robot.chain(), entry.states[-1][:3])
    assert np.hypot(hand[0] - grasp[0], hand[2] - grasp[1]) <= 1e-2
    assert highest <= 1e-3


def test_post_grasp_state_equals_the_adapters_impact_in_mujoco(traverse, plans):
    """The planner's impact + switch against the robot adapter's M-orthogonal projection on
    MuJoCo's own mass matrix and site Jacobians, at the gait's grasp state."""
    _, gait, _ = plans
    run = prepare("brachiation-traverse", controller="zero", sets=[])
    model, data, robot = run.model, run.data, run.robot
    robot.reset(data)
    x = gait.states[-1]
    robot.set_joints(data, x[:3], x[3:])
    mujoco.mj_forward(model, data)
    robot.supervisor.project_impact(data, (2, 1))
    robot.phase.fixed_hand = 2
    theta, rate = robot.raw_theta(data)
    expected = post_grasp_state(robot.chains[1], x)
    wrapped = np.array(
        [np.pi - np.mod(np.pi - theta[0], 2 * np.pi), theta[1], np.pi - np.mod(np.pi - theta[2], 2 * np.pi)]
    )
    np.testing.assert_allclose(wrapped, expected[:3], atol=1e-9)
    np.testing.assert_allclose(rate, expected[3:], atol=1e-6)


def test_cache_key_follows_the_model_and_the_settings(plans, fresh_cache):
    (chain, spacing, u_max, theta_max, settings), _, _ = plans
    assert not plan_swing(chain, spacing, u_max, theta_max, settings, kind="gait").cache_hit
    assert plan_swing(chain, spacing, u_max, theta_max, settings, kind="gait").cache_hit
    other = replace(settings, time_weight=settings.time_weight * 2)
    assert not plan_swing(chain, spacing, u_max, theta_max, other, kind="gait").cache_hit
    heavier = replace(chain, m3=chain.m3 * 1.1)
    assert not plan_swing(heavier, spacing, u_max, theta_max, settings, kind="gait").cache_hit


def _ipopt_reference(chain, n, dt, x0, x_ref, u_ref, goal, goal_stage, tracked, weights, u_max):
    """The tracking OCP of rti_tracker as an NLP (``tracking_nlp``), solved by IPOPT."""
    ocp = tracking_nlp(chain, n, 2, u_max, weights)
    nlp = ca.nlpsol(
        "ref",
        "ipopt",
        ocp.nlp,
        {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-12},
    )
    lbx, ubx = ocp.bounds()
    p = ocp.params(dt, x0, x_ref, u_ref, goal, goal_stage, tracked)
    sol = nlp(x0=ocp.guess(x_ref, u_ref), p=p, lbx=lbx, ubx=ubx, lbg=0, ubg=0)
    assert nlp.stats()["success"]
    return ocp.first_input(sol["x"])


def test_rti_iterated_to_convergence_equals_ipopt_on_the_same_ocp(traverse, plans):
    """At states along the entry plan (perturbed), Gauss-Newton steps of the RTI repeated from
    the plan converge to IPOPT's solution of the same OCP: first torque to 1e-8 N m (measured
    1e-13). Without the Levenberg-Marquardt damping (it only slows the steps; the fixed point is
    the same)."""
    (chain, _, u_max, _, _), _, entry = plans
    n, dt = 10, 0.02
    weights = RtiWeights(10.0, 0.1, 0.01, 2e4, 1e4, 0.0)
    tracker = RtiTracker(chain, n, 2, u_max, weights)
    rng = np.random.default_rng(3)
    for t0 in (0.1, 0.3):
        x_ref, _ = entry.sample(t0 + dt * np.arange(n + 1))
        u_ref = entry.mean_input(t0 + dt * np.arange(n + 1))
        x0 = x_ref[0] + rng.normal(scale=[0.02] * 3 + [0.1] * 3)
        goal = np.asarray(free_hand_position(chain, x_ref[n][:3]))
        tracked = np.ones(n)
        tracker.warm_start(x_ref, u_ref)
        for _ in range(60):
            u, _, _ = tracker.step(x0, x_ref, u_ref, dt, goal, n, tracked)
        reference = _ipopt_reference(chain, n, dt, x0, x_ref, u_ref, goal, n, tracked, weights, u_max)
        assert abs(u - reference) <= 1e-8, (t0, u, reference)


def test_real_time_fallback_is_counted_with_a_tiny_wall_time_cap(tmp_path):
    """A 1 ns wall-time cap: every tick's RTI step is over it, so each applies the plan's feed-forward
    plus the last feedback, and metrics.json counts them all."""
    row = execute(
        RunRequest(
            "brachiation-traverse",
            "swing-rti",
            0.4,
            ("controller.wall_time_cap=1e-9", "controller.replan=off"),
            0,
            trace_dir=str(tmp_path),
        )
    )
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert row["status"] == "ok" and metrics["ticks_over_period"] == metrics["ticks"] == 20
    again = execute(RunRequest("brachiation-traverse", "swing-rti", 0.1, ("controller.replan=off",), 0))
    assert again["plan_cache_hit"] is True and again["ticks_over_period"] == 0  # plans from the cache


@pytest.mark.slow
@pytest.mark.parametrize(
    ("sets", "grasps", "above"),
    [((), 88, 0.001), (("plant.body_mass=3.6",), 89, 0.001)],
    ids=["nominal", "body-mass+20%"],
)
def test_traverse_closed_loop(sets, grasps, above):
    """60 s of brachiation-traverse with its default controller, replans off (deterministic):
    its measured 88 strict forward grasps exactly (89 with the body 20 % heavier, its mass
    estimated online; 88 without the estimate), the hand at most 1 mm above the line (measured
    0.22 mm and 0.23 mm). Ticks over the period are wall time: the benchmark's."""
    row = execute(RunRequest("brachiation-traverse", None, 60.0, (*sets, "controller.replan=off"), 0))
    assert row["status"] == "ok"
    assert row["grasps"] == grasps and row["hand_above_line_max_m"] <= above
    assert row["joint_limit_excess_max_rad"] <= 1e-3 and row["torque_max_abs_Nm"] <= 30.0 + 1e-9
