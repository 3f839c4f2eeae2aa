"""The QP-solver seam: every backend gives OSQP's answer on the controller's own QPs, and the
fixed sparsity is enforced."""

import numpy as np
import pytest
import scipy.sparse as sp
from recording import Recording

from cablesim.loop import simulate
from cablesim.runs import prepare
from controllers.common.qp_seam import BACKENDS, KroneckerHessian, QpOptions, QpSeamError, QpSolver, QpStatus

TIGHT = QpOptions(eps=1e-9, max_iter=100000)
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
    reference = QpSolver("osqp", ctrl.qp.hessian, pattern, TIGHT)
    options = QpOptions(
        eps=TIGHT.eps, max_iter=TIGHT.max_iter, unconstrained_first=first, working_set=working_set
    )
    h = KroneckerHessian(ctrl.qp.hessian1, 6) if hessian == "kron" else ctrl.qp.hessian
    solver = QpSolver(backend, h, pattern, options)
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


@pytest.mark.parametrize("backend", GENERAL)
def test_unconstrained_first_closed_form(backend):
    """min 0.5 x'x + q'x, -1 <= x <= 1: with q = (0.5, -0.2) the optimum -q is inside and is
    returned without the backend; with q = (2, 0) the bound binds and the backend answers."""
    options = QpOptions(eps=1e-9, max_iter=10000, unconstrained_first=True)
    solver = QpSolver(backend, np.eye(2), sp.eye(2, format="csc"), options)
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
    solver = QpSolver(backend, np.eye(2), pattern)
    # A = [[1, 0], [2, 1]] (CSC order: column 0 holds 1, 2; column 1 holds 1)
    q, lo, hi = np.array([2.0, -2.0]), np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    solver.update(q=q, l=lo, u=hi, a_values=np.array([1.0, 2.0, 1.0]))
    result = solver.solve()
    assert result.solved
    # closed form: the bound x1 >= -1 binds, then x2 minimizes 0.5 x2^2 - 2 x2 inside [1, 3]
    np.testing.assert_allclose(result.x, [-1.0, 2.0], atol=1e-4)
    with pytest.raises(QpSeamError, match="sparsity"):
        solver.update(a_values=np.ones(4))
    with pytest.raises(QpSeamError, match="q needs 2"):
        solver.update(q=np.ones(3))


def test_unknown_backend_is_a_clear_error():
    with pytest.raises(QpSeamError, match="osqp"):
        QpSolver("nope", np.eye(2), sp.eye(2, format="csc"))


def test_options_that_do_not_fit_the_backend_are_refused():
    h, a = np.eye(2), sp.eye(2, format="csc")
    with pytest.raises(QpSeamError, match="stage sizes"):
        QpSolver("hpipm", h, a)
    with pytest.raises(QpSeamError, match="working set"):
        QpSolver("osqp", h, a, QpOptions(working_set=4))
    with pytest.raises(QpSeamError, match="variable bounds"):
        QpSolver("daqp", h, a).bound_variables(-np.ones(2), np.ones(2))
