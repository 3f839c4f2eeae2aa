"""Screenshots of rerun's own viewer on both robots' recordings, to check by eye what a
person sees (framing, colours, panels).

Records ``cable-seed`` (5 s) and ``brachiation-sim1`` (5 s) with ``--rerun``, then runs
``rerun --screenshot-to`` on each under a virtual X server (``xvfb-run``) with Mesa's software
Vulkan driver, in rerun's dark and light themes. Needs Debian's ``xvfb``, ``xauth`` and
``mesa-vulkan-drivers``. Writes ``OUT/<scenario>.rrd`` and ``OUT/<scenario>-<theme>.png``.

The viewer keeps its theme in its own settings file (``$XDG_DATA_HOME/rerun/app.ron``); the
script gives the viewer a private settings folder under OUT, lets a first run write the file,
and sets the theme in it, so a user's own settings are never touched.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

RUNS = (("cable-seed", "5"), ("brachiation-sim1", "5"))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/screenshots", help="folder of the .rrd and .png files")
    parser.add_argument("--size", default="1600x900", help="viewer window size (logical points)")
    args = parser.parse_args()
    missing = [exe for exe in ("xvfb-run", "rerun") if shutil.which(exe) is None]
    if missing:
        print(
            f"missing on PATH: {', '.join(missing)} (apt install xvfb xauth mesa-vulkan-drivers; "
            "rerun comes with rerun-sdk)",
            file=sys.stderr,
        )
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    settings = (out / "viewer-settings").resolve()
    for scenario, duration in RUNS:
        rrd = out / f"{scenario}.rrd"
        subprocess.run(
            [
                sys.executable,
                "-m",
                "cablesim.cli",
                "run",
                scenario,
                "--duration",
                duration,
                "--out",
                str(out / scenario),
                "--rerun",
                str(rrd),
                "--quiet",
            ],
            check=True,
        )
        for theme in ("dark", "light"):
            png = out / f"{scenario}-{theme}.png"
            screenshot(rrd, png, args.size, settings, theme)
            print(png)
    return 0


def screenshot(rrd: Path, png: Path, size: str, settings: Path, theme: str) -> None:
    app = settings / "rerun" / "app.ron"
    if not app.exists():  # the viewer writes its settings file when it quits
        view(rrd, png, size, settings)
    text = re.sub(r"theme_preference:\w+", f"theme_preference:{theme.title()}", app.read_text())
    app.write_text(re.sub(r"fallback_theme:\w+", f"fallback_theme:{theme.title()}", text))
    view(rrd, png, size, settings)


def view(rrd: Path, png: Path, size: str, settings: Path) -> None:
    env = dict(os.environ, XDG_DATA_HOME=str(settings))
    subprocess.run(
        [
            "xvfb-run",
            "-a",
            "-s",
            f"-screen 0 {size}x24",
            "rerun",
            "--screenshot-to",
            str(png),
            "--window-size",
            size,
            str(rrd),
        ],
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        timeout=300,
        env=env,
    )


if __name__ == "__main__":
    sys.exit(main())
