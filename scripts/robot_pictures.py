"""The README's pictures of the two robots: a frame of each robot's offscreen video (the
project's own renderer, ``cablesim run ... --video``), written as PNGs into ``OUT``
(default ``docs/images``)."""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import imageio.v3 as iio

CASES = (  # scenario, seconds of the run, the frame's time, file
    ("cable-seed", 2.0, 1.5, "cable_robot.png"),
    ("brachiation-traverse", 3.0, 2.6, "brachiation.png"),
)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/images")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fps = 30
    for scenario, seconds, at, name in CASES:
        with tempfile.TemporaryDirectory() as tmp:
            video = Path(tmp) / "v.mp4"
            cmd = [sys.executable, "-m", "cablesim.cli", "run", scenario, "--duration", str(seconds),
                   "--quiet", "--out", str(Path(tmp) / "run"), "--video", str(video), "--width", "800",
                   "--height", "448", "--fps", str(fps)]  # fmt: skip
            subprocess.run(cmd, check=True)
            frame = iio.imread(video, index=int(at * fps))
        iio.imwrite(out / name, frame)
        print(out / name)
    return 0


if __name__ == "__main__":
    sys.exit(main())
