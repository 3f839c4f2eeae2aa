"""Rotations and rigid-body helpers shared by the robots, their controllers and the tests.

Orientation as Z-Y-X Euler angles (roll, pitch, yaw), ``R = Rz(yaw) Ry(pitch)
Rx(roll)``; the pose vector is ``[x, y, z, roll, pitch, yaw]`` and ``omega_world = E(eta)
eta_dot``. The Euler functions take one angle triple (3,) or a stack (n, 3).
MuJoCo quaternions are w-x-y-z.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np


def rotation_from_euler(eta: np.ndarray) -> np.ndarray:
    """R(eta): (3,) -> (3, 3) or (n, 3) -> (n, 3, 3)."""
    eta = np.asarray(eta, dtype=float)
    if eta.shape == (3,):  # one rotation: scalar math, no array machinery (it runs every tick)
        cr, sr = math.cos(eta[0]), math.sin(eta[0])
        cp, sp = math.cos(eta[1]), math.sin(eta[1])
        cy, sy = math.cos(eta[2]), math.sin(eta[2])
        return np.array(
            [
                [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                [-sp, cp * sr, cp * cr],
            ]
        )
    r, p, y = eta[..., 0], eta[..., 1], eta[..., 2]
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    out = np.empty(eta.shape[:-1] + (3, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 0, 2] = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
    out[..., 1, 0], out[..., 1, 1], out[..., 1, 2] = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
    out[..., 2, 0], out[..., 2, 1], out[..., 2, 2] = -sp, cp * sr, cp * cr
    return out


def euler_rates(eta: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """eta_dot = E(eta)^-1 omega_world in closed form (singular at pitch = +-pi/2)."""
    return np.array(_euler_rates(eta, float(omega[0]), float(omega[1]), float(omega[2])))


def _euler_rates(eta, wx: float, wy: float, wz: float) -> tuple[float, float, float]:
    cp, sp = math.cos(eta[1]), math.sin(eta[1])
    cy, sy = math.cos(eta[2]), math.sin(eta[2])
    roll_dot = (cy * wx + sy * wy) / cp
    return roll_dot, -sy * wx + cy * wy, wz + sp * roll_dot


def euler_rate_matrix(eta: np.ndarray) -> np.ndarray:
    """E(eta) with omega_world = E eta_dot."""
    eta = np.asarray(eta, dtype=float)
    p, y = eta[..., 1], eta[..., 2]
    cp, sp, cy, sy = np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    e = np.zeros(eta.shape[:-1] + (3, 3))
    e[..., 0, 0], e[..., 0, 1] = cp * cy, -sy
    e[..., 1, 0], e[..., 1, 1] = cp * sy, cy
    e[..., 2, 0], e[..., 2, 2] = -sp, 1.0
    return e


def euler_rate_matrix_inverse(eta: np.ndarray) -> np.ndarray:
    """E(eta)^-1 in closed form for a stack of angles (n, 3) -> (n, 3, 3); the scalar form is
    :func:`euler_rates`."""
    cp, sp = np.cos(eta[:, 1]), np.sin(eta[:, 1])
    cy, sy = np.cos(eta[:, 2]), np.sin(eta[:, 2])
    out = np.zeros((eta.shape[0], 3, 3))
    out[:, 0, 0], out[:, 0, 1] = cy / cp, sy / cp
    out[:, 1, 0], out[:, 1, 1] = -sy, cy
    out[:, 2, 0], out[:, 2, 1], out[:, 2, 2] = cy * sp / cp, sy * sp / cp, 1.0
    return out


def euler_rate_matrix_dot(eta: np.ndarray, eta_dot: np.ndarray) -> np.ndarray:
    """Time derivative of E(eta) along eta_dot."""
    eta, eta_dot = np.asarray(eta, dtype=float), np.asarray(eta_dot, dtype=float)
    p, y = eta[..., 1], eta[..., 2]
    dp, dy = eta_dot[..., 1], eta_dot[..., 2]
    cp, sp, cy, sy = np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    e_dot = np.zeros(eta.shape[:-1] + (3, 3))
    e_dot[..., 0, 0], e_dot[..., 0, 1] = -sp * cy * dp - cp * sy * dy, -cy * dy
    e_dot[..., 1, 0], e_dot[..., 1, 1] = -sp * sy * dp + cp * cy * dy, -sy * dy
    e_dot[..., 2, 0] = -cp * dp
    return e_dot


def quat_from_rotation(rot: np.ndarray) -> np.ndarray:
    """MuJoCo w-x-y-z quaternion of a rotation matrix."""
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rot, dtype=float).ravel())
    return quat


def rotation_from_quat(quat: np.ndarray) -> np.ndarray:
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3)


def free_joint_pose(qpos: np.ndarray, qvel: np.ndarray):
    """Pose [x, y, z, roll, pitch, yaw], its rate, R and the world angular velocity of a free
    joint (MuJoCo: position, w-x-y-z quaternion; linear velocity, body-frame angular velocity),
    in scalar arithmetic (it runs every tick). Returns arrays (6,), (6,), (3, 3), (3,)."""
    x, y, z, qw, qx, qy, qz = qpos.tolist()
    vx, vy, vz, bx, by, bz = qvel.tolist()
    r00, r01, r02 = 1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)
    r10, r11, r12 = 2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx)
    r20, r21, r22 = 2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)
    wx = r00 * bx + r01 * by + r02 * bz  # omega_world = R omega_body
    wy = r10 * bx + r11 * by + r12 * bz
    wz = r20 * bx + r21 * by + r22 * bz
    roll, pitch, yaw = math.atan2(r21, r22), -math.asin(min(1.0, max(-1.0, r20))), math.atan2(r10, r00)
    eta = (roll, pitch, yaw)
    pose = np.array([x, y, z, roll, pitch, yaw])
    rate = np.array([vx, vy, vz, *_euler_rates(eta, wx, wy, wz)])
    rot = np.array([[r00, r01, r02], [r10, r11, r12], [r20, r21, r22]])
    return pose, rate, rot, np.array([wx, wy, wz])


def quat_from_euler(eta) -> tuple[float, float, float, float]:
    """w-x-y-z quaternion of R(eta) = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(eta[0] / 2), math.sin(eta[0] / 2)
    cp, sp = math.cos(eta[1] / 2), math.sin(eta[1] / 2)
    cy, sy = math.cos(eta[2] / 2), math.sin(eta[2] / 2)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def orientation_error(quat, quat_ref) -> float:
    """Angle (rad) of the rotation taking ``quat_ref`` to ``quat`` (both w-x-y-z), in the
    well-conditioned form 2 atan2(|v|, |w|) of the relative quaternion."""
    w1, x1, y1, z1 = quat_ref
    w2, x2, y2, z2 = quat.tolist() if isinstance(quat, np.ndarray) else quat
    w = w1 * w2 + x1 * x2 + y1 * y2 + z1 * z2  # conj(quat_ref) * quat
    x = w1 * x2 - x1 * w2 - y1 * z2 + z1 * y2
    y = w1 * y2 + x1 * z2 - y1 * w2 - z1 * x2
    z = w1 * z2 - x1 * y2 + y1 * x2 - z1 * w2
    return 2.0 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w))


def body_inertia(model: mujoco.MjModel, body: str | int) -> np.ndarray:
    """A body's 3x3 inertia about its centre of mass, in the body frame (MuJoCo stores the
    principal moments and the rotation ``body_iquat`` to the principal axes)."""
    b = model.body(body)
    rot = rotation_from_quat(b.iquat)
    return rot @ np.diag(b.inertia) @ rot.T
