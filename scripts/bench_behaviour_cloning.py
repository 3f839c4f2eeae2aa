"""Behaviour cloning against the MPC experts on both robots (``cablesim.envs.cloning``): the
expert's rollouts under randomization are cloned by scikit-learn's MLP and the clone, the
expert and a uniform random policy are run on 20 seeds that neither the fitting nor any test
uses. Targets: on the cable robot, the clone's settled RMS within 10x the expert's and 0
tension requests outside the bounds (the environment clips actions to the bounds); on the
brachiator, at least 5 grasps in 20 s on each seed. Writes ``OUT/bench_behaviour_cloning.json``,
the table and a figure.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

from bench_report import write_figure, write_table

from cablesim.envs.cloning import clone, evaluate

EVAL_SEEDS = range(6000, 6020)  # unseen: neither the fitting seeds nor any test's
CASES = {
    "cable": {
        "env": "cablesim/CableRobot-v0", "expert": "iol-lmpc", "duration": 5.0, "train_seeds": range(10),
        "randomize": {"plant.sensor_noise": (0.0, 2e-5)}, "noise": 0.02,
        "solver": "lbfgs", "hidden": (64, 64),
        "metrics": ("position_rms_settled_m", "tension_violation_ticks"),
    },
    "brachiation": {
        "env": "cablesim/Brachiation-v0", "expert": "swing-rti", "duration": 20.0, "train_seeds": range(3),
        "randomize": {"plant.sensor_noise": (0.0, 1e-3)}, "noise": 0.0,
        "solver": "adam", "hidden": (256, 256),
        "metrics": ("grasps", "hand_above_line_max_m"),
    },
}  # fmt: skip


def summary(rows: list[dict], metrics: tuple[str, ...]) -> dict:
    out = {"return_median": statistics.median(r["return"] for r in rows)}
    for key in metrics:
        values = [r[key] for r in rows if r.get(key) is not None]
        out[f"{key}_median"] = statistics.median(values) if values else None
        out[f"{key}_worst"] = (min(values) if key == "grasps" else max(values)) if values else None
        out[f"{key}_count"] = len(values)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="cable,brachiation")
    parser.add_argument("--out", default="runs/bench")
    args = parser.parse_args()
    results = {}
    for name in args.robots.split(","):
        case = CASES[name]
        kwargs = {"duration": case["duration"], "randomize": case["randomize"]}
        start = time.perf_counter()
        policy, report = clone(
            case["env"], case["expert"], case["train_seeds"], noise=case["noise"], solver=case["solver"],
            hidden=case["hidden"], **kwargs,
        )  # fmt: skip
        fit_s = time.perf_counter() - start
        runs = {
            "expert": evaluate(case["env"], case["expert"], EVAL_SEEDS, **kwargs),
            "behaviour cloning": evaluate(case["env"], policy, EVAL_SEEDS, **kwargs),
            "random": evaluate(case["env"], None, EVAL_SEEDS, **kwargs),
        }
        results[name] = {
            "samples": report.samples, "collect_and_fit_s": fit_s,
            "summary": {who: summary(rows, case["metrics"]) for who, rows in runs.items()},
            "runs": {who: [{k: r.get(k) for k in ("seed", "return", "steps", *case["metrics"])} for r in rows]
                     for who, rows in runs.items()},
        }  # fmt: skip
        print(name, json.dumps(results[name]["summary"], indent=1), file=sys.stderr)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_behaviour_cloning.json").write_text(json.dumps(results, indent=2, default=str))
    lines = [
        f"Evaluated on seeds {EVAL_SEEDS.start}-{EVAL_SEEDS.stop - 1}; medians (and the worst seed) "
        "over them.",
        "",
    ]
    if "cable" in results:
        c = results["cable"]["summary"]
        e_rms = c["expert"]["position_rms_settled_m_median"]
        lines += [
            f"Cable robot, `cable-seed` 5 s, sensor noise drawn in [0, 0.02] mm; clone: 64 x 64 tanh MLP, "
            f"L-BFGS, {results['cable']['samples'][0]} samples from 10 expert episodes with DART noise 0.02.",
            "",
            "| policy | return | settled RMS (mm) | worst seed (mm) | x expert | "
            "tension requests outside | target |",
            "|---|---|---|---|---|---|---|",
        ]
        for who, s in c.items():
            rms, worst = s["position_rms_settled_m_median"], s["position_rms_settled_m_worst"]
            settled = (
                "left the box" if rms is None or s["position_rms_settled_m_count"] < len(EVAL_SEEDS) else ""
            )
            lines.append(
                f"| {who} | {s['return_median']:.0f} | "
                f"{settled or f'{rms * 1e3:.3f}'} | {'' if settled else f'{worst * 1e3:.3f}'} | "
                f"{'' if settled else f'{worst / e_rms:.1f}'} | {s['tension_violation_ticks_worst']} | "
                f"{'<= 10x, 0' if who == 'behaviour cloning' else ''} |"
            )
        lines.append("")
    if "brachiation" in results:
        b = results["brachiation"]["summary"]
        lines += [
            "Brachiator, `brachiation-traverse` 20 s, sensor noise drawn in [0, 1] mm; clone: "
            f"256 x 256 ReLU MLP, Adam, {results['brachiation']['samples'][0]} samples from 3 expert "
            "episodes.",
            "",
            "| policy | return | grasps in 20 s | fewest grasps | hand above the line, max (m) | target |",
            "|---|---|---|---|---|---|",
        ]
        for who, s in b.items():
            lines.append(
                f"| {who} | {s['return_median']:.1f} | {s['grasps_median']} | {s['grasps_worst']} | "
                f"{s['hand_above_line_max_m_median']:.3f} | "
                f"{'>= 5 on every seed' if who == 'behaviour cloning' else ''} |"
            )
    print(write_table("bench_behaviour_cloning", lines, out, ("scikit-learn", "gymnasium")))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(
        1, len(results), figsize=(4.2 * len(results), 3.4), layout="constrained", squeeze=False
    )
    for ax, (name, result) in zip(axes[0], results.items(), strict=True):
        key = CASES[name]["metrics"][0]
        for i, rows in enumerate(result["runs"].values()):
            values = [r[key] * (1e3 if key.endswith("_m") else 1) for r in rows if r.get(key) is not None]
            ax.scatter([i] * len(values), values, s=12, alpha=0.7)
        ax.set_xticks(range(3), list(result["runs"]), fontsize=8)
        ax.set_ylabel("settled RMS (mm, log)" if key.endswith("_m") else "grasps in 20 s")
        if key.endswith("_m"):
            ax.set_yscale("log")
        ax.set_title(f"{name}: seeds {EVAL_SEEDS.start}-{EVAL_SEEDS.stop - 1}", fontsize=9)
    write_figure("bench_behaviour_cloning", fig, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
