"""The Gymnasium environments: Gymnasium's own checker, seeded resets, the action mapping onto
the compiled model's ctrlrange, typed errors, and the MPC experts reproducing ``cablesim run``."""

import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium", reason="the gym extra is not installed (pip install '.[gym]')")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import cablesim  # noqa: E402
import cablesim.envs  # noqa: E402
from cablesim.errors import ScenarioError, SettingsError  # noqa: E402

IDS = ["cablesim/CableRobot-v0", "cablesim/Brachiation-v0"]


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasiums_checker_passes_with_warnings_as_errors(env_id):
    env = gym.make(env_id, duration=1.0, render_mode="rgb_array", width=160, height=120)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.std() > 1.0  # a scene, not a blank frame
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_seeded_reset_is_deterministic(env_id):
    def rollout(seed):
        env = gym.make(env_id, duration=0.5, settings={"plant.sensor_noise": 1e-3})
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        out = [obs]
        for _ in range(10):
            obs, reward, *_ = env.step(env.action_space.sample())
            out += [obs, np.array([reward])]
        return np.concatenate(out)

    np.testing.assert_array_equal(rollout(3), rollout(3))
    assert not np.array_equal(rollout(3), rollout(4))


def test_actions_map_onto_the_compiled_ctrlrange_and_outside_is_clipped_and_counted():
    env = gym.make("cablesim/CableRobot-v0", duration=0.5, settings={"task.umax": 50})
    env.reset(seed=0)
    base = env.unwrapped
    np.testing.assert_array_equal(base.low, base.model.actuator_ctrlrange[:, 0])
    np.testing.assert_array_equal(base.high, base.model.actuator_ctrlrange[:, 1])
    assert base.high.max() == 50.0
    _, _, _, _, info = env.step(np.full(6, 0.5, dtype=np.float32))
    np.testing.assert_allclose(base.data.ctrl, 0.75 * 50.0)
    _, _, _, _, info = env.step(np.r_[3.0, -2.0, 0, 0, 0, 0].astype(np.float32))
    assert info["clipped_actions"] == 2
    np.testing.assert_allclose(base.data.ctrl[:2], [50.0, 0.0])


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        ({"scenario": "no-such"}, ScenarioError, "unknown scenario 'no-such'"),
        ({"scenario": "brachiation-sim1"}, ScenarioError, "of the brachiation robot"),
        ({"settings": {"plant.mass": -1}}, SettingsError, "plant.mass=-1 is out of range"),
    ],
)
def test_bad_input_raises_the_typed_error_of_run(kwargs, error, message):
    with pytest.raises(error, match=message):
        gym.make("cablesim/CableRobot-v0", **kwargs)
    if "settings" in kwargs or kwargs["scenario"] == "no-such":
        with pytest.raises(error, match=message):
            cablesim.run(kwargs.get("scenario", "cable-seed"), settings=kwargs.get("settings"))


def test_randomized_plant_settings_are_drawn_per_seeded_reset():
    env = gym.make("cablesim/CableRobot-v0", duration=0.2, randomize={"plant.mass": (8.0, 12.0)})
    masses = []
    for seed in (0, 1, 0):
        env.reset(seed=seed)
        masses.append(float(env.unwrapped.model.body("platform").mass[0]))
    assert masses[0] == masses[2] != masses[1] and all(8.0 <= m <= 12.0 for m in masses)


def expert_rollout(env_id, controller, scenario, duration, settings):
    env = gym.make(env_id, scenario=scenario, duration=duration, settings=settings, record=True)
    policy = cablesim.envs.expert(env, controller)
    obs, _ = env.reset(seed=0)
    done, total = False, 0.0
    while not done:
        obs, reward, terminated, truncated, _ = env.step(policy(obs))
        total += reward
        done = terminated or truncated
    return env.unwrapped, total


@pytest.mark.slow
@pytest.mark.parametrize(
    "env_id, controller, scenario, duration, settings",
    [
        ("cablesim/CableRobot-v0", "iol-lmpc", "cable-seed", 5.0, {}),
        ("cablesim/Brachiation-v0", "swing-rti", "brachiation-traverse", 10.0, {"controller.replan": "off"}),
    ],
)
def test_the_expert_rollout_is_cablesim_run(env_id, controller, scenario, duration, settings):
    """The same trace to 1e-9 and the same robot metrics as ``cablesim run`` (seed 0)."""
    env, _ = expert_rollout(env_id, controller, scenario, duration, settings)
    run = cablesim.run(scenario, controller=controller, duration=duration, settings=settings)
    trace = env.trace()
    for key in ("t", "qpos", "qvel", "command", "ctrl", "eq_active", *env.robot.trace_schema):
        if key in run.trace and run.trace[key].dtype.kind in "fiub":
            np.testing.assert_allclose(trace[key], run.trace[key], atol=1e-9, rtol=0, err_msg=key)
    robot_metrics = env.robot.metrics(run.trace)
    for key, value in env.robot.metrics(trace).items():
        assert value == robot_metrics[key], key
    assert trace["t"].size == run.trace["t"].size
