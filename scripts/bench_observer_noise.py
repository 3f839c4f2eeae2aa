"""Benchmark of ``iol-lmpc`` run from noisy cable lengths: the settled position RMS at each
length noise, against the target 0.05 mm + 0.8 sigma, with the observer designed from the
stated noise (controllers/common/disturbance_observer.py) and the sensing filter's measurement
noise the length noise through the FK (cablesim/robots/cable/sensing.py). ``cable-seed``,
``task.sensing=lengths``, ``task.fk=network+newton``, 5 s, seeds 0-2.
Writes ``OUT/bench_observer_noise.{json,md,png}``.

    python scripts/bench_observer_noise.py [--out runs/bench] [--fk network+newton]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from bench_report import write_figure, write_table

import cablesim

LEVELS_M = (0.0, 5e-5, 1e-4, 2e-4, 3e-4, 5e-4)
SEEDS = (0, 1, 2)


def target_m(sigma: float) -> float:
    return 5e-5 + 0.8 * sigma


def measure(fk: str) -> list[dict]:
    rows = []
    for level in LEVELS_M:
        settled, pushes = [], []
        for seed in SEEDS:
            sets = {"task.sensing": "lengths", "task.fk": fk, "plant.length_noise": level}
            m = cablesim.run("cable-seed", settings=sets, seed=seed).metrics
            settled.append(m["position_rms_settled_m"])
            pushes.append(m["tension_violation_ticks"])
            print(f"  length noise {level * 1e3:g} mm, seed {seed}: {settled[-1] * 1e3:.4f} mm", flush=True)
        rows.append(
            {
                "length_noise_m": level,
                "settled_rms_m": settled,
                "worst_m": max(settled),
                "target_m": target_m(level),
                "met": max(settled) <= target_m(level),
                "tension_violation_ticks": int(sum(pushes)),
            }
        )
    return rows


def markdown(rows: list[dict], fk: str) -> list[str]:
    lines = [
        f"`cable-seed` with `iol-lmpc` from measured lengths (`task.fk={fk}`), 5 s, seeds "
        f"{', '.join(map(str, SEEDS))}: settled position RMS per seed and the target 0.05 mm + 0.8 σ.",
        "",
        "| length noise σ | settled RMS per seed (mm) | worst (mm) | target (mm) | met "
        "| tension requests out of bounds |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        per_seed = ", ".join(f"{x * 1e3:.4f}" for x in r["settled_rms_m"])
        lines.append(
            f"| {r['length_noise_m'] * 1e3:g} mm | {per_seed} | {r['worst_m'] * 1e3:.4f} | "
            f"{r['target_m'] * 1e3:.3f} | {'yes' if r['met'] else 'no'} | {r['tension_violation_ticks']} |"
        )
    return lines


def figure(rows: list[dict]):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sigma = np.array([r["length_noise_m"] for r in rows]) * 1e3
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    for i, seed in enumerate(SEEDS):
        ax.plot(sigma, [r["settled_rms_m"][i] * 1e3 for r in rows], "o-", label=f"seed {seed}", alpha=0.8)
    ax.plot(sigma, [r["target_m"] * 1e3 for r in rows], "k--", label="target 0.05 mm + 0.8 σ")
    ax.set_xlabel("length noise σ (mm)")
    ax.set_ylabel("settled position RMS (mm)")
    ax.set_title("iol-lmpc from measured cable lengths")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return fig


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/bench")
    parser.add_argument("--fk", default="network+newton", choices=("newton", "network+newton"))
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = measure(args.fk)
    (out / "bench_observer_noise.json").write_text(json.dumps({"fk": args.fk, "rows": rows}, indent=2))
    print(write_table("bench_observer_noise", markdown(rows, args.fk), out))
    write_figure("bench_observer_noise", figure(rows), out)


if __name__ == "__main__":
    main()
