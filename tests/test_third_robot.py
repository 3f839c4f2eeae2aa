"""A minimal third robot (tests/pendulum_plugin) runs through the whole tool chain, rerun,
video and figures included, registered only through the entry-point groups."""

import json
import os
import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

TESTS = Path(__file__).parent


@pytest.fixture
def plugin_path(tmp_path):
    """A site folder whose dist-info registers the pendulum robot and its controller."""
    site = tmp_path / "site"
    info = site / "cablesim_test_pendulum-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: cablesim-test-pendulum\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        "[cablesim.robots]\npendulum = pendulum_plugin:PendulumRobot\n\n"
        "[cablesim.controllers]\npendulum-hold = pendulum_plugin:PendulumHold\n"
    )
    return os.pathsep.join([str(site), str(TESTS)])


def cablesim(plugin_path, *args):
    env = dict(os.environ, PYTHONPATH=plugin_path)
    return subprocess.run(
        [sys.executable, "-m", "cablesim.cli", *args], capture_output=True, text=True, timeout=300, env=env
    )


def test_listed(plugin_path):
    proc = cablesim(plugin_path, "list")
    assert proc.returncode == 0, proc.stderr
    assert "pendulum-hold" in proc.stdout and "[pendulum" in proc.stdout


def test_runs_with_rerun_video_and_figures(plugin_path, tmp_path):
    out = tmp_path / "run"
    proc = cablesim(
        plugin_path,
        "run",
        "pendulum-hold",
        "--out",
        str(out),
        "--rerun",
        str(tmp_path / "p.rrd"),
        "--video",
        str(tmp_path / "p.mp4"),
        "--fps",
        "20",
        "--width",
        "320",
        "--height",
        "240",
        "--plots",
    )
    assert proc.returncode == 0, proc.stderr
    assert "angle_drift_max_rad" in proc.stdout  # the robot's own metric in its run summary
    trace = np.load(out / "trace.npz")
    metrics = json.loads((out / "metrics.json").read_text())
    assert str(trace["robot"]) == "pendulum" and trace["t"].size == 100
    # holding against gravity: the angle stays where it started (analytic gravity torque)
    assert metrics["angle_drift_max_rad"] < 1e-3
    np.testing.assert_allclose(trace["ctrl"][:, 0], 1 * 9.81 * 0.5 * np.sin(trace["angle"][:, 0]))
    assert (out / "figures" / "angle.png").stat().st_size > 1000
    frames = iio.imread(tmp_path / "p.mp4", index=None)
    assert frames.shape[0] == 20 and frames.shape[1:3] == (240, 320)
    assert (tmp_path / "p.rrd").stat().st_size > 1000
