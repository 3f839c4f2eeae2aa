"""The travelling controllers' online mass estimate: its prediction against the analytic model
with the masses put in, its convergence on data of known masses (both hands' chains), and in
closed loop on MuJoCo, whose compiled body masses are the answer."""

from dataclasses import replace

import mujoco
import numpy as np
import pytest

import cablesim
from cablesim.integrators import rk4_step
from cablesim.robots.brachiation import BrachiationRobot
from cablesim.robots.brachiation.dynamics import chain_from_model, state_derivative
from cablesim.runs import prepare
from cablesim.sinks.trace import events_from_trace
from controllers.brachiation.mass_estimate import MassEstimateSettings, MassEstimator, sensitivity_function
from controllers.brachiation.rti_tracker import linearization


@pytest.fixture(scope="module")
def chains():
    model = mujoco.MjModel.from_xml_path(str(BrachiationRobot.model_path()))
    return {1: chain_from_model(model, 1), 2: chain_from_model(model, 2)}


def _rk4(chain, x, u, dt, steps):
    for _ in range(steps):
        x = rk4_step(lambda q, v: state_derivative(chain, q, v), x, u, dt / steps)
    return x


def test_the_prediction_takes_the_masses_as_an_input(chains):
    """The RTI's linearization and the estimator's stage with masses m equal the numpy model's
    RK4 on the chain with those masses (to 1e-12), and the stage's mass derivative equals
    central differences of it."""
    chain, masses = chains[2], np.array([1.5, 0.9, 3.7])
    heavy = chain.with_masses(*masses)
    x = np.array([-1.2, 0.6, 0.4, 0.8, -1.5, 2.0])
    want = _rk4(heavy, x, 4.0, 0.02, 2)
    fn = linearization(chain, 2, 2)
    f = np.asarray(fn(np.tile(x, (3, 1)).T, np.array([[4.0, 4.0]]), 0.02, np.zeros(2), masses)[0])
    assert np.allclose(f[:, 0], want, atol=1e-12, rtol=0)
    stage = sensitivity_function(chain, 2)
    nxt, jac = (np.asarray(v) for v in stage(x, 4.0, 0.02, masses))
    assert np.allclose(nxt.ravel(), want, atol=1e-12, rtol=0)
    for k in range(3):
        step = np.eye(3)[k] * 1e-5
        plus = _rk4(chain.with_masses(*(masses + step)), x, 4.0, 0.02, 2)
        minus = _rk4(chain.with_masses(*(masses - step)), x, 4.0, 0.02, 2)
        assert np.allclose(jac[:, k], (plus - minus) / 2e-5, atol=1e-7, rtol=0)


def test_the_estimate_finds_the_masses_of_swings_on_either_hand(chains):
    """Swings simulated by the analytic model with other masses (arms 1.0 and 1.45 kg, body 3.7
    kg; finer RK4 steps than the estimator's, the rates with 5 mrad/s of noise), alternating
    the fixed hand: the estimate (world labels) ends within 1 % of them, from the model's."""
    true = np.array([1.0, 1.45, 3.7])
    order = {1: [0, 1, 2], 2: [1, 0, 2]}
    period, rng = 0.02, np.random.default_rng(3)
    settings = MassEstimateSettings()
    estimator = MassEstimator(chains, 2, period, settings)
    for phase in range(6):
        hand = 1 + phase % 2
        chain = chains[hand].with_masses(*true[order[hand]])
        x = np.array([-np.pi / 2 + 0.4, 0.3, -0.2, 0.0, 0.0, 0.0])
        for k in range(60):
            u = 8.0 * np.sin(2 * np.pi * k * period / 0.7 + phase)
            noisy = x + np.concatenate([np.zeros(3), 5e-3 * rng.standard_normal(3)])
            estimator.update((hand, phase), noisy)
            estimator.acted(u)
            x = _rk4(chain, x, u, period, 20)
    assert np.allclose(estimator.masses, true, rtol=0.01, atol=0)
    assert estimator.used > 300


def test_a_disabled_estimate_keeps_the_model_masses(chains):
    estimator = MassEstimator(chains, 2, 0.02, replace(MassEstimateSettings(), enabled=False))
    x = np.array([-1.2, 0.3, -0.2, 0.0, 0.0, 0.0])
    for _ in range(5):
        estimator.update((1, 0), x)
        estimator.acted(5.0)
        x = _rk4(chains[1].with_masses(1.0, 1.0, 4.0), x, 5.0, 0.02, 10)
    assert np.array_equal(estimator.masses, np.array(chains[1].masses)) and estimator.used == 0


def test_in_closed_loop_the_estimate_is_the_plants_masses():
    """swing-line on MuJoCo with the body 20 % heavier and the arms 20 % lighter than the
    controller's model: after 5 s the estimate is within 0.5 % of the compiled plant's masses."""
    settings = {"plant.body_mass": 3.6, "plant.arm_mass": 0.96}
    sets = [f"{k}={v}" for k, v in settings.items()]
    plant = prepare("brachiation-line", controller="swing-line", sets=sets)
    want = [float(plant.model.body(name).mass[0]) for name in ("arm_1", "arm_2", "body")]
    result = cablesim.run("brachiation-line", controller="swing-line", duration=5.0, settings=settings)
    got = [float(np.ravel(result.trace[f"extra_mass_{k}"])[-1]) for k in ("arm_1", "arm_2", "body")]
    assert np.allclose(got, want, rtol=5e-3, atol=0)


@pytest.mark.parametrize("sets", [(), ("controller.mass_estimate.enabled=false",)])
def test_the_reset_builds_every_hands_stage_before_the_first_tick(sets):
    """The estimate's stages of both hands are built at the reset (the first phase of hand 2,
    at the first catch, would otherwise generate and load its code, 30-40 ms in one tick), and
    none where the estimate is off."""
    run = prepare("brachiation-traverse", controller="swing-rti", sets=list(sets))
    run.robot.reset(run.data)
    run.controller.reset(run.robot.observe(run.data))
    assert set(run.controller.masses.stages) == (set() if sets else {1, 2})


def _catch_offsets(result) -> np.ndarray:
    """Each catch's x less the grasp point the controller named for it (after the opening)."""
    trace = result.trace
    named = np.ravel(trace["extra_grasp_target_x"])
    grasps = [e for e in events_from_trace(trace) if e["kind"] == "grasp"]
    return np.array([e["x"] - named[e["tick"] - 1] for e in grasps if np.isfinite(named[e["tick"] - 1])])


@pytest.mark.slow
def test_a_heavier_robot_catches_at_its_points_with_the_estimate_and_no_early_catch():
    """Layout 1036 with the body 20 % heavier, 12 s: with the mass estimate and the RTI's rows
    below the catch band, every catch is within 3 cm of its point; without the rows, the hand
    enters the band early and at least one catch lands 5 cm or more short (the stretch where an
    early catch strands the robot further on)."""
    settings = {"task.obstacle_seed": 1036, "plant.body_mass": 3.6, "controller.replan": "sync"}
    kept = cablesim.run("brachiation-line", controller="swing-line", duration=12.0, settings=settings)
    early = cablesim.run(
        "brachiation-line", controller="swing-line", duration=12.0,
        settings={**settings, "controller.no_early_catch": False},
    )  # fmt: skip
    on, off = _catch_offsets(kept), _catch_offsets(early)
    assert len(on) >= 12 and np.abs(on).max() <= 0.03
    assert off.min() <= -0.05
