"""The brachiation robot on the MuJoCo plant: its model, settings and scenarios, and the binding
that observes MjData in paper coordinates, applies a :class:`BrachiationCommand` and writes the
trace row. The grasps are the supervisor's (cablesim/robots/brachiation/grasps.py); the
display, the metrics and the MJCF's names are modules of their own."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from cablesim.errors import ControllerError, SettingsError
from cablesim.model_files import shipped_model
from cablesim.protocol import RobotBase
from cablesim.robots.brachiation import names, record
from cablesim.robots.brachiation.clearance import geom_segments, segment_obstacle_distance
from cablesim.robots.brachiation.command import BrachiationCommand, motor_torque
from cablesim.robots.brachiation.display import DISPLAY
from cablesim.robots.brachiation.dynamics import (
    BrachiationModel,
    LinkChain,
    chain_from_model,
    free_hand_position,
    reachable_spacing,
)
from cablesim.robots.brachiation.flexible_line import add_flexible_line
from cablesim.robots.brachiation.grasps import GraspSupervisor, Phase
from cablesim.robots.brachiation.lines import MovingLine, level_start, line_of, robot_mass, settled_deflection
from cablesim.robots.brachiation.observation import BrachiationObservation
from cablesim.robots.brachiation.obstacles import add_obstacles, check_layout, keep_out
from cablesim.robots.brachiation.settings import (
    ROBOT_MODELS,
    SCENARIOS,
    BrachiationPlant,
    BrachiationTask,
    edit_plant,
)
from cablesim.robots.brachiation.solid_line import add_solid_line


class BrachiationRobot(RobotBase):
    """Adapter between MjData and a brachiation controller (one motor, joint theta2)."""

    name = "brachiation"
    Plant = BrachiationPlant
    Task = BrachiationTask
    display = DISPLAY
    trace_schema = record.TRACE_SCHEMA
    scenarios = SCENARIOS
    gym_tasks = {"cablesim/Brachiation-v0": "cablesim.robots.brachiation.env_task:BrachiationTravelTask"}
    robustness = record.LEVELS
    robustness_success = staticmethod(record.robustness_success)
    health = staticmethod(record.health)
    push_body, push_axes = names.BODY, (0, 2)  # plant.push_* pulses: the body, in the robot's plane
    per_physics_step = True  # the grasp supervisor looks at every physics step
    summary_keys = (
        "grasps", "time_to_first_grasp_s", "forward_distance_m", "torque_max_abs_Nm",
        "joint_limit_excess_max_rad", "hand_above_line_max_m", "energy_J",
    )  # fmt: skip
    sweep_metrics = (  # what a sweep's summary figures show
        "grasps",
        "forward_distance_m",
        "hand_above_line_max_m",
        "joint_limit_excess_max_rad",
        "controller_time_median_ms",
    )

    @classmethod
    def model_path(cls, task: BrachiationTask | None = None) -> Path:
        return shipped_model(ROBOT_MODELS[(task or BrachiationTask()).robot_model])

    @classmethod
    def edit_spec(cls, spec, task: BrachiationTask, plant: BrachiationPlant | None, rng) -> None:
        span = None
        if task.line == "flexible":
            span = task.span(float(spec.body(names.LINE).pos[2]))
            add_flexible_line(spec, span)
        add_obstacles(spec, task.layout(), task.line_length, span)
        if task.solid_line:
            add_solid_line(spec)
        if plant is not None:
            edit_plant(spec, plant)
        if span is not None:  # last: the robot's weight as the plant has it
            level_start(spec, span)

    @classmethod
    def analytic_model(cls, model: mujoco.MjModel) -> BrachiationModel:
        return BrachiationModel.from_model(model)

    def __init__(self, model: mujoco.MjModel, task: BrachiationTask, plant=None, nominal=None, rng=None):
        self.plant = plant or BrachiationPlant()
        self._rng = rng or np.random.default_rng(0)
        self.model = model
        self.task = task
        self.chains = {1: chain_from_model(model, 1), 2: chain_from_model(model, 2)}
        reach = self.chains[1].l1 + self.chains[1].l2
        if task.grasp_step >= reach:
            raise SettingsError(
                f"task.grasp_step={task.grasp_step:g} m is beyond the {task.robot_model} robot's "
                f"reach of {reach:g} m"
            )
        self._qadr = np.array([model.joint(n).qposadr[0] for n in names.THETA_JOINTS])
        self._dadr = np.array([model.joint(n).dofadr[0] for n in names.THETA_JOINTS])
        self.line = line_of(model, task)
        self.line_height = self.line.height
        self.torque_max = float(model.actuator(names.SHOULDER).ctrlrange[1])
        self.theta_max = float(model.joint(names.THETA_JOINTS[1]).range[1])
        self.obstacles = task.layout()
        self.line_end = np.inf if task.line_length is None else float(task.line_length)
        self._span_setup(model, task, reach)
        self.keep_out = keep_out(self.obstacles, task.obstacle_margin)
        self._link_geoms = [model.geom(n).id for n in names.LINK_GEOMS]
        if self.obstacles:
            self._check_layout(model)
        self.supervisor = GraspSupervisor(
            model, task, self.obstacles, self.keep_out, self.line_end, self.line
        )

    def _span_setup(self, model: mujoco.MjModel, task: BrachiationTask, reach: float) -> None:
        """A flexible line's end short of its second tower, its rest shapes and its gust."""
        self._gust = task.gust()
        if not isinstance(self.line, MovingLine):
            return
        if task.span_m <= reach:
            raise SettingsError(
                f"task.span_m={task.span_m:g} m is shorter than the robot's reach ({reach:g} m)"
            )
        self.span = span = self.line.span
        self.line_end = min(self.line_end, task.span_m - task.tower_distance_m - reach)
        if self.line_end <= reach:
            raise SettingsError(
                f"task.tower_distance_m={task.tower_distance_m:g} m leaves no grasp before the second tower "
                f"(the robot keeps its {reach:g} m reach from it)"
            )
        self.line_rest = span.static_deflection()  # without the robot
        self.line_settled = settled_deflection(span, model, float(model.body(names.LINE).pos[0]))
        # each node as the pivot of the robot's mass M: its equilibrium under M's weight, its
        # stiffness 1 / F_jj and its damping with the line's Rayleigh mass (see _pivot)
        mass = robot_mass(model)
        self._pivot_rest = self.line_rest - mass * float(-model.opt.gravity[2]) * span.flexibility
        self._pivot_stiffness = 1.0 / span.flexibility
        self._pivot_damping = (
            2.0 * task.line_damping_ratio * np.sqrt(self._pivot_stiffness * (mass + span.rayleigh_mass))
        )

    def _check_layout(self, model: mujoco.MjModel) -> None:
        """Refuse, before the run, a layout the robot cannot start on or travel along."""
        spacing = reachable_spacing(model)
        if spacing is None:
            raise SettingsError(
                f"task.obstacles: the {self.task.robot_model} robot has no measured reachable spacing "
                "(the MJCF's reachable_spacing); obstacles need robot_model=default"
            )
        start = free_hand_position(self.chains[1], np.asarray(self.task.initial_theta))
        hands = (0.0,) + ((float(start[0]),) if abs(start[1]) <= self.task.catch_line_tolerance else ())
        try:
            check_layout(self.obstacles, self.task.obstacle_margin, spacing, hands, self.line_end)
        except ValueError as exc:
            raise SettingsError(f"task.obstacles: {exc}") from None

    # -- state -----------------------------------------------------------------------------
    def reset(self, data: mujoco.MjData) -> None:
        mujoco.mj_resetData(self.model, data)
        data.qpos[self._qadr] = self.task.initial_theta
        if self.line.moves:  # the span at rest with the robot hanging at its start grasp
            data.qpos[self.span.qadr] = self.line_settled
        mujoco.mj_forward(self.model, data)
        self.supervisor.reset(data)

    @property
    def phase(self) -> Phase:
        """The support phase (the grasp supervisor's)."""
        return self.supervisor.phase

    def chain(self) -> LinkChain:
        return self.chains[self.phase.fixed_hand]

    def set_joints(self, data, q=None, dq=None) -> None:
        """Write MuJoCo's theta1..3 joint positions (hand 1's chain) and / or their rates."""
        if q is not None:
            data.qpos[self._qadr] = q
        if dq is not None:
            data.qvel[self._dadr] = dq

    def raw_theta(self, data) -> tuple[np.ndarray, np.ndarray]:
        """Paper coordinates of the fixed hand's chain and their rates, angles not wrapped."""
        return self.supervisor.raw_theta(data)

    def theta(self, data) -> tuple[np.ndarray, np.ndarray]:
        """Paper coordinates of the current fixed hand (eq. 1), continuous within a phase."""
        return self.supervisor.theta(data)

    def hand_position(self, data, hand: int) -> np.ndarray:
        return self.supervisor.hand_position(data, hand)

    def observe(self, data: mujoco.MjData) -> BrachiationObservation:
        theta, theta_dot = self.theta(data)
        noise = self.plant.sensor_noise
        if noise > 0:  # plant.sensor_noise: on the joint angles and rates the controller sees
            theta = theta + self._rng.normal(0.0, noise, 3)
            theta_dot = theta_dot + self._rng.normal(0.0, noise, 3)
        fixed = self.hand_position(data, self.phase.fixed_hand)
        target = self.supervisor.target(data)
        return BrachiationObservation(
            t=float(data.time),
            theta=theta,
            theta_dot=theta_dot,
            fixed_hand=self.phase.fixed_hand,
            fixed_hand_position=fixed,
            free_hand_position=self.hand_position(data, 3 - self.phase.fixed_hand),
            target=target,
            target_relative=target - fixed,
            grasps=self.phase.grasps,
            keep_out=self.keep_out,
            line_end=self.line_end,
            catch_band=self.task.catch_line_tolerance,
            catch_radius=np.inf if self.task.catch_target_radius is None else self.task.catch_target_radius,
            line_slope=self._slope(data, fixed[0], target[0]) if self.line.moves else 0.0,
            line_under_fixed=self.line.height_at(data, fixed[0]) if self.line.moves else None,
            pivot=self._pivot(data) if self.line.moves else None,
        )

    def _pivot(self, data: mujoco.MjData) -> tuple[float, ...]:
        """The node the fixed hand holds as a mass on a spring: the line's local stiffness
        1 / F_jj there (F the springs' flexibility), its mass in the shape of its static
        deflection under a load there (Rayleigh: sum m_i (F_ij / F_jj)^2), its height about its
        equilibrium under the robot's weight, and its damping ratio's damping."""
        span = self.span
        body = int(self.model.eq_obj2id[self.supervisor.grasp_constraint(self.phase.fixed_hand)])
        j = span.node_of_body[body]
        z, v = float(data.qpos[span.qadr[j]]), float(data.qvel[span.dadr[j]])
        return (
            z - float(self._pivot_rest[j]), v, float(self._pivot_stiffness[j]),
            float(self._pivot_damping[j]), float(span.rayleigh_mass[j]),
        )  # fmt: skip

    def _slope(self, data: mujoco.MjData, x_fixed: float, x_target: float) -> float:
        """The line's chord from the fixed hand to the target, rise per metre."""
        if abs(x_target - x_fixed) < 1e-6:
            return 0.0
        rise = self.line.height_at(data, x_target) - self.line.height_at(data, x_fixed)
        return float(rise / (x_target - x_fixed))

    def apply(self, data: mujoco.MjData, command: BrachiationCommand | np.ndarray) -> np.ndarray:
        """A :class:`BrachiationCommand` (or an array of one torque) -> ctrl of the shoulder
        motor, clamped, in the motor's frame; its grasp point to the supervisor."""
        if isinstance(command, BrachiationCommand):
            torque, grasp_x, window = float(command.torque), command.grasp_x, command.catch_window
            usable = np.isfinite(torque) and (grasp_x is None or np.isfinite(grasp_x))
            if window is not None:
                usable = usable and bool(np.all(np.isfinite(window))) and window[0] <= window[1]
        else:
            array = np.atleast_1d(np.asarray(command, dtype=float))
            usable = array.shape == (1,) and bool(np.isfinite(array[0]))
            torque, grasp_x, window = (float(array[0]) if usable else np.nan), None, None
        if not usable:
            raise ControllerError(f"brachiation controller returned an unusable command: {command}")
        self.supervisor.aim(
            None if grasp_x is None else float(grasp_x),
            None if window is None else (float(window[0]), float(window[1])),
        )
        torque = float(np.clip(torque, -self.torque_max, self.torque_max))
        data.ctrl[0] = motor_torque(torque, self.phase.fixed_hand)
        return np.array([torque])

    def before_physics_step(self, data: mujoco.MjData) -> None:
        """``task.wind_gust``: its force now, spread over the span's nodes."""
        if self._gust is not None:
            bodies = self.span.bodies
            data.xfrc_applied[bodies, 2] = self._gust.at(float(data.time)) / len(bodies)

    def after_physics_step(self, data: mujoco.MjData) -> list[dict]:
        """The grasp supervisor's look at the physics step (cablesim/robots/brachiation/grasps.py)."""
        return self.supervisor.after_physics_step(data)

    # -- trace, display and metrics --------------------------------------------------------
    def trace_row(self, data: mujoco.MjData, obs: BrachiationObservation) -> dict:
        rel = obs.free_hand_position - obs.fixed_hand_position
        theta, theta_dot = self.theta(data) if self.plant.sensor_noise > 0 else (obs.theta, obs.theta_dot)
        model_rel = free_hand_position(self.chain(), theta)
        free = obs.free_hand_position
        return {
            "theta": theta,
            "theta_dot": theta_dot,
            "fixed_hand": np.array([obs.fixed_hand]),
            "grasps": np.array([obs.grasps]),
            "hand_1": self.hand_position(data, 1),
            "hand_2": self.hand_position(data, 2),
            "free_hand_xyz": np.array([free[0], 0.0, free[1]]),
            "target": obs.target,
            "target_xyz": np.array([obs.target[0], 0.0, obs.target[1]]),
            "free_hand_model_error": np.array([np.linalg.norm(rel - np.asarray(model_rel))]),
            "joint_q": data.qpos[self._qadr].copy(),
            "grasps_refused": np.array([len(self.supervisor.refused)]),
            "obstacle_contact_steps": np.array([self.supervisor.contact_steps]),
            "obstacle_clearance": np.array([self._clearance(data, obs.fixed_hand_position)]),
            **(self._line_row(data, obs) if self.line.moves else {}),
        }

    def _line_row(self, data: mujoco.MjData, obs: BrachiationObservation) -> dict:
        """A flexible line: its nodes' heights, its height under each hand, its deflection under
        the fixed hand against its rest shape without the robot, and its energy."""
        span, h1, h2 = self.span, self.hand_position(data, 1), self.hand_position(data, 2)
        x = float(obs.fixed_hand_position[0])
        rest = span.chord + float(np.interp(x, span.x, self.line_rest))
        return {
            "line_z": data.xpos[span.bodies, 2].copy(),
            "line_at_hands": np.array([self.line.height_at(data, h1[0]), self.line.height_at(data, h2[0])]),
            "line_deflection": np.array([rest - self.line.height_at(data, x)]),
            "line_energy": np.array([span.energy(data, self.line_rest)]),
        }

    def _clearance(self, data: mujoco.MjData, fixed: np.ndarray) -> float:
        """The links' least distance to an obstacle within reach, on the capsules as MuJoCo
        placed them (the swing as flown)."""
        near = tuple(o for o in self.obstacles if abs(o.centre - fixed[0]) < 2.0)
        if not near:
            return np.nan
        mujoco.mj_kinematics(self.model, data)  # the capsules at this qpos (mj_step's are a step old)
        start, end, radii = geom_segments(self.model, data, self._link_geoms)
        return float(
            min(
                (segment_obstacle_distance(start, end, o, self.line.height_at(data, o.centre)) - radii).min()
                for o in near
            )
        )

    def constants(self) -> dict[str, np.ndarray]:
        rule = self.task.catch_rule()
        out: dict[str, Any] = {
            "const_line_height": self.line_height,
            "const_torque_limit": self.torque_max,
            "const_theta_max": self.theta_max,
        }
        for key, value in rule.items():
            out[f"const_{key}"] = np.nan if value is None else value
        out["const_obstacles"] = np.array(
            [[o.start, o.end, o.radius, float(o.shape == "sphere")] for o in self.obstacles]
        ).reshape(-1, 4)
        out["const_line_end"] = self.line_end
        if self.line.moves:
            span = self.span
            out["const_line_x"] = span.x
            out["const_line_rest_z"] = span.chord + self.line_rest
            out["const_line_tension"] = span.span.tension()
        return {k: np.asarray(v, dtype=float) for k, v in out.items()}

    def prediction_points(self, obs: BrachiationObservation, prediction: np.ndarray) -> np.ndarray:
        """The predicted free-hand path (relative to the fixed hand) as world points."""
        rel = np.asarray(prediction, dtype=float).reshape(-1, 2)
        base = obs.fixed_hand_position
        return np.column_stack([base[0] + rel[:, 0], np.zeros(len(rel)), base[1] + rel[:, 1]])

    def static_paths(self, duration: float) -> dict[str, np.ndarray]:
        return {}

    @classmethod
    def metrics(cls, trace: Mapping[str, np.ndarray]) -> dict:
        from cablesim.robots.brachiation.metrics import brachiation_metrics

        return brachiation_metrics(trace)

    @classmethod
    def figures(cls, trace, metrics: dict, out: Path) -> list[Path]:
        from cablesim.robots.brachiation.figures import brachiation_figures

        return brachiation_figures(trace, metrics, out)

    figure_sets = {"paper": "paper 001 Figs. 3-9, the grasp switches marked"}

    @classmethod
    def figure_set(cls, name: str, trace, metrics: dict, out: Path) -> list[Path]:
        from cablesim.robots.brachiation.figures import paper_figures

        if name != "paper":
            return super().figure_set(name, trace, metrics, out)
        return paper_figures(trace, metrics, out)
