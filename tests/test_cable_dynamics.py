"""Paper 000 eq. (1)-(3) against MuJoCo's own computation at random states."""

import mujoco
import numpy as np
import pytest

from cablesim.model_files import compile_spec
from cablesim.robots.cable import CablePlant, CableRobot, CableTask
from cablesim.robots.cable.dynamics import CableRobotDynamics
from cablesim.rotations import rotation_from_quat
from controllers.cable.tension_distribution import distribute

RTOL = 1e-9


@pytest.fixture(scope="module", params=["seed", "ipanema2", "cogiro", "robocrane"])
def model(request):
    """Each shipped robot: 6 and 8 cables, a centre of mass off the platform frame (ipanema2,
    cogiro) and products of inertia (cogiro)."""
    return compile_spec(CableRobot.model_spec(plant=CablePlant(robot=request.param)))


def random_states(model, n=20, seed=1):
    rng = np.random.default_rng(seed)
    data = mujoco.MjData(model)
    home = model.body("platform").pos
    for _ in range(n):
        data.qpos[:3] = home + rng.uniform([-0.4, -0.4, -0.7], [0.4, 0.4, 0.7])
        data.qpos[3:7] = _small_rotation(rng)
        data.qvel[:] = rng.normal(scale=[0.5, 0.5, 0.5, 1.0, 1.0, 1.0])
        mujoco.mj_forward(model, data)
        yield data


def _small_rotation(rng):
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = rng.uniform(-0.5, 0.5)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])


def frame_map(rot):
    """qvel (world linear, body angular) -> world-frame velocity: T = diag(I, R)."""
    t = np.eye(6)
    t[3:, 3:] = rot
    return t


def actuator_moments(model, data) -> np.ndarray:
    """MuJoCo's actuator moments as a dense (nu, nv) matrix."""
    moment = np.zeros((model.nu, model.nv))
    mujoco.mju_sparse2dense(
        moment, data.actuator_moment, data.moment_rownnz, data.moment_rowadr, data.moment_colind
    )
    return moment


def rel_err(a, b):
    return np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-12)


def test_structure_matrix_matches_actuator_moments(model):
    dyn = CableRobotDynamics.from_model(model)
    worst = 0.0
    for data in random_states(model):
        rot = rotation_from_quat(data.qpos[3:7])
        # generalized force of unit tensions in qvel coordinates = T^T J
        expected = actuator_moments(model, data).T
        got = frame_map(rot).T @ dyn.structure_matrix(data.qpos[:3], rot)
        worst = max(worst, rel_err(got, expected))
    assert worst < RTOL


def test_mass_matrix_matches_fullM(model):
    dyn = CableRobotDynamics.from_model(model)
    worst = 0.0
    for data in random_states(model):
        rot = rotation_from_quat(data.qpos[3:7])
        full = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, full)
        t = frame_map(rot)
        worst = max(worst, rel_err(t.T @ dyn.mass_matrix(rot) @ t, full))
    assert worst < RTOL


def test_bias_matches_qfrc_bias(model):
    dyn = CableRobotDynamics.from_model(model)
    worst = 0.0
    for data in random_states(model):
        rot = rotation_from_quat(data.qpos[3:7])
        omega = rot @ data.qvel[3:6]
        got = frame_map(rot).T @ dyn.bias(rot, omega)
        worst = max(worst, rel_err(got, data.qfrc_bias))
    assert worst < RTOL


def test_cable_lengths_match_ten_length(model):
    dyn = CableRobotDynamics.from_model(model)
    worst = 0.0
    for data in random_states(model):
        rot = rotation_from_quat(data.qpos[3:7])
        worst = max(worst, rel_err(dyn.cable_lengths(data.qpos[:3], rot), data.ten_length))
    assert worst < RTOL


def test_forward_accelerations_match_mujoco(model):
    dyn = CableRobotDynamics.from_model(model)
    rng = np.random.default_rng(3)
    for data in random_states(model, n=5):
        u = rng.uniform(*model.actuator_ctrlrange.T)
        data.ctrl[:] = u
        mujoco.mj_forward(model, data)
        rot = rotation_from_quat(data.qpos[3:7])
        omega = rot @ data.qvel[3:6]
        acc = dyn.accelerations(data.qpos[:3], rot, omega, u)
        # MuJoCo: linear acceleration world, angular acceleration body frame
        np.testing.assert_allclose(acc[:3], data.qacc[:3], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(acc[3:], rot @ data.qacc[3:], rtol=1e-9, atol=1e-9)


def test_static_tensions_hold_platform_still(model):
    dyn = CableRobotDynamics.from_model(model)
    robot = CableRobot(model, CableTask())
    data = mujoco.MjData(model)
    robot.reset(data)
    start = data.qpos[:3].copy()
    rot = rotation_from_quat(data.qpos[3:7])
    p = dyn.params
    found = distribute(
        "qp", dyn.structure_matrix(start, rot), dyn.bias(rot, np.zeros(3)), p.tension_min, p.tension_max
    )
    u = found.tensions
    assert found.feasible and np.all(u >= p.tension_min - 1e-9) and np.all(u <= p.tension_max + 1e-9)
    weight = [0, 0, 9.81 * p.mass, 0, 0, 0]
    np.testing.assert_allclose(dyn.structure_matrix(start, rot) @ u, weight, atol=1e-9 * max(1.0, p.mass))
    data.ctrl[:] = u
    drift = 0.0
    while data.time < 1.0:
        mujoco.mj_step(model, data)
        drift = max(drift, np.linalg.norm(data.qpos[:3] - start))
    assert drift < 1e-3


def test_negative_command_is_never_a_push(model):
    robot = CableRobot(model, CableTask())
    data = mujoco.MjData(model)
    robot.reset(data)
    lo, hi = model.actuator_ctrlrange.T
    command = np.resize([-50.0, 20.0, -1e-3, 1e6, 30.0, 0.0, -7.0, 9e3], model.nu)
    applied = robot.apply(data, command)
    assert np.all(applied >= lo) and np.all(applied <= hi)
    mujoco.mj_forward(model, data)
    assert np.all(data.actuator_force >= 0)
    assert np.all(data.sensordata >= 0)


def test_rotation_helpers_agree_with_their_matrix_forms():
    """The scalar fast paths against the matrix definitions and MuJoCo's own conversion."""
    from cablesim.rotations import (
        euler_rate_matrix,
        euler_rates,
        orientation_error,
        quat_from_euler,
        quat_from_rotation,
        rotation_from_euler,
    )

    rng = np.random.default_rng(5)
    etas = rng.uniform(-1.2, 1.2, (50, 3))
    batch = rotation_from_euler(etas)
    for eta, rot in zip(etas, batch, strict=True):
        np.testing.assert_allclose(rotation_from_euler(eta), rot, atol=1e-15)
        q = quat_from_rotation(rot)
        assert abs(abs(q @ np.array(quat_from_euler(eta))) - 1.0) < 1e-12
        omega = rng.normal(size=3)
        np.testing.assert_allclose(
            euler_rates(eta, omega), np.linalg.solve(euler_rate_matrix(eta), omega), atol=1e-12
        )
        other = rng.uniform(-1.2, 1.2, 3)
        angle = np.arccos(np.clip((np.trace(rotation_from_euler(other).T @ rot) - 1) / 2, -1, 1))
        assert abs(orientation_error(q, quat_from_euler(other)) - angle) < 1e-7
    small = quat_from_euler([1e-9, 0.0, 0.0])
    assert abs(orientation_error(np.array([1.0, 0, 0, 0]), small) - 1e-9) < 1e-15  # well conditioned
