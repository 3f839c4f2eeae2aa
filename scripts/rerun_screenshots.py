"""Screenshots of rerun's own viewer on both robots' recordings, to check by eye what a
person sees (framing, colours, panels).

Records ``cable-seed`` (5 s) and ``brachiation-sim1`` (5 s) with ``--rerun``, then runs
``rerun --screenshot-to`` on each under a virtual X server (``xvfb-run``) with Mesa's software
Vulkan driver. Needs Debian's ``xvfb``, ``xauth`` and ``mesa-vulkan-drivers``. Writes
``OUT/<scenario>.rrd`` and ``OUT/<scenario>.png``.
"""

from __future__ import annotations

import argparse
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
    for scenario, duration in RUNS:
        rrd, png = out / f"{scenario}.rrd", out / f"{scenario}.png"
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
        subprocess.run(
            [
                "xvfb-run",
                "-a",
                "-s",
                f"-screen 0 {args.size}x24",
                "rerun",
                "--screenshot-to",
                str(png),
                "--window-size",
                args.size,
                str(rrd),
            ],
            check=True,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            timeout=300,
        )
        print(png)
    return 0


if __name__ == "__main__":
    sys.exit(main())
