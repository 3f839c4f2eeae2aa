"""Robot adapter of the 6-cable robot: observation, command -> ctrl, plant perturbations."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from cablesim.errors import ControllerError
from cablesim.robots.cable_dynamics import N_CABLES, CableRobotDynamics
from cablesim.robots.reference import make_reference
from cablesim.robots.rotations import (
    euler_from_rotation,
    euler_rate_matrix,
    orientation_error,
    quat_from_rotation,
    rotation_from_euler,
    rotation_from_quat,
)
from cablesim.settings import require


@dataclass(frozen=True)
class CablePlant:
    """Perturbations of the simulated plant; the controller's model stays nominal."""

    mass: float | None = None  # kg; None keeps the MJCF value
    inertia: tuple[float, ...] | None = None  # principal moments (kg m^2)
    anchor_noise: float = 0.0  # std of a seeded random offset of each anchor, per axis (m)

    def __post_init__(self):
        require(self.mass is None or self.mass > 0, "mass must be > 0")
        require(self.inertia is None or (len(self.inertia) == 3 and min(self.inertia) > 0),
                "inertia needs three positive principal moments")
        require(0.0 <= self.anchor_noise <= 0.5, "anchor_noise must be in [0, 0.5] m")


@dataclass(frozen=True)
class CableTask:
    """Initial pose and reference of a cable-robot run."""

    initial_pose: tuple[float, ...] = (-0.1, -0.1, 1.5, 0.002, 0.001, -0.001)
    reference: str = "paper"  # "paper" or a CSV path (t, x, y, z, roll, pitch, yaw)
    settle_time: float = 1.5  # s; metrics "settled" from here on
    umax: float | None = None  # tension limit of every cable (N); None keeps the MJCF ctrlrange

    def __post_init__(self):
        require(len(self.initial_pose) == 6, "initial_pose needs 6 numbers")
        require(self.umax is None or self.umax > 0, "umax must be > 0")
        require(self.settle_time >= 0, "settle_time must be >= 0")


def apply_plant(spec: mujoco.MjSpec, plant: CablePlant, rng: np.random.Generator) -> None:
    """Edit the plant's MjSpec in place (mjlab style: typed config -> MjSpec edits)."""
    body = spec.body("platform")
    if plant.mass is not None:
        body.mass = plant.mass
    if plant.inertia is not None:
        body.inertia = list(plant.inertia)
    if plant.anchor_noise > 0:
        for i in range(N_CABLES):
            site = spec.site(f"anchor_{i + 1}")
            site.pos = np.asarray(site.pos) + rng.normal(0.0, plant.anchor_noise, 3)


def apply_task(spec: mujoco.MjSpec, task: CableTask) -> None:
    """Task settings that change the robot itself (plant and controller model alike)."""
    if task.umax is not None:
        for i in range(N_CABLES):
            spec.actuator(f"tension_{i + 1}").ctrlrange = [0.0, task.umax]


@dataclass
class CableObservation:
    """State the controller may see (world frame), with the reference to track."""

    t: float
    pose: np.ndarray  # [x, y, z, roll, pitch, yaw]
    pose_rate: np.ndarray  # time derivative of pose
    position: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray  # linear velocity of the centre of mass
    omega: np.ndarray  # angular velocity, world frame
    reference: object  # has .sample(times) -> (pose, rate, acc)


class CableRobot:
    """Adapter between MjData and a cable-robot controller."""

    kind = "cable"
    model_name = "cable_robot"
    Plant = CablePlant
    Task = CableTask

    def __init__(self, model: mujoco.MjModel, task: CableTask):
        self.model = model
        self.task = task
        self.dynamics = CableRobotDynamics.from_model(model)
        self.reference = make_reference(task.reference)
        self.umax = self.dynamics.params.tension_max
        self._sensor_adr = [model.sensor(f"tension_{i + 1}").adr[0] for i in range(N_CABLES)]

    def reset(self, data: mujoco.MjData) -> None:
        mujoco.mj_resetData(self.model, data)
        pose = np.asarray(self.task.initial_pose)
        data.qpos[:3] = pose[:3]
        data.qpos[3:7] = quat_from_rotation(rotation_from_euler(pose[3:]))
        data.qvel[:] = 0.0
        mujoco.mj_forward(self.model, data)

    def observe(self, data: mujoco.MjData) -> CableObservation:
        rot = rotation_from_quat(data.qpos[3:7])
        omega = rot @ data.qvel[3:6]  # MuJoCo gives free-joint angular velocity in the body frame
        eta = euler_from_rotation(rot)
        eta_dot = np.linalg.solve(euler_rate_matrix(eta), omega)
        position = data.qpos[:3].copy()
        velocity = data.qvel[:3].copy()
        return CableObservation(
            t=float(data.time),
            pose=np.concatenate([position, eta]),
            pose_rate=np.concatenate([velocity, eta_dot]),
            position=position,
            rotation=rot,
            velocity=velocity,
            omega=omega,
            reference=self.reference,
        )

    def apply(self, data: mujoco.MjData, command: np.ndarray) -> np.ndarray:
        """Requested tensions -> data.ctrl, clamped to [0, umax]: a cable never pushes."""
        command = np.asarray(command, dtype=float)
        if command.shape != (N_CABLES,) or not np.all(np.isfinite(command)):
            raise ControllerError(f"cable controller returned an unusable command: {command}")
        applied = np.clip(command, 0.0, self.model.actuator_ctrlrange[:, 1])
        data.ctrl[:] = applied
        return applied

    def after_physics_step(self, data: mujoco.MjData) -> list[dict]:
        return []

    def trace_row(self, data: mujoco.MjData, obs: CableObservation) -> dict:
        pose_ref, _, _ = self.reference.sample(obs.t)
        return {
            "pose": obs.pose,
            "pose_ref": pose_ref[0],
            "tension": data.sensordata[self._sensor_adr].copy(),
        }

    def metrics(self, trace: dict[str, np.ndarray]) -> dict:
        t = trace["t"]
        if t.size == 0:
            return {}
        pos_err = np.linalg.norm(trace["pose"][:, :3] - trace["pose_ref"][:, :3], axis=1)
        ori_err = np.array(
            [orientation_error(rotation_from_euler(p[3:]), rotation_from_euler(r[3:]))
             for p, r in zip(trace["pose"], trace["pose_ref"], strict=True)]
        )
        settled = t >= self.task.settle_time
        cmd = trace["command"]
        umax = self.model.actuator_ctrlrange[:, 1]
        violations = np.any((cmd < -1e-6) | (cmd > umax + 1e-6), axis=1)
        out = {
            "position_rms_m": _rms(pos_err),
            "position_rms_settled_m": _rms(pos_err[settled]) if settled.any() else None,
            "position_max_settled_m": float(pos_err[settled].max()) if settled.any() else None,
            "orientation_rms_rad": _rms(ori_err),
            "tension_requested_min_N": float(cmd.min()),
            "tension_requested_max_N": float(cmd.max()),
            "tension_violation_ticks": int(violations.sum()),
            "tension_applied_min_N": float(trace["ctrl"].min()),
            "tension_applied_max_N": float(trace["ctrl"].max()),
            "umax_N": float(umax.max()),
        }
        return out


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))
