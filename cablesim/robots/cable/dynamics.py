r"""Newton-Euler model of a cable robot with m >= 6 cables, paper 000 eq. (1)-(3), read from the
compiled MJCF.

World-frame form of eq. (2), $M \ddot x + C \dot x + D = J u$, with
$\ddot x = [\ddot c; \alpha]$ ($\alpha$ the angular acceleration in the world frame),
$M = \mathrm{diag}(m I, I_w)$, $C \dot x = [0;\ \omega \times I_w \omega]$,
$D = -[m g;\ 0]$ (no external load) and $J = [l_i;\ R b_i \times l_i]$ (a column per cable),
$l_i$ the unit vector from the platform point towards the anchor; $J$ is 6 x m. The
input-output form of section 4, for the output $y = [c; \eta]$ (Z-Y-X Euler angles), is
eq. (4): $\ddot y = P + W u$, $W$ 6 x m.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from cablesim.errors import ModelError
from cablesim.robots.cable import names
from cablesim.rotations import (
    body_inertia,
    euler_rate_matrix,
    euler_rate_matrix_dot,
    euler_rate_matrix_inverse,
    rotation_from_euler,
)

DOF = 6  # the platform's degrees of freedom


def cable_count(model: mujoco.MjModel) -> int:
    """m: the tendons ``cable_1`` .. ``cable_m`` of the model."""
    names_ = {model.tendon(i).name for i in range(model.ntendon)}
    m = 0
    while names.cable(m + 1) in names_:
        m += 1
    return m


def solve_small(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with a x = b for a small dense system: LAPACK's dgesv without numpy.linalg's
    per-call overhead (a fifth of the time at 6 x 6); a singular ``a`` is a LinAlgError."""
    from scipy.linalg.lapack import dgesv  # imported on first use (startup time)

    _, _, x, info = dgesv(a, b)
    if info != 0:
        raise np.linalg.LinAlgError(f"singular system (dgesv info {info})")
    return x


@dataclass(frozen=True)
class CableRobotParameters:
    mass: float
    inertia_body: np.ndarray  # 3x3, about the centre of mass, platform frame
    anchors: np.ndarray  # (m, 3) a_i, world frame
    attachments: np.ndarray  # (m, 3) b_i, platform frame
    gravity: np.ndarray  # 3
    tension_max: np.ndarray  # (m,), upper end of each motor's ctrlrange
    tension_min: np.ndarray  # (m,), lower end of each motor's ctrlrange
    home: np.ndarray  # (3,), the platform's position at t = 0 in the model (its description's start)
    ea: np.ndarray  # (m,) N, each cable's axial stiffness E A (the tendons' user data)
    damping: np.ndarray  # (m,) N s, each cable's damping per unit length

    @property
    def n_cables(self) -> int:
        return len(self.anchors)

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> CableRobotParameters:
        """Read every parameter from the compiled model (the single source of truth)."""
        m = cable_count(model)
        if m < DOF:
            raise ModelError(f"cable robot model has {m} cables (cable_1 ..); a spatial platform needs {DOF}")
        try:
            body = model.body(names.PLATFORM)
            anchors = np.array([model.site(names.anchor(i + 1)).pos for i in range(m)])
            attach = np.array([model.site(names.attachment(i + 1)).pos for i in range(m)])
            ranges = np.array([model.actuator(names.motor(i + 1)).ctrlrange for i in range(m)])
            tendons = [model.tendon(names.cable(i + 1)).id for i in range(m)]
        except KeyError as exc:
            raise ModelError(f"cable robot model lacks an element: {exc}") from exc
        if model.nuser_tendon < 2:
            raise ModelError(
                "cable robot model lacks the tendons' user data (E A, damping): use a description"
            )
        tendon_user = np.asarray(model.tendon_user)[tendons, :2]
        if np.linalg.norm(body.ipos) > 1e-12:
            raise ModelError("platform centre of mass must sit at the origin of the b_i frame")
        return cls(
            mass=float(body.mass[0]),
            inertia_body=body_inertia(model, names.PLATFORM),
            anchors=anchors,
            attachments=attach,
            gravity=np.array(model.opt.gravity),
            tension_max=ranges[:, 1].copy(),
            tension_min=ranges[:, 0].copy(),
            home=np.array(body.pos, dtype=float),
            ea=tendon_user[:, 0].copy(),
            damping=tendon_user[:, 1].copy(),
        )


class CableRobotDynamics:
    """Analytic model of paper 000; all quantities in the world frame unless named otherwise."""

    def __init__(self, params: CableRobotParameters):
        self.params = params
        self._anchor_attach = list(zip(params.anchors.tolist(), params.attachments.tolist(), strict=True))
        self._weight = (-params.mass * params.gravity).tolist()
        self._inertia_body = np.ascontiguousarray(params.inertia_body)
        self._inertia_rows = params.inertia_body.tolist()
        self._inertia_body_inv = np.linalg.inv(params.inertia_body)

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> CableRobotDynamics:
        return cls(CableRobotParameters.from_model(model))

    def without(self, cables) -> CableRobotDynamics:
        """The same platform held by every cable but ``cables`` (indices from 0): the robot
        that is left after they snap."""
        keep = np.setdiff1d(np.arange(self.params.n_cables), np.asarray(cables, dtype=int))
        p = self.params
        return CableRobotDynamics(
            dataclasses.replace(
                p,
                anchors=p.anchors[keep],
                attachments=p.attachments[keep],
                tension_max=p.tension_max[keep],
                tension_min=p.tension_min[keep],
                ea=p.ea[keep],
                damping=p.damping[keep],
            )
        )

    def cable_vectors(self, position: np.ndarray, rot: np.ndarray) -> np.ndarray:
        r"""$T_i = a_i - R b_i - c$, one row per cable (section 2)."""
        p = self.params
        return p.anchors - (rot @ p.attachments.T).T - position

    def cable_lengths(self, position: np.ndarray, rot: np.ndarray) -> np.ndarray:
        return np.linalg.norm(self.cable_vectors(position, rot), axis=1)

    def structure_matrix(self, position: np.ndarray, rot: np.ndarray) -> np.ndarray:
        r"""$J$ of eq. (2): column $i$ is $[l_i;\ R b_i \times l_i]$.

        Written with Python floats: for six to ten cables this is a third of the time of the
        same arithmetic on small numpy arrays (it runs every tick)."""
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rot.tolist()
        px, py, pz = position.tolist()
        cols = []
        for (ax, ay, az), (bx, by, bz) in self._anchor_attach:
            wx = r00 * bx + r01 * by + r02 * bz  # R b_i
            wy = r10 * bx + r11 * by + r12 * bz
            wz = r20 * bx + r21 * by + r22 * bz
            vx, vy, vz = ax - wx - px, ay - wy - py, az - wz - pz  # T_i = a_i - R b_i - c
            inv = 1.0 / math.sqrt(vx * vx + vy * vy + vz * vz)
            ux, uy, uz = vx * inv, vy * inv, vz * inv
            cols.append((ux, uy, uz, wy * uz - wz * uy, wz * ux - wx * uz, wx * uy - wy * ux))
        return np.array(cols).T

    def inertia_world(self, rot: np.ndarray) -> np.ndarray:
        return rot @ self.params.inertia_body @ rot.T

    def mass_matrix(self, rot: np.ndarray) -> np.ndarray:
        r"""$M$ of eq. (2), $\mathrm{diag}(m I_3, I_w)$."""
        m = np.zeros((6, 6))
        m[:3, :3] = self.params.mass * np.eye(3)
        m[3:, 3:] = self.inertia_world(rot)
        return m

    def bias(self, rot: np.ndarray, omega: np.ndarray) -> np.ndarray:
        r"""$C \dot x + D$ of eq. (2): $[-m g;\ \omega \times I_w \omega]$."""
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rot.tolist()
        wx, wy, wz = omega.tolist()
        bx = r00 * wx + r10 * wy + r20 * wz  # R^T w: body frame
        by = r01 * wx + r11 * wy + r21 * wz
        bz = r02 * wx + r12 * wy + r22 * wz
        (i00, i01, i02), (i10, i11, i12), (i20, i21, i22) = self._inertia_rows
        lx, ly, lz = (
            i00 * bx + i01 * by + i02 * bz,
            i10 * bx + i11 * by + i12 * bz,
            i20 * bx + i21 * by + i22 * bz,
        )
        hx = r00 * lx + r01 * ly + r02 * lz  # I_w w = R I_b R^T w, in Python floats (every tick)
        hy = r10 * lx + r11 * ly + r12 * lz
        hz = r20 * lx + r21 * ly + r22 * lz
        gx, gy, gz = self._weight
        return np.array([gx, gy, gz, wy * hz - wz * hy, wz * hx - wx * hz, wx * hy - wy * hx])

    def accelerations(self, position, rot, omega, tensions) -> np.ndarray:
        r"""$[\ddot c;\ \alpha]$ from eq. (2)."""
        rhs = self.structure_matrix(position, rot) @ tensions - self.bias(rot, omega)
        return np.linalg.solve(self.mass_matrix(rot), rhs)

    def output_affine(self, pose: np.ndarray, pose_rate: np.ndarray):
        r"""$(P, W)$ with $\ddot y = P + W u$ for $y = [c; \eta]$ (section 4, eq. 4).

        Includes the orientation-rate term: $\ddot\eta = E^{-1}(\alpha - \dot E \dot\eta)$.
        """
        drift, gain = output_affine_batch(self, np.asarray(pose)[None], np.asarray(pose_rate)[None])
        return drift[0], gain[0]


def cable_vectors_batch(params: CableRobotParameters, positions: np.ndarray, rot: np.ndarray):
    """R b_i and T_i = a_i - R b_i - c (section 2) for a batch: positions (n, 3), rotations
    (n, 3, 3) or one (3, 3) for all -> two (n, 3, m) stacks, one column per cable."""
    arm = rot @ params.attachments.T
    arm = arm[None] if arm.ndim == 2 else arm
    return arm, params.anchors.T[None] - arm - positions[:, :, None]


def cable_units_and_moments(params: CableRobotParameters, positions: np.ndarray, rot: np.ndarray):
    """The two row blocks of J (eq. 2) for a batch: l_i and R b_i x l_i, each (n, 3, m)."""
    arm, vec = cable_vectors_batch(params, positions, rot)
    unit = vec / np.sqrt((vec * vec).sum(axis=1, keepdims=True))
    if arm.shape[0] != unit.shape[0]:  # one rotation for every position
        arm = np.broadcast_to(arm, unit.shape)
    return unit, _cross_columns(arm, unit)


def structure_matrix_batch(params: CableRobotParameters, positions: np.ndarray, rot: np.ndarray):
    """J of eq. (2) for a batch, (n, 6, m): column i is [l_i; R b_i x l_i]."""
    return np.concatenate(cable_units_and_moments(params, positions, rot), axis=1)


def output_affine_batch(dyn: CableRobotDynamics, poses: np.ndarray, rates: np.ndarray):
    """Batched :meth:`CableRobotDynamics.output_affine`: (n, 6) poses -> P (n, 6), W (n, 6, m).

    With I_w^-1 = R I_b^-1 R^T, the angular rows are eta_dd = E^-1 (I_w^-1 (moments u - w x I_w w)
    - E_dot eta_dot); E^-1 in closed form (Z-Y-X angles, pitch != +-pi/2)."""
    p = dyn.params
    n = poses.shape[0]
    eta, eta_dot = poses[:, 3:], rates[:, 3:]
    rot = rotation_from_euler(eta)
    e = euler_rate_matrix(eta)
    e_dot = euler_rate_matrix_dot(eta, eta_dot)
    omega = (e @ eta_dot[:, :, None])[:, :, 0]
    unit, moment = cable_units_and_moments(p, poses[:, :3], rot)
    rot_t = np.transpose(rot, (0, 2, 1))
    body_omega = (rot_t @ omega[:, :, None])[:, :, 0]  # I_w w = R I_b R^T w, in the body frame
    gyro = _cross_columns(omega[:, :, None], rot @ (dyn._inertia_body @ body_omega[:, :, None]))
    e_inv = euler_rate_matrix_inverse(eta)
    e_inv_i_w_inv = e_inv @ rot @ dyn._inertia_body_inv @ rot_t
    drift = np.empty((n, 6))
    drift[:, :3] = p.gravity
    drift[:, 3:] = -(e_inv_i_w_inv @ gyro)[:, :, 0] - (e_inv @ (e_dot @ eta_dot[:, :, None]))[:, :, 0]
    w = np.empty((n, 6, p.n_cables))
    w[:, :3, :] = unit / p.mass
    w[:, 3:, :] = e_inv_i_w_inv @ moment
    return drift, w


def _cross_columns(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Column-wise cross products of (n, 3, k) stacks."""
    return np.stack(
        [
            a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
            a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0],
        ],
        axis=1,
    )
