"""Paper 001's section V claims measured on ``brachiation-sim1`` and ``brachiation-sim2`` (their
defaults: the paper's NMPC on the paper-like robot, 60 s), and the runs drawn as the paper's
figures.

    python scripts/paper_claims.py --out OUT

Writes ``OUT/paper_claims.json``, the table ``paper_claims.md`` (docs/benchmarks; a test checks
its verdicts against a fresh run) and the figures ``docs/images/paper001_sim{1,2}_fig*.png``."""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

import mujoco

import cablesim
from cablesim.robots.brachiation import BrachiationRobot
from cablesim.robots.brachiation.dynamics import chain_from_model
from cablesim.robots.brachiation.paper_claims import claims
from cablesim.robots.brachiation.settings import BrachiationTask

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_report import write_table  # noqa: E402

IMAGES = Path(__file__).resolve().parents[1] / "docs" / "images"


def measure(scenario: str, out: Path) -> tuple[dict, dict]:
    run = cablesim.run(scenario, out=out / scenario)
    model = mujoco.MjModel.from_xml_path(
        str(BrachiationRobot.model_path(BrachiationTask(robot_model="paper")))
    )
    return claims(run.trace, chain_from_model(model, 1)), run.metrics


def verdict(ok: bool) -> str:
    return "holds" if ok else "does not hold"


def table_lines(c1: dict, m1: dict, c2: dict, m2: dict) -> list[str]:
    crossings = c2["4_crossings_behind"]
    best = min(crossings, key=lambda c: c["cost_excess"]) if crossings else None
    crossing = (
        f"{len(crossings)} crossing(s) behind; the best at t = {best['t']:.2f} s, x = {best['x']:.2f} m: "
        f"cost {best['cost_excess']:+.0%} against its local minimum, "
        f"{'a' if best['switch_within_1s'] else 'no'} switch within 1 s"
        if best
        else "the free hand never crosses the line behind the fixed hand"
    )
    energies = ", ".join(f"{e:.0f}" for e in c2["3_energies_J"])
    rows = [
        ("1a", "grasp when the free hand reaches y = 0", "Sec. V, Fig. 3", "sim 1",
         f"largest gap at a grasp {c1['1_gap_max_m'] * 100:.1f} cm over {c1['switches']} grasps "
         "(catch tolerance 2 cm)", c1["1_grasp_on_line"]),
        ("1b", "rates of joints 1 and 2 zero at a switch", "Fig. 5", "sim 1",
         f"largest after the impact {c1['1_rates_12_after_max']:.1g} rad/s", c1["1_rates_12_zero"]),
        ("1c", "joint 3 keeps its rate at a switch", "Fig. 5", "sim 1",
         f"median change across the impact {c1['1_rate_3_change_median']:.0%} (want <= 10 %)",
         c1["1_rate_3_kept"]),
        ("2", "switches at minima of the objective", "Fig. 7", "sim 1",
         f"{c1['2_switch_at_minimum_fraction']:.0%} of switches within 5 % of the cost's minimum over "
         f"the surrounding second; median excess {c1['2_cost_excess_median']:.0%}", c1["2_holds"]),
        ("3", "swings to gain energy before reaching the line", "Fig. 8", "sim 2",
         f"{c2['3_reversals']} reversals (>= 0.3 m) before the first grasp; energy at them {energies} J",
         c2["3_holds"]),
        ("4", "cost minimum where the hand crosses the line behind, no switch there", "Fig. 9", "sim 2",
         crossing, c2["4_holds"]),
        ("aim", ">= 5 forward grasps in 60 s, hand <= 5 cm above the line", "Abstract", "sim 1",
         f"{m1['grasps']} grasps, hand up to {m1['hand_above_line_max_m'] * 100:.1f} cm above",
         m1["grasps"] >= 5 and m1["hand_above_line_max_m"] <= 0.05),
        ("aim", ">= 5 forward grasps in 60 s, hand <= 5 cm above the line", "Abstract", "sim 2",
         f"{m2['grasps']} grasps, hand up to {m2['hand_above_line_max_m'] * 100:.1f} cm above",
         m2["grasps"] >= 5 and m2["hand_above_line_max_m"] <= 0.05),
    ]  # fmt: skip
    lines = [
        "Paper 001's section V claims on the scenarios' defaults (the paper's NMPC, T = 0.4 s, RK4 "
        "prediction, cold starts at -u_max, 0, +u_max, on the paper-like robot), 60 s each.",
        "",
        "| claim | what the paper says | where | scenario | our figure | verdict |",
        "|---|---|---|---|---|---|",
    ]
    lines += [f"| {a} | {b} | {c} | {d} | {e} | {verdict(f)} |" for a, b, c, d, e, f in rows]
    return lines


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, type=Path)
    args = parser.parse_args()
    c1, m1 = measure("brachiation-sim1", args.out)
    c2, m2 = measure("brachiation-sim2", args.out)
    (args.out / "paper_claims.json").write_text(json.dumps({"sim1": c1, "sim2": c2}, default=float))
    for sim in ("sim1", "sim2"):
        for path in cablesim.plot(
            args.out / f"brachiation-{sim}", args.out / f"figures-{sim}", figure_set="paper"
        ):
            shutil.copyfile(path, IMAGES / f"paper001_{sim}_{path.name.removeprefix('paper_')}")
    print(write_table("paper_claims", table_lines(c1, m1, c2, m2), args.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
