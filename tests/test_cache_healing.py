"""A corrupt cache entry (truncated to 64 bytes, or written under another key) is deleted with
one warning line and rebuilt once: codegen libraries, FK-network weights, swing plans."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cablesim.cache import cache_dir, cache_path, load_arrays, save_arrays
from cablesim.codegen import compile_function, find_compiler
from cablesim.robots.cable import CableRobot
from cablesim.robots.cable.fk_network import cache_file, load_or_train, training_settings
from cablesim.robots.cable.settings import CableTask
from cablesim.runs import prepare
from controllers.brachiation.swing_plan import plan_swing
from controllers.brachiation.swing_rti import SwingRtiSettings

WARNING = "cablesim: warning: cache entry"
pytestmark = pytest.mark.usefixtures("fresh_cache")  # these tests damage entries: not the shared cache


def truncate(path: Path, size: int = 64) -> None:
    with open(path, "r+b") as handle:
        handle.truncate(size)


def warnings_in(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.startswith(WARNING)]


def test_npz_entry_written_under_another_key_is_discarded(tmp_path, capsys):
    path = cache_path("test-kind", "abc", ".npz")
    save_arrays(path, {"x": np.arange(3.0)})
    np.testing.assert_array_equal(load_arrays(path, ("x",))["x"], np.arange(3.0))
    moved = path.with_name("other.npz")
    os.replace(path, moved)
    assert load_arrays(moved, ("x",)) is None
    assert not moved.exists()
    assert len(warnings_in(capsys.readouterr().err)) == 1
    save_arrays(path, {"x": np.arange(3.0)})
    assert load_arrays(path, ("y",)) is None and not path.exists()


PROBE = """
import casadi as ca
x = ca.SX.sym("x", 2)
PROBE_FN = ca.Function("heal_probe", [x], [ca.vertcat(x[0] * x[1], ca.sin(x[0]))])
"""


@pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
def test_truncated_codegen_library_is_rebuilt(capsys):
    """Built by another process (a loaded library is never reloaded in the same process)."""
    build = PROBE + "from cablesim.codegen import compile_function; compile_function(PROBE_FN)"
    built = subprocess.run([sys.executable, "-c", build], capture_output=True, text=True)
    assert built.returncode == 0, built.stderr
    (library,) = [p for p in (cache_dir() / "codegen").glob("*.so") if b"heal_probe" in p.read_bytes()]
    truncate(library)
    namespace: dict = {}
    exec(PROBE, namespace)
    capsys.readouterr()
    compiled = compile_function(namespace["PROBE_FN"])
    np.testing.assert_allclose(compiled(np.array([0.5, 3.0]))[0], [1.5, np.sin(0.5)], atol=1e-15)
    assert len(warnings_in(capsys.readouterr().err)) == 1
    assert library.stat().st_size > 1000
    compile_function(namespace["PROBE_FN"])
    assert warnings_in(capsys.readouterr().err) == []


def test_truncated_fk_weights_are_retrained(capsys):
    model = CableRobot.model_spec().compile()
    task = CableTask(fk_samples=600, fk_iterations=20, fk_span=1.0)
    quiet = lambda m: None  # noqa: E731
    first, hit, accuracy = load_or_train(model, task, quiet)
    path = cache_file(model, training_settings(task, model))
    truncate(path)
    capsys.readouterr()
    again, hit, accuracy_again = load_or_train(model, task, quiet)
    assert not hit and len(warnings_in(capsys.readouterr().err)) == 1
    assert accuracy_again == accuracy  # the same seed trains the same network
    _, hit, _ = load_or_train(model, task, quiet)
    assert hit and warnings_in(capsys.readouterr().err) == []


def test_truncated_swing_plan_is_replanned(capsys):
    m = prepare(
        "brachiation-traverse", controller="swing-rti", sets=["controller.replan=off"]
    ).controller.model
    args = (m.chains[1], 0.7, m.torque_max, m.theta_max, SwingRtiSettings().planner)
    plan = plan_swing(*args, kind="gait")
    for path in (cache_dir() / "swing-plans").glob("*.npz"):
        truncate(path)  # the gait's entry among them: its call meets only its own
    capsys.readouterr()
    again = plan_swing(*args, kind="gait")
    assert not again.cache_hit and len(warnings_in(capsys.readouterr().err)) == 1
    np.testing.assert_allclose(again.inputs, plan.inputs, atol=1e-9)
    assert plan_swing(*args, kind="gait").cache_hit


@pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
def test_a_run_survives_every_truncated_library(tmp_path):
    """The CLI as a user meets it: every compiled library of the cache truncated, the next run
    succeeds, warns once per entry, and leaves valid entries behind."""
    cmd = [sys.executable, "-m", "cablesim.cli", "run", "cable-seed", "--duration", "0.2", "--quiet"]
    env = {**os.environ, "CABLESIM_CACHE_DIR": str(tmp_path / "cache")}
    first = subprocess.run([*cmd, "--out", "a"], capture_output=True, text=True, env=env)
    assert first.returncode == 0, first.stderr
    libraries = sorted((tmp_path / "cache" / "codegen").glob("*.so"))
    assert libraries
    for library in libraries:
        truncate(library)
    second = subprocess.run([*cmd, "--out", "b"], capture_output=True, text=True, env=env)
    assert second.returncode == 0, second.stderr
    assert len(warnings_in(second.stderr)) == len(libraries)
    assert all(p.stat().st_size > 1000 for p in libraries)
    third = subprocess.run([*cmd, "--out", "c"], capture_output=True, text=True, env=env)
    assert third.returncode == 0 and warnings_in(third.stderr) == []
