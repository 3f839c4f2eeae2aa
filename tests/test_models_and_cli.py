"""Shipped models step cleanly; the CLI runs every scenario and rejects bad input in one line."""

import json
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from cablesim.cli import main
from cablesim.errors import ModelError, SimulationDiverged
from cablesim.loop import simulate
from cablesim.model_files import compile_spec, load_spec
from cablesim.robots import available_robots, load_robot
from cablesim.runs import all_scenarios, prepare
from cablesim.sinks.trace import TraceSink

SCENARIOS = all_scenarios()


@pytest.mark.parametrize("name", sorted(available_robots()))
def test_model_steps_one_second_without_warnings(name):
    model = compile_spec(load_robot(name).model_spec())
    data = mujoco.MjData(model)
    mujoco.mj_resetData(model, data)
    if name == "cable":
        data.ctrl[:] = 25.0
    while data.time < 1.0:
        mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning), [w.number for w in data.warning]
    assert np.all(np.isfinite(data.qpos))


def test_malformed_mjcf_is_a_model_error(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body><geom type='nonsense'/></body></worldbody></mujoco>")
    with pytest.raises(ModelError):
        load_spec(bad)


@pytest.mark.parametrize(
    "scenario",  # brachiation-line first builds its swing library (minutes): the slow tier's
    [pytest.param(s, marks=pytest.mark.slow) if s == "brachiation-line" else s for s in sorted(SCENARIOS)],
)
def test_every_scenario_runs(scenario, tmp_path):
    rc = main(["run", scenario, "--duration", "0.5", "--out", str(tmp_path), "--quiet"])
    assert rc == 0
    trace = np.load(tmp_path / "trace.npz")
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert trace["t"].size == round(0.5 / SCENARIOS[scenario].period)
    for key in ("t", "qpos", "qvel", "command", "ctrl", "eq_active", "controller_wall_time_s", "cost"):
        assert key in trace
    if SCENARIOS[scenario].robot == "cable":
        assert trace["pose_ref"].shape == (trace["t"].size, 6)
    assert metrics["completed"] is True


def run_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "cablesim.cli", *args], capture_output=True, text=True, timeout=120
    )


@pytest.mark.parametrize(
    "args, needle",
    [
        (["run", "nope"], "cable-seed"),
        (["run", "cable-seed", "--controller", "nope"], "hold"),
        (["run", "cable-seed", "--controller", "zero"], "brachiation"),
        (["run", "cable-seed", "--set", "plant.nope=1"], "plant.mass"),
        (["run", "cable-seed", "--set", "plant.mass=heavy"], "plant.mass"),
        (["run", "cable-seed", "--set", "plant.mass=-3"], "mass"),
        (["run", "cable-seed", "--set", "bogus.x=1"], "controller"),
        (["run", "cable-seed", "--duration", "-1"], "duration"),
    ],
)
def test_bad_input_exits_2_with_one_line(args, needle, tmp_path, cablesim_cli):
    proc = cablesim_cli(*args, "--out", str(tmp_path))
    assert proc.returncode == 2
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert needle in lines[0]


def test_the_installed_entry_point_gives_the_same_one_line(tmp_path):
    """The bad-input cases above run ``main`` in this process; the real process once."""
    proc = run_cli("run", "nope", "--out", str(tmp_path))
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "cable-seed" in proc.stderr


class _Exploding:
    """Robot wrapper that corrupts the state after 30 ticks (stands in for a blow-up)."""

    def __init__(self, robot):
        self.robot = robot
        self.ticks = 0

    def __getattr__(self, name):
        return getattr(self.robot, name)

    def apply(self, data, command):
        self.ticks += 1
        if self.ticks > 30:
            data.qvel[0] = np.nan
        return self.robot.apply(data, command)


def test_divergence_stops_with_clear_error_and_keeps_trace(tmp_path):
    run = prepare("cable-seed", duration=1.0)
    sink = TraceSink(tmp_path, run.info())
    outcome = simulate(
        run.model, run.data, _Exploding(run.robot), run.controller, run.period, run.duration, [sink]
    )
    assert isinstance(outcome.error, SimulationDiverged)
    assert "diverged" in str(outcome.error)
    trace = np.load(tmp_path / "trace.npz")
    assert trace["t"].size == 31
    assert json.loads((tmp_path / "metrics.json").read_text())["completed"] is False


def test_same_seed_same_trace(tmp_path):
    for sub, seed in (("a", "7"), ("b", "7"), ("c", "8")):
        args = ["run", "cable-seed", "--duration", "0.3", "--set", "plant.anchor_noise=0.01"]
        main([*args, "--seed", seed, "--out", str(tmp_path / sub), "--quiet"])
    a, b, c = (np.load(tmp_path / s / "trace.npz") for s in ("a", "b", "c"))
    np.testing.assert_array_equal(a["qpos"], b["qpos"])
    assert np.abs(a["qpos"][-1, :3] - c["qpos"][-1, :3]).max() > 1e-5  # the seed moves the anchors
