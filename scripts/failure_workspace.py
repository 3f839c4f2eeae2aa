"""The post-failure workspace of each cable (``cablesim workspace --failed-cable I``) beside the
intact robot's wrench-feasible workspace at the level orientation: volumes, the share of the
paper's reference inside, and cable 3's slices as the docs' figure.

    python scripts/failure_workspace.py --out OUT [--resolution 16] [--max-tilt 15]

Writes ``OUT/failure_workspace.json``, the table ``failure_workspace.md`` (docs/benchmarks) and
``docs/images/failure_workspace_cable3.png``."""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

import cablesim

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_report import write_table  # noqa: E402

FIGURE = Path(__file__).resolve().parents[1] / "docs" / "images" / "failure_workspace_cable3.png"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, type=Path)
    parser.add_argument("--resolution", type=int, default=16)
    parser.add_argument("--max-tilt", type=float, default=15.0)
    args = parser.parse_args()
    rows = []
    intact = cablesim.workspace("cable-seed", out=args.out / "intact", resolution=args.resolution).data
    for cable in range(1, 7):
        start = time.perf_counter()
        report = cablesim.workspace(
            "cable-seed", out=args.out / f"cable{cable}", resolution=args.resolution,
            failed_cable=cable, max_tilt_deg=args.max_tilt,
        )  # fmt: skip
        r = report.data
        rows.append({
            "cable": cable, "volume_m3": r["volume_m3"], "cells": r["feasible_cells"],
            "reference_inside": r["reference"]["fraction_inside"], "seconds": time.perf_counter() - start,
        })  # fmt: skip
        print(json.dumps(rows[-1]), flush=True)
    shutil.copyfile(args.out / "cable3" / "workspace_slices.png", FIGURE)
    summary = {"intact_volume_m3": intact["volume_m3"], "cables": rows}
    (args.out / "failure_workspace.json").write_text(json.dumps(summary))
    n = args.resolution
    lines = [
        f"Post-failure workspace ({n}^3 cells over the frame's box; resting orientations with tilt <= "
        f"{args.max_tilt:g} deg, tensions in [0, umax]) beside the intact robot's wrench-feasible "
        f"workspace at the level orientation ({intact['volume_m3']:.3f} m^3 on the same grid).",
        "",
        "| failed cable | volume | share of the intact level workspace | paper reference inside | time |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        share = r["volume_m3"] / intact["volume_m3"] if intact["volume_m3"] else float("nan")
        lines.append(f"| {r['cable']} | {r['volume_m3']:.3f} m^3 | {share:.2f} | "
                     f"{100 * r['reference_inside']:.0f} % | {r['seconds']:.0f} s |")  # fmt: skip
    print(write_table("failure_workspace", lines, args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
