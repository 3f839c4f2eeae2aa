"""How small the excursion after a snapped cable can be: for each case, the trajectory
optimization that the recovery criteria allow, solved offline, beside what ``iol-lmpc``'s
five-cable recovery achieves.

From the state at detection (the run's own trace), over ``--horizon`` seconds (default 3 s, the
criterion's time to rest) in stages of 0.05 s with one RK4 step each (the model of paper 000
eq. 4 on the five intact cables), minimize the largest distance from the position at the failure
subject to 0 <= u <= umax, tilt <= 15 deg at every stage, and rest at the end (zero velocity
and acceleration). IPOPT, from a start that holds the state; its answer is a local optimum,
so a case it finds infeasible, or above 0.2 m, is evidence and not a proof.

    python scripts/recovery_bound.py --out OUT [--cases 3@1,4@1.5:circle ...]

Writes ``OUT/recovery_bound.json`` and the table ``recovery_bound.md`` (docs/benchmarks)."""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

import cablesim
from cablesim.robots.cable.adapter import SNAPPED_CABLE_CASES

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_report import write_table  # noqa: E402

STEP = 0.05
TILT = math.radians(15.0)
CIRCLE = {"task.reference": "circle", "task.initial_pose": "0,0,1.2,0,0,0"}


def all_cases() -> list[str]:
    """Every case of the battery's snapped-cable category, as CABLE@T[:circle]."""
    out = []
    for sets in SNAPPED_CABLE_CASES.values():
        failure = sets[0].split("=", 1)[1]
        out.append(failure + (":circle" if "task.reference=circle" in sets else ""))
    return out


def settings_of(case: str) -> dict:
    failure, _, reference = case.partition(":")
    return {"plant.cable_failure": failure, **(CIRCLE if reference == "circle" else {})}


def detection_state(case: str):
    """The recovery run of the case (iol-lmpc, 5 s) and the state at its detection tick."""
    run = cablesim.run("cable-seed", controller="iol-lmpc", duration=5.0, settings=settings_of(case))
    trace = run.trace
    cable = int(case.split("@")[0]) - 1
    k = int(np.flatnonzero(trace["failed_cables"][:, cable] > 0)[0])
    pose = trace["pose"][k]
    rate = (trace["pose"][k] - trace["pose"][k - 1]) / (trace["t"][k] - trace["t"][k - 1])
    return run.metrics, np.concatenate([pose, rate]), cable


def bound(x0: np.ndarray, cable: int, horizon: float):
    """The optimal recovery's largest excursion (m), or None when IPOPT finds none."""
    import casadi as ca

    from cablesim.robots.cable.dynamics import CableRobotDynamics
    from cablesim.robots.cable.dynamics_symbolic import output_map

    model = cablesim.prepare("cable-seed", duration=0.1).model
    dyn = CableRobotDynamics.from_model(model)
    rates = output_map(dyn)
    keep = [i for i in range(6) if i != cable]
    umax = dyn.params.tension_max[keep]
    n = int(round(horizon / STEP))
    opti = ca.Opti()
    x, u, reach = opti.variable(12, n + 1), opti.variable(5, n), opti.variable()

    def rhs(state, tensions):
        drift, gain, _ = rates(state[:6], state[6:])
        return ca.vertcat(state[6:], drift + gain[:, keep] @ tensions)

    for k in range(n):
        xk, uk = x[:, k], u[:, k]
        k1 = rhs(xk, uk)
        k2 = rhs(xk + STEP / 2 * k1, uk)
        k3 = rhs(xk + STEP / 2 * k2, uk)
        k4 = rhs(xk + STEP * k3, uk)
        opti.subject_to(x[:, k + 1] == xk + STEP / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
        opti.subject_to(opti.bounded(0, uk, umax))
        opti.subject_to(ca.sumsqr(x[:3, k + 1] - x0[:3]) <= reach)
        opti.subject_to(ca.cos(x[3, k + 1]) * ca.cos(x[4, k + 1]) >= math.cos(TILT))
    opti.subject_to(x[:, 0] == x0)
    opti.subject_to(x[6:, n] == 0)
    opti.subject_to(rhs(x[:, n], u[:, n - 1])[6:] == 0)
    opti.minimize(reach + 1e-6 * ca.sumsqr(u) + 1e-3 * ca.sumsqr(x[6:, :]))
    opti.set_initial(u, 30.0)
    opti.set_initial(x, np.tile(x0[:, None], (1, n + 1)))
    opti.set_initial(reach, 0.01)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "max_iter": 1000, "sb": "yes"})
    try:
        solution = opti.solve()
    except RuntimeError:
        return None, None
    final = solution.value(x)[3:6, -1]
    return math.sqrt(max(float(solution.value(reach)), 0.0)), np.degrees(final).tolist()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, type=Path)
    parser.add_argument("--cases", default="", help="CABLE@T[:circle],... (default: the battery's 24)")
    parser.add_argument("--horizon", type=float, default=3.0, help="seconds to rest (default 3)")
    args = parser.parse_args()
    cases = args.cases.split(",") if args.cases else all_cases()
    rows = []
    for case in cases:
        metrics, x0, cable = detection_state(case)
        start = time.perf_counter()
        reach, final = bound(x0, cable, args.horizon)
        rows.append({
            "case": case, "bound_m": reach, "final_eta_deg": final, "solve_s": time.perf_counter() - start,
            "achieved_m": metrics["failure_excursion_max_m"], "tilt_deg": metrics["failure_tilt_max_deg"],
            "rest_s": metrics["failure_time_to_rest_s"],
        })  # fmt: skip
        print(json.dumps(rows[-1]), flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "recovery_bound.json").write_text(json.dumps(rows, indent=1))
    lines = [
        f"Snapped cable: the smallest largest excursion a recovery can have (tilt <= 15 deg, tensions "
        f"in [0, umax], at rest after {args.horizon:g} s; IPOPT's local optimum) beside `iol-lmpc`'s.",
        "",
        "| case | optimum excursion | recovery's excursion | its tilt max | its time to rest |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        optimum = "none found" if r["bound_m"] is None else f"{r['bound_m']:.3f} m"
        rest = "not at rest" if r["rest_s"] is None else f"{r['rest_s']:.2f} s"
        achieved = f"{r['achieved_m']:.3f} m | {r['tilt_deg']:.1f} deg"
        lines.append(f"| {r['case']} | {optimum} | {achieved} | {rest} |")
    print(write_table("recovery_bound", lines, args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
