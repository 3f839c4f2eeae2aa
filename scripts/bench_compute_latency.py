"""Every controller on its default scenario with the controller's compute time in the loop
(``plant.compute_latency=measured``), against the same run with ``none``, on this computer and
on slower ones (``plant.compute_speed``): does it meet the figure it meets today within 10 %,
and what is the slowest computer at which it still does. Runs one at a time (the latency is
the tick's own wall time: nothing else should run). Writes ``OUT/bench_compute_latency.json``
and ``.md``.

    python scripts/bench_compute_latency.py [--out runs/bench] [--speeds 1,0.5,0.25,0.1]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from bench_report import write_table

from cablesim.blas_threads import prefer_one_blas_thread

prefer_one_blas_thread()  # as `cablesim run` does, before numpy loads

import cablesim  # noqa: E402

# scenario, controller, the figure (metric key), its scale and unit, and which way is better
CASES = (
    ("cable-seed", "iol-lmpc", "position_rms_settled_m", 1e3, "mm", "lower"),
    ("brachiation-traverse", "swing-rti", "grasps", 1.0, "grasps", "higher"),
    ("brachiation-line", "swing-line", "obstacles_passed", 1.0, "passed", "higher"),
    ("brachiation-sim1", "nmpc", "grasps", 1.0, "grasps", "higher"),
    ("brachiation-sim2", "nmpc", "grasps", 1.0, "grasps", "higher"),
)
TOLERANCE = 0.10


def within(value: float, reference: float, better: str, metrics: dict) -> bool:
    """Within 10 % of the reference (no worse), and for the line no obstacle contact."""
    if better == "lower":
        ok = value <= reference * (1 + TOLERANCE)
    else:
        ok = value >= reference * (1 - TOLERANCE)
    return ok and not metrics.get("obstacle_contacts")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="runs/bench")
    parser.add_argument("--speeds", default="1,0.5,0.25,0.1", help="compute_speed values, fastest first")
    args = parser.parse_args()
    speeds = [float(s) for s in args.speeds.split(",") if s.strip()]
    if not speeds or any(s <= 0 for s in speeds):
        parser.error("--speeds needs positive numbers")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for scenario, controller, key, scale, unit, better in CASES:
        runs = {"none": {}}
        runs.update({f"measured x{s:g}": {"plant.compute_latency": "measured", "plant.compute_speed": s}
                     for s in speeds})  # fmt: skip
        row = {"scenario": scenario, "controller": controller, "figure": key, "unit": unit, "runs": {}}
        for label, settings in runs.items():
            start = time.perf_counter()
            result = cablesim.run(scenario, controller=controller, settings=settings)
            m = result.metrics
            row["runs"][label] = {
                "value": None if m.get(key) is None else m[key] * scale,
                "obstacle_contacts": m.get("obstacle_contacts"),
                "latency_median_ms": 1e3 * m.get("compute_latency_median_s", 0.0),
                "latency_p99_ms": 1e3 * m.get("compute_latency_p99_s", 0.0),
                "overrun_ticks": m.get("compute_overrun_ticks", 0),
                "error": None if result.error is None else str(result.error),
            }
            print(f"{scenario} / {controller} / {label}: {row['runs'][label]['value']} "
                  f"({time.perf_counter() - start:.0f} s)", file=sys.stderr, flush=True)  # fmt: skip
        reference = row["runs"]["none"]["value"]
        for r in row["runs"].values():
            r["meets"] = (
                r["value"] is not None and r["error"] is None and within(r["value"], reference, better, r)
            )
        met = [s for s in speeds if row["runs"][f"measured x{s:g}"]["meets"]]
        slowest = None
        for s in speeds:  # fastest first: the slowest before the first that fails
            if not row["runs"][f"measured x{s:g}"]["meets"]:
                break
            slowest = s
        row["slowest_speed_met"] = slowest
        row["speeds_met"] = met
        rows.append(row)
    (out / "bench_compute_latency.json").write_text(json.dumps(rows, indent=2))
    labels = ["none", *(f"measured x{s:g}" for s in speeds)]
    lines = [
        "Each controller on its default scenario, its full duration: the figure with "
        "`plant.compute_latency=none` and with `measured` at each `plant.compute_speed` "
        "(x0.25: a computer 4x slower); each cell the figure, the latency median / p99 (ms) and the "
        "ticks that overran the period; meets: within 10 % of `none` (no worse), and no obstacle "
        "contact on the line.",
        "",
        "| scenario / controller | figure | "
        + " | ".join(f"`{label}`" for label in labels)
        + " | slowest computer that meets it |",
        "|---|---|" + "---|" * len(labels) + "---|",
    ]
    for row in rows:
        cells = []
        for label in labels:
            r = row["runs"][label]
            value = "error" if r["value"] is None else f"{r['value']:.4g}"
            latency = (
                "" if label == "none" else f"; {r['latency_median_ms']:.2g} / {r['latency_p99_ms']:.2g} ms"
            )
            overrun = f", {r['overrun_ticks']} over" if r["overrun_ticks"] else ""
            mark = "" if label == "none" else (" (meets)" if r["meets"] else " (**does not**)")
            cells.append(f"{value}{latency}{overrun}{mark}")
        slowest = row["slowest_speed_met"]
        verdict = "none of these" if slowest is None else f"`compute_speed={slowest:g}`"
        lines.append(
            f"| `{row['scenario']}` / `{row['controller']}` | {row['figure']} ({row['unit']}) | "
            + " | ".join(cells)
            + f" | {verdict} |"
        )
    print(write_table("bench_compute_latency", lines, out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
