"""The native vector environments (``gymnasium.make_vec(..., vectorization_mode=
"vector_entry_point")``): the same trajectories as N single environments with the same seeds,
Gymnasium's autoreset rules at a termination, randomized settings drawn per environment and
reset, and typed errors."""

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium", reason="the gym extra is not installed (pip install '.[gym]')")

import cablesim.envs  # noqa: E402
from cablesim.envs.vector import CablesimVectorEnv  # noqa: E402
from cablesim.errors import SettingsError  # noqa: E402

CABLE = "cablesim/CableRobot-v0"
RANDOM = {"plant.mass": (8.0, 12.0), "plant.sensor_noise": (0.0, 2e-3)}


def make_vec(env_id=CABLE, n=3, **kwargs):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)


def actions_for(space, steps, seed):
    space.seed(seed)
    return [space.sample() for _ in range(steps)]


@pytest.mark.parametrize(
    "env_id, kwargs",
    [
        (CABLE, {"duration": 0.3, "randomize": RANDOM}),  # the task's batched answers
        (CABLE, {"duration": 0.3, "settings": {"plant.compute_latency": "0.025"}}),  # busy ticks: per env
        ("cablesim/Brachiation-v0", {"duration": 0.3, "settings": {"plant.sensor_noise": 1e-3}}),
    ],
)
def test_vector_trajectories_equal_single_environments_with_the_same_seeds(env_id, kwargs):
    """Two episodes each (next-step autoreset in between), with threads: to 1e-12. The cable
    task answers for all its environments at once, except where a step spans busy ticks."""
    n, steps = 3, 70
    envs = make_vec(env_id, n, **kwargs)
    assert isinstance(envs.unwrapped, CablesimVectorEnv) and envs.unwrapped.threads >= 1
    obs, _ = envs.reset(seed=11)
    actions = actions_for(envs.action_space, steps, 5)
    vector = [obs]
    for a in actions:
        obs, reward, terminated, truncated, _ = envs.step(a)
        vector.append(np.c_[obs, reward, terminated, truncated])
    envs.close()
    for i in range(n):
        env = gym.make(env_id, **kwargs)
        obs, _ = env.reset(seed=11 + i)
        single, ended = [obs], False
        for a in actions:
            if ended:  # the next-step rule: reset, the action ignored, reward 0
                obs, _ = env.reset()
                row, ended = np.r_[obs.astype(float), 0.0, False, False], False
            else:
                obs, reward, terminated, truncated, _ = env.step(a[i])
                row = np.r_[obs.astype(float), reward, terminated, truncated]
                ended = terminated or truncated
            single.append(row)
        for k, (s, v) in enumerate(zip(single, vector, strict=True)):
            np.testing.assert_allclose(v[i], s, rtol=0, atol=1e-12, err_msg=f"env {i} step {k}")


def falling(n=2, **kwargs):
    """Slack cables: the platform falls out of the anchors' box (terminated) in a few ticks."""
    return make_vec(CABLE, n, duration=2.0, **kwargs)


def test_next_step_autoreset_at_a_termination():
    envs = falling()
    envs.reset(seed=0)
    slack = -np.ones(envs.action_space.shape, dtype=np.float32)
    steps, terminated, truncated = 0, np.zeros(2, bool), np.zeros(2, bool)
    while not terminated.any() and steps < 200:
        _, _, terminated, truncated, _ = envs.step(slack)
        steps += 1
    assert terminated.all() and not truncated.any() and steps > 1
    obs, reward, terminated, truncated, info = envs.step(slack)  # the reset step: action ignored
    np.testing.assert_array_equal(reward, 0.0)
    assert not terminated.any() and not truncated.any()
    assert info["_seed"].all() and np.all(info["t"] == 0.0)
    single = gym.make(CABLE, duration=2.0)
    single.reset(seed=0)
    for _ in range(steps):
        single.step(slack[0])
    first, _ = single.reset()  # the seed its generator draws next: what the vector env did
    np.testing.assert_allclose(obs[0], first, rtol=0, atol=1e-12)


def step_to_the_first_termination(envs):
    """Reset (seed 0), then slack cables until an environment terminates: that step's answer."""
    envs.reset(seed=0)
    slack = -np.ones(envs.action_space.shape, dtype=np.float32)
    for _ in range(200):
        answer = envs.step(slack)
        if answer[2].any():
            return answer
    raise AssertionError("no environment terminated in 200 steps")


def test_same_step_autoreset_keeps_the_final_observation():
    envs = falling(autoreset_mode="same_step")
    obs, _, _, _, info = step_to_the_first_termination(envs)
    assert info["_final_obs"].all()
    assert not np.array_equal(info["final_obs"][0], obs[0])  # obs is the new episode's
    assert np.all(info["t"] == 0.0) and np.all(info["final_info"]["t"] > 0.0)


def test_disabled_autoreset_needs_a_masked_reset():
    envs = falling(autoreset_mode="disabled")
    _, _, terminated, _, _ = step_to_the_first_termination(envs)
    slack = -np.ones(envs.action_space.shape, dtype=np.float32)
    with pytest.raises(SettingsError, match="have ended: reset them"):
        envs.step(slack)
    _, info = envs.reset(options={"reset_mask": terminated.copy()})
    assert info["_seed"].tolist() == terminated.tolist()
    envs.step(slack)


def test_randomized_values_lie_in_their_ranges_and_repeat_with_the_seed():
    envs = make_vec(CABLE, 4, duration=0.05, randomize=RANDOM)
    _, first = envs.reset(seed=7)
    _, again = envs.reset(seed=7)
    _, other = envs.reset(seed=8)
    for key, (low, high) in RANDOM.items():
        drawn = first["randomized"][key]
        assert first["randomized"][f"_{key}"].all()
        assert np.all((low <= drawn) & (drawn <= high)) and len(set(drawn.tolist())) == 4
        np.testing.assert_array_equal(drawn, again["randomized"][key])
        assert not np.array_equal(drawn, other["randomized"][key])
    masses = [float(env.model.body("platform").mass[0]) for env in envs.unwrapped.envs]
    np.testing.assert_allclose(masses, other["randomized"]["plant.mass"], rtol=1e-12)  # the last reset


def test_each_environment_draws_anew_at_each_of_its_resets():
    envs = make_vec(CABLE, 2, duration=0.03, randomize={"plant.mass": (8.0, 12.0)})
    _, info = envs.reset(seed=0)
    masses = [info["randomized"]["plant.mass"].copy()]
    hold = np.zeros(envs.action_space.shape, dtype=np.float32)
    for _ in range(8):  # 3-tick episodes: two next-step autoresets
        _, _, _, _, info = envs.step(hold)
        if "randomized" in info:
            masses.append(info["randomized"]["plant.mass"].copy())
    assert len(masses) == 3 and len({m for ms in masses for m in ms.tolist()}) == 6


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: make_vec(randomize={"plant.nope": (1, 2)}), "randomize plant.nope: unknown setting"),
        (lambda: make_vec(randomize={"plant.mass": (12, 8)}), "randomize plant.mass: .* low <= high"),
        (lambda: make_vec(randomize={"plant.mass": (-2, -1)}), "randomize plant.mass: .*out of range"),
        (lambda: make_vec(n=0), "num_envs must be an integer >= 1"),
        (lambda: cablesim.envs.make_vec(CABLE, 2, vectorization_mode="threads"), "mode 'threads'"),
        (lambda: cablesim.envs.make_vec(CABLE, 0), "num_envs"),
        (lambda: make_vec(autoreset_mode="sometimes"), "autoreset_mode 'sometimes'"),
        (lambda: make_vec(threads=0), "threads must be"),
        (lambda: make_vec(settings={"plant.compute_latency": "measured"}), "compute_latency=measured"),
    ],
)
def test_bad_input_raises_the_typed_error_naming_the_key(call, message):
    with pytest.raises(SettingsError, match=message):
        call()


def test_render_gives_each_environments_frame():
    envs = make_vec(CABLE, 2, duration=0.1, render_mode="rgb_array", width=32, height=24)
    envs.reset(seed=0)
    frames = envs.render()
    assert len(frames) == 2 and all(f.shape == (24, 32, 3) for f in frames)
    envs.close()


def test_the_stable_baselines_adapter_resets_in_the_same_step_and_keeps_the_last_observation():
    pytest.importorskip("stable_baselines3", reason="the rl extra is not installed (pip install '.[rl]')")
    from cablesim.envs.sb3 import StableBaselinesVecEnv

    venv = StableBaselinesVecEnv(CABLE, 2, seed=4, duration=2.0)
    obs = venv.reset()
    assert obs.shape == (2, 36)
    slack = -np.ones((2, 6), dtype=np.float32)
    for _ in range(200):
        obs, rewards, dones, infos = venv.step(slack)
        if dones.any():
            break
    assert dones.all() and rewards.dtype == np.float32
    for i in range(2):
        assert infos[i]["terminal_observation"].shape == (36,) and not infos[i]["TimeLimit.truncated"]
        assert not np.array_equal(infos[i]["terminal_observation"], obs[i])  # obs: the new episode's
    venv.close()
