"""The LMPC's QP forms (``controller.qp_form``): the per-output (Kronecker) condensed matrices
equal their definition from the 12-state model, the stage-wise problem solved by HPIPM and the
working set give the condensed problem's answer on the controller's own QPs (bounds active and
inactive, soft and hard terminal), ``auto`` chooses by the horizon, and a long horizon tracks."""

import numpy as np
import pytest
from recording import Recording

import cablesim
from cablesim.errors import SettingsError
from cablesim.loop import simulate
from cablesim.runs import prepare
from controllers.cable.iol_lmpc import WORKING_SET_FROM, IolLmpcSettings, qp_form_for
from controllers.cable.lmpc_qp import CondensedLmpc, double_integrator
from controllers.cable.lmpc_stagewise import StagewiseLmpc
from controllers.common.qp import DaqpOptions, KroneckerHessian, QpSolver

TIGHT = DaqpOptions(max_iter=100000)


def record(horizon: int, duration: float, *sets: str):
    run = prepare("cable-seed", duration=duration, sets=[f"controller.horizon={horizon}", *sets])
    ctrl = Recording(run.controller)
    simulate(run.model, run.data, run.robot, ctrl, run.period, run.duration, [], run.disturbances)
    return ctrl.inner, ctrl.recorded


def test_the_condensed_matrices_equal_their_definition_on_the_12_state_model():
    """H = 2 (G'QG + S + D'RD) with G built from powers of the 12-state (A, B) of eq. (6), the
    prediction equal to the rollout xi_{j+1} = A xi_j + B v_j, and -H^-1 q."""
    n, period, q, r, s = 7, 0.01, 100.0, 1.0, 0.01
    qp = CondensedLmpc(period, n, q, r, s, 1.0)
    a, b = double_integrator(period)
    gamma = np.zeros((12 * n, 6 * n))
    for j in range(n):
        for i in range(j + 1):
            gamma[12 * j : 12 * j + 12, 6 * i : 6 * i + 6] = np.linalg.matrix_power(a, j - i) @ b
    qx = np.diag([q] * 6 + [0.0] * 6)
    qbar = np.kron(np.eye(n), qx)
    qbar[-12:, -12:] += qp.terminal
    diff = np.eye(6 * n) - np.eye(6 * n, k=-6)
    hessian = 2.0 * (gamma.T @ qbar @ gamma + s * np.eye(6 * n) + r * diff.T @ diff)
    np.testing.assert_allclose(qp.hessian, hessian, rtol=1e-12, atol=1e-12)
    rng = np.random.default_rng(3)
    xi0, v = rng.normal(size=12), rng.normal(size=(n, 6))
    states, xi = [], xi0
    for j in range(n):
        xi = a @ xi + b @ v[j]
        states.append(xi)
    np.testing.assert_allclose(qp.predict(xi0, v), np.array(states), atol=1e-13)
    qvec = rng.normal(size=6 * n)
    np.testing.assert_allclose(qp.unconstrained(qvec), -np.linalg.solve(hessian, qvec), rtol=1e-9)


@pytest.fixture(scope="module")
def soft():
    return record(30, 1.0)


def condensed_answer(ctrl, rec, solver):
    q, _ = ctrl.qp.objective_terms(rec["xi0"], rec["xi_ref"], rec["v_ref"], rec["v_prev"])
    values = ctrl.problem["slots"].csc_values(rec["rows"].reshape(-1))
    solver.update(q=q, l=rec["lo"].ravel(), u=rec["hi"].ravel(), a_values=values)
    return solver.solve()


def test_the_stagewise_problem_gives_the_condensed_answer(soft):
    """On 1 s of recorded QPs (the bounds bind over the first 0.25 s, then not), HPIPM on the
    stage-wise form against DAQP on the condensed one, every input of the horizon."""
    ctrl, recs = soft
    condensed = QpSolver(TIGHT, ctrl.qp.hessian, ctrl.problem["slots"].matrix)
    stagewise = StagewiseLmpc(ctrl.qp, hard=False, eps=1e-6, max_iter=200)
    active = 0
    for rec in recs[::3]:
        want = condensed_answer(ctrl, rec, condensed)
        stagewise.update(
            rec["xi0"], rec["xi_ref"], rec["v_ref"], rec["v_prev"], rec["rows"], rec["lo"], rec["hi"]
        )
        got = stagewise.solve()
        assert want.solved and got.solved, got.detail
        active += bool(np.any(want.y != 0))
        scale = max(1.0, float(np.max(np.abs(want.x))))
        assert np.max(np.abs(got.x - want.x)) / scale < 2e-5
    assert 0 < active < len(recs[::3])  # both branches


def test_the_stagewise_hard_terminal_gives_the_condensed_answer():
    ctrl, recs = record(20, 0.6, "controller.terminal=hard")
    problem = ctrl.problem
    condensed = QpSolver(TIGHT, ctrl.qp.hessian, problem["slots"].matrix)
    stagewise = StagewiseLmpc(ctrl.qp, hard=True, eps=1e-6, max_iter=200)
    compared = 0
    for rec in recs[::4]:
        q, _ = ctrl.qp.objective_terms(rec["xi0"], rec["xi_ref"], rec["v_ref"], rec["v_prev"])
        target = rec["xi_ref"][-1] - ctrl.qp.a_pow_n @ rec["xi0"]
        values = np.concatenate([rec["rows"].reshape(-1), problem["extra"].ravel()])
        lo = np.concatenate([rec["lo"].ravel(), target])
        hi = np.concatenate([rec["hi"].ravel(), target])
        condensed.update(q=q, l=lo, u=hi, a_values=problem["slots"].csc_values(values))
        want = condensed.solve()
        if not want.solved:  # the hard terminal is infeasible on these ticks (the controller softens)
            continue
        args = (rec["xi0"], rec["xi_ref"], rec["v_ref"], rec["v_prev"], rec["rows"], rec["lo"], rec["hi"])
        stagewise.update(*args, target=rec["xi_ref"][-1])
        got = stagewise.solve()
        assert got.solved, got.detail
        scale = max(1.0, float(np.max(np.abs(want.x))))
        assert np.max(np.abs(got.x - want.x)) / scale < 1e-4
        compared += 1
    assert compared >= 3


def test_the_working_set_gives_every_rows_answer_at_a_long_horizon():
    """N = 100: DAQP on a working set that starts at 6 rows and grows, against DAQP on every
    row, on the recorded QPs of the start (where the bounds bind)."""
    ctrl, recs = record(100, 0.4)
    kron = KroneckerHessian(ctrl.qp.hessian1, 6)
    pattern = ctrl.problem["slots"].matrix
    every = QpSolver(TIGHT, kron, pattern)
    working = QpSolver(TIGHT, kron, pattern, working_set=6)
    binding = 0
    for rec in recs:
        want, got = condensed_answer(ctrl, rec, every), condensed_answer(ctrl, rec, working)
        assert want.solved and got.solved
        binding += bool(np.any(want.y != 0))
        scale = max(1.0, float(np.max(np.abs(want.x))))
        assert np.max(np.abs(got.x - want.x)) / scale < 1e-8
    assert binding >= 10
    assert len(working.impl.slots) > 6  # it grew


def test_auto_chooses_the_form_by_the_horizon_deterministically():
    assert qp_form_for(IolLmpcSettings(horizon=25)) == "condensed"
    assert qp_form_for(IolLmpcSettings(horizon=WORKING_SET_FROM - 1)) == "condensed"
    assert qp_form_for(IolLmpcSettings(horizon=WORKING_SET_FROM)) == "working-set"
    assert qp_form_for(IolLmpcSettings(horizon=200)) == "working-set"
    assert qp_form_for(IolLmpcSettings(horizon=200, qp_solver="osqp")) == "condensed"  # no working set
    assert qp_form_for(IolLmpcSettings(horizon=10, qp_form="stagewise")) == "stagewise"
    forms = {
        prepare("cable-seed", duration=0.1, sets=["controller.horizon=60"]).controller.qp_form
        for _ in range(2)
    }
    assert forms == {"working-set"}
    with pytest.raises(SettingsError, match="working-set needs qp_solver=daqp"):
        prepare("cable-seed", sets=["controller.qp_form=working-set", "controller.qp_solver=osqp"])


@pytest.mark.slow
def test_a_long_horizon_tracks_as_the_default_does():
    """N = 100 on the paper's trajectory keeps N = 25's settled error within 10 % (or better),
    with no tension request outside its bounds. The runs end at 4 s, so that N = 100's preview
    (1 s) stays inside the paper's 5 s: past them the reference comes to rest, and a preview
    that sees the stop brakes for it."""
    base = cablesim.run("cable-seed", duration=4.0).metrics
    long = cablesim.run("cable-seed", duration=4.0, settings={"controller.horizon": 100}).metrics
    assert long["tension_violation_ticks"] == 0 and long["solver_failures"] == 0
    assert long["position_rms_settled_m"] <= 1.1 * base["position_rms_settled_m"]
