"""The QP layer: every backend and wrapper gives OSQP's answer on the controller's own QPs, the
fixed sparsity is enforced, and the one-shot dense QP meets closed forms."""

import numpy as np
import pytest
import scipy.sparse as sp
from recording import Recording

from cablesim.loop import simulate
from cablesim.runs import prepare
from controllers.common.qp import (
    BACKENDS,
    HpipmOptions,
    KroneckerHessian,
    OsqpOptions,
    QpError,
    QpSolver,
    QpStatus,
    backend_options,
    solve_dense,
)

TIGHT = OsqpOptions(eps=1e-9, max_iter=100000)
GENERAL = sorted(b for b in BACKENDS if b != "hpipm")  # hpipm takes stage-wise QPs (test_lmpc_forms)
VARIANTS = [(b, "dense", 0) for b in GENERAL] + [
    ("daqp", "kron", 0),
    ("daqp", "kron", 6),
    ("osqp", "kron", 0),
]


@pytest.fixture(scope="module")
def recorded():
    run = prepare("cable-seed", duration=1.0)
    ctrl = Recording(run.controller)
    simulate(run.model, run.data, run.robot, ctrl, run.period, run.duration, [], run.disturbances)
    return ctrl.inner, ctrl.recorded[::4]


def qp_data(ctrl, rec):
    q, _ = ctrl.qp.objective_terms(rec["xi0"], rec["xi_ref"], rec["v_ref"], rec["v_prev"])
    values = ctrl.problem["slots"].csc_values(rec["rows"].reshape(-1))
    return q, values, rec["lo"].ravel(), rec["hi"].ravel()


@pytest.mark.parametrize("first", [False, True], ids=["backend", "unconstrained-first"])
@pytest.mark.parametrize(("backend", "hessian", "working_set"), VARIANTS)
def test_backends_agree_with_osqp_on_recorded_qps(recorded, backend, hessian, working_set, first):
    """Every backend, with the Hessian dense or as kron(H_1, I_6), and DAQP on a working set
    of 6 rows that has to grow, against OSQP on the dense problem."""
    ctrl, recs = recorded
    pattern = ctrl.problem["slots"].matrix
    reference = QpSolver(TIGHT, ctrl.qp.hessian, pattern)
    options = backend_options(backend, TIGHT.eps, TIGHT.max_iter)
    h = KroneckerHessian(ctrl.qp.hessian1, 6) if hessian == "kron" else ctrl.qp.hessian
    solver = QpSolver(options, h, pattern, unconstrained_first=first, working_set=working_set)
    shortcuts = 0
    for rec in recs:
        q, values, lo, hi = qp_data(ctrl, rec)
        for s in (reference, solver):
            s.update(q=q, l=lo, u=hi, a_values=values)
        want, got = reference.solve(), solver.solve()
        assert want.status == got.status == QpStatus.SOLVED
        shortcuts += got.detail == "unconstrained optimum meets the bounds"
        scale = max(1.0, np.max(np.abs(want.x[:6])))
        assert np.max(np.abs(got.x[:6] - want.x[:6])) / scale < 1e-6
        assert got.objective == pytest.approx(want.objective, rel=1e-6, abs=1e-6)
        # the constraints hold at the backend's answer
        a = pattern.copy()
        a.data = values
        ax = a @ got.x
        assert np.all(ax >= lo - 1e-6) and np.all(ax <= hi + 1e-6)
    if first:  # the recording has ticks of both kinds: bounds active (the start) and not
        assert 0 < shortcuts < len(recs)
    elif not working_set:
        assert shortcuts == 0


@pytest.mark.parametrize("working_set", [0, 6], ids=["daqp", "daqp-working-set"])
def test_a_forgotten_solver_answers_as_a_new_one(recorded, working_set):
    """After solves that leave an active set (and a working set that grew), ``forget`` makes the
    next answer bit for bit a new solver's on the same data: what a controller's reset needs for
    its run not to depend on the ticks before it."""
    ctrl, recs = recorded
    pattern = ctrl.problem["slots"].matrix
    options = backend_options("daqp", 1e-9, 10000)

    def solver():
        return QpSolver(options, ctrl.qp.hessian, pattern, unconstrained_first=True, working_set=working_set)

    used, fresh = solver(), solver()
    for rec in recs[:8]:  # the start: bounds active
        q, values, lo, hi = qp_data(ctrl, rec)
        used.update(q=q, l=lo, u=hi, a_values=values)
        used.solve()
    used.forget()
    q, values, lo, hi = qp_data(ctrl, recs[2])
    answers = []
    for s in (used, fresh):
        s.update(q=q, l=lo, u=hi, a_values=values)
        answers.append(s.solve())
    assert answers[0].detail != "unconstrained optimum meets the bounds"  # DAQP answered
    np.testing.assert_array_equal(answers[0].x, answers[1].x)
    assert answers[0].iterations == answers[1].iterations


def test_a_run_does_not_depend_on_the_warm_up_ticks(monkeypatch):
    """iol-lmpc's reset forgets its QP's active set: warmed on one tick or on ten, its run is
    the same bit for bit."""
    import cablesim
    import cablesim.runs as runs

    traces = []
    for ticks in (1, 10):
        monkeypatch.setattr(runs, "WARM_TICKS", ticks)
        traces.append(cablesim.run("cable-seed", controller="iol-lmpc", duration=1.0).trace)
    for key in ("command", "qpos", "solver_iterations"):
        np.testing.assert_array_equal(traces[0][key], traces[1][key])


@pytest.mark.parametrize("backend", GENERAL)
def test_unconstrained_first_closed_form(backend):
    """min 0.5 x'x + q'x, -1 <= x <= 1: with q = (0.5, -0.2) the optimum -q is inside and is
    returned without the backend; with q = (2, 0) the bound binds and the backend answers."""
    options = backend_options(backend, 1e-9, 10000)
    solver = QpSolver(options, np.eye(2), sp.eye(2, format="csc"), unconstrained_first=True)
    lo, hi = -np.ones(2), np.ones(2)
    solver.update(q=np.array([0.5, -0.2]), l=lo, u=hi, a_values=np.ones(2))
    inside = solver.solve()
    assert inside.iterations == 0 and "unconstrained" in inside.detail
    np.testing.assert_allclose(inside.x, [-0.5, 0.2], atol=1e-15)
    assert inside.objective == pytest.approx(-0.5 * (0.25 + 0.04))
    solver.update(q=np.array([2.0, 0.0]), l=lo, u=hi)
    bound = solver.solve()
    assert bound.solved and "unconstrained" not in bound.detail
    np.testing.assert_allclose(bound.x, [-1.0, 0.0], atol=1e-6)


@pytest.mark.parametrize("backend", GENERAL)
def test_an_update_that_changes_the_sparsity_is_refused(backend):
    pattern = sp.csc_matrix(np.array([[1.0, 0.0], [1.0, 1.0]]))
    solver = QpSolver(backend_options(backend, 1e-5, 4000), np.eye(2), pattern)
    # A = [[1, 0], [2, 1]] (CSC order: column 0 holds 1, 2; column 1 holds 1)
    q, lo, hi = np.array([2.0, -2.0]), np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    solver.update(q=q, l=lo, u=hi, a_values=np.array([1.0, 2.0, 1.0]))
    result = solver.solve()
    assert result.solved
    # closed form: the bound x1 >= -1 binds, then x2 minimizes 0.5 x2^2 - 2 x2 inside [1, 3]
    np.testing.assert_allclose(result.x, [-1.0, 2.0], atol=1e-4)
    with pytest.raises(QpError, match="sparsity"):
        solver.update(a_values=np.ones(4))
    with pytest.raises(QpError, match="q needs 2"):
        solver.update(q=np.ones(3))


def test_unknown_backend_is_a_clear_error():
    with pytest.raises(QpError, match="osqp"):
        backend_options("nope", 1e-5, 10)
    with pytest.raises(QpError, match="not the options"):
        QpSolver("osqp", np.eye(2), sp.eye(2, format="csc"))


def test_options_that_do_not_fit_the_backend_are_refused():
    h, a = np.eye(2), sp.eye(2, format="csc")
    with pytest.raises(QpError, match="H\\^-1"):
        QpSolver(HpipmOptions(stages=(1, [1, 1], [1, 0], [0, 0])), h, a, unconstrained_first=True)
    with pytest.raises(QpError, match="working set"):
        QpSolver(OsqpOptions(), h, a, working_set=4)
    with pytest.raises(QpError, match="variable bounds"):
        QpSolver(backend_options("daqp", 1e-5, 10), h, a).bound_variables(-np.ones(2), np.ones(2))


def test_dense_qp_closed_forms():
    """min 0.5 |x|^2 + f'x on a box, and with the row x1 + x2 >= 1: the box clips -f; the row
    binds at the projection of -f onto the half plane; contradictory rows are infeasible."""
    h, lo, hi = np.eye(2), -np.ones(2), np.ones(2)
    box = solve_dense(h, np.array([3.0, -0.5]), lo, hi)
    assert box.solved
    np.testing.assert_allclose(box.x, [-1.0, 0.5], atol=1e-12)
    row = np.array([[1.0, 1.0]])
    bound = solve_dense(h, np.array([0.2, 0.2]), lo, hi, row, np.array([1.0]), np.array([1e30]))
    np.testing.assert_allclose(bound.x, [0.5, 0.5], atol=1e-12)  # -f + t (1, 1), x1 + x2 = 1
    assert bound.objective == pytest.approx(0.5 * 0.5 + 0.2 * 1.0)
    rows = np.array([[1.0, 0.0], [1.0, 0.0]])
    clash = solve_dense(h, np.zeros(2), lo, hi, rows, np.array([0.5, -1.0]), np.array([1.0, 0.0]))
    assert clash.status == QpStatus.INFEASIBLE and clash.x is None


def test_condensing_equals_the_simulated_prediction():
    """x_(k+1) = A_k x_k + B_k u_k + c_k stepped forward against Phi_k x_0 + G_k U + h_k, and G
    is block lower triangular (a stage's inputs do not move earlier states)."""
    from controllers.common.condensing import condense

    rng = np.random.default_rng(3)
    n, nx, nu = 7, 4, 2
    a, b, c = rng.normal(size=(n, nx, nx)) * 0.5, rng.normal(size=(n, nx, nu)), rng.normal(size=(n, nx))
    x0, u = rng.normal(size=nx), rng.normal(size=(n, nu))
    condensed = condense(a, b, c)
    x = x0
    for k in range(n):
        x = a[k] @ x + b[k] @ u[k] + c[k]
        predicted = condensed.initial[k] @ x0 + condensed.inputs[k] @ u.ravel() + condensed.offset[k]
        np.testing.assert_allclose(predicted, x, rtol=1e-12, atol=1e-12)
        assert np.all(condensed.inputs[k][:, (k + 1) * nu :] == 0.0)
    np.testing.assert_allclose(condense(a, b).offset, 0.0)
