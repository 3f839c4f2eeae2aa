"""The five-cable recovery after a snapped cable (controllers/cable/five_cable_recovery.py) and
its statics (cablesim/robots/cable/five_cable_statics.py), against MuJoCo's own computation."""

import json
import math

import mujoco
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import cablesim
from cablesim.model_files import compile_spec
from cablesim.robots.cable import CableRobot
from cablesim.robots.cable.dynamics import CableRobotDynamics, structure_matrix_batch
from cablesim.robots.cable.five_cable_statics import rest_margins, resting_orientations, tilt_grid, tilt_of
from cablesim.rotations import free_joint_pose, quat_from_euler, rotation_from_euler, rotation_from_quat
from controllers.cable.five_cable_step import Rk4Step, numpy_step
from controllers.cable.recovery_plan import RecoveryPlanner
from controllers.cable.recovery_settings import RecoverySettings
from tests.test_cable_dynamics import actuator_moments, frame_map, random_states, rel_err
from tests.test_workspace import cli

FAILED = 2  # cable 3, from 0


@pytest.fixture(scope="module")
def model():
    return compile_spec(CableRobot.model_spec())


@pytest.fixture(scope="module")
def five_cable_model():
    """The robot with the failed cable's actuator (and the sensors that read it) deleted."""
    spec = CableRobot.model_spec()
    name = f"tension_{FAILED + 1}"
    for sensor in [s for s in spec.sensors if s.objname == name]:
        spec.delete(sensor)
    spec.delete(spec.actuator(name))
    return compile_spec(spec)


def test_the_five_cable_structure_matrix_is_mujocos_moments_without_the_failed_actuator(
    model, five_cable_model
):
    assert five_cable_model.nu == 5
    keep = [i for i in range(6) if i != FAILED]
    worst = 0.0
    for data in random_states(five_cable_model):
        rot = rotation_from_quat(data.qpos[3:7])
        moment = actuator_moments(five_cable_model, data)
        jac = structure_matrix_batch(CableRobotDynamics.from_model(model).params, data.qpos[None, :3], rot)[0]
        worst = max(worst, rel_err(frame_map(rot).T @ jac[:, keep], moment.T))
    assert worst < 1e-9


def test_every_resting_orientation_found_is_at_rest_in_mujoco(five_cable_model, model):
    """MuJoCo's accelerations at the pose with the tensions found, the failed actuator gone."""
    dyn = CableRobotDynamics.from_model(model)
    failed = np.zeros(6, bool)
    failed[FAILED] = True
    umax = dyn.params.tension_max
    pairs = tilt_grid(math.radians(15), math.radians(5))
    eq = resting_orientations(dyn, np.array([0.1, -0.2, 1.3]), failed, pairs, 1.0, umax)
    assert len(eq) > 0
    assert np.all(np.degrees(tilt_of(eq.eta)) <= 15 + 1e-9)
    data = mujoco.MjData(five_cable_model)
    worst = 0.0
    for eta, tensions in zip(eq.eta, eq.tensions, strict=True):
        assert tensions[FAILED] == 0 and np.all(np.delete(tensions, FAILED) >= 1.0 - 1e-9)
        data.qpos[:3], data.qpos[3:7], data.qvel[:] = [0.1, -0.2, 1.3], quat_from_euler(eta), 0.0
        data.ctrl[:] = np.delete(tensions, FAILED)
        mujoco.mj_forward(five_cable_model, data)
        worst = max(worst, float(np.abs(data.qacc).max()))
    assert worst < 1e-6


def test_a_level_platform_cannot_rest_on_five_cables(model):
    dyn = CableRobotDynamics.from_model(model)
    for cable in range(6):
        failed = np.zeros(6, bool)
        failed[cable] = True
        level = resting_orientations(dyn, np.array([0.0, 0.0, 1.2]), failed, np.zeros((1, 2)), 0.0,
                                     dyn.params.tension_max, (-0.05, 0.05), 4)  # fmt: skip
        assert len(level) == 0


def test_the_compiled_rk4_step_equals_its_numpy_form_and_its_jacobians_differences(model):
    dyn = CableRobotDynamics.from_model(model)
    rng = np.random.default_rng(3)
    states = np.tile([0.1, 0.2, 1.2, 0.05, -0.1, 0.3, 0.1, 0.2, 0.3, 0.1, 0.2, -0.3], (4, 1))
    states += 0.05 * rng.standard_normal(states.shape)
    inputs = 30 + 10 * rng.standard_normal((4, 6))
    compiled = Rk4Step(dyn, 4, 0.05)
    assert compiled.compiled is not None
    for got, want in zip(compiled(states, inputs), numpy_step(dyn, states, inputs, 0.05), strict=True):
        assert np.abs(got - want).max() < 1e-7 * max(1.0, np.abs(want).max())


@pytest.mark.slow  # the recovery's path planner is compiled once (about 40 s on an empty cache)
def test_after_a_failure_the_intact_tensions_stay_in_bounds_and_the_failed_one_is_zero():
    run = cablesim.run("cable-seed", duration=1.6, settings={"plant.cable_failure": "2@1"})
    trace = run.trace
    after = trace["failed_cables"][:, 1] > 0
    assert after.sum() > 50
    command, umax = trace["command"][after], trace["const_umax"]
    assert np.all(command[:, 1] == 0.0)
    assert np.all((command >= 0.0) & (command <= umax))
    assert np.all(np.char.find(trace["status_detail"][after].astype(str), "five-cable recovery") >= 0)
    assert run.metrics["failure_intact_tension_violation_ticks"] == 0


@pytest.mark.slow
@pytest.mark.parametrize("case", ["2@1", "6@1.5"])
def test_a_snapped_cable_closed_loop_meets_the_recovery_criteria(case):
    metrics = cablesim.run("cable-seed", duration=5.0, settings={"plant.cable_failure": case}).metrics
    assert metrics["failure_lost"] is False
    assert metrics["failure_excursion_max_m"] <= 0.2
    assert metrics["failure_tilt_max_deg"] <= 15.0
    assert metrics["failure_time_to_rest_s"] is not None and metrics["failure_time_to_rest_s"] <= 3.0
    assert metrics["failure_intact_tension_violation_ticks"] == 0


@pytest.mark.slow
def test_the_hardest_snapped_cable_rests_within_every_criterion():
    """Cable 3 at 1 s of the paper's reference: near its yaw the platform rests only tilted
    17-18 deg at the failure's position, and a statics target 0.15-0.2 m away left it 0.24 m
    from the failure. The recovery's path (controllers/cable/recovery_plan.py) turns it to rest
    within the criteria."""
    m = cablesim.run("cable-seed", duration=5.0, settings={"plant.cable_failure": "3@1"}).metrics
    assert m["failure_lost"] is False and m["failure_intact_tension_violation_ticks"] == 0
    assert m["failure_time_to_rest_s"] is not None and m["failure_time_to_rest_s"] <= 3.0
    assert m["failure_tilt_max_deg"] <= 15.0
    assert m["failure_excursion_max_m"] <= 0.2


@pytest.fixture(scope="module")
def detection_state():
    """The platform's state on the paper's reference at 1 s (moving), as [pose; rate]."""
    trace = cablesim.run("cable-seed", duration=1.0).trace
    pose, rate, _, _ = free_joint_pose(trace["qpos"][-1], trace["qvel"][-1])
    return float(trace["t"][-1]), np.concatenate([pose, rate])


def _rate(dyn, x, u):
    drift, gain = dyn.output_affine(x[:6], x[6:])
    return np.concatenate([x[6:], drift + gain @ u])


@pytest.mark.slow
def test_the_recovery_path_is_a_trajectory_of_the_model_that_ends_at_rest_in_mujoco(
    model, five_cable_model, detection_state
):
    """The path from a moving state, against an adaptive integration of the model (eq. 4) under
    its tensions, and its end against MuJoCo's accelerations with the failed actuator gone (and
    every mode controllable there from the five cables, PBH); its bounds: tensions in
    [0, umax] (the failed one 0, 1 N margins at rest), tilt <= 14 deg, and the excursion it
    reports is its nodes' largest distance from the failure."""
    dyn = CableRobotDynamics.from_model(model)
    failed = np.zeros(6, bool)
    failed[FAILED] = True
    t0, x0 = detection_state
    settings = RecoverySettings()
    path = RecoveryPlanner(dyn, settings)(t0, x0, x0[:3], failed)
    assert path is not None and path.states.shape == (settings.path_stages + 1, 12)
    assert np.abs(path.states[0] - x0).max() < 1e-9
    moved, _, _ = numpy_step(dyn, path.states[:-1], path.tensions, path.step)  # the shooting's defects
    assert np.abs(moved - path.states[1:]).max() < 1e-6
    worst = 0.0
    for k, u in enumerate(path.tensions):  # its RK4 steps against an adaptive integration
        end = solve_ivp(
            lambda _, y, u=u: _rate(dyn, y, u), (0.0, path.step), path.states[k], rtol=1e-10, atol=1e-12
        ).y[:, -1]
        worst = max(worst, float(np.abs(end - path.states[k + 1]).max() / (1 + np.abs(end).max())))
    assert worst < 1e-2  # RK4's truncation over 50 ms, the platform turning at up to several rad/s
    umax = dyn.params.tension_max
    assert np.all(path.tensions[:, FAILED] == 0.0)
    assert np.all((path.tensions >= 0.0) & (path.tensions <= umax))
    assert np.all(np.delete(path.tensions[-1], FAILED) >= 1.0 - 1e-6)
    assert np.degrees(tilt_of(path.states[:, 3:6])).max() <= 14.0 + 1e-4  # IPOPT's tolerance
    distances = np.linalg.norm(path.states[:, :3] - x0[:3], axis=1)
    assert path.excursion == pytest.approx(distances.max(), abs=1e-5)
    data = mujoco.MjData(five_cable_model)
    end = path.states[-1]
    data.qpos[:3], data.qpos[3:7], data.qvel[:] = end[:3], quat_from_euler(end[3:6]), 0.0
    data.ctrl[:] = np.delete(path.tensions[-1], FAILED)
    mujoco.mj_forward(five_cable_model, data)
    assert np.abs(end[6:]).max() < 1e-6 and np.abs(data.qacc).max() < 1e-5
    _, a, b = Rk4Step(dyn, 1, 0.05, codegen=False)(end[None], path.tensions[-1][None])  # PBH at the end
    b_r = np.delete(b[0], FAILED, axis=1)
    for z in np.linalg.eigvals(a[0]):
        pbh = np.hstack([a[0] - z * np.eye(12), b_r])
        assert np.linalg.matrix_rank(pbh, tol=1e-8 * np.abs(pbh).max()) == 12


def test_the_equilibrium_rotation_is_what_mujoco_compiles(model):
    """The rotation the statics use for Z-Y-X angles is MuJoCo's for the same quaternion."""
    eta = np.array([0.1, -0.2, 0.9])
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, quat_from_euler(eta))
    assert np.allclose(mat.reshape(3, 3), rotation_from_euler(eta), atol=1e-12)


def test_the_batched_rest_margins_equal_the_per_position_search(model):
    """rest_margins (batched, secant-refined) against resting_orientations (bisected) at random
    positions: the best tension margin over the resting orientations, or none at both."""
    dyn = CableRobotDynamics.from_model(model)
    umax = dyn.params.tension_max
    pairs = tilt_grid(math.radians(15), math.radians(5))
    points = np.random.default_rng(0).uniform([-1, -1, 0.5], [1, 1, 2.5], (24, 3))
    failed = np.zeros(6, bool)
    failed[FAILED] = True
    margins = rest_margins(dyn, points, failed, pairs, umax)
    assert 0 < np.isfinite(margins).sum() < len(points)  # some positions in, some out
    for point, margin in zip(points, margins, strict=True):
        eq = resting_orientations(dyn, point, failed, pairs, 0.0, umax, yaw_samples=72)
        best = max((np.minimum(np.delete(u, FAILED), np.delete(umax - u, FAILED)).min() for u in eq.tensions),
                   default=-np.inf)  # fmt: skip
        assert (np.isinf(best) and np.isinf(margin)) or best == pytest.approx(margin, abs=1e-6)


def test_the_post_failure_workspace_command(tmp_path):
    out = tmp_path / "ws"
    proc = cli("workspace", "cable-seed", "--failed-cable", "3", "--resolution", "5", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "workspace.json").read_text())
    feasible = np.array(doc["feasible"], dtype=bool)
    assert doc["failed_cable"] == 3 and doc["max_tilt_deg"] == 15.0 and feasible.shape == (5, 5, 5)
    assert 0 < feasible.sum() < feasible.size
    assert doc["volume_m3"] == pytest.approx(feasible.sum() * doc["cell_volume_m3"])
    assert 0.0 <= doc["reference"]["fraction_inside"] <= 1.0
    assert (out / "workspace_slices.png").stat().st_size > 1000
    assert "failed cable" in proc.stdout


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--failed-cable", "7"], "1..6"),
        (["--failed-cable", "0"], "1..6"),
        (["--failed-cable", "2", "--max-tilt", "0"], "(0, 60]"),
        (["--failed-cable", "2", "--max-tilt", "nan"], "(0, 60]"),
        (["--failed-cable", "2", "--orientation", "0,0,0.5"], "no --orientation"),
        (["--failed-cable", "2", "--wrench", "0,0,5,0,0,0"], "no --wrench"),
        (["--failed-cable", "2", "--resolution", "100"], "2..60"),
    ],
)
def test_the_post_failure_workspace_refuses_bad_input(tmp_path, args, needle, cablesim_cli):
    proc = cablesim_cli("workspace", "cable-seed", "--out", str(tmp_path / "w"), *args)
    assert proc.returncode == 2
    assert needle in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_every_mode_is_controllable_from_the_five_cables_at_resting_poses(model):
    """PBH at resting poses the recovery targets: for every eigenvalue z of the RK4 step's
    Jacobian A (50 ms), [A - z I, B_r] has full rank 12 with B_r the five intact columns."""
    dyn = CableRobotDynamics.from_model(model)
    step = Rk4Step(dyn, 1, 0.05, codegen=False)
    pairs = tilt_grid(math.radians(13), math.radians(2.5))
    checked = 0
    for cable in range(6):
        failed = np.zeros(6, bool)
        failed[cable] = True
        eq = resting_orientations(
            dyn, np.array([0.1, 0.2, 1.2]), failed, pairs, 2.0, dyn.params.tension_max - 2
        )
        for i in np.linspace(0, len(eq) - 1, min(3, len(eq))).astype(int):
            x = np.concatenate([[0.1, 0.2, 1.2], eq.eta[i], np.zeros(6)])
            _, a, b = step(x[None], eq.tensions[i][None])
            b_r = np.delete(b[0], cable, axis=1)
            for z in np.linalg.eigvals(a[0]):
                pbh = np.hstack([a[0] - z * np.eye(12), b_r])
                assert np.linalg.matrix_rank(pbh, tol=1e-8 * np.abs(pbh).max()) == 12
            checked += 1
    assert checked >= 12


def _recovery_on_a_still_path(model, settings: RecoverySettings):
    """A recovery of cable 3 following a path that holds the start pose on 30 N (its QP active)."""
    from types import SimpleNamespace

    from controllers.cable.five_cable_recovery import FiveCableRecovery
    from controllers.cable.recovery_plan import RecoveryPath

    dyn = CableRobotDynamics.from_model(model)
    failed = np.arange(6) == FAILED
    pose = np.array([0.05, -0.05, 1.1, 0.02, -0.03, 0.1])
    n = settings.path_stages
    states = np.tile(np.concatenate([pose, np.zeros(6)]), (n + 1, 1))
    tensions = np.tile(np.where(failed, 0.0, 30.0), (n, 1))
    path = RecoveryPath(0.0, 0.05, states, tensions, 0.0, 10.0 * np.eye(12))
    obs = SimpleNamespace(t=0.0, pose=pose + 0.01, pose_rate=np.full(6, 0.05))
    step = Rk4Step(dyn, settings.horizon, settings.stage, codegen=False)
    recovery = FiveCableRecovery(dyn, 0.01, failed, obs, step, path, settings, False)
    reference, u_reference = recovery._path_reference(0.0)
    return recovery, np.concatenate([obs.pose, obs.pose_rate]), reference[1:], u_reference


def test_blocked_tension_corrections_are_held_over_each_block(model):
    """input_blocks: one correction a block, held over its stages (the plan changes by the same
    tensions on each stage of a block, where no bound clips it); blocks of one stage are the
    unblocked QP, to the bit."""
    settings = RecoverySettings()
    lengths = settings.block_lengths()
    assert lengths.sum() == settings.horizon and lengths.size < settings.horizon
    blocked, x, reference, u_reference = _recovery_on_a_still_path(model, settings)
    before = blocked.plan.copy()
    blocked._iterate(x, reference, u_reference)
    assert blocked.solved
    change = blocked.plan - before
    clipped = (blocked.plan <= 0.0) | (blocked.plan >= blocked.umax[blocked.keep])
    start = 0
    for length in lengths:
        stages = slice(start, start + length)
        free = ~clipped[stages].any(axis=0)
        assert np.abs(change[stages][:, free] - change[start, free]).max() < 1e-12
        start += length
    assert np.abs(change).max() > 1e-3  # the QP did correct the plan
    commands = []
    for blocks in ((), (1,) * settings.horizon):
        recovery, x, reference, u_reference = _recovery_on_a_still_path(
            model, RecoverySettings(input_blocks=blocks)
        )
        commands.append((recovery._iterate(x, reference, u_reference), recovery.plan.copy()))
    assert all(np.array_equal(a, b) for a, b in zip(*commands, strict=True))


def test_input_blocks_are_cut_at_the_horizon_and_the_rest_is_one_block():
    assert RecoverySettings(horizon=10).block_lengths().tolist() == [1, 1, 1, 1, 2, 2, 2]
    assert RecoverySettings(horizon=40).block_lengths().tolist() == [1, 1, 1, 1, 2, 2, 2, 4, 4, 4, 18]
    assert RecoverySettings(horizon=8, input_blocks=(3, 3)).block_lengths().tolist() == [3, 3, 2]
    assert RecoverySettings(horizon=5, input_blocks=()).block_lengths().tolist() == [1] * 5


def test_a_landed_path_is_taken_over_where_the_platform_is_nearer_it_and_never_at_rest(model):
    """prefers: the path that lands replaces the template followed only where the observed state
    is nearer the path's state now than the template's (in the MPC's Q), and not once at rest."""
    from types import SimpleNamespace

    from controllers.cable.recovery_plan import RecoveryPath

    recovery, _, _, _ = _recovery_on_a_still_path(model, RecoverySettings())
    template = recovery.path
    obs = SimpleNamespace(t=0.2, pose=template.states[0, :6] + [0.05, 0, 0, 0, 0, 0], pose_rate=np.zeros(6))
    toward = template.states.copy()
    toward[:, 0] += 0.04  # a path whose states lie 1 cm from the platform, the template's 5 cm
    away = template.states.copy()
    away[:, 0] -= 0.04
    near = RecoveryPath(0.0, template.step, toward, template.tensions, 0.0, template.terminal)
    far = RecoveryPath(0.0, template.step, away, template.tensions, 0.0, template.terminal)
    assert recovery.prefers(near, obs) and not recovery.prefers(far, obs)
    recovery.tracking = True  # at rest: the template's end is kept
    assert not recovery.prefers(near, obs) and not recovery.prefers(None, obs)
