"""The cable robot on the MuJoCo plant: its model, settings and scenarios, and the binding that
observes MjData, applies tensions and writes the trace row. Its other jobs are modules of their
own: display, observation, faults (a snapped cable), metrics and health, battery, analyses, and
the MJCF's names."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np

from cablesim.errors import ControllerError
from cablesim.model_files import shipped_model
from cablesim.protocol import RobotBase
from cablesim.robots.cable import battery, names
from cablesim.robots.cable import metrics as cable_metrics
from cablesim.robots.cable.analyses import ANALYSES
from cablesim.robots.cable.display import DISPLAY, SENSING_DISPLAY
from cablesim.robots.cable.dynamics import N_CABLES, CableRobotDynamics
from cablesim.robots.cable.estimation.faults import SensorFaults
from cablesim.robots.cable.failure_metrics import anchor_box
from cablesim.robots.cable.faults import CableFailure
from cablesim.robots.cable.observation import CableObservation
from cablesim.robots.cable.reference import make_reference, reference_positions
from cablesim.robots.cable.settings import SCENARIOS, CablePlant, CableTask, edit_plant, edit_task
from cablesim.rotations import (
    euler_rate_matrix,
    free_joint_pose,
    orientation_error,
    quat_from_euler,
    quat_from_rotation,
    rotation_from_euler,
)

__all__ = ["CableObservation", "CableRobot"]


class CableRobot(RobotBase):
    """Adapter between MjData and a cable-robot controller."""

    name = "cable"
    Plant = CablePlant
    Task = CableTask
    display = DISPLAY
    trace_schema = cable_metrics.TRACE_SCHEMA
    scenarios = SCENARIOS
    gym_tasks = {"cablesim/CableRobot-v0": "cablesim.robots.cable.env_task:CableTrackingTask"}
    robustness = battery.LEVELS  # cablesim robustness (cablesim/sweeps/robustness.py)
    push_body, push_axes = names.PLATFORM, (0, 1, 2)  # plant.push_* pulses: the platform, any direction
    summary_keys = cable_metrics.SUMMARY_KEYS
    sweep_metrics = cable_metrics.SWEEP_METRICS
    wall_clock_metrics = cable_metrics.WALL_CLOCK_METRICS
    metrics = staticmethod(cable_metrics.metrics)
    health = staticmethod(cable_metrics.health)
    robustness_success = staticmethod(battery.robustness_success)
    analyses = ANALYSES

    @classmethod
    def model_path(cls, task=None) -> Path:
        return shipped_model("cable_robot.xml")

    @classmethod
    def edit_spec(cls, spec, task: CableTask, plant: CablePlant | None, rng) -> None:
        edit_task(spec, task)
        if plant is not None:
            edit_plant(spec, plant, rng)

    @classmethod
    def analytic_model(cls, model: mujoco.MjModel) -> CableRobotDynamics:
        return CableRobotDynamics.from_model(model)

    def __init__(
        self,
        model: mujoco.MjModel,
        task: CableTask,
        plant: CablePlant | None = None,
        nominal: mujoco.MjModel | None = None,
        rng: np.random.Generator | None = None,
    ):
        self.model = model
        self.task = task
        self.plant = plant or CablePlant()
        self.reference = make_reference(task)
        params = CableRobotDynamics.from_model(model).params
        self.umax, self.anchors = params.tension_max, params.anchors
        self._tension = _sensor_slice(model, names.TENSION_SENSORS)
        self._length = _sensor_slice(model, names.LENGTH_SENSORS)
        p = self.plant
        self._length_faults = SensorFaults(
            N_CABLES, p.length_noise, p.length_bias, p.encoder_resolution, rng or np.random.default_rng(0)
        )
        self.sensing = None
        self.display = DISPLAY
        if task.sensing == "lengths":
            from cablesim.robots.cable.sensing import LengthSensing  # only then: startup time

            self.sensing = LengthSensing(nominal if nominal is not None else model, task, self._length_faults)
            self.display = SENSING_DISPLAY
        self._rng = rng or np.random.default_rng(0)
        self.failure = CableFailure(model, self.plant.failure())
        self._reset_pending = True

    def reset(self, data: mujoco.MjData) -> None:
        mujoco.mj_resetData(self.model, data)
        pose = np.asarray(self.task.initial_pose)
        data.qpos[:3] = pose[:3]
        data.qpos[3:7] = quat_from_rotation(rotation_from_euler(pose[3:]))
        data.qvel[:] = 0.0
        self.failure.reset()
        mujoco.mj_forward(self.model, data)
        self._reset_pending = True

    def observe(self, data: mujoco.MjData) -> CableObservation:
        true_pose, true_rate, rot, omega = free_joint_pose(data.qpos, data.qvel)
        t = float(data.time)
        pose, rate, estimate, lengths = true_pose, true_rate, None, None
        pose_std = rate_std = None
        if self.sensing is not None or self._length_faults.active:
            # mj_step computes the sensors before it integrates: bring the position-stage
            # sensors (the lengths) to the state at t. The next mj_step recomputes them anyway.
            mujoco.mj_fwdPosition(self.model, data)
            mujoco.mj_sensorPos(self.model, data)
            true_lengths = data.sensordata[self._length].copy()
            if self.sensing is None:
                lengths = self._length_faults.apply(true_lengths)
            else:
                if self._reset_pending:
                    initial = np.asarray(self.task.initial_pose, dtype=float)
                    estimate = self.sensing.reset(true_lengths, t, initial)
                else:
                    estimate = self.sensing.step(true_lengths, t)
                pose, rate, lengths = estimate.pose, estimate.rate, estimate.lengths
                pose_std, rate_std = estimate.pose_std, estimate.rate_std
                rot = rotation_from_euler(pose[3:])
                omega = euler_rate_matrix(pose[3:]) @ rate[3:]
        noise = self.plant.sensor_noise
        if noise > 0:  # plant.sensor_noise: on the pose and its rate the controller sees
            pose = pose + self._rng.normal(0.0, noise, 6)
            rate = rate + self._rng.normal(0.0, noise, 6)
            rot = rotation_from_euler(pose[3:])
            omega = euler_rate_matrix(pose[3:]) @ rate[3:]
            pose_std = np.hypot(noise, np.zeros(6) if pose_std is None else pose_std)
            rate_std = np.hypot(noise, np.zeros(6) if rate_std is None else rate_std)
        if self.failure.watched:  # only a configured failure can slacken a cable
            self.failure.detect(data, data.sensordata[self._tension])
        self._reset_pending = False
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
            true_pose=true_pose,
            lengths=lengths,
            estimate=estimate,
            failed_cables=self.failure.failed.copy() if self.failure.watched else None,
            pose_std=pose_std,
            rate_std=rate_std,
        )

    def apply(self, data: mujoco.MjData, command: np.ndarray) -> np.ndarray:
        """Requested tensions -> data.ctrl, clamped to [0, umax]: a cable never pushes."""
        command = np.asarray(command, dtype=float)
        if command.shape != (N_CABLES,) or not math.isfinite(command.sum()):  # a NaN or inf anywhere
            raise ControllerError(f"cable controller returned an unusable command: {command}")
        ctrl = data.ctrl
        np.minimum(np.maximum(command, 0.0, out=ctrl), self.umax, out=ctrl)  # ufuncs: no np.clip wrapper
        applied = ctrl.copy()
        self.failure.inject(data)  # plant.cable_failure (cablesim/robots/cable/faults.py)
        if self.sensing is not None:  # the filter's known input: the cables not detected slack
            self.sensing.applied(np.where(self.failure.failed, 0.0, applied))
        return applied

    def tick_events(self) -> list[dict]:
        """Events of the tick (a cable failure), taken once."""
        return self.failure.take_events()

    def trace_row(self, data: mujoco.MjData, obs: CableObservation) -> dict:
        ref = obs.pose_ref
        truth = obs.true_pose
        row = {
            "pose": truth,
            "pose_ref": ref,
            "position_error": math.dist(truth[:3].tolist(), ref[:3].tolist()),
            "orientation_error": orientation_error(data.qpos[3:7], quat_from_euler(ref[3:])),
            "tension": data.sensordata[self._tension].copy(),
        }
        if obs.lengths is not None:
            row["lengths"] = obs.lengths
        if obs.failed_cables is not None:
            row["failed_cables"] = obs.failed_cables.astype(float)
        est = obs.estimate
        if est is not None:
            fk_error = pose_difference(est.fk.pose, truth)
            estimate_error = pose_difference(est.pose, truth)
            row.update(
                pose_estimate=est.pose,
                fk_pose=est.fk.pose,
                fk_error=fk_error,
                estimate_error=estimate_error,
                fk_error_norm=math.hypot(*fk_error[:3].tolist()),
                estimate_error_norm=math.hypot(*estimate_error[:3].tolist()),
                fk_iterations=est.fk.iterations,
                fk_ok=est.fk.ok,
                fk_time_s=est.fk_time_s,
            )
        return row

    def constants(self) -> dict[str, np.ndarray]:
        anchors = self.anchors
        return {
            "const_umax": self.umax.copy(),
            "const_settle_time": np.asarray(float(self.task.settle_time)),
            "const_anchor_box": anchor_box(anchors),
        }

    def prediction_points(self, obs: CableObservation, prediction: np.ndarray) -> np.ndarray:
        """The predicted poses' positions."""
        return np.asarray(prediction, dtype=float)[:, :3]

    def check_run(self, duration: float) -> list[str]:
        """The reference over the run: in the anchors' box, and in the wrench-feasible workspace
        as ``task.workspace_check`` says (:func:`~cablesim.robots.cable.reference_check.check_reference`)."""
        from cablesim.robots.cable.reference_check import check_reference

        warning = check_reference(self.model, self.task, duration)
        return [] if warning is None else [warning]

    def static_paths(self, duration: float) -> dict[str, np.ndarray]:
        return {"/world/reference/path": reference_positions(self.reference, duration)}

    @classmethod
    def figures(cls, trace, metrics: dict, out: Path) -> list[Path]:
        from cablesim.robots.cable.figures import cable_figures

        return cable_figures(trace, metrics, out)


def _sensor_slice(model: mujoco.MjModel, prefix: str):
    """The sensordata slice of the six sensors ``PREFIX_1`` .. ``PREFIX_6``."""
    adr = [model.sensor(f"{prefix}_{i + 1}").adr[0] for i in range(N_CABLES)]
    return slice(adr[0], adr[0] + N_CABLES) if adr == list(range(adr[0], adr[0] + N_CABLES)) else adr


def pose_difference(pose: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """pose - truth, the angles wrapped to (-pi, pi]."""
    d = np.asarray(pose, dtype=float) - truth
    d[3:] = -((-d[3:] + math.pi) % (2 * math.pi) - math.pi)
    return d
