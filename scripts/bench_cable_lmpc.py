"""Benchmark of the cable robot's iol-lmpc: per-tick controller time for the box and exact
mappings, OSQP's own solve time beside it, the closed loop's real-time factor, and the same QPs
(recorded from the closed loop) solved through cvxpy (parametrized, warm-started OSQP) and
through do-mpc (the same OCP in multiple-shooting form, its default IPOPT setup) as ratios;
then the horizons: the tick of each QP form (``controller.qp_form``) at each N, interleaved, the
ratio tick(200) / tick(25) of the default, and each form's first input against OSQP's (eps =
1e-9) on QPs recorded at that N. Writes ``OUT/bench_cable_lmpc.json`` and the table.

    python scripts/bench_cable_lmpc.py [--out runs/bench] [--repeats 3] [--horizons 10,25,50,100,200]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

from bench_report import write_figure, write_table

from cablesim.blas_threads import prefer_one_blas_thread

prefer_one_blas_thread()  # as `cablesim run` does, before numpy loads

import numpy as np  # noqa: E402

from cablesim.loop import simulate  # noqa: E402
from cablesim.runs import prepare  # noqa: E402
from cablesim.sinks.trace import TraceSink  # noqa: E402
from controllers.cable.lmpc_qp import NY, SlotMatrix  # noqa: E402
from controllers.common.qp import DaqpOptions, OsqpOptions, QpSolver, backend_options  # noqa: E402


class Recording:
    """Wraps a controller (its public step only) and keeps every k-th tick's QP data."""

    def __init__(self, inner, every: int):
        self.inner, self.every, self.recorded, self.ticks = inner, every, [], 0
        self.robot, self.Settings = inner.robot, inner.Settings

    def reset(self, observation):
        self.inner.reset(observation)

    def step(self, observation):
        result = self.inner.step(observation)
        if self.every and self.ticks % self.every == 0:
            self.recorded.append(dict(self.inner.last_qp))
        self.ticks += 1
        return result


def closed_loop(
    mapping: str,
    record_every: int = 0,
    qp_solver: str = "osqp",
    first: bool = True,
    codegen: bool = True,
    extra: tuple[str, ...] = (),
):
    sets = [f"controller.mapping={mapping}", f"controller.qp_solver={qp_solver}", *extra]
    sets += [f"controller.unconstrained_first={str(first).lower()}"]
    sets += [f"controller.codegen={str(codegen).lower()}"]
    run = prepare("cable-seed", sets=sets)
    ctrl = Recording(run.controller, record_every)
    sink = TraceSink(None, run.info())
    outcome = simulate(
        run.model, run.data, run.robot, ctrl, run.period, run.duration, [sink], run.disturbances
    )
    recorded, ctrl = ctrl.recorded, ctrl.inner
    a = sink.arrays
    return (
        {
            "tick_median_ms": float(np.median(a["controller_wall_time_s"]) * 1e3),
            "tick_p99_ms": float(np.percentile(a["controller_wall_time_s"], 99) * 1e3),
            "qp_median_ms": float(np.median(a["solver_own_time_s"]) * 1e3),
            "qp_p99_ms": float(np.percentile(a["solver_own_time_s"], 99) * 1e3),
            "qp_update_median_ms": float(np.median(a["extra_qp_update_time_s"]) * 1e3),
            "real_time_factor": outcome.real_time_factor,
            "position_rms_settled_mm": float(outcome_metric(sink, "position_rms_settled_m") * 1e3),
            "tension_violation_ticks": int(outcome_metric(sink, "tension_violation_ticks")),
        },
        recorded,
        ctrl,
    )


def outcome_metric(sink, key: str) -> float:
    from cablesim.sinks.trace import metrics_from_trace

    return metrics_from_trace(sink.arrays)[key]


FORMS = ("auto", "condensed", "working-set", "stagewise")


def horizon_sweep(horizons: list[int], repeats: int) -> dict:
    """Tick and tracking of every QP form at every horizon (DAQP, exact mapping), the repeats
    interleaved; then each form's first input on QPs recorded at that N against OSQP's."""
    runs: dict = {}
    for _ in range(repeats):
        for n in horizons:
            for form in FORMS:
                extra = (f"controller.horizon={n}", f"controller.qp_form={form}")
                stats = closed_loop("exact", qp_solver="daqp", extra=extra)[0]
                runs.setdefault(f"{n}/{form}", []).append(stats)
    out: dict = {
        "ticks": {k: {m: float(np.median([r[m] for r in v])) for m in v[0]} for k, v in runs.items()}
    }
    out["agreement"] = {}
    for n in horizons:
        _, recorded, ctrl = closed_loop(
            "exact", record_every=5, qp_solver="daqp", extra=(f"controller.horizon={n}",)
        )
        out["agreement"][n] = form_agreement(recorded, ctrl)
    return out


def form_agreement(recorded, ctrl) -> dict:
    """Each form's first input against OSQP's at eps = 1e-9, largest relative difference."""
    from controllers.cable.iol_lmpc import WORKING_SET_ROWS
    from controllers.cable.lmpc_stagewise import StagewiseLmpc
    from controllers.common.qp import KroneckerHessian

    pattern = ctrl.problem["slots"].matrix
    kron = KroneckerHessian(ctrl.qp.hessian1, NY)
    reference = QpSolver(OsqpOptions(eps=1e-9, max_iter=200000), kron, pattern)
    solvers = {
        "condensed": QpSolver(DaqpOptions(), kron, pattern),
        "working-set": QpSolver(DaqpOptions(), kron, pattern, working_set=WORKING_SET_ROWS),
    }
    stagewise = StagewiseLmpc(ctrl.qp, False, eps=1e-6, max_iter=200)  # tighter: HPIPM stalls
    worst = dict.fromkeys([*solvers, "stagewise"], 0.0)
    for rec in recorded:
        q, _, values, lo, hi = recorded_qp(rec, ctrl)
        reference.update(q=q, l=lo, u=hi, a_values=values)
        ref = reference.solve().x[:NY]
        scale = max(1.0, float(np.max(np.abs(ref))))
        for name, solver in solvers.items():
            solver.update(q=q, l=lo, u=hi, a_values=values)
            worst[name] = max(worst[name], float(np.max(np.abs(solver.solve().x[:NY] - ref))) / scale)
        stagewise.update(
            rec["xi0"], rec["xi_ref"], rec["v_ref"], rec["v_prev"], rec["rows"], rec["lo"], rec["hi"]
        )
        worst["stagewise"] = max(
            worst["stagewise"], float(np.max(np.abs(stagewise.solve().x[:NY] - ref))) / scale
        )
    return {"qps": len(recorded), "max_rel_first_input_diff_to_osqp": worst}


def horizon_figure(sweep: dict, horizons: list[int], repeats: int):
    """The horizon table's ticks as a plot: median and p99 against N, one line per QP form."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ticks = sweep["ticks"]
    figure, ax = plt.subplots(figsize=(7.5, 4.2))
    for k, form in enumerate(FORMS):
        colour = f"C{k}"
        median = [ticks[f"{n}/{form}"]["tick_median_ms"] for n in horizons]
        p99 = [ticks[f"{n}/{form}"]["tick_p99_ms"] for n in horizons]
        ax.plot(horizons, median, "o-", color=colour, label=f"qp_form={form}: median")
        ax.plot(horizons, p99, "s--", color=colour, alpha=0.6, label=f"qp_form={form}: p99")
    ax.axhline(10.0, color="k", lw=0.8, ls=":", label="the period (10 ms)")
    ax.set(xscale="log", yscale="log", xlabel="horizon N", ylabel="controller tick (ms)")
    ax.set_xticks(horizons, [str(n) for n in horizons])
    ax.set_title(f"iol-lmpc on cable-seed, DAQP, exact mapping (median of {repeats} runs)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    figure.tight_layout()
    return figure


def horizon_lines(sweep: dict, horizons: list[int], repeats: int) -> list[str]:
    ticks, agree = sweep["ticks"], sweep["agreement"]
    lines = [
        "",
        f"Horizons: cable-seed, DAQP, exact mapping, median of {repeats} interleaved runs per cell "
        "(tick median / p99, ms; settled RMS, mm; tension violations).",
        "",
        "| N | " + " | ".join(f"`qp_form={f}`" for f in FORMS) + " | auto's first input vs OSQP (rel.) |",
        "|---|" + "---|" * (len(FORMS) + 1),
    ]
    for n in horizons:
        cells = []
        for form in FORMS:
            r = ticks[f"{n}/{form}"]
            cells.append(
                f"{r['tick_median_ms']:.3f} / {r['tick_p99_ms']:.2f}; {r['position_rms_settled_mm']:.3f} mm; "
                f"{r['tension_violation_ticks']:.0f}"
            )
        worst = agree[n]["max_rel_first_input_diff_to_osqp"]
        lines.append(
            f"| {n} | " + " | ".join(cells) + f" | {max(worst['condensed'], worst['working-set']):.1e} |"
        )
    if 25 in horizons and 200 in horizons:
        ratio = ticks["200/auto"]["tick_median_ms"] / ticks["25/auto"]["tick_median_ms"]
        lines += ["", f"Default (`auto`) tick median, N = 200 against N = 25: {ratio:.2f}x."]
    lines += [
        "",
        "First input against OSQP (eps = 1e-9) on QPs recorded every 5 ticks, largest relative difference:",
    ]
    for n in horizons:
        worst = agree[n]["max_rel_first_input_diff_to_osqp"]
        lines.append(
            f"N = {n} ({agree[n]['qps']} QPs): " + ", ".join(f"{k} {v:.1e}" for k, v in worst.items()) + "."
        )
    return lines


def recorded_qp(rec, ctrl):
    """(H, q, A pattern, A values, l, u) of a recorded tick, built as iol-lmpc builds it."""
    q, _ = ctrl.qp.objective_terms(rec["xi0"], rec["xi_ref"], rec["v_ref"], rec["v_prev"])
    slots = ctrl.problem["slots"]
    return q, slots, slots.csc_values(rec["rows"].reshape(-1)), rec["lo"].ravel(), rec["hi"].ravel()


def backend_agreement(recorded, ctrl):
    """Every backend through the seam on the recorded QPs against a tightly solved OSQP."""
    diffs = {}
    reference = QpSolver(
        OsqpOptions(eps=1e-9, max_iter=100000), ctrl.qp.hessian, ctrl.problem["slots"].matrix
    )
    firsts = []
    for rec in recorded:
        q, _, values, lo, hi = recorded_qp(rec, ctrl)
        reference.update(q=q, l=lo, u=hi, a_values=values)
        firsts.append(reference.solve().x[:NY])
    for backend in ("osqp", "daqp"):  # hpipm takes the stage-wise form: form_agreement
        solver = QpSolver(
            backend_options(backend, 1e-9, 100000), ctrl.qp.hessian, ctrl.problem["slots"].matrix
        )
        worst = 0.0
        for rec, ref in zip(recorded, firsts, strict=True):
            q, _, values, lo, hi = recorded_qp(rec, ctrl)
            solver.update(q=q, l=lo, u=hi, a_values=values)
            x = solver.solve().x[:NY]
            worst = max(worst, float(np.max(np.abs(x - ref)) / max(1.0, np.max(np.abs(ref)))))
        diffs[backend] = worst
    return {"qps": len(recorded), "max_rel_first_input_diff": diffs}


def sparse_formulation(recorded, ctrl):
    """The same exact-mapping QPs in the sparse (uncondensed) form, through the seam with OSQP:
    z = [v_0..v_{N-1}, xi_1..xi_N], the dynamics xi_{j+1} = A xi_j + B v_j as equality rows,
    the mapping rows G_j v_j; block-banded Hessian. Its times and iterations beside the condensed
    QP's through the same backend on the same QPs, and the largest first-input difference."""
    import scipy.sparse as sp

    qp, n, nx = ctrl.qp, ctrl.settings.horizon, 2 * NY
    qx = np.zeros((nx, nx))
    qx[:NY, :NY] = ctrl.settings.q * np.eye(NY)
    hv = qp.sbar + qp.diff.T @ qp.rbar @ qp.diff
    hx = np.kron(np.eye(n), qx)
    hx[-nx:, -nx:] += qp.terminal
    hessian = 2.0 * sp.block_diag([hv, hx], format="csc")
    dynamics = sp.hstack([-sp.kron(sp.eye(n), qp.b), sp.eye(nx * n) - sp.kron(sp.eye(n, k=-1), qp.a)]).tocoo()
    j, r, c = np.meshgrid(np.arange(n), np.arange(NY), np.arange(NY), indexing="ij")  # G_j[r, c]
    slots = SlotMatrix(
        np.concatenate([dynamics.row, nx * n + (NY * j + r).ravel()]),
        np.concatenate([dynamics.col, (NY * j + c).ravel()]),
        (nx * n + NY * n, (NY + nx) * n),
    )
    solver = QpSolver(OsqpOptions(eps=ctrl.settings.eps), hessian.toarray(), slots.matrix)
    condensed = QpSolver(OsqpOptions(eps=ctrl.settings.eps), qp.hessian, ctrl.problem["slots"].matrix)
    times, condensed_times, iterations, diffs = [], [], [], []
    for rec in recorded:
        cq, _, cvalues, clo, chi = recorded_qp(rec, ctrl)
        start = time.perf_counter()
        condensed.update(q=cq, l=clo, u=chi, a_values=cvalues)
        condensed.solve()
        condensed_times.append(time.perf_counter() - start)
        ref = rec["xi_ref"].ravel()
        q = np.concatenate([-2.0 * ctrl.settings.s * rec["v_ref"].ravel(), -2.0 * (hx @ ref)])
        q[:NY] -= 2.0 * ctrl.settings.r * rec["v_prev"]
        beq = np.zeros(nx * n)
        beq[:nx] = qp.a @ rec["xi0"]
        values = slots.csc_values(np.concatenate([dynamics.data, rec["rows"].reshape(-1)]))
        lo = np.concatenate([beq, rec["lo"].ravel()])
        hi = np.concatenate([beq, rec["hi"].ravel()])
        start = time.perf_counter()
        solver.update(q=q, l=lo, u=hi, a_values=values)
        res = solver.solve()
        times.append(time.perf_counter() - start)
        iterations.append(res.iterations)
        diffs.append(np.max(np.abs(res.x[:NY] - rec["v0"])) / max(1.0, np.max(np.abs(rec["v0"]))))
    return {
        "qps": len(recorded),
        "sparse_median_ms": float(np.median(times) * 1e3),
        "sparse_iterations_median": float(np.median(iterations)),
        "condensed_median_ms": float(np.median(condensed_times) * 1e3),
        "max_rel_first_input_diff": float(np.max(diffs)),
    }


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
        g = blocks[j] @ v[j * NY : (j + 1) * NY]
        cons += [g >= lo[j * NY : (j + 1) * NY], g <= hi[j * NY : (j + 1) * NY]]
    prob = cp.Problem(cp.Minimize(0.5 * cp.sum_squares(chol.T @ v) + q @ v), cons)
    times = []
    eps = ctrl.settings.eps
    for rec in recorded:
        qv, _ = ctrl.qp.objective_terms(rec["xi0"], rec["xi_ref"], rec["v_ref"], rec["v_prev"])
        rows, l_val, h_val = rec["rows"], rec["lo"], rec["hi"]
        q.value = qv
        for j in range(n):
            blocks[j].value = rows[j]
        lo.value, hi.value = l_val.ravel(), h_val.ravel()
        t0 = time.perf_counter()
        prob.solve(solver=cp.OSQP, warm_start=True, eps_abs=eps, eps_rel=eps, polish=False)
        times.append(time.perf_counter() - t0)
    return np.array(times[1:])  # the first call compiles the problem


def do_mpc_times(recorded, ctrl):
    """The same OCP in do-mpc: discrete double integrators (eq. 6), stage cost on xi_1..xi_N
    and v, rterm R on the increments, the soft terminal weight as mterm, the exact mapping as
    per-stage linear constraints with G_j = W_j^-1 and their bounds as time-varying parameters.
    Returns the solve times and the largest first-input difference to OSQP's solution."""
    import warnings

    import casadi as ca

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import do_mpc

    st = ctrl.settings
    qp = ctrl.qp
    model = do_mpc.model.Model("discrete")
    xi = model.set_variable("_x", "xi", shape=(2 * NY, 1))
    v = model.set_variable("_u", "v", shape=(NY, 1))
    xi_ref = model.set_variable("_tvp", "xi_ref", shape=(2 * NY, 1))
    v_ref = model.set_variable("_tvp", "v_ref", shape=(NY, 1))
    g = model.set_variable("_tvp", "g", shape=(NY, NY))
    lo = model.set_variable("_tvp", "lo", shape=(NY, 1))
    hi = model.set_variable("_tvp", "hi", shape=(NY, 1))
    model.set_rhs("xi", ca.DM(qp.a) @ xi + ca.DM(qp.b) @ v)
    model.setup()
    mpc = do_mpc.controller.MPC(model)
    mpc.settings.n_horizon = st.horizon
    mpc.settings.t_step = ctrl.period
    mpc.settings.store_full_solution = False
    mpc.settings.supress_ipopt_output()
    err = xi - xi_ref
    lterm = st.q * ca.sumsqr(err[:NY]) + st.s * ca.sumsqr(v - v_ref)
    mterm = st.q * ca.sumsqr(err[:NY]) + ca.mtimes([err.T, ca.DM(qp.terminal), err])
    mpc.set_objective(lterm=lterm, mterm=mterm)
    mpc.set_rterm(v=st.r)
    mpc.set_nl_cons("upper", g @ v - hi, ub=0.0)
    mpc.set_nl_cons("lower", lo - g @ v, ub=0.0)
    template = mpc.get_tvp_template()
    current = {"rec": recorded[0]}

    def tvp_fun(t_now):
        rec = current["rec"]
        rows, l_val, h_val = rec["rows"], rec["lo"], rec["hi"]
        for k in range(st.horizon + 1):
            j = min(k, st.horizon - 1)
            # stage k's state cost acts on xi_k; our xi_ref row k-1 is xi_k (k = 1..N)
            template["_tvp", k, "xi_ref"] = rec["xi_ref"][max(k - 1, 0)]
            template["_tvp", k, "v_ref"] = rec["v_ref"][j]
            template["_tvp", k, "g"] = rows[j]
            template["_tvp", k, "lo"] = l_val[j]
            template["_tvp", k, "hi"] = h_val[j]
        return template

    mpc.set_tvp_fun(tvp_fun)
    mpc.setup()
    times, diffs = [], []
    mpc.x0 = recorded[0]["xi0"]
    mpc.set_initial_guess()
    for rec in recorded:
        current["rec"] = rec
        mpc.x0 = rec["xi0"]
        mpc.u0 = rec["v_prev"]
        t0 = time.perf_counter()
        v0 = np.asarray(mpc.make_step(rec["xi0"])).ravel()
        times.append(time.perf_counter() - t0)
        diffs.append(np.max(np.abs(v0 - rec["v0"])) / max(1.0, np.max(np.abs(rec["v0"]))))
    return np.array(times[1:]), float(np.max(diffs))


def peer_entry(times, tick_ms, extra=None):
    entry = {
        "median_ms": float(np.median(times) * 1e3),
        "p99_ms": float(np.percentile(times, 99) * 1e3),
        "qps": int(times.size),
        "ratio_to_iol_lmpc_tick": float(np.median(times) * 1e3 / tick_ms),
    }
    entry.update(extra or {})
    return entry


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/bench")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--horizons", default="10,25,50,100,200", help="comma-separated N of the horizon table"
    )
    args = parser.parse_args()
    horizons = [int(h) for h in args.horizons.split(",") if h.strip()]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results = {
        "machine": f"{platform.processor() or platform.machine()}, "
        f"{platform.system()}, Python {platform.python_version()}"
    }
    cases = [(solver, mapping) for solver in ("osqp", "daqp") for mapping in ("exact", "box")]
    cases += [(f"{solver}-always", "exact") for solver in ("osqp", "daqp")]  # every tick to the backend
    cases += [(f"{solver}-numpy", "exact") for solver in ("osqp", "daqp")]  # the mapping without codegen
    for _ in range(args.repeats):  # interleaved: each repeat runs every case once
        for solver, mapping in cases:
            backend = solver.split("-")[0]
            first, codegen = not solver.endswith("-always"), not solver.endswith("-numpy")
            stats = closed_loop(mapping, qp_solver=backend, first=first, codegen=codegen)[0]
            results.setdefault(f"{solver}/{mapping}", []).append(stats)
    for key in (f"{s}/{m}" for s, m in cases):
        runs = results[key]
        results[key] = {k: float(np.median([r[k] for r in runs])) for k in runs[0]}
    stats, recorded, ctrl = closed_loop("exact", record_every=5)
    tick_ms = results["osqp/exact"]["tick_median_ms"]
    results["backend_agreement"] = backend_agreement(recorded, ctrl)
    results["sparse_vs_condensed_osqp"] = sparse_formulation(recorded, ctrl)
    try:
        results["cvxpy_exact"] = peer_entry(cvxpy_times(recorded, ctrl), tick_ms)
    except ImportError:
        results["cvxpy_exact"] = None
    try:
        times, diff = do_mpc_times(recorded, ctrl)
        results["do_mpc_exact"] = peer_entry(times, tick_ms, {"max_rel_first_input_diff": diff})
    except ImportError:
        results["do_mpc_exact"] = None
    for key in (f"{s}/{m}" for s, m in cases):
        r = results[key]
        r["overhead_over_qp"] = r["tick_median_ms"] / r["qp_median_ms"] - 1.0
        r["overhead_over_qp_update_and_solve"] = (
            r["tick_median_ms"] / (r["qp_median_ms"] + r["qp_update_median_ms"]) - 1.0
        )
    results["horizons"] = horizon_sweep(horizons, args.repeats)
    (out / "bench_cable_lmpc.json").write_text(json.dumps(results, indent=2, default=str))
    lines = [
        f"cable-seed, T = 10 ms, N = 25, median of {args.repeats} runs.",
        "",
        "| | tick median (ms) | tick p99 (ms) | QP solve median (ms) | QP update median (ms) "
        "| overhead over QP solve / update + solve | real-time factor |",
        "|---|---|---|---|---|---|---|",
    ]
    for solver, mapping in cases:
        r = results[f"{solver}/{mapping}"]
        backend, _, variant = solver.partition("-")
        label = {
            "always": f"{backend}, every tick to the backend",
            "numpy": f"{backend}, unconstrained first, mapping in numpy (codegen=false)",
        }.get(variant, f"{backend}, unconstrained first")
        lines.append(
            f"| iol-lmpc, {label}, mapping={mapping} | {r['tick_median_ms']:.3f} | {r['tick_p99_ms']:.3f} "
            f"| {r['qp_median_ms']:.3f} | {r['qp_update_median_ms']:.3f} "
            f"| {100 * r['overhead_over_qp']:.0f} % / "
            f"{100 * r['overhead_over_qp_update_and_solve']:.0f} % "
            f"| {r['real_time_factor']:.1f} |"
        )
    peers = {
        "cvxpy_exact": "cvxpy (parametrized, warm-started OSQP)",
        "do_mpc_exact": "do-mpc (multiple shooting, default IPOPT)",
    }
    for key, label in peers.items():
        cv = results[key]
        if cv:
            lines.append(
                f"| {label}, same recorded exact QPs ({cv['qps']}) "
                f"| {cv['median_ms']:.3f} | {cv['p99_ms']:.3f} | | | "
                f"{cv['ratio_to_iol_lmpc_tick']:.1f}x the iol-lmpc tick | |"
            )
    agree, form = results["backend_agreement"], results["sparse_vs_condensed_osqp"]
    lines += [
        "",
        f"Formulation, OSQP on the same {form['qps']} recorded exact QPs (update + solve): condensed "
        f"{form['condensed_median_ms']:.3f} ms, sparse {form['sparse_median_ms']:.3f} ms "
        f"({form['sparse_iterations_median']:.0f} iterations median; first input within "
        f"{form['max_rel_first_input_diff']:.1e} of the condensed).",
        "",
        f"Backends on the same {agree['qps']} recorded exact QPs, first input against OSQP at "
        f"eps = 1e-9: " + ", ".join(f"{k} {v:.1e}" for k, v in agree["max_rel_first_input_diff"].items()),
    ]
    lines += horizon_lines(results["horizons"], horizons, args.repeats)
    print(write_table("bench_cable_lmpc", lines, out, ("cvxpy", "do-mpc")))
    print(write_figure("bench_cable_lmpc", horizon_figure(results["horizons"], horizons, args.repeats), out))


if __name__ == "__main__":
    main()
