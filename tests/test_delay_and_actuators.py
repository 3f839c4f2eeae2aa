"""Loop-delay compensation (``controller.delay``) against closed forms, the actuators' response
and noise (``plant.torque_*``, ``plant.tension_*``) against their recurrence, and the bad input
of both."""

import numpy as np
import pytest

import cablesim
from controllers.common.actuator import ActuatorInverse
from controllers.common.delay import InFlight


def double_integrator(x, u):
    return np.concatenate([x[1:], u])


def test_the_prediction_of_a_double_integrator_over_its_delay_is_exact():
    """Commands u_j sent at t_j = j T act from t_j + d: the state at t + d from the pieces of
    constant acceleration, y += v h + a h^2 / 2, v += a h, against the predictor."""
    period, delay = 0.01, 0.025  # 2.5 ticks in flight
    in_flight = InFlight(delay, period, max_step=period)
    sent = {0: 1.0, 1: -2.0, 2: 0.5, 3: 3.0, 4: -1.0}
    for j, u in sent.items():
        in_flight.record(j * period, [u])
    t, x = 5 * period, np.array([0.3, -0.7])
    # over [t, t + d) = [0.05, 0.075): u_2 until 0.045 + ... : arrivals t_j + d = 0.025 + j T
    pieces = [(0.055 - 0.05, sent[2]), (0.065 - 0.055, sent[3]), (0.075 - 0.065, sent[4])]
    y, v = x
    for h, a in pieces:
        y, v = y + v * h + 0.5 * a * h * h, v + a * h
    np.testing.assert_allclose(in_flight.predict(x, t, double_integrator), [y, v], atol=1e-15)
    assert [(round(h, 12), float(u[0])) for h, u in in_flight.segments(t, t + delay)] == [
        (round(h, 12), a) for h, a in pieces
    ]


def test_the_first_command_is_held_until_it_arrives_and_nothing_predicts_the_first_tick():
    in_flight = InFlight(0.03, 0.01, 0.01)
    x = np.array([1.0, 2.0])
    np.testing.assert_array_equal(in_flight.predict(x, 0.0, double_integrator), x)  # nothing sent yet
    in_flight.record(0.0, [4.0])  # arrives at 0.03; the plant holds it from the start
    pieces = in_flight.segments(0.01, 0.04)
    assert sum(h for h, _ in pieces) == pytest.approx(0.03) and all(u[0] == 4.0 for _, u in pieces)
    assert InFlight(0.0, 0.01, 0.01).segments(0.0, 0.0) == []


def run_trace(scenario, *sets, seed=0, duration=0.5):
    return cablesim.run(
        scenario, duration=duration, seed=seed, settings=dict(s.split("=", 1) for s in sets)
    ).trace


def motor_command(trace) -> np.ndarray:
    """The command in the actuators' own units (data.ctrl): the brachiation motor's sign flips
    against the paper's theta2 while hand 2 holds the line."""
    if "fixed_hand" not in trace:
        return trace["ctrl"]
    return trace["ctrl"] * np.where(trace["fixed_hand"] == 1, 1.0, -1.0).reshape(-1, 1)


@pytest.mark.parametrize(
    ("scenario", "prefix", "k"), [("brachiation-traverse", "torque", 0.4), ("cable-seed", "tension", 1.6)]
)
def test_the_actuator_response_follows_its_recurrence(scenario, prefix, k):
    """level_0 = command_0, level_j = level_{j-1} + k (command_j - level_{j-1}), clamped to the
    actuators' range; the trace keeps both."""
    trace = run_trace(scenario, f"plant.{prefix}_response={k}", duration=3.0)
    command, delivered = motor_command(trace), trace["ctrl_actuator"]
    level = command[0].copy()
    lo, hi = (-30.0, 30.0) if prefix == "torque" else (0.0, 100.0)
    for j in range(len(command)):
        if j:
            level = level + k * (command[j] - level)
        np.testing.assert_allclose(delivered[j], np.clip(level, lo, hi), atol=1e-9)
    assert np.max(np.abs(delivered - command)) > 0.1  # it does lag (or overshoot)


@pytest.mark.slow
def test_the_actuator_noise_is_seeded():
    a, b, c = (
        run_trace("brachiation-sim1", "plant.torque_noise=1.1", seed=s, duration=10.0) for s in (3, 3, 4)
    )
    np.testing.assert_array_equal(a["ctrl_actuator"], b["ctrl_actuator"])
    assert not np.array_equal(a["ctrl_actuator"], c["ctrl_actuator"])
    noise = a["ctrl_actuator"] - motor_command(a)
    inside = np.abs(a["ctrl"]) < 25  # away from the clamp
    assert inside.sum() > 50 and 0.8 < float(np.std(noise[inside])) < 1.4


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["run", "cable-seed", "--set", "controller.delay=-0.01"], "controller.delay"),
        (["run", "brachiation-sim1", "--set", "plant.torque_response=0"], "torque_response"),
        (["run", "brachiation-sim1", "--set", "plant.torque_response=2.5"], "torque_response"),
        (["run", "cable-seed", "--set", "plant.tension_noise=-1"], "tension_noise"),
        (["run", "cable-seed", "--set", "plant.torque_noise=1"], "torque_noise"),
        (["run", "cable-seed", "--set", "controller.actuator_response=0"], "actuator_response"),
        (
            [
                "run",
                "brachiation-sim1",
                "--controller",
                "swing-rti",
                "--set",
                "controller.actuator_response=3",
            ],
            "actuator_response",
        ),
    ],
)
def test_bad_fault_settings_are_one_line_and_exit_2(args, words, cablesim_cli):
    done = cablesim_cli(*args)
    assert done.returncode == 2
    assert words in done.stderr and len(done.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "controller",
    [
        "iol-lmpc",
        pytest.param("iol-pd", marks=pytest.mark.slow),
        pytest.param("ctc-tdqp", marks=pytest.mark.slow),
    ],
)
def test_compensating_the_loop_delay_tracks_better(controller):
    """cable-seed with a 40 ms loop delay: the settled error with controller.delay = 0.04 is
    smaller than without, and no tension request leaves its bounds."""
    plain = cablesim.run("cable-seed", controller=controller, settings={"plant.delay": 0.04}).metrics
    kept = cablesim.run(
        "cable-seed", controller=controller, settings={"plant.delay": 0.04, "controller.delay": 0.04}
    ).metrics
    assert kept["completed"]
    assert kept["position_rms_settled_m"] < 0.5 * plain["position_rms_settled_m"] or not plain["completed"]


@pytest.mark.slow
def test_the_estimation_filter_drops_a_detected_slack_cable_from_its_known_input():
    """After the robot detects cable 3 slack, the tensions the filter integrates exclude it,
    whatever a controller commands."""
    run = cablesim.prepare(
        "cable-seed", duration=1.0, settings={"task.sensing": "lengths", "plant.cable_failure": "3@0.3"}
    )
    run.simulate([])
    robot = run.robot
    failed = robot.failure.failed
    assert failed[2] and not failed[[0, 1, 3, 4, 5]].any()
    robot.apply(run.data, np.full(6, 10.0))
    np.testing.assert_array_equal(robot.sensing.last_tensions, [10.0, 10.0, 0.0, 10.0, 10.0, 10.0])


@pytest.mark.parametrize("k", [0.1, 0.5, 1.5, 2.0])
def test_the_actuator_inverse_brings_the_plants_level_to_what_is_wanted(k):
    """The inverse's commands through the plant's recurrence level_k = level_(k-1) + k (c_k -
    level_(k-1)): the level equals the wanted value whenever the command is not clamped (always
    for k >= 1), and the inverse follows the level exactly."""
    rng = np.random.default_rng(0)
    inverse = ActuatorInverse(k, 0.0, 100.0)
    level = None
    clamped = 0
    for wanted in 50 + 20 * np.sin(0.05 * np.arange(300)) + rng.normal(0, 0.5, 300):
        sent = inverse.command([wanted])
        level = sent.copy() if level is None else level + k * (np.clip(sent, 0, 100) - level)
        assert inverse.level is None or np.allclose(inverse.level, level, atol=1e-12)
        if 0.0 < sent[0] < 100.0:
            assert level[0] == pytest.approx(wanted, abs=1e-9)
        else:
            clamped += 1
    assert clamped == 0 or k < 1


@pytest.mark.parametrize("k", [0.1, 2.0])
def test_compensating_the_actuator_response_tracks_better(k):
    """cable-seed with slow (k = 0.1) and overshooting (k = 2) winches: iol-lmpc's settled error
    with controller.actuator_response = k is below 0.1 mm, without it over 2 mm (k = 0.1: 5.8 mm,
    k = 2: 0.8 m)."""
    sets = {"plant.tension_response": k}
    plain = cablesim.run("cable-seed", settings=sets).metrics
    kept = cablesim.run("cable-seed", settings={**sets, "controller.actuator_response": k}).metrics
    assert kept["position_rms_settled_m"] < 1e-4 < 2e-3 < plain["position_rms_settled_m"]
    assert kept["tension_violation_ticks"] == 0


def test_the_push_detector_takes_in_a_push_faster(nominal_cable_seed):
    """cable-seed under 60 N pushes (the battery's case, seed 0): iol-lmpc's settled error with
    the observer's CUSUM push detector meets the battery's 5 mm; with the detector off
    (push_threshold = 1e9: the steady-state Kalman gain alone) it does not; without pushes the
    detector never fires, so nominal tracking is the same."""
    sets = {"plant.push_force": 60, "plant.push_duration": 0.1, "plant.push_interval": 1.0}
    detected = cablesim.run("cable-seed", settings=sets).metrics
    plain_gain = cablesim.run("cable-seed", settings={**sets, "controller.push_threshold": 1e9}).metrics
    assert detected["position_rms_settled_m"] < 5e-3 < plain_gain["position_rms_settled_m"]
    nominal = nominal_cable_seed.metrics["position_rms_settled_m"]
    off = cablesim.run("cable-seed", settings={"controller.push_threshold": 1e9}).metrics
    assert nominal == pytest.approx(off["position_rms_settled_m"], rel=1e-9)


def test_the_rti_tracker_plans_only_torques_a_slow_motor_can_reach():
    """swing-rti with a motor of response k = 0.1 told to it plans only torques reachable from
    the motor's level by a command in range, |u_k - (1 - k) u_(k-1)| <= k u_max: the motor
    follows the plant's recurrence and the robot still brachiates (a grasp per 4 s, the hand
    below the line), where the exact inverse alone let the hand rise 0.12 m above it."""
    k = 0.1
    run = cablesim.run(
        "brachiation-traverse", duration=8.0,
        settings={"plant.torque_response": k, "controller.actuator_response": k},
    )  # fmt: skip
    sent = motor_command(run.trace)[:, 0]  # the command in the motor's sign (data.ctrl)
    level = run.trace["ctrl_actuator"][:, 0]
    recurrence = level[:-1] + k * (np.clip(sent[1:], -30.0, 30.0) - level[:-1])
    np.testing.assert_allclose(level[1:], recurrence, atol=1e-9)
    assert run.metrics["grasps"] >= 2 and run.metrics["hand_above_line_max_m"] <= 0.05
