"""The cable robot as it is really run: length sensors and their faults, forward kinematics
(Newton, network, network+newton), the Kalman filter and the closed loop through them."""

import dataclasses
import math
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from cablesim.cache import cache_key, model_hash
from cablesim.model_files import compile_spec
from cablesim.robots.cable import CableRobot
from cablesim.robots.cable.dynamics import CableRobotParameters
from cablesim.robots.cable.estimation.faults import SensorFaults
from cablesim.robots.cable.estimation.kalman import DoubleIntegratorKalman
from cablesim.robots.cable.fk_network import cache_file, load_or_train, training_settings
from cablesim.robots.cable.kinematics import NewtonFk, cable_lengths_batch
from cablesim.robots.cable.settings import CableTask
from cablesim.runs import prepare
from cablesim.sinks.trace import TraceSink

# A small, fast network for the tests: the reference's first second, 3,000 poses.
SMALL_NET = dict(fk_samples=3000, fk_iterations=150, fk_span=1.0)


def model():
    return CableRobot.model_spec().compile()


def random_poses(n, seed=0):
    rng = np.random.default_rng(seed)
    low = np.array([-0.4, -0.6, 0.8, -0.1, -0.1, -0.1])
    high = np.array([0.4, 0.6, 2.4, 0.1, 0.1, 0.1])
    return low + (high - low) * rng.random((n, 6))


def test_length_sensors_are_mujoco_tendon_lengths():
    m = model()
    d = mujoco.MjData(m)
    pose = np.array([0.1, -0.2, 1.4, 0.05, -0.03, 0.02])
    robot = CableRobot(m, dataclasses.replace(CableTask(), initial_pose=tuple(pose), sensing="lengths"))
    robot.reset(d)
    obs = robot.observe(d)
    np.testing.assert_allclose(obs.lengths, d.ten_length, atol=1e-12)
    np.testing.assert_allclose(
        obs.lengths, cable_lengths_batch(CableRobotParameters.from_model(m), pose)[0], atol=1e-12
    )


def test_newton_fk_inverts_the_lengths_exactly():
    params = CableRobotParameters.from_model(model())
    fk = NewtonFk(params)
    poses = random_poses(200)
    rng = np.random.default_rng(1)
    for pose, lengths in zip(poses, cable_lengths_batch(params, poses), strict=True):
        guess = pose + np.r_[rng.normal(0, 0.02, 3), rng.normal(0, 0.02, 3)]
        result = fk.solve(lengths, guess)
        assert result.ok, result.reason
        assert np.abs(result.pose[:3] - pose[:3]).max() < 1e-9
        assert np.abs(result.pose[3:] - pose[3:]).max() < 1e-9
        assert 1 <= result.iterations <= fk.max_iterations


@pytest.mark.parametrize(
    "lengths, reason",
    [
        ([0.5, 3.0, 2.0, 2.0, 2.0, 2.0], "no pose fits"),  # cables 1 and 2 share an anchor: too different
        ([2.5, 2.5, np.nan, 2.5, 2.5, 2.5], "not finite"),
        ([2.5, 2.5, -1.0, 2.5, 2.5, 2.5], "not finite and positive"),
    ],
)
def test_newton_fk_refuses_lengths_that_fit_no_pose(lengths, reason):
    fk = NewtonFk(CableRobotParameters.from_model(model()))
    result = fk.solve(np.array(lengths), np.array([0.0, 0.0, 1.5, 0.0, 0.0, 0.0]))
    assert not result.ok
    assert reason in result.reason


def test_network_fk_meets_its_accuracy_on_held_out_poses(fresh_cache):
    m = model()
    task = dataclasses.replace(CableTask(), **SMALL_NET)
    network, hit, accuracy = load_or_train(m, task, announce=lambda msg: None)
    assert not hit
    assert accuracy["held_out_poses"] == 2000
    assert accuracy["position_rms_m"] <= 1e-3
    assert math.degrees(accuracy["orientation_rms_rad"]) <= 0.1
    # The accuracy is the network's own: recompute it here on fresh poses of the same box.
    params = CableRobotParameters.from_model(m)
    training = training_settings(task, m)
    rng = np.random.default_rng(123)
    low, high = np.array(training.box_low), np.array(training.box_high)
    poses = low + (high - low) * rng.random((500, 6))
    error = network.predict(cable_lengths_batch(params, poses)) - poses
    assert np.sqrt(np.mean(np.sum(error[:, :3] ** 2, axis=1))) <= 1e-3
    one = network.predict_one(cable_lengths_batch(params, poses[:1])[0])
    np.testing.assert_allclose(one, network.predict(cable_lengths_batch(params, poses[:1]))[0], atol=1e-12)
    # A second call reads the cache.
    _, hit, again = load_or_train(m, task, announce=lambda msg: None)
    assert hit and again == accuracy


def test_cache_key_follows_the_model_and_the_settings():
    m = model()
    task = dataclasses.replace(CableTask(), **SMALL_NET)
    base = cache_file(m, training_settings(task, m))
    assert cache_file(m, training_settings(dataclasses.replace(task, fk_seed=1), m)) != base
    assert cache_file(m, training_settings(dataclasses.replace(task, fk_margin=0.06), m)) != base
    spec = CableRobot.model_spec()
    spec.site("anchor_1").pos = np.asarray(spec.site("anchor_1").pos) + [0.001, 0.0, 0.0]
    moved = compile_spec(spec)
    assert model_hash(moved) != model_hash(m)
    assert cache_file(moved, training_settings(task, moved)) != base
    assert model_hash(model()) == model_hash(m)  # and is stable
    assert cache_key("a", {"x": 1}) == cache_key("a", {"x": 1})


def test_sensor_faults_bias_noise_and_resolution():
    rng = np.random.default_rng(0)
    truth = np.full(6, 2.0)
    biased = SensorFaults(6, 0.0, (0.01,), 0.0, rng).apply(truth)
    np.testing.assert_allclose(biased, 2.01)
    per_cable = SensorFaults(6, 0.0, tuple(range(6)), 0.0, rng).apply(truth)
    np.testing.assert_allclose(per_cable, 2.0 + np.arange(6))
    noisy = np.array([SensorFaults(6, 1e-3, (0.0,), 0.0, rng).apply(truth) for _ in range(4000)])
    assert abs(noisy.std() - 1e-3) < 5e-5 and abs(noisy.mean() - 2.0) < 1e-4
    quantized = SensorFaults(6, 0.0, (0.0,), 1e-3, rng).apply(truth + 0.00037)
    np.testing.assert_allclose(quantized, 2.0)
    assert not SensorFaults(6, 0.0, (0.0,), 0.0, rng).active


def test_kalman_covariance_matches_the_simulated_error():
    """The filter's steady covariance against the spread of its error over 4,000 simulated
    double integrators driven by the same white acceleration: within 8 % (4,000 samples give
    a standard error of about 2 % on a variance)."""
    dt, sigma_a, sigma_z, n = 0.01, 2.0, 2e-4, 4000
    rng = np.random.default_rng(0)
    kf = DoubleIntegratorKalman(np.full(n, sigma_a), np.full(n, sigma_z), np.full(n, 1e-3), np.full(n, 0.1))
    q = rng.normal(0, 1e-3, n)
    v = rng.normal(0, 0.1, n)
    kf.reset(np.zeros(n), np.zeros(n))
    accel = np.sin(np.arange(300) * 0.05)  # the known input
    for k in range(300):
        w = rng.normal(0, sigma_a, n)
        q, v = q + dt * v + 0.5 * dt * dt * (accel[k] + w), v + dt * (accel[k] + w)
        kf.predict(np.full(n, accel[k]), dt)
        kf.update(q + rng.normal(0, sigma_z, n))
    err_q, err_v = kf.position - q, kf.rate - v
    cov = kf.covariance()[0]
    assert abs(np.var(err_q) / cov[0, 0] - 1) < 0.08
    assert abs(np.var(err_v) / cov[1, 1] - 1) < 0.08
    assert abs(np.mean(err_q * err_v) / cov[0, 1] - 1) < 0.12
    assert abs(np.mean(err_q)) < 4 * math.sqrt(cov[0, 0] / n)


def run_sensing(tmp_path, sets, duration=0.6, seed=0):
    run = prepare("cable-seed", None, duration, ["task.sensing=lengths", *sets], seed)
    sink = TraceSink(tmp_path, run.info())
    outcome = run.simulate([sink])
    assert outcome.error is None
    return sink


def test_sensing_trace_and_metrics(tmp_path):
    sink = run_sensing(tmp_path, ["plant.length_noise=1e-4"])
    trace = sink.arrays
    for key in ("pose_estimate", "fk_pose", "fk_error", "estimate_error", "fk_iterations", "lengths"):
        assert key in trace, key
    np.testing.assert_allclose(trace["fk_error"], trace["fk_pose"] - trace["pose"], atol=1e-12)
    m = sink.metrics
    assert m["fk_failures"] == 0
    for name in ("fk", "estimate"):
        assert 0 < m[f"{name}_position_rms_m"] <= m[f"{name}_position_max_m"] < 2e-3
    # The filter is better than the raw FK under noise.
    assert m["estimate_orientation_rms_rad"] < m["fk_orientation_rms_rad"]
    # The same seed gives the same noisy lengths, another seed other ones.
    again = run_sensing(tmp_path / "b", ["plant.length_noise=1e-4"])
    np.testing.assert_array_equal(again.arrays["lengths"], trace["lengths"])
    other = run_sensing(tmp_path / "c", ["plant.length_noise=1e-4"], seed=1)
    assert not np.array_equal(other.arrays["lengths"], trace["lengths"])


def test_exact_lengths_give_the_true_pose(tmp_path):
    sink = run_sensing(tmp_path, [])
    assert sink.metrics["fk_position_max_m"] < 1e-9
    assert sink.metrics["fk_orientation_max_rad"] < 1e-9


def test_encoder_resolution_and_bias_reach_the_trace(tmp_path):
    sink = run_sensing(tmp_path, ["plant.encoder_resolution=1e-4", "plant.length_bias=0.002"], duration=0.1)
    lengths = sink.arrays["lengths"]
    np.testing.assert_allclose(lengths / 1e-4, np.round(lengths / 1e-4), atol=1e-6)
    truth = cable_lengths_batch(CableRobotParameters.from_model(model()), sink.arrays["pose"])
    assert abs(np.mean(lengths - truth) - 0.002) < 3e-5


def test_state_sensing_is_the_default_and_unchanged(tmp_path):
    run = prepare("cable-seed", None, 0.2, [], 0)
    assert run.robot.sensing is None
    sink = TraceSink(tmp_path, run.info())
    run.simulate([sink])
    assert "pose_estimate" not in sink.arrays
    np.testing.assert_allclose(sink.arrays["pose"][:, :3], sink.arrays["qpos"][:, :3])


@pytest.mark.slow
def test_closed_loop_from_noisy_lengths_network_and_newton(tmp_path):
    """The issue's run: network+newton FK from lengths with 0.1 mm noise settles within 1 mm."""
    sets = [
        "task.fk=network+newton",
        "plant.length_noise=0.0001",
        "task.fk_samples=3000",
        "task.fk_iterations=150",
    ]
    sink = run_sensing(tmp_path, sets, duration=5.0)
    m = sink.metrics
    assert m["position_rms_settled_m"] <= 1e-3
    assert m["tension_violation_ticks"] == 0
    assert m["fk_failures"] == 0


def test_train_fk_cli(tmp_path, fresh_cache):
    args = [sys.executable, "-m", "cablesim.cli", "train-fk", "cable-seed", "--samples", "300",
            "--iterations", "20", "--set", "task.fk_span=0.5", "--quiet"]  # fmt: skip
    first = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    assert "trained" in first.stdout and "training the FK network once" in first.stderr
    second = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert second.returncode == 0 and "cached" in second.stdout
    bad = subprocess.run(args[:4] + ["--samples", "10"], capture_output=True, text=True, timeout=300)
    assert (
        bad.returncode == 2
        and "task.fk_samples=10 is out of range" in bad.stderr
        and "Traceback" not in bad.stderr
    )
    wrong = subprocess.run(args[:4] + ["brachiation-sim1"], capture_output=True, text=True, timeout=300)
    assert wrong.returncode == 2 and "has no 'train-fk'" in wrong.stderr
