"""Paper 001's NMPC on its paper-like robot: from the paper as written to the scenarios'
defaults, one change per row, then the solid line, sweeps of T and N around the defaults, and
which of the cold starts matter; with ``--smallest`` also the swing preset (the whole-swing
cost, several minutes a run).

    python scripts/paper_walk.py --out OUT [--workers 2] [--smallest]

Every row runs ``brachiation-sim1`` and ``brachiation-sim2`` for 60 s from the paper's poses
and from 4 neighbours (the body's theta3 moved by -0.04, -0.02, +0.02, +0.04 rad, the hands
where the paper puts them: the runs are chaotic, one pose is not a measurement). A run
succeeds with >= 5 strict forward grasps (each >= 0.3 m ahead, the catch rule) and the free
hand never more than 5 cm above the line. Writes
``OUT/paper_walk.json`` and the table ``paper_walk.md`` (docs/benchmarks)."""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

import cablesim
from cablesim.robots.brachiation.settings import SIM1_THETA, SIM2_THETA

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_report import write_table  # noqa: E402

OFFSETS = (0.0, -0.04, -0.02, 0.02, 0.04)
WARM_ONLY = {"controller.cold_starts": ()}
PAPER = {  # the paper as written: eq. (18) Euler at one step a stage, T = 0.1 s, the old target
    **WARM_ONLY,
    "controller.sample_time": 0.1,
    "controller.integrator": "euler",
    "controller.substeps": 1,
    "task.grasp_step": 0.7,
}
WALK = (  # (label, settings): each row adds one change to the row above
    ("paper as written: Euler, T = 0.1 s, target 0.7 m", PAPER),
    ("+ target 1.6 arm lengths (1.44 m)", {**PAPER, "task.grasp_step": 1.44}),
    ("+ T = 0.4 s (Euler)", {**PAPER, "task.grasp_step": 1.44, "controller.sample_time": 0.4}),
    ("+ RK4, 4 steps a stage", WARM_ONLY),
    ("+ cold starts at -u_max, 0, +u_max besides the warm start: the scenarios' default", {}),
    ("+ a solid line (task.solid_line: the free hand cannot pass it)", {"task.solid_line": True}),
)
SWEEPS = (
    tuple((f"default, T = {period:g} s", {"controller.sample_time": period}) for period in (0.2, 0.3, 0.5))
    + tuple((f"default, N = {n}", {"controller.horizon": n}) for n in (2, 6, 8))
    + (
        ("default, one cold start (zero torque)", {"controller.cold_starts": (0.0,)}),
        ("default, cold starts at -u_max and +u_max only", {"controller.cold_starts": (-1.0, 1.0)}),
    )
)
SMALLEST = (
    (
        "swing preset (its N = 30 stages span the time to a catch planned 4 s ahead)",
        {
            **WARM_ONLY,
            "controller.preset": "swing",
            "controller.swing_time": 4.0,
            "controller.sample_time": 0.1,
        },
    ),
)


def one(job: tuple[str, dict, float]) -> dict:
    scenario, sets, offset = job
    pose = SIM1_THETA if scenario == "brachiation-sim1" else SIM2_THETA
    theta = (pose[0], pose[1], pose[2] + offset)
    settings = {**sets, "task.initial_theta": theta}
    m = cablesim.run(scenario, settings=settings).metrics
    ok = m["grasps"] >= 5 and m["hand_above_line_max_m"] <= 0.05
    return {"scenario": scenario, "offset": offset, "grasps": m["grasps"], "ok": ok,
            "above_m": m["hand_above_line_max_m"], "first_grasp_s": m["time_to_first_grasp_s"]}  # fmt: skip


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, type=Path)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--smallest", action="store_true", help="add the swing-preset row (slow)")
    args = parser.parse_args()
    rows = WALK + SWEEPS + (SMALLEST if args.smallest else ())
    jobs = [
        (s, sets, d) for _, sets in rows for s in ("brachiation-sim1", "brachiation-sim2") for d in OFFSETS
    ]
    results = []
    with ProcessPoolExecutor(args.workers) as pool:
        for k, result in enumerate(pool.map(one, jobs), 1):
            results.append(result)
            print(f"{k}/{len(jobs)}", json.dumps(result), flush=True)
    per_row = len(OFFSETS) * 2
    table = []
    for i, (label, sets) in enumerate(rows):
        res = results[i * per_row : (i + 1) * per_row]
        cells = {}
        for scenario in ("brachiation-sim1", "brachiation-sim2"):
            mine = [r for r in res if r["scenario"] == scenario]
            cells[scenario] = {
                "nominal_grasps": mine[0]["grasps"], "nominal_ok": mine[0]["ok"],
                "median_grasps": float(np.median([r["grasps"] for r in mine])),
                "success": sum(r["ok"] for r in mine) / len(mine),
            }  # fmt: skip
        table.append({"row": label, "settings": sets, **cells, "runs": res})
        print(json.dumps(table[-1]["row"]), json.dumps(cells), flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "paper_walk.json").write_text(json.dumps(table, default=str))
    lines = [
        "Paper 001's NMPC (N = 4, Q = 30 I, R = 0.15, |u| <= 30 N m, |theta| <= 4 pi / 3) on the "
        "paper-like robot, 60 s runs. Grasps on the paper's pose (nominal), their median and the "
        f"share of successful runs over that pose and {len(OFFSETS) - 1} neighbours (the body's theta3 "
        "+-0.02, +-0.04 rad). Success: >= 5 strict forward grasps, hand never > 5 cm above the line.",
        "",
        "| row | sim 1 grasps (nominal / median) | sim 1 success "
        "| sim 2 grasps (nominal / median) | sim 2 success |",
        "|---|---|---|---|---|",
    ]
    for r in table:
        a, b = r["brachiation-sim1"], r["brachiation-sim2"]
        lines.append(
            f"| {r['row']} | {a['nominal_grasps']} / {a['median_grasps']:g} | {a['success']:.0%} | "
            f"{b['nominal_grasps']} / {b['median_grasps']:g} | {b['success']:.0%} |"
        )
    print(write_table("paper_walk", lines, args.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
