"""The Python API under the CLI: runs as objects, no files unless asked, the compiled MJCF of a
run, typed errors, and the robot interface the core keeps to (no robot named in the core)."""

import ast
import json
import re
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

import cablesim
from cablesim.errors import ControllerError, ScenarioError, SettingsError
from cablesim.robots import available_robots, load_robot

ROOT = Path(__file__).resolve().parents[1]


def test_the_issue_one_liner_works_from_any_folder_and_writes_nothing(tmp_path):
    code = (
        "import cablesim; r = cablesim.run('cable-seed', duration=2); "
        "print(r.metrics['position_rms_settled_m'], r.trace['t'].shape)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    rms, shape = done.stdout.split(maxsplit=1)
    assert 0 < float(rms) < 1e-3 and shape.strip() == "(200,)"
    assert list(tmp_path.iterdir()) == []


def test_run_equals_the_cli_run_and_its_folder_replays_without_the_package(tmp_path):
    """The API's metrics are the CLI's (deterministic figures); the folder's model.xml is the
    perturbed plant (plant.mass=12) and compiles with MuJoCo alone."""
    api = cablesim.run("cable-seed", duration=0.5, settings={"plant.mass": 12}, out=tmp_path / "api")
    cli = subprocess.run(
        [sys.executable, "-m", "cablesim.cli", "run", "cable-seed", "--duration", "0.5", "--set",
         "plant.mass=12", "--out", str(tmp_path / "cli"), "--quiet"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert cli.returncode == 0, cli.stderr
    cli_metrics = json.loads((tmp_path / "cli" / "metrics.json").read_text())
    for key in ("position_rms_m", "position_rms_settled_m", "tension_violation_ticks", "ticks"):
        assert api.metrics[key] == cli_metrics[key]
    assert api.folder == tmp_path / "api" and api.settings["plant.mass"] == 12.0
    model = mujoco.MjModel.from_xml_path(str(api.folder / "model.xml"))
    assert model.body("platform").mass[0] == pytest.approx(12.0)
    data = mujoco.MjData(model)
    data.qpos[:] = api.trace["qpos"][10]
    data.qvel[:] = api.trace["qvel"][10]
    data.ctrl[:] = api.trace["ctrl"][10]
    mujoco.mj_step(model, data, round(0.01 / model.opt.timestep))
    np.testing.assert_allclose(data.qpos, api.trace["qpos"][11], atol=1e-12)  # replayed tick


def test_load_run_reads_back_what_run_wrote(tmp_path):
    run = cablesim.run("brachiation-sim2", duration=0.7, out=tmp_path / "r", figures=True)
    back = cablesim.load_run(tmp_path / "r")
    assert back.metrics == json.loads(json.dumps(run.metrics))
    for key, value in run.trace.items():
        np.testing.assert_array_equal(back.trace[key], value)
    assert back.settings == json.loads(json.dumps(run.settings)) and back.figures == sorted(run.figures)
    assert back.health["status"] in ("ok", "degraded") and back.info["scenario"] == "brachiation-sim2"


def test_settings_as_data_is_the_listing_of_the_command():
    listing = cablesim.settings("brachiation-traverse")
    done = subprocess.run(
        [sys.executable, "-m", "cablesim.cli", "settings", "brachiation-traverse"],
        capture_output=True,
        text=True,
    )
    keys = [line.split()[0] for line in done.stdout.splitlines()[2:]]
    assert [row["key"] for row in listing["rows"]] == keys
    assert listing["controller"] == "swing-rti" and "controller.planner.end_weight" in keys
    assert set(cablesim.scenarios()) >= {"cable-seed", "brachiation-traverse"}
    assert cablesim.controllers()["swing-rti"] == "brachiation"


@pytest.mark.parametrize(
    "call, error",
    [
        (lambda: cablesim.run("no-such-scenario"), ScenarioError),
        (lambda: cablesim.run("cable-seed", settings={"plant.mass": -1}), SettingsError),
        (lambda: cablesim.run("cable-seed", settings={"mass": 1}), SettingsError),
        (lambda: cablesim.run("cable-seed", controller="nmpc"), ControllerError),
        (lambda: cablesim.workspace("brachiation-sim1", out="w"), ScenarioError),
        (lambda: cablesim.sweep("cable-seed", vary={}, out="s"), SettingsError),
    ],
)
def test_bad_input_raises_the_typed_error_before_anything_runs(call, error, tmp_path):
    with pytest.raises(error):
        call()
    assert list(tmp_path.iterdir()) == []


def test_a_small_sweep_through_the_api(tmp_path):
    result = cablesim.sweep(
        "cable-seed", vary={"plant.mass": [9, 11]}, duration=0.3, seeds=1, out=tmp_path / "s", workers=1
    )
    assert [row["plant.mass"] for row in result.rows] == ["9", "11"]
    assert all(row["status"] == "ok" for row in result.rows) and result.figures


def core_sources():
    for folder in (ROOT / "cablesim", ROOT / "controllers"):
        for path in folder.rglob("*.py"):
            if "robots" not in path.relative_to(ROOT).parts:
                yield path


def test_the_core_reads_no_robot_attribute_by_name():
    pattern = re.compile(r"getattr\(robot|hasattr\(robot|hasattr\(robot_cls")
    found = [f"{p}:{n}" for p in core_sources() for n, line in enumerate(p.read_text().splitlines(), 1)
             if pattern.search(line)]  # fmt: skip
    assert found == []


def robot_names() -> set[str]:
    """Every trace column and metric name the installed robots define (metrics from a run)."""
    names: set[str] = set()
    for name in available_robots():
        robot = load_robot(name)
        names |= set(robot.trace_schema)
        scenario = next(s for s in cablesim.scenarios().values() if s.robot == name)
        run = cablesim.run(scenario.name, duration=0.3)
        names |= set(robot.metrics(run.trace))
    return names


def test_the_core_names_no_robot_metric_or_trace_column():
    """Outside cablesim/robots/ no string literal of cablesim/ is a robot's metric or column."""
    names = robot_names()
    assert {"position_rms_settled_m", "grasps", "tension", "theta"} <= names
    found = []
    for path in (ROOT / "cablesim").rglob("*.py"):
        if "robots" in path.relative_to(ROOT).parts:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in names:
                found.append(f"{path.relative_to(ROOT)}:{node.lineno}: {node.value!r}")
    assert found == []


def test_the_core_names_no_robot_analysis():
    """Outside cablesim/robots/ no name, argument or string of cablesim/ is one of a robot's own
    analyses: the cable robot's workspace and FK network, the brachiation robot's paper figures
    (each reaches the core only as an Analysis object or a named figure set)."""
    words = ("wrench", "failed_cable", "max_tilt", "train_fk", "fk_", "paper_figures")
    found = []
    for path in (ROOT / "cablesim").rglob("*.py"):
        if "robots" in path.relative_to(ROOT).parts:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Name | ast.arg | ast.Attribute | ast.FunctionDef | ast.Constant):
                text = getattr(node, "id", None) or getattr(node, "arg", None) or getattr(node, "attr", None)
                text = text or getattr(node, "name", None) or getattr(node, "value", None)
                if isinstance(text, str) and any(w in text for w in words):
                    found.append(f"{path.relative_to(ROOT)}:{node.lineno}: {text!r}")
    assert found == []
    import cablesim

    assert {"workspace", "train-fk"} <= set(cablesim.analyses())  # the robot's, through the core


def test_a_controller_registered_in_the_process_runs():
    from dataclasses import dataclass

    from cablesim.protocol import StepResult

    @dataclass(frozen=True)
    class Nothing:
        pass

    class Limp:
        robot = "brachiation"
        Settings = Nothing

        def __init__(self, model, settings, period):
            pass

        def reset(self, observation):
            pass

        def step(self, observation):
            return StepResult(np.zeros(1))

    cablesim.register_controller("test-limp", Limp)
    run = cablesim.run("brachiation-sim1", controller="test-limp", duration=0.5)
    assert run.metrics["controller"] == "test-limp" and run.metrics["torque_max_abs_Nm"] == 0.0
    with pytest.raises(ControllerError):
        cablesim.register_controller("nmpc", Limp)


def test_a_controller_whose_reset_raises_ends_the_run_cleanly(tmp_path):
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class Nothing:
        pass

    class Broken:
        robot = "cable"
        Settings = Nothing

        def __init__(self, model, settings, period):
            pass

        def reset(self, observation):
            raise ValueError("no reset today")

        def step(self, observation):
            raise AssertionError("never stepped")

    cablesim.register_controller("test-broken-reset", Broken)
    run = cablesim.run("cable-seed", controller="test-broken-reset", duration=0.5, out=tmp_path / "r")
    assert isinstance(run.error, ControllerError) and "ValueError in reset: no reset today" in str(run.error)
    assert run.metrics["ticks"] == 0 and run.health["status"] == "failed"
    assert (tmp_path / "r" / "trace.npz").exists()  # no good run to protect there: the trace is kept
