"""Robot adapter of the 6-cable robot: observation, command -> ctrl, trace row, display."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import mujoco
import numpy as np

from cablesim.errors import ControllerError
from cablesim.protocol import Display, Marker, OverlayLine, Panel, Series
from cablesim.robots.cable.dynamics import N_CABLES, CableRobotDynamics
from cablesim.robots.cable.reference import make_reference
from cablesim.robots.cable.settings import SCENARIOS, CablePlant, CableTask, edit_plant, edit_task
from cablesim.rotations import (
    free_joint_pose,
    orientation_error,
    quat_from_euler,
    quat_from_rotation,
    rotation_from_euler,
)

# Six hues that read on rerun's dark and light backgrounds alike.
CABLE_COLORS = ((70, 140, 230), (245, 140, 40), (60, 180, 90), (230, 80, 70), (170, 120, 220), (40, 190, 200))
BOUND_COLOR = (150, 150, 150)
SETTLED_ERROR_DEGRADED_M = 0.01  # run health: settled position error over this is "degraded"
SETTLED_ERROR_FAILED_M = 1.0  # and over this "failed"

TRACE_SCHEMA = {
    "pose": "platform pose [x, y, z, roll, pitch, yaw] (m, rad), Z-Y-X Euler angles",
    "pose_ref": "reference pose at the tick (m, rad)",
    "position_error": "|position - reference position| (m)",
    "orientation_error": "angle of the rotation from the reference orientation (rad)",
    "tension": "cable tensions from the tendon force sensors (N)",
    "const_umax": "upper tension bound of each cable (N), the motors' ctrlrange",
    "const_settle_time": "settled metrics count from this time on (s)",
}

DISPLAY = Display(
    panels=(
        Panel(
            "/tension",
            "cable tensions (N)",
            tuple(
                Series(f"/tension/cable_{i + 1}", f"cable {i + 1}", "tension", i, c)
                for i, c in enumerate(CABLE_COLORS)
            )
            + (
                Series("/tension/bounds/min", "bound", color=BOUND_COLOR, value=0.0),
                Series("/tension/bounds/max", "bound", "const_umax", color=BOUND_COLOR),
            ),
        ),
        Panel(
            "/tracking",
            "tracking error (mm, mrad)",
            (
                Series("/tracking/position_error", "position (mm)", "position_error", 0, (230, 80, 70), 1e3),
                Series(
                    "/tracking/orientation_error",
                    "orientation (mrad)",
                    "orientation_error",
                    0,
                    (70, 140, 230),
                    1e3,
                ),
            ),
        ),
    ),
    markers=(
        Marker("/world/reference/pose", "pose_ref", (250, 200, 40), 0.025, video=True),
        Marker("/world/platform_trail", "pose", (230, 80, 70), 0.004, trail=True),
    ),
    overlay=(
        OverlayLine("position error {:7.2f} mm", "position_error", 0, 1e3),
        OverlayLine("tensions {:5.1f} .. {:5.1f} N", "tension", reduce="min..max"),
    ),
    video_camera="workspace",
    eye=(3.4, -3.6, 3.0),
    look_at=(0.0, 0.0, 1.2),
    tendon_tension="tension",
    tension_limit="const_umax",
)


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
    reference: object  # has .sample(times) -> (pose, rate, acc), for a preview
    pose_ref: np.ndarray  # the reference pose at t (sampled once, read by the trace too)


class CableRobot:
    """Adapter between MjData and a cable-robot controller."""

    name = "cable"
    Plant = CablePlant
    Task = CableTask
    display = DISPLAY
    trace_schema = TRACE_SCHEMA
    scenarios = SCENARIOS

    @classmethod
    def model_path(cls) -> Path:
        return Path(str(resources.files("cablesim.models").joinpath("cable_robot.xml")))

    @classmethod
    def edit_spec(cls, spec, task: CableTask, plant: CablePlant | None, rng) -> None:
        edit_task(spec, task)
        if plant is not None:
            edit_plant(spec, plant, rng)

    @classmethod
    def analytic_model(cls, model: mujoco.MjModel) -> CableRobotDynamics:
        return CableRobotDynamics.from_model(model)

    def __init__(self, model: mujoco.MjModel, task: CableTask):
        self.model = model
        self.task = task
        self.reference = make_reference(task.reference)
        self.umax = CableRobotDynamics.from_model(model).params.tension_max
        adr = [model.sensor(f"tension_{i + 1}").adr[0] for i in range(N_CABLES)]
        contiguous = adr == list(range(adr[0], adr[0] + N_CABLES))
        self._tension = slice(adr[0], adr[0] + N_CABLES) if contiguous else adr

    def reset(self, data: mujoco.MjData) -> None:
        mujoco.mj_resetData(self.model, data)
        pose = np.asarray(self.task.initial_pose)
        data.qpos[:3] = pose[:3]
        data.qpos[3:7] = quat_from_rotation(rotation_from_euler(pose[3:]))
        data.qvel[:] = 0.0
        mujoco.mj_forward(self.model, data)

    def observe(self, data: mujoco.MjData) -> CableObservation:
        pose, rate, rot, omega = free_joint_pose(data.qpos, data.qvel)
        t = float(data.time)
        return CableObservation(
            t=t,
            pose=pose,
            pose_rate=rate,
            position=pose[:3],
            rotation=rot,
            velocity=rate[:3],
            omega=omega,
            reference=self.reference,
            pose_ref=self.reference.pose_at(t),
        )

    def apply(self, data: mujoco.MjData, command: np.ndarray) -> np.ndarray:
        """Requested tensions -> data.ctrl, clamped to [0, umax]: a cable never pushes."""
        command = np.asarray(command, dtype=float)
        if command.shape != (N_CABLES,) or not math.isfinite(command.sum()):  # a NaN or inf anywhere
            raise ControllerError(f"cable controller returned an unusable command: {command}")
        ctrl = data.ctrl
        np.minimum(np.maximum(command, 0.0, out=ctrl), self.umax, out=ctrl)  # ufuncs: no np.clip wrapper
        return ctrl.copy()

    def trace_row(self, data: mujoco.MjData, obs: CableObservation) -> dict:
        ref = obs.pose_ref
        return {
            "pose": obs.pose,
            "pose_ref": ref,
            "position_error": math.dist(obs.position.tolist(), ref[:3].tolist()),
            "orientation_error": orientation_error(data.qpos[3:7], quat_from_euler(ref[3:])),
            "tension": data.sensordata[self._tension].copy(),
        }

    def constants(self) -> dict[str, np.ndarray]:
        return {"const_umax": self.umax.copy(), "const_settle_time": np.asarray(float(self.task.settle_time))}

    def prediction_points(self, obs: CableObservation, prediction: np.ndarray) -> np.ndarray:
        """The predicted poses' positions."""
        return np.asarray(prediction, dtype=float)[:, :3]

    def static_paths(self, duration: float) -> dict[str, np.ndarray]:
        pose, _, _ = self.reference.sample(np.linspace(0.0, duration, 400))
        return {"/world/reference/path": pose[:, :3]}

    @classmethod
    def metrics(cls, trace: Mapping[str, np.ndarray]) -> dict:
        t = trace["t"]
        if t.size == 0:
            return {}
        pos_err = trace["position_error"]
        settled = t >= float(trace["const_settle_time"])
        cmd = trace["command"]
        umax = trace["const_umax"]
        violations = np.any((cmd < -1e-6) | (cmd > umax + 1e-6), axis=1)
        return {
            "position_rms_m": _rms(pos_err),
            "position_rms_settled_m": _rms(pos_err[settled]) if settled.any() else None,
            "position_max_settled_m": float(pos_err[settled].max()) if settled.any() else None,
            "orientation_rms_rad": _rms(trace["orientation_error"]),
            "tension_requested_min_N": float(cmd.min()),
            "tension_requested_max_N": float(cmd.max()),
            "tension_violation_ticks": int(violations.sum()),
            "tension_applied_min_N": float(trace["ctrl"].min()),
            "tension_applied_max_N": float(trace["ctrl"].max()),
            "umax_N": float(umax.max()),
        }

    @classmethod
    def health(cls, metrics: dict) -> list[tuple[str, str]]:
        """Tension requests outside the bounds (clamped by the plant); a settled position error
        over 1 cm (degraded) or 1 m (failed)."""
        out = []
        if metrics.get("tension_violation_ticks"):
            out.append(
                (
                    "degraded",
                    f"{metrics['tension_violation_ticks']} ticks requested tensions "
                    "outside [0, umax] (clamped)",
                )
            )
        worst = metrics.get("position_max_settled_m")
        if worst is not None and worst > SETTLED_ERROR_FAILED_M:
            out.append(("failed", f"settled position error up to {worst:.3g} m"))
        elif worst is not None and worst > SETTLED_ERROR_DEGRADED_M:
            out.append(("degraded", f"settled position error up to {worst * 1e3:.3g} mm"))
        return out

    @classmethod
    def figures(cls, trace, metrics: dict, out: Path) -> list[Path]:
        from cablesim.robots.cable.figures import cable_figures

        return cable_figures(trace, metrics, out)


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))
