"""The one-way data flow and its seams: events in their tick, metrics from the trace alone,
the standalone MJCF, every model under random controls, and the small pieces no closed loop
exercises (hold, zero, the steady-state target, the hard-terminal fallback, the CSV reference,
plant perturbations)."""

import json

import mujoco
import numpy as np
import pytest

from cablesim.api import assignments
from cablesim.cli import main
from cablesim.model_files import compile_spec, load_spec
from cablesim.protocol import Status
from cablesim.robots import available_robots, load_robot
from cablesim.robots.brachiation.dynamics import chain_from_model, energy
from cablesim.robots.brachiation.settings import PAPER_AS_WRITTEN
from cablesim.robots.cable.reference import CsvReference, EndingReference, PaperReference
from cablesim.sinks.trace import metrics_from_trace
from controllers.cable.lmpc_qp import double_integrator, steady_state_target


def run_cli(tmp_path, *args):
    out = tmp_path / "run"
    assert main(["run", *args, "--out", str(out), "--quiet"]) == 0
    return np.load(out / "trace.npz"), json.loads((out / "metrics.json").read_text())


# the paper scenario as written on the default robot: a grasp at 0.606 s
SIM_AS_WRITTEN = [f"--set={s}" for s in assignments(PAPER_AS_WRITTEN)]


def test_last_interval_event_reaches_the_trace(tmp_path):
    """The sim-2 grasp at 0.606 s happens in the last control interval of a 0.7 s run."""
    trace, metrics = run_cli(tmp_path, "brachiation-sim2", "--duration", "0.7", *SIM_AS_WRITTEN)
    grasp_t = [e["t"] for e in metrics["events"] if e["kind"] == "grasp" and e["t"] > 0]
    assert grasp_t and abs(grasp_t[0] - 0.606) < 0.01
    kinds = list(trace["event_kind"])
    assert kinds == ["grasp", "release"]  # the new hand grasps, the other lets go
    period = metrics["period_s"]
    # each event sits in the tick whose physics interval holds its time
    np.testing.assert_array_equal(trace["event_tick"], np.floor(trace["event_t"] / period + 1e-9))
    assert trace["event_tick"].max() == trace["t"].size - 1


@pytest.mark.parametrize("scenario, duration", [("cable-seed", "0.5"), ("brachiation-sim2", "0.7")])
def test_metrics_recomputed_from_the_saved_trace_equal_metrics_json(tmp_path, scenario, duration):
    trace, metrics = run_cli(tmp_path, scenario, "--duration", duration)
    recomputed = json.loads(json.dumps(metrics_from_trace(trace)))
    assert recomputed == metrics


def test_standalone_brachiation_mjcf_has_the_documented_friction():
    """The shipped file alone (no adapter): qfrc_passive = -Fv(theta_dot) with Fv read by the
    analytic model, and the hand-2 tendons carry none."""
    robot = load_robot("brachiation")
    model = compile_spec(robot.model_spec())
    data = mujoco.MjData(model)
    rng = np.random.default_rng(3)
    names = ("theta1", "theta2", "theta3")
    dofs = [model.joint(n).dofadr[0] for n in names]
    data.qpos[[model.joint(n).qposadr[0] for n in names]] = (-3 * np.pi / 4, -np.pi / 2, np.pi / 4)
    data.qvel[dofs] = rng.normal(0.0, 2.0, 3)
    mujoco.mj_forward(model, data)
    fv = np.array(chain_from_model(model, 1).damping) * data.qvel[dofs]
    np.testing.assert_allclose(data.qfrc_passive[dofs], -fv, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(fv / data.qvel[dofs], 0.05)  # the documented 0.05 N m s/rad
    assert np.all(model.tendon_damping == 0.0)


@pytest.mark.parametrize("name", sorted(available_robots()))
def test_every_model_takes_random_controls_without_a_warning(name):
    """mujoco_menagerie's check: random controls over the full control range, 2 s."""
    model = compile_spec(load_robot(name).model_spec())
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    while data.time < 2.0:
        data.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(model, data, 20)
    assert all(w.number == 0 for w in data.warning), [w.number for w in data.warning]
    assert np.all(np.isfinite(data.qpos))


def test_hold_keeps_the_platform_at_rest(tmp_path):
    """hold commands zero acceleration through the analytic model: MuJoCo keeps the pose."""
    trace, metrics = run_cli(tmp_path, "cable-seed", "--controller", "hold", "--duration", "1")
    drift = np.abs(trace["qpos"] - trace["qpos"][0]).max()
    assert drift < 1e-8
    assert metrics["tension_violation_ticks"] == 0 and trace["ctrl"].min() > 0


def test_zero_torque_swing_loses_energy_to_friction(tmp_path):
    trace, metrics = run_cli(tmp_path, "brachiation-sim1", "--controller", "zero", "--duration", "2")
    assert metrics["grasps"] == 0 and np.all(trace["ctrl"] == 0.0)
    robot = load_robot("brachiation")
    model = compile_spec(load_spec(robot.model_path(robot.Task(robot_model="paper"))))  # sim 1's robot
    chain = chain_from_model(model, 1)
    e = np.array([energy(chain, th, dth) for th, dth in zip(trace["theta"], trace["theta_dot"], strict=True)])
    assert e[-1] < e[0] - 1e-3
    assert np.max(np.diff(e)) < 1e-4  # friction only takes energy out


def test_steady_state_target_matches_its_closed_form():
    """Eq. (15) on the double-integrator chain: the only steady state at y_sp is at rest with
    v = 0, whatever input the target would prefer."""
    a, b = double_integrator(0.01)
    y_sp = np.array([0.3, -0.2, 1.1, 0.01, -0.02, 0.03])
    xi_d, v_d = steady_state_target(a, b, y_sp, u_des=np.full(6, 5.0), qs=2.0)
    np.testing.assert_allclose(xi_d, np.concatenate([y_sp, np.zeros(6)]), atol=1e-10)
    np.testing.assert_allclose(v_d, 0.0, atol=1e-10)


def test_hard_terminal_falls_back_to_the_soft_problem_where_infeasible(tmp_path):
    """A 3-stage horizon cannot reach the reference's terminal state from the start pose: those
    ticks solve the soft problem (status softened, not a failure) and stay inside the bounds."""
    trace, metrics = run_cli(
        tmp_path,
        "cable-seed",
        "--duration",
        "0.3",
        "--set",
        "controller.terminal=hard",
        "--set",
        "controller.horizon=3",
    )
    status = list(trace["status"])
    assert status.count(Status.SOFTENED) > 0
    assert metrics["solver_failures"] == 0 and metrics["tension_violation_ticks"] == 0


def test_csv_reference_interpolates_and_holds(tmp_path):
    paper = PaperReference()
    t = np.linspace(0.0, 5.0, 501)
    pose, _, _ = paper.sample(t)
    path = tmp_path / "ref.csv"
    np.savetxt(path, np.column_stack([t, pose]), delimiter=",", header="t,x,y,z,roll,pitch,yaw")
    ref = EndingReference(CsvReference(path), stop_s=0.0)
    probe = np.random.default_rng(1).uniform(0.5, 4.5, 50)
    got, rate, _ = ref.sample(probe)
    want, want_rate, _ = paper.sample(probe)
    np.testing.assert_allclose(got, want, atol=1e-7)
    np.testing.assert_allclose(rate, want_rate, atol=1e-4)
    after, after_rate, after_acc = ref.sample(np.array([6.0, 9.0]))
    np.testing.assert_allclose(after, np.tile(pose[-1], (2, 1)), atol=1e-12)
    assert np.all(after_rate == 0.0) and np.all(after_acc == 0.0)


def test_brachiation_plant_perturbation_reaches_the_plant_only():
    from cablesim.runs import prepare

    run = prepare(
        "brachiation-traverse", sets=["plant.arm_mass=1.44", "plant.body_mass=3.3", "plant.friction=0.1"]
    )
    m = run.model
    assert m.body("arm_1").mass[0] == 1.44 and m.body("arm_2").mass[0] == 1.44
    assert m.body("body").mass[0] == 3.3
    assert all(m.joint(n).damping[0] == 0.1 for n in ("theta1", "theta2", "theta3"))
    nominal = run.controller.model.chains[1]
    assert (nominal.m1, nominal.m3, nominal.damping) == (1.2, 3.0, (0.05, 0.05, 0.05))
    assert run.robot.chains[1].m1 == 1.44  # the adapter reads the plant
