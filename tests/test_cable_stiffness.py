"""The stiffness analysis against MuJoCo's own forces: the platform on cables made tendon springs
(stiffness k_i, rest length L0_i), K against a central difference of the springs' wrench."""

import mujoco
import numpy as np
import pytest

from cablesim.robots.cable import CablePlant, CableRobot
from cablesim.robots.cable.dynamics import CableRobotDynamics
from cablesim.robots.cable.stiffness import natural_frequencies, stiffness_matrix
from cablesim.rotations import quat_from_euler, rotation_from_euler
from controllers.cable.tension_distribution import distribute


def _spring_model(robot: str, pose: np.ndarray):
    """The robot with each cable a tendon spring stretched to its share of holding ``pose``."""
    spec = CableRobot.model_spec(plant=CablePlant(robot=robot))
    dyn = CableRobotDynamics.from_model(spec.compile())
    p = dyn.params
    rot = _rot(pose)
    jac = dyn.structure_matrix(pose[:3], rot)
    tensions = distribute("qp", jac, dyn.bias(rot, np.zeros(3)), p.tension_min, p.tension_max).tensions
    lengths = dyn.cable_lengths(pose[:3], rot)
    l0 = p.ea * lengths / (p.ea + tensions)
    for i, (k, rest) in enumerate(zip(p.ea / l0, l0, strict=True)):
        tendon = spec.tendon(f"cable_{i + 1}")
        tendon.stiffness = [float(k), 0.0, 0.0]
        tendon.springlength = [0.0, float(rest)]  # a dead band: the spring pulls only beyond L0
    return spec.compile(), dyn, tensions


def _wrench(model, data, qpos):
    """The springs' wrench on the platform, world frame: force and torque about the COM."""
    data.qpos[:] = qpos
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, data.qpos[3:7])
    force = data.qfrc_passive[:3].copy()
    return np.concatenate([force, rot.reshape(3, 3) @ data.qfrc_passive[3:6]])


@pytest.mark.parametrize("robot, pose", [("seed", [-0.1, -0.1, 1.5, 0.05, -0.03, 0.1]),
                                         ("ipanema2", [-1.0, 1.0, 2.0, 0.0, 0.02, 0.0])])  # fmt: skip
def test_stiffness_equals_a_difference_of_mujocos_spring_forces(robot, pose):
    pose = np.asarray(pose)
    model, dyn, tensions = _spring_model(robot, pose)
    data = mujoco.MjData(model)
    base = np.concatenate([pose[:3], quat_from_euler(pose[3:])])
    wrench = _wrench(model, data, base)
    held = dyn.structure_matrix(pose[:3], _rot(pose)) @ tensions
    np.testing.assert_allclose(wrench, held, atol=1e-6)  # the springs pull with the tensions
    h = 1e-6
    fd = np.zeros((6, 6))
    for j in range(6):
        out = []
        for sign in (1.0, -1.0):
            q = base.copy()
            if j < 3:
                q[j] += sign * h
            else:
                turn = np.zeros(4)
                mujoco.mju_axisAngle2Quat(turn, np.eye(3)[j - 3], sign * h)
                mujoco.mju_mulQuat(q[3:7], turn, base[3:7])  # a rotation about the world axis
            out.append(_wrench(model, data, q))
        fd[:, j] = -(out[0] - out[1]) / (2 * h)
    k, cables, geometric = stiffness_matrix(dyn, pose, tensions)
    np.testing.assert_allclose(k, fd, rtol=0, atol=1e-5 * np.abs(fd).max())
    np.testing.assert_allclose(cables, cables.T, atol=1e-9 * np.abs(cables).max())
    assert np.abs(geometric).max() < 1e-2 * np.abs(cables).max()  # stiff cables: K is mostly theirs


def _rot(pose):
    return rotation_from_euler(np.asarray(pose[3:], dtype=float))


def test_natural_frequency_of_a_translation_is_sqrt_k_over_m():
    """A platform whose stiffness is k along x alone, mass m: its x mode at sqrt(k / m) / 2 pi."""
    dyn = CableRobotDynamics.from_model(CableRobot.model_spec().compile())
    k = np.diag([4.0e5, 1e9, 1e9, 1e9, 1e9, 1e9])
    freqs = natural_frequencies(dyn, np.zeros(6), k)
    assert freqs[0] == pytest.approx(np.sqrt(4.0e5 / dyn.params.mass) / (2 * np.pi), rel=1e-12)


def test_stiffness_command_writes_what_the_analysis_computes(tmp_path, cablesim_cli):
    import json

    proc = cablesim_cli("stiffness", "cable-tour", "--set", "plant.robot=ipanema2", "--resolution", "4",
                        "--out", str(tmp_path / "s"))  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((tmp_path / "s" / "stiffness.json").read_text())
    dyn = CableRobotDynamics.from_model(CableRobot.model_spec(plant=CablePlant(robot="ipanema2")).compile())
    pose, tensions = np.array(doc["pose"]), np.array(doc["tensions_N"])
    np.testing.assert_allclose(doc["stiffness"], stiffness_matrix(dyn, pose, tensions)[0])
    freqs = np.array(doc["natural_frequencies_hz"])
    assert np.all(freqs > 0) and np.all(np.diff(freqs) >= 0)
    assert (tmp_path / "s" / "stiffness_slices.png").is_file()


def test_stiffness_refuses_a_pose_no_tensions_hold(tmp_path, cablesim_cli):
    proc = cablesim_cli(
        "stiffness", "cable-seed", "--pose", "1.1,-1.9,2.9,0,0,0", "--out", str(tmp_path / "s")
    )
    assert proc.returncode == 2 and "no bounded tensions hold" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
