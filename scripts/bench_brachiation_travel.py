"""Benchmark of the brachiation robot's travelling controller (``swing-rti``, the default of
``brachiation-traverse``): the nominal 60 s run and each off-nominal case of the plant (the
controller's model stays nominal), with today's swing NMPC (IPOPT) on the nominal run beside it.
Writes ``OUT/bench_brachiation_travel.json`` and ``.md``.

    python scripts/bench_brachiation_travel.py [--out runs/bench] [--duration 60] [--skip-nmpc]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

from cablesim.blas_threads import prefer_one_blas_thread

prefer_one_blas_thread()  # as `cablesim run` does, before numpy loads

from cablesim.sweeps.runner import RunRequest, execute  # noqa: E402

SIM2 = "task.initial_theta=-3.141592653589793,0,1.5707963267948966"
CASES = (
    ("nominal", ()),
    ("arm mass -20 %", ("plant.arm_mass=0.96",)),
    ("arm mass +20 %", ("plant.arm_mass=1.44",)),
    ("body mass -20 %", ("plant.body_mass=2.4",)),
    ("body mass +20 %", ("plant.body_mass=3.6",)),
    ("all masses -20 %", ("plant.arm_mass=0.96", "plant.body_mass=2.4")),
    ("all masses +20 %", ("plant.arm_mass=1.44", "plant.body_mass=3.6")),
    ("friction 2x", ("plant.friction=0.1",)),
    ("grasp spacing 0.5 m", ("task.grasp_step=0.5",)),
    ("grasp spacing 0.6 m", ("task.grasp_step=0.6",)),
    ("grasp spacing 0.8 m", ("task.grasp_step=0.8",)),
    ("grasp spacing 0.9 m", ("task.grasp_step=0.9",)),
    ("sim-2 start pose", (SIM2,)),
)
COLUMNS = (
    ("grasps", "{:d}"),
    ("hand_above_line_max_m", "{:.4f}"),
    ("joint_limit_excess_max_rad", "{:.4f}"),
    ("torque_max_abs_Nm", "{:.1f}"),
    ("controller_time_median_ms", "{:.2f}"),
    ("controller_time_p99_ms", "{:.2f}"),
    ("real_time_factor", "{:.1f}"),
    ("ticks_over_period", "{}"),
    ("replans", "{}"),
)


def meets(row: dict, nominal: bool) -> bool:
    """The issue's targets: nominal >= 25 grasps and the hand <= 2 cm above the line;
    off-nominal >= 15 and <= 5 cm; joint-stop excess <= 1e-3 rad; finished."""
    grasps, above = row.get("grasps") or 0, row.get("hand_above_line_max_m")
    if row.get("status") != "ok" or above is None:
        return False
    ok = grasps >= (25 if nominal else 15) and above <= (0.02 if nominal else 0.05)
    return ok and row.get("joint_limit_excess_max_rad", 1.0) <= 1e-3


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/bench")
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--skip-nmpc", action="store_true", help="leave out the nmpc row (it runs ~100 s)")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    runs = [("swing-rti", name, sets) for name, sets in CASES]
    if not args.skip_nmpc:
        runs.append(("nmpc", "nominal", ()))
    for controller, name, sets in runs:
        start = time.perf_counter()
        row = execute(RunRequest("brachiation-traverse", controller, args.duration, tuple(sets), 0))
        row.update(controller=controller, case_name=name, meets=meets(row, name == "nominal"))
        rows.append(row)
        print(f"{controller} / {name}: {time.perf_counter() - start:.0f} s", file=sys.stderr, flush=True)
    machine = f"{platform.processor() or platform.machine()}, {platform.system()}"
    machine += f", Python {platform.python_version()}"
    (out / "bench_brachiation_travel.json").write_text(
        json.dumps({"machine": machine, "rows": rows}, indent=2)
    )
    header = " | ".join(key for key, _ in COLUMNS)
    lines = [
        f"Machine: {machine}. brachiation-traverse, {args.duration:g} s each.",
        "",
        f"| controller | case | {header} | meets the targets |",
        "|" + "---|" * (len(COLUMNS) + 3),
    ]
    for row in rows:
        cells = []
        for key, fmt in COLUMNS:
            value = row.get(key)
            cells.append("" if value is None else fmt.format(value))
        mark = "yes" if row["meets"] else f"no ({row.get('status')})" if row.get("status") != "ok" else "no"
        lines.append(f"| {row['controller']} | {row['case_name']} | {' | '.join(cells)} | {mark} |")
    (out / "bench_brachiation_travel.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
