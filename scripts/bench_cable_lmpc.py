"""Benchmark of the cable robot's iol-lmpc: per-tick controller time for the box and exact
mappings, OSQP's own solve time beside it, the closed loop's real-time factor, and the same QPs
(recorded from the closed loop) solved through cvxpy (parametrized, warm-started OSQP) as a
ratio. Writes ``OUT/bench_cable_lmpc.json`` and ``OUT/bench_cable_lmpc.md``.

    python scripts/bench_cable_lmpc.py [--out runs/bench] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

from cablesim.loop import simulate
from cablesim.scenarios import prepare
from cablesim.sinks.trace import TraceSink
from controllers.constraint_mapping import exact_rows
from controllers.lmpc_qp import NY


def closed_loop(mapping: str, record_every: int = 0):
    run = prepare("cable-seed", sets=[f"controller.mapping={mapping}"])
    ctrl = run.controller
    recorded = []
    if record_every:
        original = ctrl._solve

        def recording(problem, xi0, xi_ref, v_ref, drift, gain):
            if len(recorded) < 10_000 and (len(recorded) == 0 or ctrl._ticks % record_every == 0):
                q = problem["qp"].linear_term(xi0, xi_ref, v_ref, ctrl.v_prev)
                rows, lo, hi = exact_rows(drift, gain, ctrl.u_lo, ctrl.u_hi)
                recorded.append((q, rows, lo, hi))
            ctrl._ticks += 1
            return original(problem, xi0, xi_ref, v_ref, drift, gain)

        ctrl._ticks = 0
        ctrl._solve = recording
    sink = TraceSink(None, run.info())
    outcome = simulate(run.model, run.data, run.robot, ctrl, run.period, run.duration, [sink])
    a = sink.arrays
    return {
        "tick_median_ms": float(np.median(a["solve_time_s"]) * 1e3),
        "tick_p99_ms": float(np.percentile(a["solve_time_s"], 99) * 1e3),
        "osqp_median_ms": float(np.median(a["solver_time_s"]) * 1e3),
        "osqp_p99_ms": float(np.percentile(a["solver_time_s"], 99) * 1e3),
        "real_time_factor": outcome.real_time_factor,
    }, recorded, ctrl


def cvxpy_times(recorded, ctrl):
    """The same exact-mapping QPs through cvxpy: Parameters for q, the W^-1 blocks and bounds."""
    import cvxpy as cp

    n = ctrl.settings.horizon
    h = ctrl.qp.hessian
    chol = np.linalg.cholesky(h + 1e-12 * np.eye(h.shape[0]))
    v = cp.Variable(n * NY)
    q = cp.Parameter(n * NY)
    blocks = [cp.Parameter((NY, NY)) for _ in range(n)]
    lo = cp.Parameter(n * NY)
    hi = cp.Parameter(n * NY)
    cons = []
    for j in range(n):
        g = blocks[j] @ v[j * NY:(j + 1) * NY]
        cons += [g >= lo[j * NY:(j + 1) * NY], g <= hi[j * NY:(j + 1) * NY]]
    prob = cp.Problem(cp.Minimize(0.5 * cp.sum_squares(chol.T @ v) + q @ v), cons)
    times = []
    eps = ctrl.settings.eps
    for qv, rows, l_val, h_val in recorded:
        q.value = qv
        for j in range(n):
            blocks[j].value = rows[j]
        lo.value, hi.value = l_val.ravel(), h_val.ravel()
        t0 = time.perf_counter()
        prob.solve(solver=cp.OSQP, warm_start=True, eps_abs=eps, eps_rel=eps, polish=False)
        times.append(time.perf_counter() - t0)
    return np.array(times[1:])  # the first call compiles the problem


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/bench")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results = {"machine": f"{platform.processor() or platform.machine()}, "
                          f"{platform.system()}, Python {platform.python_version()}"}
    for mapping in ("exact", "box"):
        runs = [closed_loop(mapping)[0] for _ in range(args.repeats)]
        results[mapping] = {k: float(np.median([r[k] for r in runs])) for k in runs[0]}
    stats, recorded, ctrl = closed_loop("exact", record_every=5)
    try:
        cv = cvxpy_times(recorded, ctrl)
        results["cvxpy_exact"] = {"median_ms": float(np.median(cv) * 1e3),
                                  "p99_ms": float(np.percentile(cv, 99) * 1e3),
                                  "qps": int(cv.size),
                                  "ratio_to_iol_lmpc_tick": float(np.median(cv) * 1e3
                                                                  / results["exact"]["tick_median_ms"])}
    except ImportError:
        results["cvxpy_exact"] = None
    for mapping in ("exact", "box"):
        r = results[mapping]
        r["overhead_over_osqp"] = r["tick_median_ms"] / r["osqp_median_ms"] - 1.0
    (out / "bench_cable_lmpc.json").write_text(json.dumps(results, indent=2))
    lines = [
        f"Machine: {results['machine']}. cable-seed, T = 10 ms, N = 25, median of {args.repeats} runs.",
        "",
        "| | tick median (ms) | tick p99 (ms) | OSQP solve median (ms) | overhead over OSQP "
        "| real-time factor |",
        "|---|---|---|---|---|---|",
    ]
    for mapping in ("exact", "box"):
        r = results[mapping]
        lines.append(f"| iol-lmpc, mapping={mapping} | {r['tick_median_ms']:.3f} | {r['tick_p99_ms']:.3f} "
                     f"| {r['osqp_median_ms']:.3f} | {100 * r['overhead_over_osqp']:.0f} % "
                     f"| {r['real_time_factor']:.1f} |")
    cv = results["cvxpy_exact"]
    if cv:
        lines.append(f"| cvxpy (parametrized, warm-started OSQP), same recorded exact QPs ({cv['qps']}) "
                     f"| {cv['median_ms']:.3f} | {cv['p99_ms']:.3f} | | "
                     f"{cv['ratio_to_iol_lmpc_tick']:.1f}x the iol-lmpc tick | |")
    (out / "bench_cable_lmpc.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
