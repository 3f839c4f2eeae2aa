"""Robot adapter of the 6-cable robot: observation, command -> ctrl, trace row, display."""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from cablesim.errors import ControllerError, SettingsError
from cablesim.model_files import shipped_model
from cablesim.protocol import (
    AnalysisReport,
    Display,
    Marker,
    OverlayLine,
    Panel,
    RobotBase,
    RobustnessLevels,
    Series,
)
from cablesim.robots.cable.dynamics import N_CABLES, CableRobotDynamics
from cablesim.robots.cable.estimation.faults import SensorFaults
from cablesim.robots.cable.failure_metrics import anchor_box, failure_metrics, rms
from cablesim.robots.cable.recovery_criteria import RECOVERY
from cablesim.robots.cable.reference import make_reference
from cablesim.robots.cable.settings import SCENARIOS, CablePlant, CableTask, edit_plant, edit_task
from cablesim.rotations import (
    euler_rate_matrix,
    free_joint_pose,
    orientation_error,
    quat_from_euler,
    quat_from_rotation,
    rotation_from_euler,
)

if TYPE_CHECKING:
    from cablesim.robots.cable.sensing import Estimate

# Six hues that read on rerun's dark and light backgrounds alike.
CABLE_COLORS = ((70, 140, 230), (245, 140, 40), (60, 180, 90), (230, 80, 70), (170, 120, 220), (40, 190, 200))
BOUND_COLOR = (150, 150, 150)
SETTLED_ERROR_DEGRADED_M = 0.01  # run health: settled position error over this is "degraded"
SETTLED_ERROR_FAILED_M = 1.0  # and over this "failed"

TRACE_SCHEMA = {
    "pose": "true platform pose [x, y, z, roll, pitch, yaw] (m, rad), Z-Y-X Euler angles",
    "pose_ref": "reference pose at the tick (m, rad)",
    "position_error": "|position - reference position| (m)",
    "orientation_error": "angle of the rotation from the reference orientation (rad)",
    "tension": "cable tensions from the tendon force sensors (N)",
    "lengths": "cable lengths as measured: the tendon length sensors with the plant's faults (m); "
    "recorded with task.sensing=lengths or any plant length fault",
    "pose_estimate": "with task.sensing=lengths: the filter's pose, what the controller sees (m, rad)",
    "fk_pose": "with task.sensing=lengths: the forward kinematics' pose of the measured lengths",
    "fk_error": "fk_pose minus the true pose (m, rad)",
    "estimate_error": "pose_estimate minus the true pose (m, rad)",
    "fk_iterations": "Newton iterations of the tick's forward kinematics (0: the network alone)",
    "fk_ok": "the forward kinematics found a pose that fits the lengths (else the filter predicted)",
    "fk_time_s": "wall time of the tick's forward kinematics (s)",
    "fk_error_norm": "position part of fk_error, its length (m)",
    "estimate_error_norm": "position part of estimate_error, its length (m)",
    "failed_cables": "with plant.cable_failure: the cables the robot has detected slack (1 each)",
    "const_umax": "upper tension bound of each cable (N), the motors' ctrlrange",
    "const_anchor_box": "the anchors' box, rows min and max of x, y, z (m): z from the floor (0) up",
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
    tendon_path="/world/cables",
    tendon_slack_below=0.5,  # N: a cable under this tension is drawn as slack
)

SENSING_DISPLAY = replace(
    DISPLAY,
    panels=DISPLAY.panels
    + (
        Panel(
            "/estimation",
            "estimate - truth (mm)",
            (
                Series(
                    "/estimation/fk_position", "FK position (mm)", "fk_error_norm", 0, (245, 140, 40), 1e3
                ),
                Series(
                    "/estimation/filter_position",
                    "filter position (mm)",
                    "estimate_error_norm",
                    0,
                    (60, 180, 90),
                    1e3,
                ),
            ),
        ),
    ),
    markers=DISPLAY.markers
    + (Marker("/world/estimate/pose", "pose_estimate", (60, 180, 90), 0.02, video=True),),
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
    true_pose: np.ndarray  # MuJoCo's pose (equal to ``pose`` with task.sensing=state)
    lengths: np.ndarray | None  # the measured cable lengths (when sensed or faulted)
    estimate: Estimate | None = None  # the sensing chain's tick, with task.sensing=lengths
    failed_cables: np.ndarray | None = None  # cables detected slack (bool per cable)


SNAPPED_CABLE_CASES = {  # every cable, early and late, on the paper's reference and the shipped circle
    f"snapped cable: cable {i} at {t:g} s, {name}": (f"plant.cable_failure={i}@{t:g}", *sets)
    for name, sets in (
        ("paper", ()),
        ("circle", ("task.reference=circle", "task.initial_pose=0,0,1.2,0,0,0")),
    )
    for t in (1.0, 1.5)  # the battery runs 5 s: 3.5 s or more left to come to rest
    for i in range(1, N_CABLES + 1)
}


class CableRobot(RobotBase):
    """Adapter between MjData and a cable-robot controller."""

    name = "cable"
    Plant = CablePlant
    Task = CableTask
    display = DISPLAY
    trace_schema = TRACE_SCHEMA
    scenarios = SCENARIOS
    gym_tasks = {"cablesim/CableRobot-v0": "cablesim.robots.cable.env_task:CableTrackingTask"}
    robustness = RobustnessLevels(  # cablesim robustness (cablesim/sweeps/robustness.py)
        controllers=("iol-lmpc", "iol-pd", "ctc-tdqp"),
        duration=5.0,
        model_parameters={"plant.mass": 10.0, "plant.inertia": (0.42, 0.42, 0.83)},
        sensor_noise=(1e-4, 3e-4, 1e-3),
        push_force=(10.0, 30.0, 60.0),
        push_duration=0.1,
        push_interval=1.0,
        actuator_noise=("plant.tension_noise", (0.5, 1.0, 2.0)),  # N, against tensions of 20-60 N
        actuator_response=("plant.tension_response", (0.1, 0.5, 1.5, 2.0)),
        extra=SNAPPED_CABLE_CASES,
    )
    push_body, push_axes = "platform", (0, 1, 2)  # plant.push_* pulses: the platform, any direction
    summary_keys = (
        "position_rms_m", "position_rms_settled_m", "position_max_settled_m", "orientation_rms_rad",
        "tension_requested_min_N", "tension_requested_max_N", "tension_violation_ticks",
        "tension_applied_min_N", "tension_applied_max_N",
    )  # fmt: skip
    sweep_metrics = (  # what a sweep's summary figures show
        "position_rms_settled_m",
        "position_max_settled_m",
        "orientation_rms_rad",
        "tension_violation_ticks",
        "controller_time_median_ms",
    )
    wall_clock_metrics = ("fk_time_median_ms", "fk_time_p99_ms")
    analyses = frozenset({"workspace", "train-fk"})
    analysis_options = {
        "train-fk": {
            "samples": "task.fk_samples",
            "layers": "task.fk_layers",
            "seed": "task.fk_seed",
            "iterations": "task.fk_iterations",
        }
    }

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
        self.reference = make_reference(task.reference)
        params = CableRobotDynamics.from_model(model).params
        self.umax, self.anchors = params.tension_max, params.anchors
        self._tension = _sensor_slice(model, "tension")
        self._length = _sensor_slice(model, "length")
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
        self._failure = self.plant.failure()
        self._gain = model.actuator_gainprm[:, 0].copy()
        self._reset_state()

    def reset(self, data: mujoco.MjData) -> None:
        mujoco.mj_resetData(self.model, data)
        pose = np.asarray(self.task.initial_pose)
        data.qpos[:3] = pose[:3]
        data.qpos[3:7] = quat_from_rotation(rotation_from_euler(pose[3:]))
        data.qvel[:] = 0.0
        self.model.actuator_gainprm[:, 0] = self._gain
        mujoco.mj_forward(self.model, data)
        self._reset_state()

    def _reset_state(self) -> None:
        self.failed = np.zeros(N_CABLES, dtype=bool)  # detected slack cables (latched)
        self._failed_in_plant = False
        self._events = []
        self._reset_pending = True

    def observe(self, data: mujoco.MjData) -> CableObservation:
        true_pose, true_rate, rot, omega = free_joint_pose(data.qpos, data.qvel)
        t = float(data.time)
        pose, rate, estimate, lengths = true_pose, true_rate, None, None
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
                rot = rotation_from_euler(pose[3:])
                omega = euler_rate_matrix(pose[3:]) @ rate[3:]
        noise = self.plant.sensor_noise
        if noise > 0:  # plant.sensor_noise: on the pose and its rate the controller sees
            pose = pose + self._rng.normal(0.0, noise, 6)
            rate = rate + self._rng.normal(0.0, noise, 6)
            rot = rotation_from_euler(pose[3:])
            omega = euler_rate_matrix(pose[3:]) @ rate[3:]
        if self._failure is not None:  # only a configured failure can slacken a cable
            self._detect_failures(data)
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
            failed_cables=self.failed.copy() if self._failure is not None else None,
        )

    def _detect_failures(self, data: mujoco.MjData) -> None:
        """A cable whose winch pulled (ctrl >= 1 N over the last physics step: the command in
        effect, which a loop delay holds back) but whose tension sensor reads nothing has gone
        slack: latched in ``failed`` and given to the controller in the observation."""
        slack = (data.ctrl >= 1.0) & (np.abs(data.sensordata[self._tension]) < 1e-9)
        self.failed |= slack

    def apply(self, data: mujoco.MjData, command: np.ndarray) -> np.ndarray:
        """Requested tensions -> data.ctrl, clamped to [0, umax]: a cable never pushes."""
        command = np.asarray(command, dtype=float)
        if command.shape != (N_CABLES,) or not math.isfinite(command.sum()):  # a NaN or inf anywhere
            raise ControllerError(f"cable controller returned an unusable command: {command}")
        ctrl = data.ctrl
        np.minimum(np.maximum(command, 0.0, out=ctrl), self.umax, out=ctrl)  # ufuncs: no np.clip wrapper
        applied = ctrl.copy()
        if self._failure is not None and not self._failed_in_plant and data.time >= self._failure[1] - 1e-9:
            cable = self._failure[0]
            self.model.actuator_gainprm[cable, 0] = 0.0  # plant.cable_failure: its motor pulls no more
            self._failed_in_plant = True
            self._events.append({"t": float(data.time), "kind": "cable_failure", "cable": cable + 1})
        if self.sensing is not None:  # the filter's known input: the cables not detected slack
            self.sensing.applied(np.where(self.failed, 0.0, applied))
        return applied

    def tick_events(self) -> list[dict]:
        """Events of the tick (a cable failure), taken once."""
        events, self._events = self._events, []
        return events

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

    def static_paths(self, duration: float) -> dict[str, np.ndarray]:
        return {"/world/reference/path": reference_positions(self.reference, duration)}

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
            "position_rms_m": rms(pos_err),
            "position_rms_settled_m": rms(pos_err[settled]) if settled.any() else None,
            "position_max_settled_m": float(pos_err[settled].max()) if settled.any() else None,
            "orientation_rms_rad": rms(trace["orientation_error"]),
            "tension_requested_min_N": float(cmd.min()),
            "tension_requested_max_N": float(cmd.max()),
            "tension_violation_ticks": int(violations.sum()),
            "tension_applied_min_N": float(trace["ctrl"].min()),
            "tension_applied_max_N": float(trace["ctrl"].max()),
            "umax_N": float(umax.max()),
            "cable_failures": int(np.count_nonzero(trace["event_kind"] == "cable_failure"))
            if "event_kind" in trace
            else 0,
            **_sensing_metrics(trace),
            **failure_metrics(trace),
        }

    @staticmethod
    def robustness_success(row: dict) -> bool:
        """settled position RMS <= 5 mm and no tension request outside [0, umax]; for a snapped
        cable, the recovery: not lost, excursion <= 0.2 m and tilt <= 15 deg after the
        failure, at rest within 3 s of it, no intact cable's request outside [0, umax]."""
        if row.get("category") == "snapped cable":
            rest = row.get("failure_time_to_rest_s")
            return (
                row.get("failure_lost") is False
                and (row.get("failure_excursion_max_m") or np.inf) <= RECOVERY.excursion_m
                and (row.get("failure_tilt_max_deg") or np.inf) <= RECOVERY.tilt_deg
                and rest is not None
                and rest <= RECOVERY.rest_s
                and row.get("failure_intact_tension_violation_ticks") == 0
            )
        settled = row.get("position_rms_settled_m")
        return settled is not None and settled <= 5e-3 and row.get("tension_violation_ticks") == 0

    @classmethod
    def health(cls, metrics: dict) -> list[tuple[str, str]]:
        """Tension requests outside the bounds (clamped by the plant); a settled position error
        over 1 cm (degraded) or 1 m (failed); a cable failure (degraded, and the error after
        it counts as degraded only: five cables cannot hold six degrees of freedom)."""
        out = []
        if metrics.get("tension_violation_ticks"):
            out.append(
                (
                    "degraded",
                    f"{metrics['tension_violation_ticks']} ticks requested tensions "
                    "outside [0, umax] (clamped)",
                )
            )
        if metrics.get("cable_failures"):
            out.append(("degraded", f"{metrics['cable_failures']} cable(s) failed during the run"))
        if metrics.get("fk_failures"):
            out.append(("degraded", f"{metrics['fk_failures']} ticks found no pose that fits the lengths"))
        worst = metrics.get("position_max_settled_m")
        if worst is not None and worst > SETTLED_ERROR_DEGRADED_M and metrics.get("cable_failures"):
            out.append(("degraded", f"settled position error up to {worst:.3g} m after the cable failure"))
        elif worst is not None and worst > SETTLED_ERROR_FAILED_M:
            out.append(("failed", f"settled position error up to {worst:.3g} m"))
        elif worst is not None and worst > SETTLED_ERROR_DEGRADED_M:
            out.append(("degraded", f"settled position error up to {worst * 1e3:.3g} mm"))
        return out

    @classmethod
    def workspace(
        cls, model, task: CableTask, duration: float, orientation, wrench, resolution: int, out: Path, rerun,
        failed_cable: int | None = None, max_tilt_deg: float = 15.0,
    ) -> AnalysisReport:  # fmt: skip
        """``cablesim workspace``: workspace.json, its figures and an optional rerun recording
        (see :mod:`cablesim.robots.cable.workspace`); with ``failed_cable`` the post-failure
        workspace (:mod:`cablesim.robots.cable.failure_workspace`); the summary and its lines."""
        from cablesim.robots.cable import workspace as ws

        if failed_cable is not None:
            return cls._failure_workspace(model, task, duration, wrench, resolution, out, rerun, failed_cable,
                                          max_tilt_deg)  # fmt: skip
        grid, meta = ws.compute(model, orientation, wrench, resolution)
        reference = ws.reference_check(model, task, duration, wrench)
        summary = ws.write(out, grid, meta, reference, resolution)
        path = reference_positions(make_reference(task.reference), duration)
        summary["figures"] = [str(p) for p in ws.figures(out, grid, path)]
        if rerun is not None:
            ws.write_rerun(rerun, grid, path)
        ref = summary["reference"]
        if ref["inside"]:
            where = (
                f"inside (smallest margin {ref['min_margin_N']:.2f} N at t = {ref['min_margin_t_s']:.2f} s)"
            )
        else:
            spans = ", ".join(f"{a:.2f}-{b:.2f} s" for a, b in ref["outside_intervals_s"])
            where = f"leaves it at t = {ref['first_exit_t_s']:.2f} s (outside {spans})"
        lines = [
            ("feasible volume", f"{summary['volume_m3']:.4f} m^3 ({summary['feasible_cells']} cells)"),
            ("reference", where),
            ("written", f"{out / 'workspace.json'}, {', '.join(summary['figures'])}"),
        ]
        if rerun is not None:
            lines.append(("rerun recording", str(rerun)))
        return AnalysisReport(summary, tuple(lines))

    @classmethod
    def _failure_workspace(cls, model, task, duration, wrench, resolution, out, rerun, cable, max_tilt_deg):
        from cablesim.robots.cable import failure_workspace as fws
        from cablesim.robots.cable import workspace as ws

        if np.any(np.asarray(wrench, float) != 0):
            raise SettingsError("--failed-cable takes no --wrench (the platform holds its weight only)")
        grid, meta = fws.compute(model, cable, max_tilt_deg, resolution)
        reference = fws.reference_check(model, task, duration, cable, max_tilt_deg)
        summary = ws.write(out, grid, meta, reference, resolution)
        path = reference_positions(make_reference(task.reference), duration)
        title = f"Post-failure workspace, cable {cable} failed, tilt <= {max_tilt_deg:g} deg"
        summary["figures"] = [str(p) for p in ws.figures(out, grid, path, title)]
        if rerun is not None:
            ws.write_rerun(rerun, grid, path)
        lines = [
            ("failed cable", f"{cable} (resting orientations with tilt <= {max_tilt_deg:g} deg)"),
            ("feasible volume", f"{summary['volume_m3']:.4f} m^3 ({summary['feasible_cells']} cells)"),
            ("reference inside", f"{100 * reference['fraction_inside']:.1f} % of {reference['samples']}"),
            ("written", f"{out / 'workspace.json'}, {', '.join(summary['figures'])}"),
        ]
        if rerun is not None:
            lines.append(("rerun recording", str(rerun)))
        return AnalysisReport(summary, tuple(lines))

    @classmethod
    def train_fk(cls, model, task: CableTask, progress, retrain: bool) -> AnalysisReport:
        """``cablesim train-fk``: train (or read from the cache) the FK network of the task's
        workspace; its cache file, whether it was cached, and its held-out accuracy."""
        from cablesim.robots.cable import fk_network

        start = time.perf_counter()
        _, hit, accuracy = fk_network.load_or_train(model, task, progress=progress, retrain=retrain)
        result = {
            "cache_file": str(fk_network.cache_file(model, fk_network.training_settings(task))),
            "cache_hit": hit,
            **accuracy,
        }
        elapsed = time.perf_counter() - start
        lines = (
            ("network", f"{result['cache_file']} ({'cached' if hit else 'trained'}, {elapsed:.1f} s)"),
            ("held-out poses", str(result["held_out_poses"])),
            ("position RMS / max",
             f"{result['position_rms_m'] * 1e3:.3f} / {result['position_max_m'] * 1e3:.3f} mm"),
            ("orientation RMS / max", f"{math.degrees(result['orientation_rms_rad']):.4f} / "
             f"{math.degrees(result['orientation_max_rad']):.4f} deg"),
        )  # fmt: skip
        return AnalysisReport(result, lines)

    @classmethod
    def figures(cls, trace, metrics: dict, out: Path) -> list[Path]:
        from cablesim.robots.cable.figures import cable_figures

        return cable_figures(trace, metrics, out)


def reference_positions(reference, duration: float) -> np.ndarray:
    """The reference's positions over [0, duration], 400 samples (n, 3)."""
    pose, _, _ = reference.sample(np.linspace(0.0, duration, 400))
    return pose[:, :3]


def _sensing_metrics(trace: Mapping[str, np.ndarray]) -> dict:
    """FK and filter error (estimate minus truth), RMS and max, with task.sensing=lengths."""
    if "fk_error" not in trace:
        return {}
    out = {}
    for name, key in (("fk", "fk_error"), ("estimate", "estimate_error")):
        err = trace[key]
        position = np.linalg.norm(err[:, :3], axis=1)
        angle = np.linalg.norm(err[:, 3:], axis=1)
        out[f"{name}_position_rms_m"] = rms(position)
        out[f"{name}_position_max_m"] = float(position.max())
        out[f"{name}_orientation_rms_rad"] = rms(angle)
        out[f"{name}_orientation_max_rad"] = float(angle.max())
    fk_time = trace["fk_time_s"]
    out["fk_failures"] = int(np.count_nonzero(~trace["fk_ok"].astype(bool)))
    out["fk_iterations_mean"] = float(trace["fk_iterations"].mean())
    out["fk_iterations_max"] = int(trace["fk_iterations"].max())
    out["fk_time_median_ms"] = float(np.median(fk_time) * 1e3)
    out["fk_time_p99_ms"] = float(np.percentile(fk_time, 99) * 1e3)
    return out


def _sensor_slice(model: mujoco.MjModel, prefix: str):
    """The sensordata slice of the six sensors ``PREFIX_1`` .. ``PREFIX_6``."""
    adr = [model.sensor(f"{prefix}_{i + 1}").adr[0] for i in range(N_CABLES)]
    return slice(adr[0], adr[0] + N_CABLES) if adr == list(range(adr[0], adr[0] + N_CABLES)) else adr


def pose_difference(pose: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """pose - truth, the angles wrapped to (-pi, pi]."""
    d = np.asarray(pose, dtype=float) - truth
    d[3:] = -((-d[3:] + math.pi) % (2 * math.pi) - math.pi)
    return d
