"""Input-output linearization, constraint mapping and the LMPC QP of paper 000 §4-5."""

import json

import casadi as ca
import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cablesim.cli import main
from cablesim.model_files import compile_spec
from cablesim.protocol import Status
from cablesim.robots.cable import CableObservation, CableRobot, CableTask
from cablesim.robots.cable.dynamics import CableRobotDynamics, output_affine_batch
from cablesim.robots.cable.reference import PaperReference
from cablesim.robots.cable.wrench_zonotope import facets, subset_inverses
from cablesim.rotations import (
    euler_rate_matrix,
    euler_rate_matrix_dot,
    rotation_from_quat,
)
from controllers.cable.constraint_mapping import box_bounds
from controllers.cable.iol_lmpc import IolLmpcController, IolLmpcSettings
from controllers.cable.tension_distribution import distribute


def tensions(drift, gain, v):
    """u = W^-1 (v - P) (section 4; six cables)."""
    return np.linalg.solve(gain, v - drift)


@pytest.fixture(scope="module")
def model():
    return compile_spec(CableRobot.model_spec())


def random_state(model, data, rng):
    data.qpos[:3] = rng.uniform([-0.3, -0.3, 0.9], [0.3, 0.3, 2.0])
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = rng.uniform(-0.4, 0.4)
    data.qpos[3:7] = np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])
    data.qvel[:] = rng.normal(scale=[0.4, 0.4, 0.4, 0.8, 0.8, 0.8])
    mujoco.mj_forward(model, data)


def test_iol_gives_commanded_output_acceleration_in_mujoco(model):
    """u = W^-1 (v - P) applied in MuJoCo gives y'' = v (to 1e-8)."""
    dyn = CableRobotDynamics.from_model(model)
    robot = CableRobot(model, CableTask())
    data = mujoco.MjData(model)
    rng = np.random.default_rng(5)
    worst = 0.0
    for _ in range(20):
        random_state(model, data, rng)
        obs = robot.observe(data)
        drift, gain = dyn.output_affine(obs.pose, obs.pose_rate)
        v = rng.normal(scale=2.0, size=6)
        data.ctrl[:] = 0
        mujoco.mj_forward(model, data)
        # apply u as a generalized force so negative tensions are exercised too
        u = tensions(drift, gain, v)
        moment = np.zeros((6, 6))
        mujoco.mju_sparse2dense(
            moment, data.actuator_moment, data.moment_rownnz, data.moment_rowadr, data.moment_colind
        )
        data.qfrc_applied[:] = moment.T @ u
        mujoco.mj_forward(model, data)
        rot = rotation_from_quat(data.qpos[3:7])
        eta = obs.pose[3:]
        eta_dot = obs.pose_rate[3:]
        alpha_w = rot @ data.qacc[3:]  # body-frame angular acceleration -> world
        eta_dd = np.linalg.solve(
            euler_rate_matrix(eta), alpha_w - euler_rate_matrix_dot(eta, eta_dot) @ eta_dot
        )
        y_dd = np.concatenate([data.qacc[:3], eta_dd])
        worst = max(worst, np.max(np.abs(y_dd - v)))
        data.qfrc_applied[:] = 0
    assert worst < 1e-8


def _affine_at_random_state(seed):
    model = compile_spec(CableRobot.model_spec())
    dyn = CableRobotDynamics.from_model(model)
    rng = np.random.default_rng(seed)
    pose = np.concatenate([rng.uniform([-0.3, -0.3, 0.9], [0.3, 0.3, 2.0]), rng.uniform(-0.3, 0.3, 3)])
    rate = rng.normal(scale=0.5, size=6)
    drift, gain = output_affine_batch(dyn, pose[None], rate[None])
    return drift, gain, dyn.params.tension_max


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), weights=st.lists(st.floats(-1, 1), min_size=6, max_size=6))
def test_exact_constraints_map_into_tension_bounds_and_box_contains_them(seed, weights):
    drift, gain, umax = _affine_at_random_state(seed)
    lo, hi = np.zeros(6), umax
    # a point of the exact set: v = P + W u for u in the box
    u = lo + (np.asarray(weights) + 1) / 2 * (hi - lo)
    v = drift[0] + gain[0] @ u
    rows, l_exact, h_exact = facets(gain, subset_inverses(gain), drift, lo, hi)
    g = rows[0] @ v
    assert np.all(g >= l_exact[0] - 1e-9) and np.all(g <= h_exact[0] + 1e-9)
    np.testing.assert_allclose(rows[0], np.linalg.inv(gain[0]), atol=1e-12)  # six cables: W^-1
    u_back = distribute("qp", gain[0], v - drift[0], lo, hi).tensions
    assert np.all(u_back >= -1e-9) and np.all(u_back <= umax + 1e-9)
    vmin, vmax = box_bounds(drift, gain, lo, hi)
    assert np.all(v >= vmin[0] - 1e-9) and np.all(v <= vmax[0] + 1e-9)


def _observation(model, seed=0):
    robot = CableRobot(model, CableTask())
    data = mujoco.MjData(model)
    robot.reset(data)
    rng = np.random.default_rng(seed)
    data.qvel[:] = rng.normal(scale=0.2, size=6)
    mujoco.mj_forward(model, data)
    obs = robot.observe(data)
    assert isinstance(obs, CableObservation)
    return obs


@pytest.mark.parametrize("mapping", ["exact", "box"])
def test_osqp_solution_matches_an_independent_solver(model, mapping):
    """The same QP solved by CasADi's qpOASES (an active-set method): first tensions agree
    to 1e-4 of their size."""
    dyn = CableRobotDynamics.from_model(model)
    ctrl = IolLmpcController(
        dyn, IolLmpcSettings(horizon=5, mapping=mapping, eps=1e-9, max_iter=20000, qp_solver="osqp"), 0.01
    )
    obs = _observation(model)
    result = ctrl.step(obs)
    assert result.status == Status.OK and result.detail == "solved"
    # rebuild the QP data exactly as the controller did on its first tick
    ctrl.reset(None)
    xi0 = np.concatenate([obs.pose, obs.pose_rate])
    xi_ref, v_ref = ctrl._targets(obs.t, obs.reference)
    states = ctrl._horizon_states(xi0)
    drift, gain = output_affine_batch(dyn, states[:, :6], states[:, 6:])
    qp = ctrl.qp
    q, _ = qp.objective_terms(xi0, xi_ref, v_ref, ctrl.v_prev)
    if mapping == "exact":
        rows, lo, hi = facets(gain, subset_inverses(gain), drift, ctrl.u_lo, ctrl.u_hi)
        a = np.zeros((30, 30))
        for j in range(5):
            a[6 * j : 6 * j + 6, 6 * j : 6 * j + 6] = rows[j]
    else:
        lo, hi = box_bounds(drift, gain, ctrl.u_lo, ctrl.u_hi)
        a = np.eye(30)
    lo, hi = lo.ravel(), hi.ravel()
    solver = ca.conic(
        "qp",
        "qpoases",
        {"h": ca.DM(qp.hessian).sparsity(), "a": ca.DM(a).sparsity()},
        {"printLevel": "none", "error_on_fail": True},
    )
    sol = solver(h=qp.hessian, g=q, a=a, lba=lo, uba=hi)
    x_ref = np.asarray(sol["x"]).ravel()
    ctrl2 = IolLmpcController(
        dyn, IolLmpcSettings(horizon=5, mapping=mapping, eps=1e-9, max_iter=20000, qp_solver="osqp"), 0.01
    )
    res = ctrl2.step(obs)
    u_ref = tensions(drift[0], gain[0], x_ref[:6])
    np.testing.assert_allclose(res.command, u_ref, atol=1e-4 * np.max(np.abs(u_ref)))


def test_reference_derivatives_are_consistent():
    ref = PaperReference()
    t = np.linspace(0, 5, 11)
    h = 1e-6
    p1, r1, a1 = ref.sample(t)
    p2, r2, _ = ref.sample(t + h)
    np.testing.assert_allclose((p2 - p1) / h, r1, atol=1e-5)
    np.testing.assert_allclose((r2 - r1) / h, a1, atol=1e-5)


def _run(tmp_path, *args):
    out = tmp_path / "run"
    assert main(["run", *args, "--out", str(out), "--quiet"]) == 0
    return json.loads((out / "metrics.json").read_text())


@pytest.mark.slow
def test_cable_seed_closed_loop_meets_the_figures(nominal_cable_seed):
    m = nominal_cable_seed.metrics
    assert m["tension_violation_ticks"] == 0
    assert m["position_rms_settled_m"] == pytest.approx(5.18e-5, rel=0.1)  # the README's 0.052 mm
    assert m["position_max_settled_m"] == pytest.approx(1.96e-4, rel=0.1)  # and its 0.20 mm
    assert m["orientation_rms_rad"] < np.deg2rad(0.2)
    assert 0 <= m["tension_applied_min_N"] and m["tension_applied_max_N"] <= 100 + 1e-9
    assert m["solver_failures"] == 0


@pytest.mark.slow
def test_box_mapping_completes_and_reports_violations(tmp_path):
    m = _run(tmp_path, "cable-seed", "--set", "controller.mapping=box")
    assert m["completed"]
    # the box mapping ignores the coupling of the outputs: some requests leave [0, umax]
    # (measured: 24 of 500 ticks, down to -37 N), and the plant clamps them
    assert m["tension_violation_ticks"] > 0 and m["tension_requested_min_N"] < 0
    assert m["tension_applied_min_N"] >= 0


@pytest.mark.slow
def test_tight_bounds_stay_inside_with_exact_mapping(tmp_path):
    m = _run(tmp_path, "cable-seed-tight")
    assert m["completed"]
    assert m["tension_violation_ticks"] == 0
    assert m["tension_requested_max_N"] <= 50 + 1e-6
    assert m["position_rms_m"] < 0.5


@pytest.mark.slow
@pytest.mark.parametrize(
    "sets",
    [
        ["plant.mass=12"],
        ["plant.mass=8"],
        ["plant.mass=12", "plant.inertia=0.546,0.546,1.079", "plant.anchor_noise=0.005"],
    ],
)
def test_offset_free_under_mismatch_settles_within_a_millimetre(tmp_path, sets):
    args = [a for s in sets for a in ("--set", s)]
    m = _run(tmp_path, "cable-seed", *args)
    assert m["position_rms_settled_m"] < 1e-3
    assert m["tension_violation_ticks"] == 0
    without = _run(tmp_path, "cable-seed", *args, "--set", "controller.offset_free=false")
    if "plant.mass=12" in sets:  # the offset that the observer removes
        assert without["position_rms_settled_m"] > 0.02


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["iol-pd", "ctc-tdqp"])
def test_baselines_track_inside_the_bounds(tmp_path, controller):
    m = _run(tmp_path, "cable-seed", "--controller", controller)
    assert m["tension_violation_ticks"] == 0
    assert m["position_rms_settled_m"] < 1e-3
    heavy = _run(tmp_path, "cable-seed", "--controller", controller, "--set", "plant.mass=12")
    assert heavy["position_rms_settled_m"] < 1e-3  # the integral removes the mass offset


def test_reported_cost_is_the_whole_objective_of_eq_11():
    """OSQP's objective plus the constant term equals eq. (11) evaluated from its definition."""
    from controllers.cable.lmpc_qp import CondensedLmpc

    qp = CondensedLmpc(0.01, 25, 100.0, 1.0, 0.01, 1.0)
    rng = np.random.default_rng(0)
    xi0, xi_ref = rng.normal(size=12), rng.normal(size=(25, 12))
    v_ref, v_prev, v = rng.normal(size=(25, 6)), rng.normal(size=6), rng.normal(size=150)
    err = qp.phi @ xi0 + qp.gamma @ v - xi_ref.ravel()
    steps = qp.diff @ v - np.concatenate([v_prev, np.zeros(144)])
    direct = (
        err @ qp.qbar @ err + (v - v_ref.ravel()) @ qp.sbar @ (v - v_ref.ravel()) + steps @ qp.rbar @ steps
    )
    q, constant = qp.objective_terms(xi0, xi_ref, v_ref, v_prev)
    assert 0.5 * v @ qp.hessian @ v + q @ v + constant == pytest.approx(direct, rel=1e-12)
