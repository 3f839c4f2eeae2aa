"""Any cable robot, against its targets: every shipped robot on its scenario with ``iol-lmpc``
(settled RMS, requests outside the bounds, the tick median, the tick of the 8-cable robots
against the seed's in the same run, interleaved); each robot's workspace volume against an
independent estimate (an LP per grid point); the three tension distributions on IPAnema 2
(time per call and success on wrenches near the boundary of what its cables can hold, the LP
the judge); and every single snapped cable of ``cable-ipanema2`` at 2 s (the platform's RMS from
1 s after the failure, the intact cables' requests).

    python scripts/bench_cable_robots.py --out OUT [--repeats 3] [--wrenches 10000]

Writes ``OUT/bench_cable_robots.json`` and the table ``bench_cable_robots.md`` (docs/benchmarks).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_report import write_table  # noqa: E402

from cablesim.blas_threads import prefer_one_blas_thread  # noqa: E402

prefer_one_blas_thread()  # as `cablesim run` does

import cablesim  # noqa: E402
from cablesim.robots.cable import CablePlant, CableRobot  # noqa: E402
from cablesim.robots.cable.dynamics import CableRobotDynamics  # noqa: E402
from cablesim.robots.cable.reference_check import frame_box, structure_batch  # noqa: E402
from cablesim.robots.cable.workspace import compute as workspace  # noqa: E402
from cablesim.robots.cable.workspace import required_wrench  # noqa: E402
from cablesim.robots.cable.wrench_workspace import cell_axes, feasible_tensions  # noqa: E402
from controllers.cable.tension_distribution import METHODS, distribute  # noqa: E402

SCENARIOS = {name: f"cable-{name}" for name in ("seed", "tour", "ipanema2", "cogiro", "robocrane")}
ROBOTS = ("seed", "ipanema2", "cogiro", "robocrane")
TARGET_RMS_M, TARGET_TICK_RATIO, TARGET_VOLUME, TARGET_SNAPPED_M = 1e-4, 2.0, 0.05, 5e-3
FAILURE_S = 2.0


def closed_loops(repeats: int) -> dict:
    """Each scenario ``repeats`` times, interleaved; the tick medians' median."""
    rows: dict[str, dict] = {}
    ticks: dict[str, list[float]] = {name: [] for name in SCENARIOS}
    for _ in range(repeats):
        for name, scenario in SCENARIOS.items():
            run = cablesim.run(scenario)
            m = run.metrics
            ticks[name].append(m["controller_time_median_ms"])
            rows[name] = {
                "scenario": scenario,
                "cables": int(run.trace["command"].shape[1]),
                "settled_rms_m": m["position_rms_settled_m"],
                "settled_max_m": m["position_max_settled_m"],
                "violations": m["tension_violation_ticks"],
                "health": run.health["status"],
            }
    for name, row in rows.items():
        row["tick_median_ms"] = statistics.median(ticks[name])
        row["tick_runs_ms"] = ticks[name]
    return rows


def volumes(resolution: int, lp_resolution: int) -> dict:
    """The analysis' volume (level platform, gravity) at ``resolution``^3 cells against an LP at
    every centre of a ``lp_resolution``^3 grid of the same box."""
    out = {}
    for robot in ROBOTS:
        model = CableRobot.model_spec(plant=CablePlant(robot=robot)).compile()
        grid, _ = workspace(model, (0.0, 0.0, 0.0), np.zeros(6), resolution)
        params = CableRobotDynamics.from_model(model).params
        low, high = frame_box(params)
        points = np.stack(np.meshgrid(*cell_axes(low, high, lp_resolution), indexing="ij"), axis=-1).reshape(
            -1, 3
        )
        jac = structure_batch(params, np.eye(3))(points)
        w = required_wrench(params, np.zeros(6))
        start = time.perf_counter()
        held = [feasible_tensions(j, w, params.tension_min, params.tension_max) is not None for j in jac]
        lp_s = time.perf_counter() - start
        lp_volume = float(np.mean(held) * np.prod(high - low))
        out[robot] = {
            "volume_m3": grid.volume,
            "lp_volume_m3": lp_volume,
            "relative": abs(grid.volume - lp_volume) / lp_volume if lp_volume else None,
            "lp_points": int(points.shape[0]),
            "lp_s": lp_s,
        }
    return out


def boundary_wrenches(n: int, rng: np.random.Generator):
    """IPAnema 2 at its start (level): wrenches of tensions drawn towards their bounds (a beta
    distribution with its mass at both ends), half of them pushed 3 % further out from the
    middle wrench: near the boundary, on both sides of it."""
    model = CableRobot.model_spec(plant=CablePlant(robot="ipanema2")).compile()
    dyn = CableRobotDynamics.from_model(model)
    p = dyn.params
    jac = dyn.structure_matrix(p.home, np.eye(3))
    mid = jac @ (0.5 * (p.tension_min + p.tension_max))
    t = p.tension_min + (p.tension_max - p.tension_min) * rng.beta(0.3, 0.3, (n, p.n_cables))
    w = (jac @ t.T).T
    out = rng.random(n) < 0.5
    w[out] = mid + 1.03 * (w[out] - mid)
    return jac, w, p.tension_min, p.tension_max


def distributions(n: int) -> dict:
    jac, wrenches, lo, hi = boundary_wrenches(n, np.random.default_rng(0))
    lp = np.array([feasible_tensions(jac, w, lo, hi) is not None for w in wrenches])
    out = {"wrenches": n, "lp_feasible": int(lp.sum())}
    for method in METHODS:
        found, times = np.zeros(n, dtype=bool), []
        for i, w in enumerate(wrenches):
            start = time.perf_counter()
            d = distribute(method, jac, w, lo, hi)
            times.append(time.perf_counter() - start)
            found[i] = d.feasible
        out[method] = {
            "us_per_call": 1e6 * statistics.median(times),
            "success": float(found[lp].mean()),
            "false_claims": int((found & ~lp).sum()),
        }
    return out


def snapped_cables() -> dict:
    out = {}
    for cable in range(1, 9):
        run = cablesim.run("cable-ipanema2", settings={"plant.cable_failure": f"{cable}@{FAILURE_S:g}"})
        t, err = run.trace["t"], run.trace["position_error"]
        after = t >= FAILURE_S + 1.0
        m = run.metrics
        tracked = np.nan_to_num(run.trace["extra_recovery_on_reference"][t > FAILURE_S + 0.05]) > 0
        out[cable] = {
            "tracks": bool(tracked.all()),
            "rms_from_1s_m": float(np.sqrt(np.mean(err[after] ** 2))),
            "max_from_1s_m": float(err[after].max()),
            "excursion_m": m.get("failure_excursion_max_m"),
            "tilt_deg": m.get("failure_tilt_max_deg"),
            "rest_s": m.get("failure_time_to_rest_s"),
            "lost": m.get("failure_lost"),
            "intact_violations": m.get("failure_intact_tension_violation_ticks"),
        }
    return out


def table(results: dict) -> list[str]:
    loops, seed_tick = results["closed_loops"], results["closed_loops"]["seed"]["tick_median_ms"]
    lines = [
        f"Every shipped robot on its scenario, `iol-lmpc`, tick medians the median of {results['repeats']} "
        "interleaved runs. Targets: settled RMS <= 0.1 mm, 0 requests outside the bounds, the tick at "
        "m = 8 at most 2x the seed's.",
        "",
        "| scenario | cables | settled RMS / max (mm) | requests outside | tick median (ms) | x seed's |",
        "|---|---|---|---|---|---|",
    ]
    for row in loops.values():
        ratio = row["tick_median_ms"] / seed_tick
        lines.append(
            f"| `{row['scenario']}` | {row['cables']} | {row['settled_rms_m'] * 1e3:.3f} / "
            f"{row['settled_max_m'] * 1e3:.3f} | {row['violations']} | {row['tick_median_ms']:.3f} | "
            f"{ratio:.2f} |"
        )
    vol = results["volumes"]
    lines += [
        "",
        f"Workspace volume (level platform, its weight): the analysis at {results['resolution']}^3 cells "
        f"against an LP (HiGHS) at each centre of a {results['lp_resolution']}^3 grid of the same box. "
        "Target: within 5 %.",
        "",
        "| robot | analysis (m^3) | LP (m^3) | difference | LP points, time |",
        "|---|---|---|---|---|",
    ]
    for robot, v in vol.items():
        lines.append(
            f"| {robot} | {v['volume_m3']:.3f} | {v['lp_volume_m3']:.3f} | {100 * v['relative']:.2f} % | "
            f"{v['lp_points']}, {v['lp_s']:.1f} s |"
        )
    dist = results["distributions"]
    lines += [
        "",
        f"Tension distributions on IPAnema 2 at its start, {dist['wrenches']} wrenches near the boundary "
        f"({dist['lp_feasible']} of them held by some bounded tensions, the LP says): median time per call, "
        "the share of the holdable ones each finds tensions for, and claims where the LP finds none.",
        "",
        "| method | time per call (us) | success | false claims |",
        "|---|---|---|---|",
    ]
    for method in METHODS:
        d = dist[method]
        lines.append(
            f"| `{method}` | {d['us_per_call']:.1f} | {100 * d['success']:.1f} % | {d['false_claims']} |"
        )
    lines += [
        "",
        f"`cable-ipanema2` with one cable snapped at {FAILURE_S:g} s, the controller rebuilt on the seven "
        "left: it tracks the tour where they hold it, else moves to the nearest position they hold and "
        "rests. The tour stays where the robot holds the platform without cable 3 "
        "(`task.tour_without=3`); without another cable it may not. Target for cable 3: RMS <= 5 mm from "
        "1 s after the failure, the intact tensions in bounds.",
        "",
        "| cable | after it | RMS / max to the reference from 1 s after (mm) | excursion (m) | tilt (deg) "
        "| at rest after (s) | lost | intact requests outside |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for cable, s in results["snapped"].items():
        rest = "-" if s["rest_s"] is None else f"{s['rest_s']:.2f}"
        lines.append(
            f"| {cable} | {'tracks' if s['tracks'] else 'rests'} | {s['rms_from_1s_m'] * 1e3:.2f} / "
            f"{s['max_from_1s_m'] * 1e3:.1f} | {s['excursion_m']:.3f} | {s['tilt_deg']:.1f} | {rest} | "
            f"{'yes' if s['lost'] else 'no'} | {s['intact_violations']} |"
        )
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("runs/bench"))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--wrenches", type=int, default=10_000)
    parser.add_argument("--resolution", type=int, default=40)
    parser.add_argument("--lp-resolution", type=int, default=20)
    args = parser.parse_args()
    results = {"repeats": args.repeats, "resolution": args.resolution, "lp_resolution": args.lp_resolution}
    results["closed_loops"] = closed_loops(args.repeats)
    results["volumes"] = volumes(args.resolution, args.lp_resolution)
    results["distributions"] = distributions(args.wrenches)
    results["snapped"] = snapped_cables()
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_cable_robots.json").write_text(json.dumps(results, indent=2))
    print(write_table("bench_cable_robots", table(results), args.out))


if __name__ == "__main__":
    main()
