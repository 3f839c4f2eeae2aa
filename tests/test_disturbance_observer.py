"""The offset-free observer designed from stated noises (controllers/common/disturbance_observer.py)
and the sensing path's statement of its own noise (cablesim/robots/cable/sensing.py)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

import cablesim
from controllers.common.disturbance_observer import DisturbanceKalman

T = 0.01


def riccati_gain(accel_std: float, drift_std: float, r: np.ndarray) -> np.ndarray:
    """The steady-state Kalman gain written out here from the model's equations."""
    a = np.array([[1, T, T * T / 2], [0, 1, T], [0, 0, 1]])
    g = np.array([T * T / 2, T, 0.0])
    q = accel_std**2 * np.outer(g, g) + np.diag([0.0, 0.0, drift_std**2 * T])
    c = np.eye(3)[: r.shape[0]]
    p = solve_discrete_are(a.T, c.T, q, r)
    return p @ c.T @ np.linalg.inv(c @ p @ c.T + r)


@pytest.mark.parametrize("measures_rate", [True, False])
def test_the_gain_converges_to_the_riccati_solution(measures_rate):
    """From a covariance far from steady state, the filter's recursion under constant noises
    ends at the gain of scipy's discrete algebraic Riccati solution, per output."""
    accel, drift = np.array([0.5, 1.0, 2.0]), np.array([1.0, 3.5, 8.0])
    pos_std, rate_std = np.array([1e-4, 3e-4, 1e-3]), np.array([1e-3, 5e-3, 2e-2])
    rates = rate_std if measures_rate else None
    kf = DisturbanceKalman(3, T, accel, drift, 0.5, 1e9)
    kf.start(np.zeros(3), np.zeros(3))
    kf.p = np.tile(np.eye(3), (3, 1, 1))  # far from the steady state
    rng = np.random.default_rng(0)
    for _ in range(3000):
        kf.step(np.zeros(3), rng.normal(0, pos_std), rng.normal(0, rate_std), pos_std, rates)
    gains = kf.gain(pos_std, rates)
    for i in range(3):
        nz = 2 if measures_rate else 1
        r = np.diag([pos_std[i] ** 2, rate_std[i] ** 2][:nz])
        np.testing.assert_allclose(gains[i], riccati_gain(accel[i], drift[i], r), rtol=1e-8, atol=1e-10)


def test_a_longer_interval_predicts_as_its_steps():
    """Predicting over 3 T at once (after ticks the loop skipped) moves the estimate as three
    steps of T do under the same acceleration, with nothing measured (position std inf)."""
    once, thrice = (DisturbanceKalman(2, T, 1.0, 3.5, 0.5, 1e9) for _ in range(2))
    std = np.full(2, 1e-4)
    for kf in (once, thrice):
        kf.step(np.zeros(2), np.array([0.1, -0.2]), np.array([0.3, 0.0]), std, std)
        kf.x[:, 2] = [0.5, -0.7]  # a disturbance already estimated
    accel, none, zero = np.array([1.0, -2.0]), np.full(2, np.inf), np.zeros(2)
    for _ in range(3):
        thrice.step(accel, zero, zero, none, None)
    once.step(accel, zero, zero, none, None, dt=3 * T)
    np.testing.assert_allclose(once.x, thrice.x, rtol=1e-12, atol=1e-15)
    assert once.p is not None and np.all(np.linalg.eigvalsh(once.p) > 0)


def test_a_constant_disturbance_is_estimated_and_noise_raises_no_alarm():
    """A double integrator y'' = a + d under stated white noise: the estimate ends at d within
    its stated uncertainty, and over 5,000 ticks of noise alone the detector stays quiet."""
    d = np.array([0.4, -1.2, 2.0])
    pos_std, rate_std = np.full(3, 1e-4), np.full(3, 2e-3)
    kf = DisturbanceKalman(3, T, 1.0, 3.5, 0.5, 3.0)
    rng = np.random.default_rng(1)
    y, v = np.zeros(3), np.zeros(3)
    for _ in range(5000):
        accel = -40 * y - 10 * v  # a stabilizing feedback: the loop stays near the origin
        y, v = y + T * v + T * T / 2 * (accel + d), v + T * (accel + d)
        kf.step(accel, y + rng.normal(0, pos_std), v + rng.normal(0, rate_std), pos_std, rate_std)
    assert kf.p is not None
    np.testing.assert_allclose(kf.disturbance, d, atol=4 * np.sqrt(kf.p[:, 2, 2]).max())
    assert kf.alarms <= 5  # a CUSUM with k = 0.5, h = 3 alarms about once per 10^3 samples


def test_a_step_is_detected_and_taken_in_faster_than_by_the_steady_gain():
    """A 6 m/s^2 step in d (a 60 N push on 10 kg): the CUSUM alarms within three ticks and the
    estimate is within 10 % of the step sooner than without the detector."""

    def ticks_to_take_in(threshold: float) -> tuple[int, int]:
        kf = DisturbanceKalman(1, T, 1.0, 3.5, 0.5, threshold)
        y, v, std = np.zeros(1), np.zeros(1), np.full(1, 1e-6)
        kf.step(np.zeros(1), y, v, std, std)
        alarm_at = -1
        for k in range(200):
            y, v = y + T * v + T * T / 2 * 6.0, v + T * 6.0
            kf.step(np.zeros(1), y, v, std, std)
            if alarm_at < 0 and kf.alarms:
                alarm_at = k
            if abs(kf.disturbance[0] - 6.0) < 0.6:
                return k, alarm_at
        raise AssertionError("the step was never taken in")

    detected, alarm_at = ticks_to_take_in(3.0)
    plain, no_alarm = ticks_to_take_in(1e9)
    assert 0 <= alarm_at <= 2 and no_alarm == -1
    assert detected < plain


@pytest.mark.parametrize("noise", [1e-4, 3e-4])
def test_the_settled_error_from_noisy_lengths_meets_its_target(noise):
    """cable-seed from measured lengths (Newton FK): settled position RMS <= 0.05 mm + 0.8 sigma,
    with no tension request out of bounds (docs/benchmarks: the sweep over six levels)."""
    sets = {"task.sensing": "lengths", "plant.length_noise": noise}
    m = cablesim.run("cable-seed", settings=sets).metrics
    assert m["position_rms_settled_m"] <= 5e-5 + 0.8 * noise
    assert m["tension_violation_ticks"] == 0


def test_the_fk_pose_noise_matches_monte_carlo():
    """The FK pose's stated standard deviations (the length noise through J^-1) against the
    spread of Newton's poses from noisy lengths at the start pose, 2,000 draws, within 10 %."""
    from cablesim.runs import prepare

    run = prepare("cable-seed", sets=["task.sensing=lengths", "plant.length_noise=1e-4"])
    sensing = run.robot.sensing
    pose = np.asarray(run.robot.task.initial_pose, dtype=float)
    lengths = sensing.newton.residual(pose.tolist(), [0.0] * 6)
    stated = sensing.fk_pose_std(pose, np.array(lengths))
    rng = np.random.default_rng(2)
    poses = [sensing.newton.solve(np.array(lengths) + rng.normal(0, 1e-4, 6), pose).pose for _ in range(2000)]
    np.testing.assert_allclose(np.std(poses, axis=0), stated, rtol=0.1)
