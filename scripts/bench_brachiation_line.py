"""Benchmark of brachiation past obstacles (``brachiation-line``, 60 s): the fixed gait of
``swing-rti`` (obstacles ignored: the contacts it would make) and ``swing-line`` on the shipped
layout, on random layouts (``task.obstacle_seed``) and with every mass 20 % off (the
controller's model nominal). Tick figures are over the travelling ticks (up to the last grasp;
the robot then rests at the line's end). Writes ``OUT/bench_brachiation_line.json`` and ``.md``.

    python scripts/bench_brachiation_line.py [--out runs/bench] [--duration 60] [--seeds 1,2,3,4,5]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from bench_report import write_figure, write_table

from cablesim.blas_threads import prefer_one_blas_thread

prefer_one_blas_thread()  # as `cablesim run` does, before numpy loads

import numpy as np  # noqa: E402

import cablesim  # noqa: E402
from cablesim.robots.brachiation.metrics import grasp_events  # noqa: E402
from cablesim.sinks.trace import events_from_trace  # noqa: E402

PERIOD = 0.02
MASSES = {"-20 %": (0.96, 2.4), "+20 %": (1.44, 3.6)}  # arm, body (kg): the MJCF's 1.2, 3.0
COLUMNS = (
    ("passed", "{}"),
    ("obstacle_contacts", "{:d}"),
    ("grasps_refused_on_obstacle", "{:d}"),
    ("catches_declined", "{:d}"),
    ("grasps", "{:d}"),
    ("hand_above_line_max_cm", "{:.2f}"),
    ("obstacle_clearance_min_cm", "{:.1f}"),
    ("spacing_m", "{}"),
    ("forward_speed_mps", "{:.2f}"),
    ("tick_median_ms", "{:.2f}"),
    ("tick_p99_ms", "{:.2f}"),
    ("tick_max_ms", "{:.1f}"),
    ("ticks_over_period", "{:d}"),
)


def tick_figures(trace) -> dict:
    """Controller wall time per tick up to the last grasp (the travelling ticks), less the time
    a tick waits for a replan in flight (``extra_paced_s``: swing-rti paces a simulation faster
    than real time to its planner worker; a robot's tick would not wait)."""
    wall = (np.ravel(trace["controller_wall_time_s"]) - np.ravel(trace["extra_paced_s"])) * 1e3
    grasps = grasp_events(events_from_trace(trace))
    end = grasps[-1]["t"] if grasps else trace["t"][-1]
    wall = wall[trace["t"] <= end]
    return {
        "tick_median_ms": float(np.median(wall)),
        "tick_p99_ms": float(np.percentile(wall, 99)),
        "tick_max_ms": float(wall.max()),
        "ticks_over_period": int(np.sum(wall > PERIOD * 1e3)),
        "travelling_ticks": int(wall.size),
    }


def one_row(name: str, controller: str, settings: dict, duration: float) -> dict:
    result = cablesim.run("brachiation-line", controller=controller, duration=duration, settings=settings)
    m = result.metrics
    row = {"case": name, "controller": controller, "settings": settings, **tick_figures(result.trace)}
    row.update({k: m.get(k) for k in ("obstacles", "obstacles_passed", "obstacle_contacts", "grasps")})
    row.update({k: m.get(k) for k in ("grasps_refused_on_obstacle", "forward_speed_mps", "spacing_min_m")})
    row["catches_declined"] = m.get("catches_declined")
    row.update(spacing_max_m=m.get("spacing_max_m"), health=result.health["status"])
    row["error"] = None if result.error is None else str(result.error)
    row["hand_above_line_max_cm"] = 100 * m["hand_above_line_max_m"]
    clearance = m.get("obstacle_clearance_min_m")
    row["obstacle_clearance_min_cm"] = None if clearance is None else 100 * clearance
    row["passed"] = f"{m.get('obstacles_passed')}/{m.get('obstacles')}"
    if m.get("spacing_min_m") is not None:
        row["spacing_m"] = f"{m['spacing_min_m']:.2f}-{m['spacing_max_m']:.2f}"
    row["meets"] = meets(row)
    return row


def meets(row: dict) -> bool:
    """The issue's targets: >= 12 obstacles passed, no contact, no grasp refused on an obstacle,
    the hand <= 2 cm above the line, tick median <= 2 ms, p99 <= the period, none over it."""
    return (
        row["error"] is None
        and (row.get("obstacles_passed") or 0) >= min(12, row.get("obstacles") or 0)
        and row.get("obstacle_contacts") == 0
        and row.get("grasps_refused_on_obstacle") == 0
        and row["hand_above_line_max_cm"] <= 2.0
        and row["tick_median_ms"] <= 2.0
        and row["tick_p99_ms"] <= PERIOD * 1e3
        and row["ticks_over_period"] == 0
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/bench")
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--seeds", default="1,2,3,4,5", help="random layouts (task.obstacle_seed)")
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    if args.duration <= 0:
        parser.error("--duration must be > 0")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cases = [("shipped layout, fixed gait (obstacles ignored)", "swing-rti", {})]
    cases.append(("shipped layout", "swing-line", {}))
    cases += [(f"obstacle_seed {s}", "swing-line", {"task.obstacle_seed": s}) for s in seeds]
    for label, (arm, body) in MASSES.items():
        cases.append((f"masses {label}", "swing-line", {"plant.arm_mass": arm, "plant.body_mass": body}))
    rows = []
    for name, controller, settings in cases:
        start = time.perf_counter()
        rows.append(one_row(name, controller, settings, args.duration))
        print(f"{controller} / {name}: {time.perf_counter() - start:.0f} s", file=sys.stderr, flush=True)
    (out / "bench_brachiation_line.json").write_text(json.dumps({"rows": rows}, indent=2, default=str))
    header = " | ".join(key for key, _ in COLUMNS)
    lines = [
        f"brachiation-line, {args.duration:g} s each; ticks: the controller's wall time per tick up to the "
        "last grasp, less its wait for a replan in flight (the period is 20 ms).",
        "",
        f"| controller | case | {header} | meets the targets |",
        "|" + "---|" * (len(COLUMNS) + 3),
    ]
    for row in rows:
        cells = ["" if row.get(key) is None else fmt.format(row[key]) for key, fmt in COLUMNS]
        mark = "yes" if row["meets"] else "no"
        lines.append(f"| {row['controller']} | {row['case']} | {' | '.join(cells)} | {mark} |")
    print(write_table("bench_brachiation_line", lines, out))
    print(write_figure("bench_brachiation_line", layout_figure(rows, args.duration), out))


def layout_figure(rows: list[dict], duration: float):
    """The table's main series per case: grasps and obstacles passed, and the tick's median,
    p99 and max against the period."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [f"{r['controller']}\n{r['case'].replace(' (obstacles ignored)', '')}" for r in rows]
    x = np.arange(len(rows))
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    top.bar(x - 0.2, [r.get("grasps") or 0 for r in rows], 0.4, label="grasps")
    passed = [r.get("obstacles_passed") or 0 for r in rows]
    top.bar(x + 0.2, passed, 0.4, label="obstacles passed")
    top.plot(x + 0.2, [r.get("obstacles") or 0 for r in rows], "k_", ms=14, label="obstacles")
    for xi, r in zip(x, rows, strict=True):
        if r.get("obstacle_contacts"):
            top.annotate(f"{r['obstacle_contacts']} contact steps", (xi, 1), rotation=90, fontsize=7)
    top.set(ylabel=f"count in {duration:g} s", title="brachiation-line: grasps and obstacles per case")
    top.legend(fontsize=8)
    for key, marker in (("tick_median_ms", "o"), ("tick_p99_ms", "s"), ("tick_max_ms", "^")):
        bottom.plot(x, [r[key] for r in rows], marker, label=key.removeprefix("tick_").removesuffix("_ms"))
    bottom.axhline(PERIOD * 1e3, color="k", lw=0.8, ls=":", label="the period")
    bottom.set(yscale="log", ylabel="controller tick (ms)")
    bottom.set_xticks(x, labels, rotation=60, ha="right", fontsize=7)
    bottom.legend(fontsize=8, ncol=4)
    for axis in (top, bottom):
        axis.grid(True, axis="y", alpha=0.3)
    figure.tight_layout()
    return figure


if __name__ == "__main__":
    main()
