"""Rerun's web viewer in headless Chromium (``scripts/web_viewer.py``): a served ``cable-seed``
run shows the platform and its cables in their colours and lines in the tension panel, and the
same check fails on a recording that holds no entity. Skipped only where no browser can be
installed (never under CI, whose script installs Debian's chromium)."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import web_viewer  # noqa: E402
from browser_helpers import need_a_browser  # noqa: E402
from net_helpers import free_port, port_open  # noqa: E402

pytestmark = pytest.mark.slow


def test_the_web_viewer_shows_the_cable_robot_and_its_tensions(tmp_path):
    need_a_browser()
    with web_viewer.served_run("cable-seed", tmp_path, free_port(), free_port()) as url:
        image = web_viewer.settled_screenshot(url)
    platform, cables, series = web_viewer.cable_colours(tmp_path)
    assert web_viewer.cable_view_faults(image, platform, cables, series) == []


def test_the_check_fails_on_a_recording_without_entities(tmp_path):
    """The negative control: the same blueprint, served the same way, with nothing logged."""
    need_a_browser()
    import rerun as rr

    from cablesim.robots.cable.display import DISPLAY
    from cablesim.sinks.rerun_sink import blueprint

    web_port, grpc_port = free_port(), free_port()
    rerun_exe = Path(sys.executable).parent / "rerun"
    server = subprocess.Popen(
        [str(rerun_exe), "--serve-web", "--bind", "127.0.0.1", "--port", str(grpc_port),
         "--web-viewer-port", str(web_port), "--hide-welcome-screen"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 30
        while not (port_open(grpc_port) and port_open(web_port)) and time.monotonic() < deadline:
            time.sleep(0.1)
        url = f"rerun+http://127.0.0.1:{grpc_port}/proxy"
        rec = rr.RecordingStream("cablesim", recording_id="empty")
        rec.set_sinks(rr.GrpcSink(url), default_blueprint=blueprint(DISPLAY))
        rec.flush()
        image = web_viewer.settled_screenshot(f"http://localhost:{web_port}/?url={url}")
    finally:
        os.killpg(server.pid, signal.SIGTERM)  # the launcher and its viewer
        server.wait(timeout=30)
    run = tmp_path / "run"
    done = subprocess.run(
        [sys.executable, "-m", "cablesim.cli", "run", "cable-seed", "--duration", "0.5", "--out", str(run)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    faults = web_viewer.cable_view_faults(image, *web_viewer.cable_colours(run))
    assert len(faults) == 3, faults
