"""The flexible power line (task.line=flexible): its rest shape, its modes and its settled start
against the taut string's closed forms, computed from MuJoCo's own forces; grasps that hold the
hand to the moving segment; the refusals of bad spans."""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import pytest

import cablesim
from cablesim.errors import SettingsError
from cablesim.robots.brachiation.adapter import BrachiationRobot
from cablesim.robots.brachiation.flexible_line import FlexibleLine
from cablesim.robots.brachiation.lines import chord_height, settled_deflection
from cablesim.robots.brachiation.settings import BrachiationTask

G = 9.81


def compiled(**changes) -> tuple[mujoco.MjModel, BrachiationTask]:
    task = BrachiationTask(line="flexible", **changes)
    spec = mujoco.MjSpec.from_file(str(BrachiationRobot.model_path(task)))
    BrachiationRobot.edit_spec(spec, task, None, None)
    return spec.compile(), task


def line_of(model, task) -> FlexibleLine:
    return FlexibleLine(model, task.span(chord_height(model)))


def node_accelerations(model, line: FlexibleLine, w: np.ndarray, v=None) -> np.ndarray:
    """MuJoCo's qacc of the line's nodes at deflection ``w`` (the robot let go of the line)."""
    data = mujoco.MjData(model)
    data.eq_active[:] = 0
    data.qpos[line.qadr] = w
    if v is not None:
        data.qvel[line.dadr] = v
    mujoco.mj_forward(model, data)
    return data.qacc[line.dadr].copy()


def test_rest_shape_is_the_parabola_in_mujocos_forces():
    """With no bending stiffness the lumped string rests exactly on the parabola at its nodes:
    MuJoCo's springs and gravity balance there."""
    model, task = compiled(line_bending_stiffness=0.0)
    line = line_of(model, task)
    parabola = line.span.parabola(line.x)
    assert np.abs(node_accelerations(model, line, parabola)).max() < 1e-9 * G
    assert parabola.min() == pytest.approx(-task.sag_m, rel=1e-3)  # the nodes straddle mid-span


def test_rest_shape_with_bending_stays_within_its_bound():
    """The default bending stiffness (50 N m^2) moves the rest shape off the parabola by under
    0.05 mm (the model's discretisation is exact at the nodes; this is the stiffness's effect),
    and the solved shape is MuJoCo's equilibrium."""
    model, task = compiled()
    line = line_of(model, task)
    rest = line.static_deflection()
    assert np.abs(node_accelerations(model, line, rest)).max() < 1e-8 * G
    assert np.abs(rest - line.span.parabola(line.x)).max() < 5e-5


def test_first_modes_are_the_taut_strings():
    """Eigenfrequencies of MuJoCo's linearised line (finite differences of its accelerations)
    equal f_n = (n / 2L) sqrt(H / mu) within 1 % for a low-bending line."""
    model, task = compiled(line_bending_stiffness=1.0)
    line = line_of(model, task)
    rest = line.static_deflection()
    n, eps = len(line.x), 1e-6
    base = node_accelerations(model, line, rest)
    a = np.empty((n, n))
    for j in range(n):
        w = rest.copy()
        w[j] += eps
        a[:, j] = (node_accelerations(model, line, w) - base) / eps
    omega = np.sort(np.sqrt(-np.linalg.eigvals(a).real))
    f1 = np.sqrt(task.span(0).tension() / task.line_mass_per_m) / (2 * task.span_m)
    for k in range(3):
        assert omega[k] / (2 * np.pi) == pytest.approx((k + 1) * f1, rel=0.01)


def test_settled_start_is_the_strings_point_load_deflection():
    """The start's settled shape adds the robot's weight P at its grasp: P a (L - a) / (H L)
    below the rest shape under the load (a string with no bending stiffness)."""
    model, task = compiled(line_bending_stiffness=0.0)
    line = line_of(model, task)
    settled = settled_deflection(line, model, 0.0)
    node = line.span.node_at(0.0)
    a = line.x[node] - line.span.first_tower_x
    weight = model.body_subtreemass[model.body("arm_1").id] * G
    drop = weight * a * (task.span_m - a) / (line.span.tension() * task.span_m)
    rest = line.static_deflection()
    assert rest[node] - settled[node] == pytest.approx(drop, rel=1e-9)


def test_the_line_passes_through_the_starting_grasp():
    """The towers are raised so that the settled line holds the robot where the rigid line
    would (the ``line`` body's point)."""
    model, task = compiled()
    line = line_of(model, task)
    data = mujoco.MjData(model)
    data.qpos[line.qadr] = settled_deflection(line, model, 0.0)
    mujoco.mj_kinematics(model, data)
    assert line.height_at(data, 0.0) == pytest.approx(model.body("line").pos[2], abs=1e-12)


def test_a_grasp_holds_the_hand_to_its_moving_segment():
    """Hand 1 hangs from the node under it while a gust moves the line by centimetres: its
    height above the node stays as it was at the grasp, to 1 mm."""
    run = cablesim.run(
        "brachiation-traverse",
        controller="zero",
        duration=3.0,
        settings={"task.line": "flexible", "task.wind_gust": "300@0.2:1"},
    )
    trace = run.trace
    assert np.all(trace["fixed_hand"][:, 0] == 1)
    x = trace["const_line_x"]
    node = int(np.argmin(np.abs(x - trace["hand_1"][0, 0])))
    line_z = trace["line_z"][:, node]
    assert np.ptp(line_z) > 0.01  # the line moved
    offset = trace["hand_1"][:, 1] - line_z
    assert np.abs(offset - offset[0]).max() < 1e-3
    assert run.metrics["line_energy_max_J"] > 0.0


def test_rigid_line_runs_record_no_line_columns():
    run = cablesim.run("brachiation-traverse", controller="zero", duration=0.1)
    assert "line_z" not in run.trace and "line_deflection_max_m" not in run.metrics


@pytest.mark.parametrize(
    ("setting", "needle"),
    [
        ("task.sag_m=0", "task.sag_m"),
        ("task.sag_m=3.5", "task.sag_m"),
        ("task.line_mass_per_m=0", "task.line_mass_per_m"),
        ("task.span_m=0.9", "task.span_m"),
        ("task.tower_distance_m=31", "task.tower_distance_m"),
        ("task.wind_gust=strong", "task.wind_gust"),
    ],
)
def test_bad_spans_are_refused_with_one_line(cablesim_cli, setting, needle):
    short = ["task.tower_distance_m=0.3", "task.line_length=0.5", "task.sag_m=0.05"]
    extra = [a for s in short for a in ("--set", s)] if "span_m" in setting else []
    done = cablesim_cli(
        "run", "brachiation-powerline", "--duration", "0.02", "--quiet", "--set", setting, *extra
    )
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], done.stderr


def test_a_span_shorter_than_the_reach_is_refused():
    task = replace(BrachiationTask(line="flexible"), span_m=0.9, tower_distance_m=0.3, sag_m=0.05)
    spec = mujoco.MjSpec.from_file(str(BrachiationRobot.model_path(task)))
    BrachiationRobot.edit_spec(spec, task, None, None)
    with pytest.raises(SettingsError, match="task.span_m"):
        BrachiationRobot(spec.compile(), task)


@pytest.mark.slow
def test_swing_line_brachiates_on_a_ten_metre_span():
    """The closed loop on a 10 m flexible span (a heavy conductor, 3 kg/m, 0.1 m of sag): at
    least 5 grasps, each caught within the 2 cm band of the line where it was at the catch, each
    connected to the segment under the hand."""
    run = cablesim.run(
        "brachiation-powerline",
        duration=10.0,
        settings={
            "task.span_m": 10.0,
            "task.tower_distance_m": 2.0,
            "task.line_length": 7.0,
            "task.obstacles": (),
            "task.sag_m": 0.1,
            "task.line_mass_per_m": 3.0,
        },
    )
    m = run.metrics
    assert m["grasps"] >= 5
    assert m["catch_line_distance_max_m"] <= 0.02
    x = run.trace["const_line_x"]
    h = x[1] - x[0]
    for e in (e for e in m["events"] if e["kind"] == "grasp" and e["t"] > 0):
        assert abs(e["z"] - e["line_z"]) <= 0.02
        assert np.min(np.abs(x - e["x"])) <= h / 2 + 1e-9  # a segment under the hand


def _pivot_rig(stiffness: float):
    """The robot alone (no grasps) on its root's vertical slide as a spring of ``stiffness``
    that holds its weight at z = 0, root_x held (a huge armature), no friction."""
    spec = mujoco.MjSpec.from_file(str(BrachiationRobot.model_path(BrachiationTask())))
    for eq in list(spec.equalities):
        spec.delete(eq)
    model = spec.compile()
    mass = model.body_subtreemass[model.body("arm_1").id]
    model.jnt_stiffness[model.joint("root_z").id] = stiffness
    model.qpos_spring[model.joint("root_z").qposadr[0]] = mass * G / stiffness
    model.dof_armature[model.joint("root_x").dofadr[0]] = 1e12
    model.dof_damping[:] = 0.0
    model.tendon_damping[:] = 0.0
    return model


def _pivot_derivative(model):
    import casadi as ca

    from cablesim.robots.brachiation.dynamics import chain_from_model
    from cablesim.robots.brachiation.dynamics_symbolic import pivot_state_derivative

    chain = replace(chain_from_model(model, 1), damping=(0.0, 0.0, 0.0))
    x, u, line = ca.SX.sym("x", 8), ca.SX.sym("u"), ca.SX.sym("line", 3)
    f = ca.Function("f", [x, u, line], [pivot_state_derivative(chain, x, u, (line[0], line[1], line[2]))])
    return chain, lambda xv, uv, lv: np.asarray(f(xv, uv, lv)).ravel()


def test_the_pivot_model_equals_mujocos_robot_on_a_spring():
    """The prediction model of a moving line's pivot (a spring under the fixed hand, no line
    mass) against MuJoCo's robot on a sprung vertical slide: the same accelerations, to 1e-9."""
    k = 1500.0
    model = _pivot_rig(k)
    data = mujoco.MjData(model)
    _, f = _pivot_derivative(model)
    q = [model.joint(n).qposadr[0] for n in ("theta1", "theta2", "theta3")]
    d = [model.joint(n).dofadr[0] for n in ("theta1", "theta2", "theta3")]
    zq, zd = model.joint("root_z").qposadr[0], model.joint("root_z").dofadr[0]
    rng = np.random.default_rng(3)
    for _ in range(5):
        theta, rate = rng.uniform(-3, 3, 3), rng.uniform(-2, 2, 3)
        z, z_dot, u = rng.uniform(-0.05, 0.05), rng.uniform(-0.3, 0.3), rng.uniform(-20, 20)
        data.qpos[:], data.qvel[:] = 0.0, 0.0
        data.qpos[q], data.qvel[d], data.qpos[zq], data.qvel[zd] = theta, rate, z, z_dot
        data.ctrl[0] = u
        mujoco.mj_forward(model, data)
        ours = f(np.concatenate([theta, rate, [z, z_dot]]), u, [k, 0.0, 0.0])
        np.testing.assert_allclose(ours[3:6], data.qacc[d], atol=1e-9 * (1 + np.abs(data.qacc[d]).max()))
        assert ours[7] == pytest.approx(data.qacc[zd], abs=1e-9 * (1 + abs(data.qacc[zd])))


def test_the_pivot_model_with_line_mass_conserves_energy():
    """With a line mass m on the pivot, no damping and no torque, the energy
    T = 1/2 theta_dot' D theta_dot + M z_dot J_c theta_dot + (M + m) z_dot^2 / 2 and
    V = V_chain + k z^2 / 2 stays constant along an RK4 integration, to 1e-6 relative."""
    from cablesim.robots.brachiation.dynamics import energy, gravity

    model = _pivot_rig(1500.0)
    chain, f = _pivot_derivative(model)
    mass = chain.m1 + chain.m2 + chain.m3
    line = [1500.0, 0.0, 15.0]

    def total(x):
        jc = gravity(chain, x[:3]) / (chain.g * mass)
        cross = mass * x[7] * (jc @ x[3:6])
        return (
            energy(chain, x[:3], x[3:6])
            + cross
            + 0.5 * (mass + line[2]) * x[7] ** 2
            + 0.5 * line[0] * x[6] ** 2
        )

    x = np.array([-2.0, -1.2, 0.6, 1.0, -0.5, 0.3, 0.02, -0.1])
    start, h = total(x), 1e-4
    for _ in range(5000):  # 0.5 s
        k1 = f(x, 0.0, line)
        k2 = f(x + h / 2 * k1, 0.0, line)
        k3 = f(x + h / 2 * k2, 0.0, line)
        k4 = f(x + h * k3, 0.0, line)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert total(x) == pytest.approx(start, rel=1e-6)
    assert abs(x[6]) > 1e-3  # the pivot moved


def test_a_level_plan_turned_by_the_slope_ends_on_the_sloped_line():
    """Turning theta1 (the chain's absolute angle) by atan(slope) turns the whole chain, so a
    level plan's grasp point turns onto the line through the fixed hand with that slope: the
    turn the travelling controllers give a level plan on a sloped span."""
    from cablesim.robots.brachiation.dynamics import chain_from_model, free_hand_position

    model, _ = compiled()
    chain = chain_from_model(model, 1)
    theta = np.array([-2.4, -1.3, 0.7])
    hand = np.asarray(free_hand_position(chain, theta))
    for slope in (-0.05, 0.03):
        tilt = np.arctan(slope)
        turned = np.asarray(free_hand_position(chain, theta + [tilt, 0.0, 0.0]))
        rotation = np.array([[np.cos(tilt), -np.sin(tilt)], [np.sin(tilt), np.cos(tilt)]])
        np.testing.assert_allclose(turned, rotation @ hand, atol=1e-12)
