"""Orientation parametrization of the cable robot: Z-Y-X Euler angles (roll, pitch, yaw).

``R = Rz(yaw) Ry(pitch) Rx(roll)``; the pose vector is ``[x, y, z, roll, pitch, yaw]``. Its
angular-velocity map is ``omega_world = E(eta) eta_dot`` with ``eta = (roll, pitch, yaw)``.
"""

from __future__ import annotations

import numpy as np


def rotation_from_euler(eta: np.ndarray) -> np.ndarray:
    r, p, y = eta
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def euler_from_rotation(rot: np.ndarray) -> np.ndarray:
    pitch = -np.arcsin(np.clip(rot[2, 0], -1.0, 1.0))
    return np.array([np.arctan2(rot[2, 1], rot[2, 2]), pitch, np.arctan2(rot[1, 0], rot[0, 0])])


def euler_rate_matrix(eta: np.ndarray) -> np.ndarray:
    """E(eta) with omega_world = E eta_dot."""
    _, p, y = eta
    cp, sp, cy, sy = np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([[cp * cy, -sy, 0.0], [cp * sy, cy, 0.0], [-sp, 0.0, 1.0]])


def euler_rate_matrix_dot(eta: np.ndarray, eta_dot: np.ndarray) -> np.ndarray:
    """Time derivative of E(eta) along eta_dot."""
    _, p, y = eta
    _, dp, dy = eta_dot
    cp, sp, cy, sy = np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [-sp * cy * dp - cp * sy * dy, -cy * dy, 0.0],
            [-sp * sy * dp + cp * cy * dy, -sy * dy, 0.0],
            [-cp * dp, 0.0, 0.0],
        ]
    )


def quat_from_rotation(rot: np.ndarray) -> np.ndarray:
    """MuJoCo w-x-y-z quaternion of a rotation matrix."""
    import mujoco

    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rot).ravel())
    return quat


def rotation_from_quat(quat: np.ndarray) -> np.ndarray:
    import mujoco

    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3)


def orientation_error(rot: np.ndarray, rot_ref: np.ndarray) -> float:
    """Angle (rad) of the rotation taking ``rot_ref`` to ``rot``."""
    c = (np.trace(rot_ref.T @ rot) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))
