"""Benchmark of the cable robot run from measured cable lengths: the FK network's accuracy on
held-out poses, each FK method's time per tick and the closed loop through it (against
``task.sensing=state``), the noise level at which tracking degrades past 5 mm, and the
wrench-feasible workspace (time, volume at three resolutions, agreement with HiGHS).
Writes ``OUT/bench_cable_sensing.json`` and ``OUT/bench_cable_sensing.md``.

    python scripts/bench_cable_sensing.py [--out runs/bench] [--repeats 3]

The first call trains the default FK network (about two minutes on two cores; cached after).
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import numpy as np
from bench_report import write_table

from cablesim.robots.cable import workspace as ws
from cablesim.robots.cable.dynamics import CableRobotParameters
from cablesim.robots.cable.fk_network import load_or_train
from cablesim.robots.cable.reference_check import frame_box
from cablesim.robots.cable.wrench_workspace import lp_feasible, static_tensions, tension_margin
from cablesim.rotations import rotation_from_euler
from cablesim.runs import prepare
from cablesim.sinks.trace import TraceSink

METHODS = ("newton", "network", "network+newton")
NOISE_LEVELS = (1e-4, 3e-4, 1e-3, 1.5e-3, 2e-3, 3e-3, 5e-3, 1e-2)
# The FK's pose error per metre of length noise (measured: 1.4 m/m in position, 3.4 rad/m in
# angle); the "tuned" rows give the filter these measurement noises.
FK_GAIN_POSITION, FK_GAIN_ANGLE = 1.4, 3.4
DEGRADED_M = 5e-3


def closed_loop(sets: list[str], seed: int = 0) -> dict:
    run = prepare("cable-seed", sets=sets, seed=seed)
    sink = TraceSink(None, run.info())
    outcome = run.simulate([sink])
    m = sink.metrics
    keys = (
        "position_rms_settled_m",
        "orientation_rms_rad",
        "tension_violation_ticks",
        "fk_position_rms_m",
        "fk_orientation_rms_rad",
        "estimate_position_rms_m",
        "estimate_orientation_rms_rad",
        "fk_failures",
        "fk_iterations_mean",
        "fk_time_median_ms",
        "fk_time_p99_ms",
    )
    out = {k: m[k] for k in keys if k in m}
    out["real_time_factor"] = outcome.real_time_factor
    out["completed"] = outcome.error is None
    out["error"] = str(outcome.error) if outcome.error else None
    return out


def median_of(runs: list[dict]) -> dict:
    """Per key, the median over repeated runs (wall-clock figures vary; the rest do not)."""
    return {
        k: (float(np.median([r[k] for r in runs])) if isinstance(runs[0][k], float) else runs[0][k])
        for k in runs[0]
    }


def workspace_figures() -> dict:
    run = prepare("cable-seed")
    model = run.model
    out = {}
    for n in (20, 40, 80):
        start = time.perf_counter()
        grid, _ = ws.compute(model, (0, 0, 0), np.zeros(6), n)
        out[f"res{n}"] = {"seconds": time.perf_counter() - start, "volume_m3": grid.volume}
    params = CableRobotParameters.from_model(model)
    low, high = frame_box(params)
    points = low + (high - low) * np.random.default_rng(0).random((1000, 3))
    structure = ws.structure_batch(params, rotation_from_euler(np.zeros(3)))
    w = ws.required_wrench(params, np.zeros(6))
    u, _ = static_tensions(structure, points, w)
    feasible = tension_margin(u, params.tension_max) >= 0
    jac = structure(points)
    lp = np.array([lp_feasible(jac[i], w, params.tension_max) for i in range(len(points))])
    out["lp_points"] = len(points)
    out["lp_agreement"] = float(np.mean(lp == feasible))
    out["lp_feasible_fraction"] = float(lp.mean())
    return out


def markdown(r: dict) -> str:
    net = r["network"]
    lines = [
        f"Medians of {r['repeats']} runs where wall time enters.",
        "",
        f"FK network ({net['train_note']}), {net['held_out_poses']} held-out poses: position RMS "
        f"{net['position_rms_m'] * 1e3:.3f} mm (max {net['position_max_m'] * 1e3:.2f}), orientation RMS "
        f"{math.degrees(net['orientation_rms_rad']):.4f} deg "
        f"(max {math.degrees(net['orientation_max_rad']):.3f}).",
        "",
        "| cable-seed, length noise 0.1 mm | settled RMS (mm) | violations | FK RMS (mm) | filter RMS (mm) "
        "| FK failures | FK iterations | FK median (ms) | FK p99 (ms) | real-time factor |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    base = r["state"]
    lines.append(
        f"| sensing=state | {base['position_rms_settled_m'] * 1e3:.3f} | {base['tension_violation_ticks']} "
        f"| - | - | - | - | - | - | {base['real_time_factor']:.2f} |"
    )
    for method in METHODS:
        x = r["methods"][method]
        lines.append(
            f"| sensing=lengths, fk={method} | {x['position_rms_settled_m'] * 1e3:.3f} | "
            f"{x['tension_violation_ticks']} | {x['fk_position_rms_m'] * 1e3:.3f} | "
            f"{x['estimate_position_rms_m'] * 1e3:.3f} | {x['fk_failures']} | "
            f"{x['fk_iterations_mean']:.2f} | "
            f"{x['fk_time_median_ms']:.3f} | {x['fk_time_p99_ms']:.3f} | {x['real_time_factor']:.2f} |"
        )
    lines += [
        "",
        "| length noise (mm) | filter | settled RMS (mm) | violations | FK RMS (mm) | filter RMS (mm) "
        "| FK failures |",
        "|---|---|---|---|---|---|---|",
    ]
    for (level, filt), x in ((k.split("/"), v) for k, v in r["noise"].items()):
        settled = x["position_rms_settled_m"]
        settled = f"{settled * 1e3:.3f}" if x["completed"] else f"run failed: {x['error']}"
        lines.append(
            f"| {float(level) * 1e3:g} | {filt} | {settled} | {x['tension_violation_ticks']} "
            f"| {x['fk_position_rms_m'] * 1e3:.3f} | {x['estimate_position_rms_m'] * 1e3:.3f} "
            f"| {x['fk_failures']} |"
        )
    lines += [
        "",
        f"Tracking degrades past 5 mm at: {r['degrades_past_5mm']['default']} with the filter's defaults, "
        f"{r['degrades_past_5mm']['tuned']} with its measurement noise set to the FK's.",
        "",
    ]
    w = r["workspace"]
    lines.append(
        "Workspace (level, gravity only): "
        + ", ".join(
            f"{k[3:]}^3 cells {v['volume_m3']:.4f} m^3 in {v['seconds']:.2f} s"
            for k, v in w.items()
            if k.startswith("res")
        )
        + f"; closed form vs HiGHS on {w['lp_points']} random points: {w['lp_agreement'] * 100:.1f} % agree "
        f"({w['lp_feasible_fraction'] * 100:.0f} % feasible)."
    )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/bench")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    run = prepare("cable-seed")
    start = time.perf_counter()
    _, hit, accuracy = load_or_train(run.robot.model, run.robot.task)
    note = "from the cache" if hit else f"trained in {time.perf_counter() - start:.0f} s"
    result = {
        "machine": f"{platform.machine()}, {platform.processor() or platform.system()}, "
        f"{__import__('os').cpu_count()} cores",
        "repeats": args.repeats,
        "network": dict(accuracy, train_note=note),
        "state": median_of([closed_loop([]) for _ in range(args.repeats)]),
        "methods": {},
        "noise": {},
    }
    noisy = ["task.sensing=lengths", "plant.length_noise=0.0001"]
    for method in METHODS:
        result["methods"][method] = median_of(
            [closed_loop([*noisy, f"task.fk={method}"]) for _ in range(args.repeats)]
        )
    result["degrades_past_5mm"] = {}
    for filt in ("default", "tuned"):
        degrades = None
        for level in NOISE_LEVELS:
            sets = ["task.sensing=lengths", "task.fk=network+newton", f"plant.length_noise={level}"]
            if filt == "tuned":
                sets += [
                    f"task.estimator_position_noise={FK_GAIN_POSITION * level}",
                    f"task.estimator_angle_noise={FK_GAIN_ANGLE * level}",
                ]
            x = closed_loop(sets)
            result["noise"][f"{level:g}/{filt}"] = x
            if degrades is None and (not x["completed"] or x["position_rms_settled_m"] > DEGRADED_M):
                degrades = f"{level * 1e3:g} mm of length noise"
        result["degrades_past_5mm"][filt] = degrades or f"none up to {NOISE_LEVELS[-1] * 1e3:g} mm"
    result["workspace"] = workspace_figures()
    (out / "bench_cable_sensing.json").write_text(json.dumps(result, indent=2))
    print(write_table("bench_cable_sensing", markdown(result).splitlines(), out))
    print(markdown(result))


if __name__ == "__main__":
    main()
