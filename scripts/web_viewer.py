"""Rerun's web viewer in a real browser: serve a run with ``cablesim run SCENARIO --rerun-web``,
open the page in headless Chromium (Debian's ``chromium``, driven by Playwright), wait for the
recording, take a screenshot and check its pixels. The browser test
(``tests/test_web_viewer.py``) uses this harness, and so does the docs' screenshot command:

    python scripts/web_viewer.py [--out docs/images]

which writes ``web-viewer-cable-seed.png`` and ``web-viewer-brachiation-sim1.png``.

Chromium has no GPU here: it renders WebGL through ANGLE's SwiftShader backend
(``--use-angle=swiftshader --enable-unsafe-swiftshader``). Loading the viewer's wasm and the
recording takes tens of seconds of real time, so the harness screenshots the page every two
seconds and keeps the first picture that stays the same for one interval, after at least
``MIN_WAIT_S`` seconds.
"""

from __future__ import annotations

import argparse
import io
import os
import pty
import re
import select
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

import numpy as np

BROWSER_FLAGS = ("--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist")
VIEWPORT = {"width": 1600, "height": 900}
MIN_WAIT_S = 12.0
SHOT_EVERY_S = 2.0
# Regions of the blueprint (cablesim.sinks.rerun_sink.blueprint: columns 3:2, the 3-D view over
# the event log 4:1, the robot's panels first on the right), as fractions (x0, y0, x1, y1) of the
# viewport; the tension panel's plot area leaves out its legend (right-top corner).
SCENE = (0.0, 0.06, 0.58, 0.76)
TENSION_PLOT = (0.62, 0.08, 0.86, 0.32)
COLOUR_TOLERANCE = 30.0  # Euclidean distance in RGB for a pixel to count as a colour


def chromium() -> str | None:
    """The system Chromium, or None."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


@contextmanager
def served_run(scenario: str, out: Path, web_port: int, grpc_port: int, *extra: str) -> Iterator[str]:
    """``cablesim run SCENARIO --rerun-web`` with its stdout on a pseudo-terminal, so the server
    keeps serving the finished recording (as for a person at a terminal) until SIGINT; yields
    the viewer's address once the run has finished."""
    master, slave = pty.openpty()
    cmd = [sys.executable, "-m", "cablesim.cli", "run", scenario, "--out", str(out), "--quiet", *extra,
           "--rerun-web", "--rerun-web-port", str(web_port), "--rerun-grpc-port", str(grpc_port)]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=slave, stderr=slave, start_new_session=True)
    os.close(slave)
    text = b""
    try:
        deadline = time.monotonic() + 300.0
        while b"Ctrl+C to stop" not in text:
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"the run did not start serving: {text.decode(errors='replace')[-2000:]}")
            if select.select([master], [], [], 1.0)[0]:
                text += os.read(master, 4096)
        yield re.search(rb"http://localhost:\d+/\?url=\S+", text).group(0).decode()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
            proc.wait(timeout=60)
        os.close(master)


def settled_screenshot(url: str, max_wait_s: float = 150.0) -> np.ndarray:
    """Open ``url`` in headless Chromium and return the first screenshot (RGB, uint8) that stays
    unchanged for one interval after ``MIN_WAIT_S``; the last one at ``max_wait_s``."""
    import imageio.v3 as iio
    from playwright.sync_api import sync_playwright

    exe = chromium()
    if exe is None:
        raise RuntimeError("no chromium on PATH (apt install chromium)")
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=exe, args=list(BROWSER_FLAGS))
        try:
            page = browser.new_page(viewport=VIEWPORT)
            start = time.monotonic()
            page.goto(url)
            last = b""
            while True:
                time.sleep(SHOT_EVERY_S)
                shot = page.screenshot()
                waited = time.monotonic() - start
                if (shot == last and waited >= MIN_WAIT_S) or waited >= max_wait_s:
                    return iio.imread(io.BytesIO(shot))[..., :3]
                last = shot
        finally:
            browser.close()


def region(image: np.ndarray, box: Sequence[float]) -> np.ndarray:
    h, w = image.shape[:2]
    x0, y0, x1, y1 = box
    return image[int(y0 * h) : int(y1 * h), int(x0 * w) : int(x1 * w)]


def colour_mask(pixels: np.ndarray, colours: Sequence[Sequence[float]]) -> np.ndarray:
    """Pixels within ``COLOUR_TOLERANCE`` of any of ``colours``."""
    px = pixels.astype(float)[..., None, :]
    distance = np.linalg.norm(px - np.asarray(colours, float)[None, None], axis=-1)
    return (distance < COLOUR_TOLERANCE).any(axis=-1)


def cable_view_faults(
    image: np.ndarray,
    platform_rgb: Sequence[float],
    cable_rgbs: Sequence[Sequence[float]],
    series_rgbs: Sequence[Sequence[float]],
) -> list[str]:
    """What the screenshot of a cable-robot recording lacks (empty when it shows everything):
    the platform's colour over at least 1000 pixels of the 3-D view, the cables' colours at
    the last tick over at least 150, and the tension panel's series colours in at least 60 % of
    its plot area's pixel columns (lines across the panel, not a legend's dots)."""
    faults = []
    scene = region(image, SCENE)
    platform = int(colour_mask(scene, [platform_rgb]).sum())
    if platform < 1000:
        faults.append(f"the 3-D view shows {platform} platform-coloured pixels (want >= 1000)")
    cables = int(colour_mask(scene, cable_rgbs).sum())
    if cables < 150:
        faults.append(f"the 3-D view shows {cables} cable-coloured pixels (want >= 150)")
    plot = colour_mask(region(image, TENSION_PLOT), series_rgbs)
    columns = float(plot.any(axis=0).mean())
    if columns < 0.6:
        faults.append(f"the tension panel has lines in {columns:.0%} of its columns (want >= 60 %)")
    return faults


RGB = tuple[int, int, int]


def cable_colours(run_folder: Path) -> tuple[tuple[float, ...], list[RGB], list[RGB]]:
    """The colours a cable-robot recording should show: the platform's material (from the
    compiled model the run saved), the cables' tension colours at the last tick (from its
    trace), and the tension panel's series colours."""
    import mujoco

    from cablesim import load_run
    from cablesim.robots.cable.display import CABLE_COLORS, DISPLAY
    from cablesim.sinks.rerun_scene import geom_rgba
    from cablesim.sinks.rerun_sink import tension_color

    model = mujoco.MjModel.from_xml_path(str(run_folder / "model.xml"))
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "platform")
    geom = next(g for g in range(model.ngeom) if model.geom_bodyid[g] == body)
    platform = tuple(float(c) for c in np.round(geom_rgba(model, geom)[:3] * 255))
    run = load_run(run_folder)
    umax = float(np.ravel(run.trace["const_umax"])[0])
    slack = DISPLAY.tendon_slack_below
    cables = [tension_color(float(t), umax, slack) for t in run.trace["tension"][-1]]
    return platform, cables, list(CABLE_COLORS)


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main() -> int:
    import tempfile

    import imageio.v3 as iio

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/images", help="folder of the PNG files")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for scenario, duration in (("cable-seed", "5"), ("brachiation-sim1", "5")):
        with tempfile.TemporaryDirectory() as folder:
            with served_run(scenario, Path(folder), free_port(), free_port(), "--duration", duration) as url:
                image = settled_screenshot(url)
        path = out / f"web-viewer-{scenario}.png"
        iio.imwrite(path, image)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
