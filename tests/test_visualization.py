"""Seeing a run: the rerun recording read back, the video read back, the figures, progress."""

import io
import json
import re
import shutil
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import imageio.v3 as iio
import mujoco
import numpy as np
import pytest
import rerun.chunk as rrc
from net_helpers import free_port, port_open, web_run

from cablesim import rendering
from cablesim.cli import main
from cablesim.errors import RenderError
from cablesim.loop import RunOutcome
from cablesim.runs import prepare
from cablesim.sinks.progress import ProgressSink
from cablesim.sinks.video import VideoSettings, VideoSink


def rerun_executable() -> str:
    local = Path(sys.executable).parent / "rerun"
    return str(local) if local.exists() else shutil.which("rerun")


def entity_rows(chunks, path: str, column: str):
    """(sim_time, values) of one component column of one entity, in time order."""
    times, values = [], []
    for chunk in chunks:
        if chunk.entity_path != path or chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        names = batch.schema.names
        if column not in names:
            continue
        times += batch.column(names.index("sim_time")).cast("int64").to_pylist()
        values += batch.column(names.index(column)).to_pylist()
    order = np.argsort(times, kind="stable")
    return np.array(times)[order] * 1e-9, [values[i] for i in order]


@pytest.fixture(scope="module")
def cable_recording(tmp_path_factory):
    out = tmp_path_factory.mktemp("cable_rrd")
    rrd = out / "run.rrd"
    assert (
        main(["run", "cable-seed", "--duration", "0.5", "--out", str(out), "--rerun", str(rrd), "--quiet"])
        == 0
    )
    return rrd, dict(np.load(out / "trace.npz"))


def test_rrd_verifies(cable_recording):
    rrd, _ = cable_recording
    proc = subprocess.run(
        [rerun_executable(), "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr


def test_rrd_holds_scene_poses_series_and_blueprint(cable_recording):
    rrd, trace = cable_recording
    reader = rrc.RrdReader(rrd)
    assert len(reader.recordings()) == 1
    assert len(reader.blueprints()) >= 1
    chunks = reader.store().stream().to_chunks()
    static_paths = {c.entity_path for c in chunks if c.is_static}
    model = prepare("cable-seed").model
    for g in range(model.ngeom):  # every visible geom of the compiled model is in the scene
        if model.geom_group[g] < 3 and model.geom_rgba[g][3] > 0:
            body = model.body(model.geom_bodyid[g]).name
            assert f"/world/{body}/{model.geom(g).name}" in static_paths
    n_ticks = trace["t"].size
    times, poses = entity_rows(chunks, "/world/platform", "Transform3D:translation")
    assert len(poses) == n_ticks  # one pose row per control tick
    np.testing.assert_allclose(times, trace["t"], atol=1e-9)
    for i in range(6):
        _, values = entity_rows(chunks, f"/tension/cable_{i + 1}", "Scalars:scalars")
        np.testing.assert_allclose(np.array(values).ravel(), trace["tension"][:, i], rtol=0, atol=1e-12)
    for path in ("/cost", "/solver/time/controller", "/solver/flags/failed", "/tension/bounds/max"):
        _, values = entity_rows(chunks, path, "Scalars:scalars")
        assert len(values) == n_ticks
    _, cost = entity_rows(chunks, "/cost", "Scalars:scalars")
    np.testing.assert_allclose(np.array(cost).ravel(), trace["cost"], rtol=1e-12)
    assert np.all(trace["cost"] >= 0)  # the true objective, its constant term included
    _, cables = entity_rows(chunks, "/world/cables", "LineStrips3D:strips")
    assert len(cables) == n_ticks and len(cables[0]) == 6
    _, prediction = entity_rows(chunks, "/world/prediction", "LineStrips3D:strips")
    horizon = json.loads(str(trace["run_json"]))["controller_settings"]["horizon"]
    assert len(prediction) == n_ticks and len(prediction[0][0]) == horizon
    _, ref = entity_rows(chunks, "/world/reference/pose", "Points3D:positions")
    np.testing.assert_allclose(np.array(ref).reshape(-1, 3), trace["pose_ref"][:, :3], atol=1e-6)


def test_brachiation_recording_has_the_moving_bodies(tmp_path):
    rrd = tmp_path / "b.rrd"
    assert (
        main(
            [
                "run",
                "brachiation-traverse",
                "--duration",
                "0.2",
                "--out",
                str(tmp_path),
                "--rerun",
                str(rrd),
                "--quiet",
            ]
        )
        == 0
    )
    chunks = rrc.RrdReader(rrd).store().stream().to_chunks()
    for body in ("arm_1", "arm_2", "body"):
        _, rows = entity_rows(chunks, f"/world/{body}", "Transform3D:quaternion")
        assert len(rows) == 10
    _, theta = entity_rows(chunks, "/joints/theta_2", "Scalars:scalars")
    trace = np.load(tmp_path / "trace.npz")
    np.testing.assert_allclose(np.array(theta).ravel(), trace["theta"][:, 1], atol=1e-12)
    _, target = entity_rows(chunks, "/world/target", "Points3D:positions")
    np.testing.assert_allclose(np.array(target).reshape(-1, 3), trace["target_xyz"], atol=1e-6)
    _, prediction = entity_rows(chunks, "/world/prediction", "LineStrips3D:strips")
    assert len(prediction) == 10 and len(prediction[0][0]) >= 2


def test_video_reads_back(tmp_path):
    video = tmp_path / "run.mp4"
    assert (
        main(
            [
                "run",
                "brachiation-traverse",
                "--duration",
                "1.0",
                "--out",
                str(tmp_path),
                "--video",
                str(video),
                "--fps",
                "20",
                "--width",
                "320",
                "--height",
                "240",
                "--quiet",
            ]
        )
        == 0
    )
    frames = iio.imread(video, index=None)
    assert abs(frames.shape[0] - 20) <= 1
    assert frames.shape[1:] == (240, 320, 3)
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).mean() > 1.0  # it moved


def test_two_renders_of_one_state_are_equal(tmp_path):
    run = prepare("cable-seed")
    run.robot.reset(run.data)
    sink = VideoSink(VideoSettings(tmp_path / "x.mp4", width=320, height=240), run.info())
    sink.prepare(run.model, run.robot.display)
    first, second = sink.render(run.data).copy(), sink.render(run.data).copy()
    np.testing.assert_array_equal(first, second)
    mujoco.mj_step(run.model, run.data, nstep=200)
    assert np.abs(sink.render(run.data).astype(int) - first).max() > 0
    sink.close(RunOutcome(0, 0.0, 0.0))


def test_no_gl_context_is_one_error_naming_both_backends(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(rendering, "_choice", {})
    monkeypatch.setattr(rendering, "backend_works", lambda backend: (False, "no display"))
    with pytest.raises(RenderError, match="egl.*osmesa"):
        rendering.choose_gl_backend()
    rc = main(
        [
            "run",
            "cable-seed",
            "--duration",
            "0.2",
            "--out",
            str(tmp_path),
            "--video",
            str(tmp_path / "x.mp4"),
            "--quiet",
        ]
    )
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "egl" in err[0] and "osmesa" in err[0]
    assert (tmp_path / "trace.npz").exists() and (tmp_path / "metrics.json").exists()


@pytest.mark.parametrize(
    "scenario, names",
    [
        ("cable-seed", ["fig4_pose.png", "fig5_tensions.png"]),
        (
            "brachiation-sim1",
            ["joint_angles.png", "joint_velocities.png", "hand_path.png", "torque.png", "objective.png"],
        ),
    ],
)
def test_figures_exist_have_their_size_and_are_not_blank(scenario, names, tmp_path):
    assert main(["run", scenario, "--duration", "1.0", "--out", str(tmp_path), "--plots", "--quiet"]) == 0
    for name in names:
        image = iio.imread(tmp_path / "figures" / name)
        assert image.shape[:2] == (600, 1000)
        assert image[..., :3].std() > 10  # axes, lines and text, not a blank canvas
    assert main(["plot", str(tmp_path), "--out", str(tmp_path / "again")]) == 0
    assert sorted(p.name for p in (tmp_path / "again").iterdir()) == sorted(names)


def test_plot_of_a_folder_without_a_run_fails_clearly(tmp_path, capsys):
    assert main(["plot", str(tmp_path)]) == 2
    assert "holds no run" in capsys.readouterr().err


class FakeTerminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_bar_shows_time_rate_and_eta():
    stream = FakeTerminal()
    sink = ProgressSink(stream, delay_s=0.0, every_s=0.0)
    run = prepare("cable-seed", duration=0.3)

    run.simulate([sink])
    text = stream.getvalue()
    assert "real time" in text and "ETA" in text and "0.30/0.30 s" in text
    assert ProgressSink.wanted(io.StringIO()) is False


@pytest.mark.slow
def test_rerun_web_answers_on_localhost_during_the_run(tmp_path):
    port, grpc_port = free_port(), free_port()
    proc = web_run("brachiation-traverse", "8", tmp_path, port, grpc_port, stderr=subprocess.STDOUT)
    try:
        line = ""
        deadline = time.time() + 120
        while "rerun web viewer" not in line and time.time() < deadline:
            line = proc.stdout.readline()
        address = re.search(r"http://localhost:\d+\S*", line).group(0)
        assert address.startswith(f"http://localhost:{port}/")
        with urllib.request.urlopen(f"http://localhost:{port}/", timeout=30) as response:
            assert response.status == 200
            assert b"<html" in response.read().lower()
        assert proc.poll() is None  # answered while the run was still going
    finally:
        proc.wait(timeout=300)
    assert proc.returncode == 0
    assert json.loads((tmp_path / "metrics.json").read_text())["completed"]
    assert not port_open(port)  # the web server went with the run
