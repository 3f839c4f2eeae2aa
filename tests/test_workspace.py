"""The wrench-feasible workspace against an independent linear-programming test (HiGHS),
its convergence as the grid refines, the reference check and the command's bad input."""

import json
import subprocess
import sys

import numpy as np
import pytest

from cablesim.robots.cable import CableRobot
from cablesim.robots.cable import workspace as ws
from cablesim.robots.cable.dynamics import CableRobotDynamics, CableRobotParameters
from cablesim.robots.cable.reference_check import frame_box
from cablesim.robots.cable.settings import CableTask
from cablesim.robots.cable.wrench_workspace import lp_feasible, static_tensions, tension_margin
from cablesim.rotations import rotation_from_euler


def model():
    return CableRobot.model_spec().compile()


@pytest.mark.parametrize(
    "orientation, wrench",
    [((0.0, 0.0, 0.0), np.zeros(6)), ((0.1, -0.05, 0.3), np.array([5.0, -3.0, -20.0, 1.0, 0.5, -2.0]))],
)
def test_feasibility_agrees_with_a_linear_program(orientation, wrench):
    params = CableRobotParameters.from_model(model())
    low, high = frame_box(params)
    points = low + (high - low) * np.random.default_rng(0).random((600, 3))
    structure = ws.structure_batch(params, rotation_from_euler(np.array(orientation)))
    w = ws.required_wrench(params, wrench)
    u, singular = static_tensions(structure, points, w)
    feasible = tension_margin(u, params.tension_max) >= 0
    jac = structure(points)
    lp = np.array([lp_feasible(jac[i], w, params.tension_max) for i in range(len(points))])
    assert not singular.any()
    assert 0.05 < feasible.mean() < 0.95  # both kinds of points are tested
    np.testing.assert_array_equal(feasible, lp)


def test_structure_matrix_is_the_dynamics_one_and_balances_gravity():
    m = model()
    dyn = CableRobotDynamics.from_model(m)
    rot = rotation_from_euler(np.array([0.1, -0.05, 0.3]))
    point = np.array([0.1, -0.2, 1.4])
    jac = ws.structure_batch(dyn.params, rot)(point[None])[0]
    np.testing.assert_allclose(jac, dyn.structure_matrix(point, rot), atol=1e-12)
    u, _ = static_tensions(
        ws.structure_batch(dyn.params, rot), point[None], ws.required_wrench(dyn.params, np.zeros(6))
    )
    np.testing.assert_allclose(u[0], np.linalg.solve(jac, dyn.bias(rot, np.zeros(3))), atol=1e-9)


def test_volume_converges_as_the_grid_refines():
    m = model()
    volumes = [ws.compute(m, (0, 0, 0), np.zeros(6), n)[0].volume for n in (20, 40)]
    assert abs(volumes[0] - volumes[1]) / volumes[1] < 0.01
    box = np.prod(np.subtract(*reversed(frame_box(CableRobotParameters.from_model(m)))))
    assert 0.2 * box < volumes[1] < box


def test_a_heavier_load_shrinks_the_workspace():
    m = model()
    light = ws.compute(m, (0, 0, 0), np.zeros(6), 16)[0]
    heavy = ws.compute(m, (0, 0, 0), np.array([0, 0, -150.0, 0, 0, 0]), 16)[0]
    assert heavy.volume < light.volume
    assert not np.any(heavy.feasible & ~light.feasible)


def test_reference_check_finds_where_the_reference_leaves():
    m = model()
    inside = ws.reference_check(m, CableTask(), 5.0, np.zeros(6))
    assert inside["inside"] and inside["min_margin_N"] > 0
    pulled = ws.reference_check(m, CableTask(), 5.0, np.array([0, 0, -420.0, 0, 0, 0]))
    assert not pulled["inside"]
    assert pulled["first_exit_t_s"] == pulled["outside_intervals_s"][0][0]


def cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "cablesim.cli", *args], capture_output=True, text=True, timeout=300
    )


def test_workspace_command(tmp_path):
    out = tmp_path / "ws"
    proc = cli(
        "workspace", "cable-seed", "--resolution", "12", "--out", str(out), "--rerun", str(out / "ws.rrd")
    )
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "workspace.json").read_text())
    feasible = np.array(doc["feasible"], dtype=bool)
    assert feasible.shape == (12, 12, 12)
    assert doc["volume_m3"] == pytest.approx(feasible.sum() * doc["cell_volume_m3"])
    assert doc["reference"]["inside"] is True
    margin = np.array(
        [[[np.nan if v is None else v for v in row] for row in plane] for plane in doc["margin_N"]]
    )
    np.testing.assert_array_equal(margin >= 0, feasible)
    for name in ("workspace_slices.png", "workspace_3d.png", "ws.rrd"):
        assert (out / name).stat().st_size > 1000
    assert "inside" in proc.stdout


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--resolution", "1"], "at least 2"),
        (["--orientation", "0,1.6,0"], "pitch"),
        (["--orientation", "4,0,0"], "roll and yaw"),
        (["--orientation", "0,0"], "3 comma-separated"),
        (["--wrench", "1,2,nan,0,0,0"], "finite"),
        (["--set", "plant.mass=3"], "only plant.robot"),
    ],
)
def test_workspace_bad_input(tmp_path, args, needle, cablesim_cli):
    proc = cablesim_cli("workspace", "cable-seed", "--out", str(tmp_path / "w"), *args)
    assert proc.returncode == 2
    assert needle in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_workspace_refuses_a_robot_without_it(tmp_path, cablesim_cli):
    proc = cablesim_cli("workspace", "brachiation-sim1", "--out", str(tmp_path / "w"))
    assert proc.returncode == 2 and "has no 'workspace'" in proc.stderr
