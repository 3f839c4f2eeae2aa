"""Benchmark of the sweep machinery: the 40-run cable sweep (``--vary plant.mass=8:12:5 --seeds
8``) on the local pool of 2 workers (parallel efficiency against the serial sum of the runs'
own wall times), the same sweep on a Ray head started here on 127.0.0.1 (the deterministic
columns compared with the local table), and a resumed sweep (runs re-run: 0).
Writes ``OUT/bench_sweep.json`` and ``OUT/bench_sweep.md``.

    python scripts/bench_sweep.py [--out runs/bench] [--workers 2]
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import secrets
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_report import write_table

from cablesim.sweeps.runner import WALL_CLOCK_METRICS

SWEEP = ["sweep", "cable-seed", "--vary", "plant.mass=8:12:5", "--seeds", "8"]


def cablesim(*args, env=None) -> float:
    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "cablesim.cli", *args], capture_output=True, text=True, env=env
    )
    if proc.returncode != 0:
        raise SystemExit(f"cablesim {' '.join(args)} failed:\n{proc.stderr[-3000:]}")
    return time.perf_counter() - start


def table(folder: Path) -> dict[str, dict]:
    with open(folder / "results.csv") as handle:
        return {row["run_id"]: row for row in csv.DictReader(handle)}


def differing(a: dict, b: dict) -> list[str]:
    if a.keys() != b.keys():
        return ["the run ids"]
    return sorted(
        {
            k
            for rid, row in a.items()
            for k, v in row.items()
            if k not in WALL_CLOCK_METRICS and b[rid].get(k) != v
        }
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/bench")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="sweep-"))
    result: dict = {"machine": f"{os.cpu_count()} cores", "workers": args.workers}
    try:
        local = work / "local"
        cablesim(*SWEEP, "--workers", str(args.workers), "--out", str(local))
        summary = json.loads((local / "sweep.json").read_text())
        result["local"] = {
            k: summary[k] for k in ("runs", "failed", "wall_s", "run_wall_sum_s", "parallel_efficiency")
        }
        cablesim(*SWEEP, "--workers", str(args.workers), "--out", str(local))  # again: a resume
        result["resumed_ran_now"] = json.loads((local / "sweep.json").read_text())["ran_now"]
        result["ray"] = run_ray(work, args.workers, local)
        serial = work / "serial"
        cablesim(*SWEEP, "--workers", "1", "--out", str(serial))
        result["serial_wall_s"] = json.loads((serial / "sweep.json").read_text())["wall_s"]
    finally:
        shutil.rmtree(work, ignore_errors=True)
    (out / "bench_sweep.json").write_text(json.dumps(result, indent=2))
    md = markdown(result)
    write_table("bench_sweep", md.splitlines(), out, ("ray",))
    print(md)


def run_ray(work: Path, workers: int, local: Path) -> dict:
    try:
        import ray  # noqa: F401
    except ImportError:
        return {"skipped": "Ray is not installed (pip install 'cablesim[ray]')"}
    ray_cli = shutil.which("ray", path=str(Path(sys.executable).parent)) or shutil.which("ray")
    token = work / "token"
    token.write_text(secrets.token_hex(32))
    env = dict(os.environ, RAY_AUTH_TOKEN_PATH=str(token), RAY_USAGE_STATS_ENABLED="0")
    port = "6391"
    start = [ray_cli, "start", "--head", "--node-ip-address=127.0.0.1", f"--port={port}",
             f"--num-cpus={workers}", "--include-dashboard=false", "--disable-usage-stats",
             f"--temp-dir={work / 'r'}"]  # fmt: skip
    subprocess.run(start, check=True, capture_output=True, env=env)
    try:
        folder = work / "ray"
        cablesim(*SWEEP, "--workers", str(workers), "--backend", "ray", "--address", f"127.0.0.1:{port}",
                 "--out", str(folder), env=env)  # fmt: skip
        summary = json.loads((folder / "sweep.json").read_text())
    finally:
        subprocess.run([ray_cli, "stop", "--force"], capture_output=True, env=env)
    diff = differing(table(local), table(folder))
    return {
        "runs": summary["runs"],
        "wall_s": summary["wall_s"],
        "run_wall_sum_s": summary["run_wall_sum_s"],
        "parallel_efficiency": summary["parallel_efficiency"],
        "deterministic_columns_equal": not diff,
        "differing_columns": diff,
    }


def markdown(r: dict) -> str:
    lo, ray = r["local"], r["ray"]
    lines = [
        f"`cablesim sweep cable-seed --vary plant.mass=8:12:5 --seeds 8`, {r['workers']} workers.",
        "",
        "| backend | runs | wall (s) | the runs' own wall, summed (s) | parallel efficiency |",
        "|---|---|---|---|---|",
        f"| local pool | {lo['runs']} | {lo['wall_s']:.1f} | {lo['run_wall_sum_s']:.1f} "
        f"| {lo['parallel_efficiency'] * 100:.0f} % |",
    ]
    if "skipped" in ray:
        lines.append(f"| Ray | {ray['skipped']} | | | |")
    else:
        lines.append(
            f"| Ray (head on 127.0.0.1) | {ray['runs']} | {ray['wall_s']:.1f} | {ray['run_wall_sum_s']:.1f} "
            f"| {ray['parallel_efficiency'] * 100:.0f} % |"
        )
        equal = ray["deterministic_columns_equal"]
        lines += ["", f"Ray table equals the local one in every deterministic column: {equal}."]
    lines += [
        "",
        f"The same sweep on 1 worker: {r['serial_wall_s']:.1f} s, so against a serial sweep the pool's "
        f"efficiency is {r['serial_wall_s'] / (r['workers'] * lo['wall_s']) * 100:.0f} %.",
        "",
        f"Resumed sweep: {r['resumed_ran_now']} runs re-run.",
    ]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
