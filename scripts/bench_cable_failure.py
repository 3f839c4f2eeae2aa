"""The five-cable recovery case by case: every cable snapping at 1 s and at 1.5 s, on the paper's
reference and on the shipped ``circle``, with ``iol-lmpc`` (the recovery is the same for every
cable controller), against the issue's targets.

    python scripts/bench_cable_failure.py --out OUT [--workers 2] [--duration 5]
        [--controller iol-lmpc] [--compute-latency measured [--compute-speed 0.25]]

Writes ``OUT/bench_cable_failure.json`` and the table ``bench_cable_failure.md``
(``bench_cable_failure_CONTROLLER_LATENCY_xSPEED.*`` with ``--compute-latency``: the controller's compute time
then delays its commands, and the path to rest is planned in a worker while the recovery
follows a template; run those with ``--workers 1``, so that the cases do not share the cores
with each other's planners and the latencies are this machine's)
(docs/benchmarks): per case the detection delay, the excursion from the failure, the largest
tilt, the time to rest, the intact tensions' violations, whether it is lost, and the wall time
of the detection tick (the path's plan; the loop is simulated, so the platform waits for it).
The first case of a fresh cache folder also compiles the path planner (about a minute)."""

from __future__ import annotations

import argparse
import itertools
import json
import multiprocessing
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from cablesim.blas_threads import prefer_one_blas_thread

prefer_one_blas_thread()  # as `cablesim run` does, before numpy loads (the spawned cases inherit it)

import numpy as np  # noqa: E402

import cablesim  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_report import write_figure, write_table  # noqa: E402

REFERENCES = ("paper", "circle")
TIMES = (1.0, 1.5)
TARGETS = {"excursion": 0.2, "tilt": 15.0, "rest": 3.0, "median_rest": 1.5}


def one_case(args) -> dict:
    reference, cable, when, duration, controller, latency, speed = args
    settings = {"plant.cable_failure": f"{cable}@{when:g}"}
    if latency is not None:
        settings |= {"plant.compute_latency": latency, "plant.compute_speed": speed}
    if reference != "paper":
        settings["task.reference"] = reference
    run = cablesim.run("cable-seed", controller=controller, duration=duration, settings=settings)
    m, trace = run.metrics, run.trace
    detected = np.flatnonzero(trace["failed_cables"].sum(axis=1) > 0)
    tick = float(trace["controller_wall_time_s"][detected[0]]) if detected.size else None
    rest = m.get("failure_time_to_rest_s")
    met = (
        not m["failure_lost"]
        and m["failure_excursion_max_m"] <= TARGETS["excursion"]
        and m["failure_tilt_max_deg"] <= TARGETS["tilt"]
        and rest is not None
        and rest <= TARGETS["rest"]
        and m["failure_intact_tension_violation_ticks"] == 0
    )
    return {
        "reference": reference, "cable": cable, "t_fail": when,
        "detection_delay_s": m["failure_detection_delay_s"], "excursion_m": m["failure_excursion_max_m"],
        "tilt_deg": m["failure_tilt_max_deg"], "rest_s": rest, "lost": m["failure_lost"],
        "violation_ticks": m["failure_intact_tension_violation_ticks"], "detection_tick_s": tick, "met": met,
    }  # fmt: skip


def excursion_figure(rows: list[dict], controller: str):
    """The table's cases as a plot: the excursion until rest and the time to rest per case,
    against their targets."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    for k, (reference, when) in enumerate(itertools.product(REFERENCES, TIMES)):
        cases = [r for r in rows if r["reference"] == reference and r["t_fail"] == when]
        cables = [r["cable"] + 0.15 * (k - 1.5) for r in cases]
        label = f"{reference}, fails at {when:g} s"
        left.plot(cables, [100 * r["excursion_m"] for r in cases], "o", color=f"C{k}", label=label)
        rest = [r["rest_s"] if r["rest_s"] is not None else np.nan for r in cases]
        right.plot(cables, rest, "o", color=f"C{k}", label=label)
    left.axhline(100 * TARGETS["excursion"], color="k", lw=0.8, ls=":", label="target")
    right.axhline(TARGETS["rest"], color="k", lw=0.8, ls=":", label="target")
    left.set(xlabel="snapped cable", ylabel="excursion until rest (cm)", title="excursion")
    right.set(xlabel="snapped cable", ylabel="time to rest (s)", title="time to rest")
    for axis in (left, right):
        axis.set_xticks(range(1, 7))
        axis.grid(True, alpha=0.3)
    left.legend(fontsize=7)
    figure.suptitle(f"{controller}, a cable snapping on cable-seed: every case of the table")
    figure.tight_layout()
    return figure


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, type=Path)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--duration", type=float, default=5.0)
    parser.add_argument("--controller", default="iol-lmpc")
    parser.add_argument("--compute-latency", default=None, help="plant.compute_latency (default: none)")
    parser.add_argument("--compute-speed", type=float, default=1.0, help="plant.compute_speed")
    args = parser.parse_args()
    plant = (args.controller, args.compute_latency, args.compute_speed)
    cases = [(*c, args.duration, *plant) for c in itertools.product(REFERENCES, range(1, 7), TIMES)]
    one_case(cases[0][:3] + (1.05, *plant))  # the planner compiled once (cached) before the pool starts
    # spawned: a forked case would inherit this process's recovery worker and wait on it for ever
    with ProcessPoolExecutor(args.workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        rows = list(pool.map(one_case, cases))
    suffix = ""
    if args.compute_latency is not None:
        suffix = f"_{args.controller}_{args.compute_latency}_x{args.compute_speed:g}".replace("-", "_")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / f"bench_cable_failure{suffix}.json").write_text(json.dumps(rows, indent=1))
    rests = [r["rest_s"] if r["rest_s"] is not None else float("inf") for r in rows]
    ticks = [r["detection_tick_s"] for r in rows if r["detection_tick_s"] is not None]
    median_rest = statistics.median(rests)
    latency = (
        ""
        if args.compute_latency is None
        else f" with `plant.compute_latency={args.compute_latency}` and "
        f"`plant.compute_speed={args.compute_speed:g}` (the detection tick: the controller's own "
        "compute, the path planned in a worker)"
    )
    lines = [
        f"`{args.controller}`{latency}, {args.duration:g} s runs, every cable snapping at 1 s and 1.5 s "
        f"on the paper's reference and on `circle`. Targets: excursion <= {TARGETS['excursion']:g} m, "
        f"tilt <= {TARGETS['tilt']:g} deg, at rest within {TARGETS['rest']:g} s, no intact tension outside "
        f"[0, umax], median time to rest <= {TARGETS['median_rest']:g} s.",
        "",
        "| reference | cable | fails at | detected after | excursion | tilt | at rest after | "
        "tension violations | lost | detection tick | meets |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        rest = "never" if r["rest_s"] is None else f"{r['rest_s']:.2f} s"
        delay = f"{r['detection_delay_s'] * 1e3:.0f} ms"
        lines.append(
            f"| {r['reference']} | {r['cable']} | {r['t_fail']:g} s | {delay} | {r['excursion_m']:.3f} m | "
            f"{r['tilt_deg']:.2f}° | {rest} | {r['violation_ticks']} | {'yes' if r['lost'] else 'no'} | "
            f"{r['detection_tick_s']:.2f} s | {'yes' if r['met'] else 'no'} |"
        )
    met = sum(r["met"] for r in rows)
    lines += [
        "",
        f"{met} of {len(rows)} cases meet every criterion; largest excursion "
        f"{max(r['excursion_m'] for r in rows):.3f} m, largest tilt {max(r['tilt_deg'] for r in rows):.2f}°, "
        f"time to rest median {median_rest:.3f} s (target <= {TARGETS['median_rest']:g} s: "
        f"{'met' if median_rest <= TARGETS['median_rest'] else 'not met'}), longest {max(rests):.2f} s; "
        f"detection tick median {statistics.median(ticks):.2f} s, longest {max(ticks):.2f} s.",
    ]
    print(write_table("bench_cable_failure" + suffix, lines, args.out))
    print(write_figure("bench_cable_failure" + suffix, excursion_figure(rows, args.controller), args.out))
    return 0 if met == len(rows) and median_rest <= TARGETS["median_rest"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
