"""Benchmark of the brachiation nmpc: per-tick time (median, p99) of each NLP solver on the
paper preset as written (``brachiation-sim1`` on the default robot, Euler, T = 0.1 s) and on
the default swing preset (``brachiation-traverse``; the generated sqpmethod on the paper
preset only), the closed loop's real-time factor and grasps, the first control against
IPOPT's, and the same OCP in do-mpc (its default IPOPT setup) on states recorded from the
IPOPT run, as a ratio. Writes
``OUT/bench_brachiation_nmpc.json`` and ``OUT/bench_brachiation_nmpc.md``.

    python scripts/bench_brachiation_nmpc.py [--out runs/bench] [--duration 20]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from bench_report import write_table

from cablesim.api import assignments
from cablesim.loop import simulate
from cablesim.robots.brachiation.dynamics import free_hand_position
from cablesim.robots.brachiation.dynamics_symbolic import NX, step_function
from cablesim.robots.brachiation.settings import PAPER_AS_WRITTEN
from cablesim.runs import prepare
from cablesim.sinks.trace import TraceSink

CASES = {"paper": "brachiation-sim1", "swing": "brachiation-traverse"}
# The paper preset as written (Euler, T = 0.1 s) on the default robot: the problem these figures
# have always measured (the sim scenarios' own defaults are the paper-like robot, T = 0.4 s).
AS_WRITTEN = assignments(PAPER_AS_WRITTEN)
SOLVERS = {  # row label: the controller's settings
    "ipopt": ["controller.solver=ipopt"],
    "fatrop": ["controller.solver=fatrop"],
    "sqpmethod": ["controller.solver=sqpmethod"],
    "sqpmethod, generated C": ["controller.solver=sqpmethod", "controller.codegen=true"],
}


def closed_loop(scenario: str, sets: list[str], duration: float, record_every: int = 0):
    run = prepare(scenario, controller="nmpc", sets=sets, duration=duration)
    ctrl = run.controller
    recorded = []
    if record_every:
        original = ctrl.step
        ticks = [0]

        def recording(obs):
            """Record the state and the stage length the controller itself used."""
            result = original(obs)
            if len(recorded) < 10_000 and ticks[0] % record_every == 0:
                recorded.append(
                    {
                        "x": np.concatenate([obs.theta, obs.theta_dot]),
                        "target": obs.target_relative.copy(),
                        "dt": result.extra["horizon_time_s"] / ctrl.cfg.horizon,
                        "hand": obs.fixed_hand,
                        "u0": float(result.command[0]),
                    }
                )
            ticks[0] += 1
            return result

        ctrl.step = recording
    sink = TraceSink(None, run.info())
    outcome = simulate(
        run.model, run.data, run.robot, ctrl, run.period, run.duration, [sink], run.disturbances
    )
    a, m = sink.arrays, sink.metrics
    return (
        {
            "tick_median_ms": float(np.median(a["controller_wall_time_s"]) * 1e3),
            "tick_p99_ms": float(np.percentile(a["controller_wall_time_s"], 99) * 1e3),
            "iterations_median": float(np.median(a["solver_iterations"])),  # 0: not reported
            "first_control_Nm": float(a["command"][0, 0]),
            "solver_failures": int(m["solver_failures"]),
            "real_time_factor": outcome.real_time_factor,
            "grasps": int(m.get("grasps", 0)),
            "ticks": int(outcome.ticks),
            "completed": outcome.error is None,
        },
        recorded,
        run,
    )


def do_mpc_times(recorded, run):
    """The controller's OCP in do-mpc: the same stage map F (Euler or RK4 with its substeps) as
    a discrete model with the stage length as a time-varying parameter, the same cost and soft
    penalties (do-mpc's lterm acts on x_k, so the penalties on x_1..x_N go into lterm on
    k = 1..N-1 plus the mterm), the torque bound as an input bound."""
    import casadi as ca

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import do_mpc

    ctrl = run.controller
    cfg = ctrl.cfg
    chains = ctrl.model.chains
    if chains[1] != chains[2]:
        raise RuntimeError("the do-mpc comparison assumes the nominal, symmetric chains")
    chain = chains[1]
    model = do_mpc.model.Model("discrete")
    x = model.set_variable("_x", "x", shape=(NX, 1))
    u = model.set_variable("_u", "u")
    dt = model.set_variable("_tvp", "dt")
    target = model.set_variable("_tvp", "target", shape=(2, 1))
    step = step_function(chain, cfg.integrator, cfg.substeps)
    model.set_rhs("x", step(x, u, dt))
    model.setup()
    theta_max = ctrl.model.theta_max - cfg.limit_margin
    hand = free_hand_position(chain, x[:3], ca)
    err = hand - target
    soft = cfg.soft_weight * (ca.sumsqr(ca.fmax(0, ca.fabs(x[:3]) - theta_max)) + ca.fmax(0, hand[1]) ** 2)
    scale = dt if cfg.preset == "swing" else 1.0
    velocity = ca.jtimes(hand, x[:3], x[3:])
    mpc = do_mpc.controller.MPC(model)
    mpc.settings.n_horizon = cfg.horizon
    mpc.settings.t_step = ctrl.period
    mpc.settings.store_full_solution = False
    mpc.settings.supress_ipopt_output()
    lterm = scale * (cfg.q * ca.sumsqr(err) + cfg.r * u**2) + soft
    mterm = (
        (cfg.q + cfg.terminal_weight) * ca.sumsqr(err)
        + soft
        + cfg.terminal_velocity_weight * ca.sumsqr(velocity)
    )
    mpc.set_objective(lterm=lterm, mterm=mterm)
    mpc.bounds["lower", "_u", "u"] = -ctrl.model.torque_max
    mpc.bounds["upper", "_u", "u"] = ctrl.model.torque_max
    template = mpc.get_tvp_template()
    current = {"rec": recorded[0]}

    def tvp_fun(t_now):
        for k in range(cfg.horizon + 1):
            template["_tvp", k, "dt"] = current["rec"]["dt"]
            template["_tvp", k, "target"] = current["rec"]["target"]
        return template

    mpc.set_tvp_fun(tvp_fun)
    mpc.setup()
    mpc.x0 = recorded[0]["x"]
    mpc.set_initial_guess()
    times, diffs = [], []
    for rec in recorded:
        current["rec"] = rec
        t0 = time.perf_counter()
        u0 = float(np.asarray(mpc.make_step(rec["x"])).ravel()[0])
        times.append(time.perf_counter() - t0)
        diffs.append(abs(u0 - rec["u0"]))
    return np.array(times[1:]), float(np.median(diffs))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/bench")
    parser.add_argument("--duration", type=float, default=20.0)
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results = {
        "machine": f"{platform.processor() or platform.machine()}, "
        f"{platform.system()}, Python {platform.python_version()}",
        "duration_s": args.duration,
    }
    for preset, scenario in CASES.items():
        rows = {}
        for solver, sets in SOLVERS.items():
            if preset == "swing" and "controller.codegen=true" in sets:
                continue  # generated C for the paper's small OCP only (30 RK4 stages compile slowly)
            every = (2 if preset == "paper" else 10) if solver == "ipopt" else 0
            start = time.perf_counter()
            case_sets = AS_WRITTEN + sets if preset == "paper" else sets
            stats, recorded, run = closed_loop(scenario, case_sets, args.duration, record_every=every)
            stats["first_control_diff_to_ipopt_rel"] = abs(
                stats["first_control_Nm"] - rows.get("ipopt", stats)["first_control_Nm"]
            ) / max(1.0, abs(stats["first_control_Nm"]))
            print(f"{scenario} / {solver}: {time.perf_counter() - start:.0f} s", file=sys.stderr, flush=True)
            rows[solver] = stats
            if solver == "ipopt":
                ipopt_recorded, ipopt_run = recorded, run
        try:
            start = time.perf_counter()
            times, diff = do_mpc_times(ipopt_recorded, ipopt_run)
            reliable = [
                rows[s]["tick_median_ms"]
                for s in rows
                if rows[s]["solver_failures"] <= 0.01 * rows[s]["ticks"]
            ]
            fastest = min(reliable, default=rows["ipopt"]["tick_median_ms"])
            print(f"{scenario} / do-mpc: {time.perf_counter() - start:.0f} s", file=sys.stderr, flush=True)
            rows["do-mpc"] = {
                "tick_median_ms": float(np.median(times) * 1e3),
                "tick_p99_ms": float(np.percentile(times, 99) * 1e3),
                "states": int(times.size),
                "median_abs_first_control_diff_Nm": diff,
                "ratio_to_ipopt": float(np.median(times) * 1e3 / rows["ipopt"]["tick_median_ms"]),
                "ratio_to_fastest": float(np.median(times) * 1e3 / fastest),
            }
        except ImportError:
            rows["do-mpc"] = None
        results[preset] = {"scenario": scenario, "rows": rows}
    (out / "bench_brachiation_nmpc.json").write_text(json.dumps(results, indent=2))
    lines = [
        f"{args.duration:g} s of each scenario per solver.",
        "",
        "| preset (scenario) | solver | tick median (ms) | tick p99 (ms) | iterations (median) "
        "| failures | real-time factor | grasps | first control vs IPOPT (relative) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for preset, res in results.items():
        if not isinstance(res, dict):
            continue
        for solver, r in res["rows"].items():
            label = f"{preset} ({res['scenario']})"
            if solver == "do-mpc":
                if r:
                    lines.append(
                        f"| {label} | do-mpc (default IPOPT), {r['states']} recorded states "
                        f"| {r['tick_median_ms']:.2f} | {r['tick_p99_ms']:.2f} | | | "
                        f"{r['ratio_to_fastest']:.1f}x the fastest reliable solver's tick, "
                        f"{r['ratio_to_ipopt']:.1f}x IPOPT's | | |"
                    )
                continue
            iterations = "not reported" if "generated" in solver else f"{r['iterations_median']:.0f}"
            lines.append(
                f"| {label} | {solver} | {r['tick_median_ms']:.2f} | {r['tick_p99_ms']:.2f} "
                f"| {iterations} | {r['solver_failures']} "
                f"| {r['real_time_factor']:.2f} | {r['grasps']} "
                f"| {r['first_control_diff_to_ipopt_rel']:.1e} |"
            )
    print(write_table("bench_brachiation_nmpc", lines, out, ("do-mpc",)))


if __name__ == "__main__":
    main()
