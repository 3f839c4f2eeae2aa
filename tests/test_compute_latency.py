"""``plant.compute_latency``: a controller's compute time delays its command in the simulation
(cablesim/disturbances.py, cablesim/loop.py). A controller that counts its ticks in its
command, and sleeps, shows at which physics step each command lands."""

import math
import time
from dataclasses import dataclass

import numpy as np
import pytest

import cablesim
from cablesim.protocol import StepResult

PERIOD, DT = 0.01, 0.001  # cable-seed's control period and physics step


@dataclass(frozen=True)
class NoSettings:
    pass


class Counting:
    """Tick k commands 20 + k N on every cable (tick k's own mark), after sleeping ``nap`` s."""

    robot = "cable"
    Settings = NoSettings
    nap = 0.0

    def __init__(self, model, settings, period):
        self.k = 0

    def reset(self, observation):
        self.k = 0

    def step(self, observation):
        if self.nap:
            time.sleep(self.nap)
        self.k += 1
        return StepResult(np.full(6, 20.0 + self.k - 1))


class Napping(Counting):
    nap = 0.0035


class PhysicsSteps:
    """Records the command each physics step ran with: (the step's end time, ctrl[0])."""

    def __init__(self):
        self.rows: list[tuple[float, float]] = []

    def open(self, model, data, robot, n_ticks, period):
        pass

    def on_tick(self, tick, data):
        pass

    def on_physics_step(self, data):
        self.rows.append((float(data.time), float(data.ctrl[0])))

    def close(self, outcome):
        pass


cablesim.register_controller("test-counting", Counting)
cablesim.register_controller("test-napping", Napping)


def run(controller: str, duration: float = 0.2, **settings):
    steps = PhysicsSteps()
    result = cablesim.run("cable-seed", controller=controller, duration=duration, settings=settings,
                          sinks=[steps])  # fmt: skip
    assert result.error is None
    return result, np.array(steps.rows)


def landing_steps(rows: np.ndarray) -> dict[int, int]:
    """Tick mark -> the index of the first physics step that ran with it."""
    marks = np.round(rows[:, 1] - 20.0).astype(int)
    return {int(m): int(np.flatnonzero(marks == m)[0]) for m in np.unique(marks)}


def test_a_fixed_latency_lands_each_command_at_its_physics_step_and_holds_the_last_before():
    result, rows = run("test-counting", **{"plant.compute_latency": 0.0035})
    landed = landing_steps(rows)
    steps_per_tick = round(PERIOD / DT)
    for k in range(1, 19):  # 3.5 ms rounded up to 4 steps after tick k's start
        assert landed[k] == k * steps_per_tick + 4
        before = rows[landed[k] - 1, 1]
        assert before == 20.0 + k - 1  # the previous command held until then
    assert landed[0] == 0  # the first command is held before it lands, as with plant.delay
    np.testing.assert_allclose(result.trace["compute_latency_s"], 0.004, rtol=0, atol=1e-12)
    assert result.metrics["compute_overrun_ticks"] == 0 and result.metrics["compute_busy_ticks"] == 0


def test_a_latency_over_the_period_leaves_busy_ticks_and_delays_the_next_observation():
    result, rows = run("test-counting", **{"plant.compute_latency": 0.025})
    busy = result.trace["compute_busy"]
    # 25 ms: the command lands 25 ms on, the next observation at the next tick boundary (30 ms)
    np.testing.assert_array_equal(busy, np.arange(busy.size) % 3 != 0)
    landed = landing_steps(rows)
    for mark in range(1, 6):  # the controller's mark-th call is at tick 3 * mark
        assert landed[mark] == 3 * mark * round(PERIOD / DT) + 25
    computed = result.trace["compute_latency_s"][busy == 0]
    assert np.all(np.isnan(result.trace["compute_latency_s"][busy == 1]))
    np.testing.assert_allclose(computed, 0.025, atol=1e-12)
    assert result.metrics["compute_busy_ticks"] == int(busy.sum()) == busy.size - len(computed)
    assert result.metrics["compute_overrun_ticks"] == len(computed)


@pytest.mark.parametrize("speed", [1.0, 0.5])
def test_measured_latency_is_the_ticks_own_wall_time_over_the_computers_speed(speed):
    result, rows = run("test-napping", **{"plant.compute_latency": "measured", "plant.compute_speed": speed})
    wall = result.trace["controller_wall_time_s"]
    latency = result.trace["compute_latency_s"]
    computed = result.trace["compute_busy"] == 0
    expected = np.array([math.ceil(w / speed / DT - 1e-9) * DT for w in wall[computed]])
    np.testing.assert_allclose(latency[computed], expected, atol=1e-12)
    assert np.all(latency[computed] >= Napping.nap / speed)
    landed = landing_steps(rows)
    ticks = np.flatnonzero(computed)
    for mark, tick in enumerate(ticks[1:8], 1):  # each lands its own latency after its tick
        assert landed[mark] == tick * round(PERIOD / DT) + round(latency[tick] / DT)


@pytest.mark.parametrize("seconds", [0.005, 0.01])
def test_a_fixed_latency_within_the_period_equals_the_loop_delay_of_the_same_length(seconds):
    latency = cablesim.run("cable-seed", duration=1.0, settings={"plant.compute_latency": seconds})
    delay = cablesim.run("cable-seed", duration=1.0, settings={"plant.delay": seconds})
    np.testing.assert_array_equal(latency.trace["qpos"], delay.trace["qpos"])
    np.testing.assert_array_equal(latency.trace["ctrl_in_effect"], delay.trace["ctrl_in_effect"])


LATENCY = "is not none, measured or a latency >= 0 s"


@pytest.mark.parametrize(
    "setting, line",
    [
        ("plant.compute_latency=-0.01", f"plant: compute_latency='-0.01' {LATENCY}"),
        ("plant.compute_latency=inf", f"plant: compute_latency='inf' {LATENCY}"),
        ("plant.compute_latency=soon", f"plant: compute_latency='soon' {LATENCY}"),
        ("plant.compute_speed=0", "plant.compute_speed=0 is out of range (0, 1000]"),
        ("plant.compute_speed=-1", "plant.compute_speed=-1 is out of range (0, 1000]"),
    ],
)
def test_a_bad_latency_or_speed_is_one_line_and_exit_2(cablesim_cli, tmp_path, setting, line):
    done = cablesim_cli("run", "cable-seed", "--set", setting, "--out", tmp_path / "run", "--quiet")
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [f"cablesim: error: {line}"]


def test_the_environment_runs_the_busy_ticks_inside_its_step():
    """In the Gymnasium environment a step whose latency overruns the period runs the busy
    ticks after it, the command held, so the next observation is the first the computer takes."""
    gym = pytest.importorskip("gymnasium")
    import cablesim.envs  # noqa: F401  (registers the environments)

    env = gym.make("cablesim/CableRobot-v0", settings={"plant.compute_latency": 0.025}, record=True)
    env.reset(seed=0)
    times = []
    for _ in range(4):
        _, _, terminated, truncated, info = env.step(env.action_space.sample() * 0.0)
        times.append(info["t"])
        assert not (terminated or truncated)
    np.testing.assert_allclose(np.diff(times), 3 * PERIOD, atol=1e-12)  # 25 ms: three ticks a step
    env.close()
