"""The cable robot on the MuJoCo plant: its model, settings and scenarios, and the binding that
observes MjData, applies tensions and writes the trace row. Its other jobs are modules of their
own: display, observation, faults (a snapped cable), metrics and health, battery, analyses, and
the MJCF's names."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np

from cablesim.errors import ControllerError, SettingsError
from cablesim.protocol import RobotBase
from cablesim.robots.cable import battery, names
from cablesim.robots.cable import metrics as cable_metrics
from cablesim.robots.cable.analyses import ANALYSES
from cablesim.robots.cable.display import DISPLAY, SENSING_DISPLAY
from cablesim.robots.cable.dynamics import CableRobotDynamics
from cablesim.robots.cable.estimation.faults import SensorFaults
from cablesim.robots.cable.failure_metrics import anchor_box
from cablesim.robots.cable.faults import CableFailure
from cablesim.robots.cable.observation import CableObservation
from cablesim.robots.cable.reference import initial_pose, make_reference, reference_positions
from cablesim.robots.cable.robots import description_path, robot_spec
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
    def model_spec(cls, task=None, plant: CablePlant | None = None):
        """The MjSpec generated from the description ``plant.robot`` names (default: seed)."""
        return robot_spec(plant.robot if plant is not None else CablePlant().robot)

    @classmethod
    def model_source(cls, task=None, plant: CablePlant | None = None) -> Path:
        """The description file ``plant.robot`` names."""
        return description_path(plant.robot if plant is not None else CablePlant().robot)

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
        params = CableRobotDynamics.from_model(model).params
        self.n_cables = m = params.n_cables
        self.umin, self.umax, self.anchors = params.tension_min, params.tension_max, params.anchors
        p = self.plant
        if len(p.length_bias) not in (1, m):
            raise SettingsError(f"plant.length_bias needs one value or {m} (one per cable of this robot)")
        failure = p.failure()
        if failure is not None and failure[0] >= m:
            raise SettingsError(f"plant.cable_failure={p.cable_failure!r}: this robot has cables 1..{m}")
        self.reference = make_reference(task, nominal if nominal is not None else model)
        self.initial_pose = initial_pose(task, model)
        self._tension = _sensor_slice(model, names.TENSION_SENSORS, m)
        self._length = _sensor_slice(model, names.LENGTH_SENSORS, m)
        self._length_faults = SensorFaults(
            m, p.length_noise, p.length_bias, p.encoder_resolution, rng or np.random.default_rng(0)
        )
        self.sensing = None
        self.display = DISPLAY
        if task.sensing == "lengths":
            from cablesim.robots.cable.sensing import LengthSensing  # only then: startup time

            self.sensing = LengthSensing(nominal if nominal is not None else model, task, self._length_faults)
            self.display = SENSING_DISPLAY
        self._rng = rng or np.random.default_rng(0)
        self.failure = CableFailure(model, self.plant.failure(), m)
        self.ea = params.ea  # the plant's (plant.ea_scale applied)
        self.dyn = CableRobotDynamics(params)
        self.drive = None
        if p.winch == "motor":
            from cablesim.robots.cable import winch  # only then: startup time

            self.drive = winch.WinchDrive(model, m)
            self.per_physics_step = True
            pose = self.initial_pose
            winch.check_torque_limits(
                self.drive.winches, self._structure(pose), params.mass, self.umin, self.umax
            )
        self._reset_pending = True

    def _structure(self, pose: np.ndarray) -> np.ndarray:
        return self.dyn.structure_matrix(np.asarray(pose[:3], dtype=float), rotation_from_euler(pose[3:]))

    def reset(self, data: mujoco.MjData) -> None:
        mujoco.mj_resetData(self.model, data)
        pose = self.initial_pose
        data.qpos[:3] = pose[:3]
        data.qpos[3:7] = quat_from_rotation(rotation_from_euler(pose[3:]))
        data.qvel[:] = 0.0
        self.failure.reset()
        mujoco.mj_forward(self.model, data)
        if self.drive is not None:  # the cables pretensioned to hold the platform where it starts
            from cablesim.robots.cable.winch import start_tensions

            mass = self.dyn.params.mass
            self.drive.reset(data, start_tensions(self._structure(pose), mass, self.umin, self.umax))
            mujoco.mj_forward(self.model, data)
        self._reset_pending = True

    def before_physics_step(self, data: mujoco.MjData) -> None:
        """The winches' drive (plant.winch=motor), at every physics step."""
        if self.drive is not None:
            self.drive.before_step(data)

    def _encoder_lengths(self, data: mujoco.MjData) -> np.ndarray:
        """The lengths the plant measures: the geometric lengths of ideal cables; the unstretched
        lengths paid out of elastic ones (a motor winch's encoder; an ideal winch's L - T L0 / E A
        under the tension it applies)."""
        raw = data.sensordata[self._length]
        if self.drive is not None:
            return self.drive.paid_out(raw)
        if self.plant.elastic:
            tension = np.maximum(data.ctrl[: self.n_cables], 0.0)
            return raw * self.ea / (self.ea + tension)
        return raw.copy()

    def _stretch_correction(self, data: mujoco.MjData):
        """task.stretch_correction: L0 -> L0 + T L0 / E A, T measured or requested (None: off)."""
        which = self.task.stretch_correction
        if not self.plant.elastic or which == "off":
            return None
        m = self.n_cables
        tension = data.sensordata[self._tension] if which == "measured" else data.ctrl[:m]
        tension = np.maximum(np.asarray(tension, dtype=float), 0.0)
        ea = self.ea
        return lambda paid_out: paid_out + tension * paid_out / ea

    def observe(self, data: mujoco.MjData) -> CableObservation:
        true_pose, true_rate, rot, omega = free_joint_pose(data.qpos[:7], data.qvel[:6])
        t = float(data.time)
        pose, rate, estimate, lengths = true_pose, true_rate, None, None
        pose_std = rate_std = None
        if self.sensing is not None or self._length_faults.active:
            # mj_step computes the sensors before it integrates: bring the position-stage
            # sensors (the lengths) to the state at t. The next mj_step recomputes them anyway.
            mujoco.mj_fwdPosition(self.model, data)
            mujoco.mj_sensorPos(self.model, data)
            true_lengths = self._encoder_lengths(data)
            if self.sensing is None:
                lengths = self._length_faults.apply(true_lengths)
            else:
                correct = self._stretch_correction(data)
                if self._reset_pending:
                    initial = self.initial_pose
                    estimate = self.sensing.reset(true_lengths, t, initial, correct)
                else:
                    estimate = self.sensing.step(true_lengths, t, correct)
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
        if self.drive is not None:
            self._seen = (t, pose, rot, rate[:3], omega)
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
        """Requested tensions -> data.ctrl, clamped to each cable's [umin, umax]: a cable never pushes."""
        command = np.asarray(command, dtype=float)
        if command.shape != (self.n_cables,) or not math.isfinite(command.sum()):  # a NaN or inf anywhere
            raise ControllerError(f"cable controller returned an unusable command: {command}")
        ctrl = data.ctrl[: self.n_cables]  # the tension requests (a motor winch's follow them)
        np.minimum(
            np.maximum(command, self.umin, out=ctrl), self.umax, out=ctrl
        )  # ufuncs: no np.clip wrapper
        applied = ctrl.copy()
        if self.drive is not None:  # the drives' feed-forward: the cables' motion the tick expects
            self._feed_forward(applied)
        self.failure.inject(data)  # plant.cable_failure (cablesim/robots/cable/faults.py)
        if self.sensing is not None:  # the filter's known input: the cables not detected slack
            self.sensing.applied(np.where(self.failure.failed, 0.0, applied))
        return applied

    def _feed_forward(self, tensions: np.ndarray) -> None:
        """dL/dt = -J^T twist and d2L/dt2 = -J^T [c''; alpha] (the J-dot term left out) from the
        pose the controller saw and the accelerations its tensions give (eq. 2)."""
        assert self.drive is not None
        t, pose, rot, velocity, omega = self._seen
        structure = self._structure(pose)
        accel = self.dyn.accelerations(pose[:3], rot, omega, tensions)
        self.drive.feed_forward(t, -(structure.T @ np.concatenate([velocity, omega])), -(structure.T @ accel))

    def tick_events(self) -> list[dict]:
        """Events of the tick (a cable failure), taken once."""
        return self.failure.take_events()

    def trace_row(self, data: mujoco.MjData, obs: CableObservation) -> dict:
        ref = obs.pose_ref
        truth = obs.true_pose
        ref_list = ref.tolist()  # Python floats: a third of the time of numpy scalars (every tick)
        row = {
            "pose": truth,
            "pose_ref": ref,
            "position_error": math.dist(truth[:3].tolist(), ref_list[:3]),
            "orientation_error": orientation_error(data.qpos[3:7].tolist(), quat_from_euler(ref_list[3:])),
            "tension": data.sensordata[self._tension].copy(),
        }
        if obs.lengths is not None:
            row["lengths"] = obs.lengths
        if self.plant.elastic:
            row.update(self._elastic_row(data, truth))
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

    def _elastic_row(self, data: mujoco.MjData, truth: np.ndarray) -> dict:
        """The winches' signals (plant.winch=motor), each cable's stretch, and the position error
        an FK that took the paid-out lengths for the geometric ones would make: J^T dx = -dL to
        first order (eq. 2's J), its position part's length."""
        m = self.n_cables
        if self.drive is not None:
            row = self.drive.row(data)
            row["tension_request"] = data.ctrl[:m].copy()
        else:
            lengths = data.sensordata[self._length]
            tension = np.maximum(data.ctrl[:m], 0.0)
            row = {"stretch": lengths * tension / (self.ea + tension)}
        structure = self._structure(truth)
        dx = np.linalg.lstsq(structure.T, row["stretch"], rcond=None)[0]
        row["stretch_pose_error"] = math.hypot(*dx[:3].tolist())
        return row

    def constants(self) -> dict[str, np.ndarray]:
        anchors = self.anchors
        return {
            "const_umax": self.umax.copy(),
            "const_umin": self.umin.copy(),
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


def _sensor_slice(model: mujoco.MjModel, prefix: str, m: int):
    """The sensordata slice of the m sensors ``PREFIX_1`` .. ``PREFIX_m``."""
    adr = [model.sensor(f"{prefix}_{i + 1}").adr[0] for i in range(m)]
    return slice(adr[0], adr[0] + m) if adr == list(range(adr[0], adr[0] + m)) else adr


def pose_difference(pose: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """pose - truth, the angles wrapped to (-pi, pi]."""
    d = np.asarray(pose, dtype=float) - truth
    d[3:] = -((-d[3:] + math.pi) % (2 * math.pi) - math.pi)
    return d
