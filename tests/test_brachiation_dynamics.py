"""Paper 001 eq. (1)-(3) against MuJoCo: a fixed-hand variant built with MjSpec, and the
switchable model whose hand is held by an equality constraint."""

import sys
from pathlib import Path

import casadi as ca
import mujoco
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cablesim.robots.brachiation import BrachiationRobot, BrachiationTask
from cablesim.robots.brachiation import dynamics as bd

sys.path.insert(0, str(Path(__file__).parent))
from brachiation_variants import fixed_hand_model, switchable_model  # noqa: E402

SIM1 = (-3 * np.pi / 4, -np.pi / 2, np.pi / 4)


def random_states(n=25, seed=2):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.uniform(-np.pi, np.pi, 3), rng.normal(scale=2.0, size=3)


def test_mass_matrix_and_bias_match_fixed_hand_variant():
    model = fixed_hand_model()
    data = mujoco.MjData(model)
    chain = bd.chain_from_model(switchable_model(), 1)
    worst_d = worst_h = 0.0
    for theta, rate in random_states():
        data.qpos[:] = theta
        data.qvel[:] = rate
        mujoco.mj_forward(model, data)
        full = np.zeros((3, 3))
        mujoco.mj_fullM(model, data, full)
        d = bd.mass_matrix(chain, theta)
        hg = bd.coriolis(chain, theta, rate) + bd.gravity(chain, theta)
        worst_d = max(worst_d, np.max(np.abs(d - full)) / np.max(np.abs(full)))
        worst_h = max(worst_h, np.max(np.abs(hg - data.qfrc_bias)) / np.max(np.abs(data.qfrc_bias)))
        np.testing.assert_allclose(bd.friction(chain, rate), -data.qfrc_passive, atol=1e-12)
    assert worst_d < 1e-9
    assert worst_h < 1e-9


def test_hand_position_matches_mujoco():
    model = switchable_model()
    data = mujoco.MjData(model)
    chain = bd.chain_from_model(model, 1)
    for theta, _ in random_states(n=10):
        data.qpos[:] = 0
        data.qpos[2:5] = theta
        mujoco.mj_kinematics(model, data)
        rel = data.site("hand_2").xpos - data.site("hand_1").xpos
        np.testing.assert_allclose(bd.free_hand_position(chain, theta), rel[[0, 2]], atol=1e-12)


def test_casadi_and_numpy_forms_agree():
    chain = bd.chain_from_model(switchable_model(), 1)
    q = ca.SX.sym("q", 6)
    u = ca.SX.sym("u")
    f = ca.Function("f", [q, u], [bd.state_derivative(chain, q, u, xp=ca)])
    for theta, rate in random_states(n=10):
        state = np.concatenate([theta, rate])
        tau = 7.3
        num = bd.state_derivative(chain, state, tau)
        sym = np.asarray(f(state, tau)).ravel()
        np.testing.assert_allclose(sym, num, rtol=1e-12, atol=1e-12)


def run_switchable(fixed_hand, theta0, seconds, friction=None):
    """Passive swing of the switchable model with ``fixed_hand`` grasped; paper coordinates."""
    model = switchable_model(friction)
    robot = BrachiationRobot(model, BrachiationTask(initial_theta=theta0, max_grasps=0))
    data = mujoco.MjData(model)
    robot.reset(data)
    if fixed_hand == 2:
        robot.supervisor.grasp(data, 2, release=1, project=False)
    out = []
    while data.time < seconds - 1e-12:
        mujoco.mj_step(model, data)
        theta, rate = robot.theta(data)
        out.append((data.time, theta.copy(), rate.copy()))
    return model, robot, data, out


def test_switchable_model_follows_fixed_hand_variant():
    """2 s passive swing. The pivot is a stiff soft constraint (solref 2 ms, solimp 0.9999);
    measured 8e-8 rad, allowed 1e-5 rad."""
    model, _, _, swing = run_switchable(1, SIM1, 2.0)
    fixed = fixed_hand_model()
    data = mujoco.MjData(fixed)
    data.qpos[:] = SIM1
    worst = 0.0
    for _, theta, _ in swing:
        mujoco.mj_step(fixed, data)
        worst = max(worst, np.max(np.abs(theta - data.qpos)))
    assert worst < 1e-5, worst


def test_hand2_chain_follows_analytic_model():
    """With hand 2 fixed the plant follows eq. (3) of the mirrored chain."""
    model, robot, _, swing = run_switchable(2, SIM1, 2.0)
    chain = robot.chains[2]
    theta0, rate0 = swing[0][1], swing[0][2]
    t0 = swing[0][0]
    times = np.array([s[0] for s in swing])
    sol = solve_ivp(
        lambda t, q: bd.state_derivative(chain, q, 0.0),
        (t0, times[-1]),
        np.concatenate([theta0, rate0]),
        t_eval=times,
        rtol=1e-10,
        atol=1e-10,
    )
    got = np.array([s[1] for s in swing])
    assert np.max(np.abs(sol.y[:3].T - got)) < 1e-5  # measured 1.6e-7 rad


def test_grasp_switch_causes_no_jump():
    """Grasping hand 2 where it is (with the impact projection): the hand stays within 0.1 mm
    of its grasp point and qpos moves no more than one step of the pre-switch velocity."""
    model, robot, data, _ = run_switchable(1, SIM1, 0.3)
    before = data.qpos.copy()
    speed = np.max(np.abs(data.qvel))
    grasp_point = data.site("hand_2").xpos.copy()
    robot.supervisor.grasp(data, 2, release=1, project=True)
    mujoco.mj_step(model, data)
    assert np.max(np.abs(data.qpos - before)) <= speed * model.opt.timestep + 1e-6
    drift = 0.0
    for _ in range(int(0.2 / model.opt.timestep)):
        mujoco.mj_step(model, data)
        drift = max(drift, np.linalg.norm(data.site("hand_2").xpos - grasp_point))
    assert drift < 1e-4


def test_passive_swing_conserves_energy_without_friction():
    """Friction off, 2 s: RK4 on the fixed-hand tree drifts < 1e-8 J (measured 2e-10 J); the
    switchable model, whose pivot is a constraint, < 1e-5 J (measured 4.5e-7 J of an 11 J
    kinetic-energy peak)."""
    fixed = fixed_hand_model(friction=0.0)
    chain = bd.chain_from_model(switchable_model(friction=0.0), 1)
    data = mujoco.MjData(fixed)
    data.qpos[:] = SIM1
    e0 = bd.energy(chain, data.qpos.copy(), data.qvel.copy())
    drift = 0.0
    while data.time < 2.0:
        mujoco.mj_step(fixed, data)
        drift = max(drift, abs(bd.energy(chain, data.qpos.copy(), data.qvel.copy()) - e0))
    assert drift < 1e-8
    _, _, _, swing = run_switchable(1, SIM1, 2.0, friction=0.0)
    energies = np.array([bd.energy(chain, th, w) for _, th, w in swing])
    assert np.max(np.abs(energies - e0)) < 1e-5


def test_switch_map_sends_mirrored_sim1_onto_sim1():
    mirrored = np.array([-np.pi / 4, np.pi / 2, -np.pi / 4])
    theta, rate = bd.switch_coordinates(mirrored, np.zeros(3))
    np.testing.assert_allclose(theta, SIM1, atol=1e-12)


@pytest.mark.parametrize("theta0", [SIM1, (-np.pi, 0.0, np.pi / 2)])
def test_paper_initial_conditions_put_both_hands_on_the_line(theta0):
    model = switchable_model()
    robot = BrachiationRobot(model, BrachiationTask(initial_theta=theta0))
    data = mujoco.MjData(model)
    robot.reset(data)
    line = robot.line_height
    assert abs(robot.hand_position(data, 1)[1] - line) < 1e-12
    assert abs(robot.hand_position(data, 2)[1] - line) < 1e-12
    body_dir = data.site("shoulder").xpos - data.xipos[model.body("body").id]
    np.testing.assert_allclose(body_dir[[0]], 0.0, atol=1e-12)
    assert body_dir[2] > 0


def test_start_pose_keeps_its_angles_in_controller_coordinates():
    """Paper sim 2 starts at theta1 = -pi: the controller sees -pi, not the wrapped +pi."""
    from cablesim.runs import prepare

    run = prepare("brachiation-sim2", None, 0.1)
    run.robot.reset(run.data)
    obs = run.robot.observe(run.data)
    np.testing.assert_allclose(obs.theta, [-np.pi, 0.0, np.pi / 2], atol=1e-12)
