"""Benchmark of the brachiation robot's travelling controller (``swing-rti``, the default of
``brachiation-traverse``): the nominal 60 s run and each off-nominal case of the plant (the
controller's model stays nominal), with today's swing NMPC (IPOPT) on the nominal run beside it;
then the new controller's own tracking problem, recorded every ``--every`` ticks of a nominal
run (``replan=off``), solved to convergence by IPOPT (with nmpc's options) and by do-mpc (its
default IPOPT setup), against the RTI's tick. Writes ``OUT/bench_brachiation_travel.json`` and
``.md``.

    python scripts/bench_brachiation_travel.py [--out runs/bench] [--duration 60] [--skip-nmpc]
        [--skip-peers] [--every 10]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
import warnings
from pathlib import Path

from bench_report import write_table

from cablesim.blas_threads import prefer_one_blas_thread

prefer_one_blas_thread()  # as `cablesim run` does, before numpy loads

import numpy as np  # noqa: E402

from cablesim.loop import simulate  # noqa: E402
from cablesim.robots.brachiation.dynamics import free_hand_position  # noqa: E402
from cablesim.robots.brachiation.dynamics_symbolic import NX, step_function  # noqa: E402
from cablesim.runs import prepare  # noqa: E402
from cablesim.sinks.trace import TraceSink  # noqa: E402
from cablesim.sweeps.runner import RunRequest, execute  # noqa: E402
from controllers.brachiation.nmpc_ocp import solver_options  # noqa: E402
from controllers.brachiation.rti_tracker import tracking_nlp  # noqa: E402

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


def record_tracking_problems(duration: float, every: int):
    """The RTI's problem (measurement, references, goal, guess) at every ``every``-th tick of a
    nominal swing-rti run, with the step's wall time and torque; and the run's tick median."""
    run = prepare(
        "brachiation-traverse", controller="swing-rti", sets=["controller.replan=off"], duration=duration
    )
    ctrl = run.controller
    recorded, ticks = [], [0]
    for tracker in ctrl.trackers.values():

        def recording(
            x_meas, x_ref, u_ref, dt, goal, goal_stage, tracked, tracker=tracker, step=tracker.step
        ):
            guess = (tracker.x_bar.copy(), tracker.u_bar.copy())
            start = time.perf_counter()
            result = step(x_meas, x_ref, u_ref, dt, goal, goal_stage, tracked)
            wall = time.perf_counter() - start
            if ticks[0] % every == 0:
                problem = (x_meas, x_ref, u_ref, dt, goal, goal_stage, tracked)
                recorded.append({"problem": [np.copy(v) for v in problem], "guess": guess})
                recorded[-1].update(step_s=wall, u0=result[0])
            ticks[0] += 1
            return result

        tracker.step = recording
    sink = TraceSink(None, run.info())
    simulate(run.model, run.data, run.robot, ctrl, run.period, run.duration, [sink], run.disturbances)
    return recorded, float(np.median(sink.arrays["controller_wall_time_s"])), ctrl


def ipopt_on_tracking(recorded, ctrl):
    """Today's NMPC solver (IPOPT with nmpc's options) on the same tracking OCP, warm-started
    from the RTI's own guess: wall times and first torques."""
    import casadi as ca

    cfg, chain = ctrl.settings, ctrl.model.chains[1]
    ocp = tracking_nlp(chain, cfg.horizon, cfg.substeps, ctrl.model.torque_max, ctrl.trackers[1].weights)
    solver = ca.nlpsol("tracking", "ipopt", ocp.nlp, solver_options("ipopt", 100, 1e-8, None))
    lbx, ubx = ocp.bounds()
    times, torques, failures = [], [], 0
    for rec in recorded:
        x_meas, x_ref, u_ref, dt, goal, goal_stage, tracked = rec["problem"]
        p = ocp.params(float(dt), x_meas, x_ref, u_ref, goal, int(goal_stage), tracked)
        start = time.perf_counter()
        sol = solver(x0=ocp.guess(*rec["guess"]), p=p, lbx=lbx, ubx=ubx, lbg=0, ubg=0)
        times.append(time.perf_counter() - start)
        failures += not solver.stats()["success"]
        torques.append(ocp.first_input(sol["x"]))
    return np.array(times), np.array(torques), failures


def do_mpc_on_tracking(recorded, ctrl):
    """The same tracking OCP in do-mpc: a discrete model with the RTI's stage map (RK4), the
    references, goal and stage weights as time-varying parameters (do-mpc's lterm acts on
    x_k, u_k for k = 0..N-1, its mterm on x_N: the state terms of x_1..x_N go into lterm on
    k = 1..N-1 plus the mterm, with the weights 0 at k = 0), the torque bound as an input bound;
    each solve warm-started from the RTI's guess, as IPOPT's."""
    import casadi as ca

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import do_mpc

    cfg, weights = ctrl.settings, ctrl.trackers[1].weights
    chains = ctrl.model.chains
    if chains[1] != chains[2]:
        raise RuntimeError("the do-mpc comparison assumes the nominal, symmetric chains")
    n = cfg.horizon
    model = do_mpc.model.Model("discrete")
    x = model.set_variable("_x", "x", shape=(NX, 1))
    u = model.set_variable("_u", "u")
    x_ref = model.set_variable("_tvp", "x_ref", shape=(NX, 1))
    u_ref = model.set_variable("_tvp", "u_ref")
    goal = model.set_variable("_tvp", "goal", shape=(2, 1))
    tracked = model.set_variable("_tvp", "tracked")
    at_goal = model.set_variable("_tvp", "at_goal")
    model.set_rhs("x", step_function(chains[1], "rk4", cfg.substeps)(x, u, ctrl.period))
    model.setup()
    q = ca.DM([weights.q_angle] * 3 + [weights.q_rate] * 3)
    hand = free_hand_position(chains[1], x[:3], ca)
    e = x - x_ref
    state_cost = tracked * ca.dot(q * e, e) + weights.w_line * ca.fmax(0, hand[1]) ** 2
    state_cost += at_goal * weights.q_hand * ca.sumsqr(hand - goal)
    mpc = do_mpc.controller.MPC(model)
    mpc.settings.n_horizon = n
    mpc.settings.t_step = ctrl.period
    mpc.settings.store_full_solution = False
    mpc.settings.supress_ipopt_output()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # do-mpc's note that no rterm is set
        mpc.set_objective(lterm=state_cost + weights.r * (u - u_ref) ** 2, mterm=state_cost)
    mpc.bounds["lower", "_u", "u"] = -ctrl.model.torque_max
    mpc.bounds["upper", "_u", "u"] = ctrl.model.torque_max
    template = mpc.get_tvp_template()
    current = {"problem": recorded[0]["problem"]}

    def tvp_fun(t_now):
        _, refs, inputs, _, target, goal_stage, weight = current["problem"]
        for k in range(n + 1):
            template["_tvp", k, "x_ref"] = refs[k]
            template["_tvp", k, "u_ref"] = inputs[min(k, n - 1)]
            template["_tvp", k, "goal"] = target
            template["_tvp", k, "tracked"] = weight[k - 1] if k else 0.0
            template["_tvp", k, "at_goal"] = float(k == goal_stage)
        return template

    mpc.set_tvp_fun(tvp_fun)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mpc.setup()
    mpc.x0 = recorded[0]["problem"][0]
    mpc.set_initial_guess()
    times, torques = [], []
    guess = mpc.opt_x_num
    for rec in recorded:
        current["problem"] = rec["problem"]
        x_guess, u_guess = rec["guess"]  # the RTI's own warm start, as IPOPT's above
        x_guess = np.vstack([rec["problem"][0], x_guess[1:]])
        for k in range(n + 1):
            guess["_x", k, 0, -1] = x_guess[k]
        for k in range(n):
            guess["_u", k, 0] = u_guess[k]
        start = time.perf_counter()
        torques.append(float(np.asarray(mpc.make_step(rec["problem"][0])).ravel()[0]))
        times.append(time.perf_counter() - start)
    return np.array(times), np.array(torques)


def tracking_peers(duration: float, every: int) -> dict:
    recorded, tick_median_s, ctrl = record_tracking_problems(duration, every)
    ipopt_s, ipopt_u, failures = ipopt_on_tracking(recorded, ctrl)
    do_mpc_s, do_mpc_u = do_mpc_on_tracking(recorded, ctrl)
    rti_s = np.array([r["step_s"] for r in recorded])
    rti_u = np.array([r["u0"] for r in recorded])
    ms = lambda t: {"median_ms": float(np.median(t) * 1e3), "p99_ms": float(np.percentile(t, 99) * 1e3)}  # noqa: E731
    return {
        "problems": len(recorded),
        "recorded_every_ticks": every,
        "rti_tick_median_ms": tick_median_s * 1e3,
        "rti_step": ms(rti_s),
        "ipopt": {**ms(ipopt_s), "failures": failures},
        "do_mpc": {
            **ms(do_mpc_s),
            "first_torque_vs_ipopt_median_Nm": float(np.median(abs(do_mpc_u - ipopt_u))),
        },
        "rti_first_torque_vs_converged_median_Nm": float(np.median(abs(rti_u - ipopt_u))),
        "do_mpc_over_rti_tick": float(np.median(do_mpc_s) / tick_median_s),
        "ipopt_over_rti_tick": float(np.median(ipopt_s) / tick_median_s),
    }


def peers_lines(peers: dict) -> list[str]:
    return [
        "",
        f"The tracking problem of swing-rti, {peers['problems']} problems recorded every "
        f"{peers['recorded_every_ticks']} ticks of a nominal run:",
        "",
        "| solver | per tick, median (ms) | p99 (ms) | first torque |",
        "|---|---|---|---|",
        f"| swing-rti (one RTI step; whole tick {peers['rti_tick_median_ms']:.3f} ms) "
        f"| {peers['rti_step']['median_ms']:.3f} | {peers['rti_step']['p99_ms']:.3f} "
        f"| {peers['rti_first_torque_vs_converged_median_Nm']:.2e} N m from converged (median) |",
        f"| IPOPT, nmpc's options, converged ({peers['ipopt']['failures']} failed) "
        f"| {peers['ipopt']['median_ms']:.2f} | {peers['ipopt']['p99_ms']:.2f} "
        f"| {peers['ipopt_over_rti_tick']:.1f}x the swing-rti tick |",
        f"| do-mpc (default IPOPT setup) | {peers['do_mpc']['median_ms']:.2f} "
        f"| {peers['do_mpc']['p99_ms']:.2f} "
        f"| {peers['do_mpc_over_rti_tick']:.1f}x the swing-rti tick; "
        f"{peers['do_mpc']['first_torque_vs_ipopt_median_Nm']:.1e} N m from IPOPT (median) |",
    ]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/bench")
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--skip-nmpc", action="store_true", help="leave out the nmpc row (it runs ~100 s)")
    parser.add_argument(
        "--skip-peers", action="store_true", help="leave out IPOPT and do-mpc on the tracking problem"
    )
    parser.add_argument(
        "--every", type=int, default=10, help="record the tracking problem every this many ticks"
    )
    parser.add_argument(
        "--peers-duration", type=float, default=20.0, help="length of the run the problems come from"
    )
    args = parser.parse_args()
    if args.every < 1 or args.duration <= 0 or args.peers_duration <= 0:
        parser.error("--every must be >= 1 and the durations > 0")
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
    peers = None
    if not args.skip_peers:
        start = time.perf_counter()
        peers = tracking_peers(args.peers_duration, args.every)
        print(f"tracking problem, IPOPT and do-mpc: {time.perf_counter() - start:.0f} s", file=sys.stderr)
    machine = f"{platform.processor() or platform.machine()}, {platform.system()}"
    machine += f", Python {platform.python_version()}"
    (out / "bench_brachiation_travel.json").write_text(
        json.dumps({"machine": machine, "rows": rows, "tracking_problem": peers}, indent=2)
    )
    header = " | ".join(key for key, _ in COLUMNS)
    lines = [
        f"brachiation-traverse, {args.duration:g} s each.",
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
    if peers is not None:
        lines += peers_lines(peers)
    print(write_table("bench_brachiation_travel", lines, out, ("do-mpc",)))


if __name__ == "__main__":
    main()
