"""Robot adapter of the brachiation robot: paper coordinates, torque -> ctrl, and the grasp
supervisor (catch rule, grasp switch with impact projection, release, joint re-assignment).

A command is the shoulder torque on theta2, optionally followed by the x of the grasp point the
controller aims at (its hand closes there: the catch rule's target, within
``catch_target_radius``, instead of ``grasp_step`` ahead of the fixed hand; NaN: the task's)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from cablesim.errors import ControllerError, SettingsError
from cablesim.model_files import shipped_model
from cablesim.protocol import Display, Marker, OverlayLine, Panel, RobotBase, RobustnessLevels, Series
from cablesim.robots.brachiation.clearance import LinkCapsules, clearance
from cablesim.robots.brachiation.dynamics import (
    BrachiationModel,
    LinkChain,
    chain_from_model,
    free_hand_position,
    reachable_spacing,
    switch_map,
    wrap_angle,
)
from cablesim.robots.brachiation.obstacles import add_obstacles, blocking, check_layout, keep_out
from cablesim.robots.brachiation.settings import (
    ROBOT_MODELS,
    SCENARIOS,
    THETA_JOINTS,
    BrachiationPlant,
    BrachiationTask,
    edit_plant,
)
from cablesim.robots.brachiation.solid_line import SolidLine, add_solid_line

ABOVE_LINE_DEGRADED_M = 0.05  # run health: a hand this far above the line is "degraded"
ABOVE_LINE_FAILED_M = 0.25  # and this far "failed"
JOINT_COLORS = ((70, 140, 230), (245, 140, 40), (60, 180, 90))

TRACE_SCHEMA = {
    "theta": "paper coordinates theta1..3 of the fixed hand's chain (rad), eq. (1)",
    "theta_dot": "their rates (rad/s)",
    "fixed_hand": "the grasping hand, 1 or 2",
    "grasps": "grasps made so far",
    "hand_1": "hand 1 position (x, z) in the world (m)",
    "hand_2": "hand 2 position (x, z) in the world (m)",
    "free_hand_xyz": "the free hand in the world (x, y, z) (m)",
    "target": "target grasp point (x, z) in the world (m): the controller's when it names one",
    "target_xyz": "the same as a world point (x, y, z) (m)",
    "free_hand_model_error": "|free hand from MuJoCo - from the analytic chain| (m)",
    "joint_q": "MuJoCo's theta1..3 joint positions (hand 1's chain) (rad)",
    "const_line_height": "height of the line (m)",
    "const_torque_limit": "shoulder torque bound (N m), the motor's ctrlrange",
    "const_theta_max": "theta2 stop (rad), the joint's range",
    "const_catch_line_tolerance": "catch rule: free hand within this of the line (m)",
    "const_catch_target_radius": "catch rule: and within this of the target, NaN when off (m)",
    "const_catch_min_advance": "catch rule: at least this far ahead of the fixed hand (m)",
    "const_catch_min_interval": "catch rule: at least this long after the last switch (s)",
    "const_grasp_step": "target grasp point ahead of the fixed hand (m)",
    "const_obstacle_margin": "catch rule: no grasp within this of an obstacle (m)",
    "const_obstacles": "obstacles along the line, a row each: start x, end x, radius (m), 1 if a sphere",
    "const_line_end": "the line's end: no grasp beyond it (m; inf: none)",
    "grasps_refused": "catches refused on an obstacle (or its margin) so far",
    "obstacle_contact_steps": "physics steps with a contact between the robot and an obstacle so far",
    "obstacle_clearance": "least distance of a link capsule to an obstacle within 2 m (m; NaN: none)",
    "event_hand": "the hand of each grasp / release event",
    "event_x": "its x position (m)",
    "event_z": "its height (m)",
    **{
        f"event_rate{i}_{when}": f"theta{i} rate of the {chain} chain {when} the switch's impact (rad/s); "
        "a grasp and its release share it"
        for i in (1, 2, 3)
        for when, chain in (("before", "old"), ("after", "new"))
    },
}

DISPLAY = Display(
    panels=(
        Panel(
            "/joints",
            "joint angles (rad)",
            tuple(
                Series(f"/joints/theta_{i + 1}", f"theta {i + 1}", "theta", i, c)
                for i, c in enumerate(JOINT_COLORS)
            ),
        ),
        Panel(
            "/torque",
            "shoulder torque (N m)",
            (
                Series("/torque/applied", "applied", "ctrl", 0, (230, 80, 70)),
                Series("/torque/limit_max", "bound", "const_torque_limit", None, (150, 150, 150)),
                Series("/torque/limit_min", "bound", "const_torque_limit", None, (150, 150, 150), -1.0),
            ),
        ),
    ),
    markers=(
        Marker("/world/target", "target_xyz", (230, 60, 60), 0.03, video=True),
        Marker("/world/free_hand", "free_hand_xyz", (70, 140, 230), 0.02, trail=True),
    ),
    overlay=(
        OverlayLine("torque {:+6.1f} N m", "ctrl", 0),
        OverlayLine("grasps {:.0f}", "grasps", 0),
    ),
    video_camera="track",
    eye=(0.5, -2.6, 1.75),
    look_at=(0.5, 0.0, 1.55),
)


@dataclass
class BrachiationObservation:
    """Paper coordinates of the fixed hand's chain, and the task."""

    t: float
    theta: np.ndarray
    theta_dot: np.ndarray
    fixed_hand: int
    fixed_hand_position: np.ndarray  # (x, z) world
    free_hand_position: np.ndarray  # (x, z) world
    target: np.ndarray  # target grasp point (x, z) world
    target_relative: np.ndarray  # target - fixed hand, (x along the line, y up)
    grasps: int
    keep_out: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # no-grasp x intervals
    line_end: float = np.inf  # no grasp beyond this x


@dataclass
class _Phase:
    fixed_hand: int = 1
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    last_switch: float = 0.0
    grasps: int = 0


class BrachiationRobot(RobotBase):
    """Adapter between MjData and a brachiation controller (one motor, joint theta2)."""

    name = "brachiation"
    Plant = BrachiationPlant
    Task = BrachiationTask
    display = DISPLAY
    trace_schema = TRACE_SCHEMA
    scenarios = SCENARIOS
    gym_tasks = {"cablesim/Brachiation-v0": "cablesim.robots.brachiation.env_task:BrachiationTravelTask"}
    robustness = RobustnessLevels(  # cablesim robustness (cablesim/sweeps/robustness.py)
        controllers=("swing-rti",),  # nmpc by --controller (about ten minutes: docs/sweeps.md)
        duration=12.0,
        model_parameters={"plant.arm_mass": 1.2, "plant.body_mass": 3.0, "plant.friction": 0.05},
        sensor_noise=(1e-3, 3e-3, 1e-2),
        push_force=(1.0, 3.0, 10.0),
        push_duration=0.1,
        push_interval=2.0,
        actuator_noise=("plant.torque_noise", (0.3, 0.6, 1.1)),  # N m, up to RealAIGym's 1.1
        actuator_response=("plant.torque_response", (0.1, 0.5, 1.5, 2.0)),  # RealAIGym's range of k
    )
    push_body, push_axes = "body", (0, 2)  # plant.push_* pulses: the body, in the robot's plane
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
        add_obstacles(spec, task.layout(), task.line_length)
        if task.solid_line:
            add_solid_line(spec)
        if plant is not None:
            edit_plant(spec, plant)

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
        self._solid = SolidLine(model, task.catch_line_tolerance) if task.solid_line else None
        self._qadr = np.array([model.joint(n).qposadr[0] for n in THETA_JOINTS])
        self._dadr = np.array([model.joint(n).dofadr[0] for n in THETA_JOINTS])
        self._eq = {1: model.equality("grasp_1").id, 2: model.equality("grasp_2").id}
        self._site = {1: model.site("hand_1").id, 2: model.site("hand_2").id}
        self._line = model.body("line").id
        self._obstacle_geoms = {g for g in range(model.ngeom) if model.geom(g).name.startswith("obstacle_")}
        self._damping_nominal = model.dof_damping.copy()
        self._tendon = {n: model.tendon(n).id for n in ("pivot_2", "body_2")}
        self.line_height = float(model.body("line").pos[2])
        self.torque_max = float(model.actuator("shoulder").ctrlrange[1])
        self.theta_max = float(model.joint("theta2").range[1])
        self.obstacles = task.layout()
        self.line_end = np.inf if task.line_length is None else float(task.line_length)
        self.keep_out = keep_out(self.obstacles, task.obstacle_margin)
        self._capsules = LinkCapsules.from_model(model)
        if self.obstacles:
            self._check_layout(model)
        self.phase = _Phase()
        self.events: list[dict] = []
        self._refused: set[tuple[int, int]] = set()  # (swing, obstacle) refusals counted
        self._contact_steps = 0
        self._named_target: float | None = None  # the controller's grasp point (x)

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
        self.phase = _Phase()
        mujoco.mj_forward(self.model, data)
        self.grasp(data, 1, release=None, project=False)
        self.phase.grasps = 0
        self.events = []
        self._refused = set()
        self._contact_steps = 0
        self._named_target = None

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
        q = data.qpos[self._qadr]
        dq = data.qvel[self._dadr]
        if self.phase.fixed_hand == 1:
            return q.copy(), dq.copy()
        return switch_map(q, dq)

    def theta(self, data) -> tuple[np.ndarray, np.ndarray]:
        """Paper coordinates of the current fixed hand (eq. 1), continuous within a phase."""
        raw, rate = self.raw_theta(data)
        return raw + self.phase.offset, rate

    def hand_position(self, data, hand: int) -> np.ndarray:
        p = data.site_xpos[self._site[hand]]
        return np.array([p[0], p[2]])

    def target(self, data) -> np.ndarray:
        """The grasp point: the controller's (its command's second element) or the task's."""
        if self._named_target is not None:
            return np.array([self._named_target, self.line_height])
        fixed = data.site_xpos[self._site[self.phase.fixed_hand]]
        return np.array([fixed[0] + self.task.grasp_step, self.line_height])

    def observe(self, data: mujoco.MjData) -> BrachiationObservation:
        theta, theta_dot = self.theta(data)
        noise = self.plant.sensor_noise
        if noise > 0:  # plant.sensor_noise: on the joint angles and rates the controller sees
            theta = theta + self._rng.normal(0.0, noise, 3)
            theta_dot = theta_dot + self._rng.normal(0.0, noise, 3)
        fixed = self.hand_position(data, self.phase.fixed_hand)
        target = self.target(data)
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
        )

    def apply(self, data: mujoco.MjData, command: np.ndarray) -> np.ndarray:
        """Torque on the paper's theta2 -> ctrl of the shoulder motor (sign flips with hand 2);
        a second element names the grasp point's x (NaN: the task's target)."""
        command = np.atleast_1d(np.asarray(command, dtype=float))
        named = command.shape == (2,) and (np.isfinite(command[1]) or np.isnan(command[1]))
        if not (command.shape == (1,) or named) or not np.isfinite(command[0]):
            raise ControllerError(f"brachiation controller returned an unusable command: {command}")
        self._named_target = float(command[1]) if named and np.isfinite(command[1]) else None
        torque = float(np.clip(command[0], -self.torque_max, self.torque_max))
        data.ctrl[0] = torque if self.phase.fixed_hand == 1 else -torque
        return np.array([torque])

    # -- grasp supervisor ------------------------------------------------------------------
    def catch_ready(self, data: mujoco.MjData) -> bool:
        """The catch rule (scenario settings, written into the trace); cheapest tests first,
        since it runs after every physics step."""
        task, phase = self.task, self.phase
        if data.time - phase.last_switch < task.catch_min_interval or phase.grasps >= task.max_grasps:
            return False
        free = data.site_xpos[self._site[3 - phase.fixed_hand]]
        if abs(free[2] - self.line_height) > task.catch_line_tolerance:
            return False
        fixed_x = data.site_xpos[self._site[phase.fixed_hand], 0]
        if free[0] - fixed_x < task.catch_min_advance:
            return False
        if task.catch_target_radius is not None:
            target_x = fixed_x + task.grasp_step if self._named_target is None else self._named_target
            dx = free[0] - target_x
            dz = free[2] - self.line_height
            if dx * dx + dz * dz > task.catch_target_radius**2:
                return False
        if free[0] > self.line_end:
            return False
        if self.obstacles and (k := blocking(self.keep_out, free[0])) is not None:
            self._refuse(data, k)
            return False
        return True

    def _refuse(self, data: mujoco.MjData, obstacle: int) -> None:
        """A catch on an obstacle or its margin: refused, and counted once per swing and obstacle."""
        key = (self.phase.grasps, obstacle)
        if key in self._refused:
            return
        self._refused.add(key)
        hand = 3 - self.phase.fixed_hand
        free = data.site_xpos[self._site[hand]]
        _, rate = self.theta(data)
        event = {
            "t": float(data.time),
            "kind": "refused",
            "hand": hand,
            "x": float(free[0]),
            "z": float(free[2]),
        }
        for i in range(3):  # no switch, no impact: the rates as they are
            event[f"rate{i + 1}_before"] = event[f"rate{i + 1}_after"] = float(rate[i])
        self.events.append(event)

    def after_physics_step(self, data: mujoco.MjData) -> list[dict]:
        if data.ncon and self._touches_obstacle(data):
            self._contact_steps += 1
        if self._solid is not None:
            free = 3 - self.phase.fixed_hand
            self._solid.arm_when_clear(free, self.line_height - float(data.site_xpos[self._site[free]][2]))
        before = len(self.events)
        if not self.catch_ready(data):
            return self.events[before:]
        self.grasp(data, 3 - self.phase.fixed_hand, release=self.phase.fixed_hand, project=True)
        return self.events[before:]

    def _touches_obstacle(self, data: mujoco.MjData) -> bool:
        """A contact with an obstacle geom (the others: a solid line's, with a free hand)."""
        return any(not self._obstacle_geoms.isdisjoint(data.contact[i].geom) for i in range(data.ncon))

    def project_impact(self, data: mujoco.MjData, hands: tuple[int, ...]) -> None:
        """Plastic impact: the M-orthogonal projection of qvel onto 'these hands at rest'."""
        m, nv = self.model, self.model.nv
        rows = []
        for hand in hands:
            jacp = np.zeros((3, nv))
            mujoco.mj_jacSite(m, data, jacp, None, self._site[hand])
            rows.extend([jacp[0], jacp[2]])
        jac = np.array(rows)
        mass = np.zeros((nv, nv))
        mujoco.mj_fullM(m, data, mass)
        m_inv_jt = np.linalg.solve(mass, jac.T)
        impulse = np.linalg.solve(jac @ m_inv_jt, jac @ data.qvel)
        data.qvel[:] = data.qvel - m_inv_jt @ impulse

    def grasp(self, data: mujoco.MjData, hand: int, release: int | None, project: bool) -> None:
        """``hand`` takes the line where it is (releasing ``release``), with the impact's
        M-orthogonal projection of the velocities when ``project``."""
        m = self.model
        pos = data.site_xpos[self._site[hand]] - data.xpos[self._line]
        m.eq_data[self._eq[hand], 3:6] = pos
        _, rate_before = self.theta(data)  # the old chain's rates, before the impact
        if project:
            self.project_impact(data, (hand,) if release is None else (hand, release))
        data.eq_active[self._eq[hand]] = 1
        grasp_event = {
            "t": float(data.time),
            "kind": "grasp",
            "hand": hand,
            "x": float(pos[0]),
            "z": float(data.site_xpos[self._site[hand]][2]),
        }
        self.events.append(grasp_event)
        switch_events = [grasp_event]
        if release is not None:
            data.eq_active[self._eq[release]] = 0
            rp = data.site_xpos[self._site[release]]
            release_event = {"t": float(data.time), "kind": "release", "hand": release}
            release_event.update(x=float(rp[0]), z=float(rp[2]))
            switch_events.append(release_event)
            self.events.append(release_event)
            self.phase.grasps += 1
        self.phase.fixed_hand = hand
        self.phase.last_switch = float(data.time)
        self._set_friction(hand)
        if self._solid is not None:
            self._solid.disarm()
        raw, _ = self.raw_theta(data)
        if release is None:  # the run's start: the task's angles as given (sim 2: theta1 = -pi)
            self.phase.offset = np.zeros(3)
        else:  # a switch: the new chain's angles wrapped to (-pi, pi]
            wrapped = np.array([wrap_angle(raw[0]), raw[1], wrap_angle(raw[2])])
            self.phase.offset = wrapped - raw
        _, rate_after = self.theta(data)  # the new chain's rates, after the impact
        for event in switch_events:  # a grasp and its release share the impact
            for i in range(3):
                event[f"rate{i + 1}_before"] = float(rate_before[i])
                event[f"rate{i + 1}_after"] = float(rate_after[i])
        mujoco.mj_forward(m, data)

    def _set_friction(self, hand: int) -> None:
        """Pivot and body-joint friction act in the fixed hand's chain (see the MJCF)."""
        m = self.model
        d1, d3 = self._dadr[0], self._dadr[2]
        m.dof_damping[:] = self._damping_nominal
        pivot, body = self._tendon["pivot_2"], self._tendon["body_2"]
        if hand == 1:
            m.tendon_damping[[pivot, body]] = 0.0
        else:
            m.tendon_damping[pivot] = self._damping_nominal[d1]
            m.tendon_damping[body] = self._damping_nominal[d3]
            m.dof_damping[[d1, d3]] = 0.0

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
            "grasps_refused": np.array([len(self._refused)]),
            "obstacle_contact_steps": np.array([self._contact_steps]),
            "obstacle_clearance": np.array([self._clearance(theta, obs.fixed_hand_position)]),
        }

    def _clearance(self, theta: np.ndarray, fixed: np.ndarray) -> float:
        near = tuple(o for o in self.obstacles if abs(o.centre - fixed[0]) < 2.0)
        if not near:
            return np.nan
        return float(clearance(self._capsules, theta[None, :], fixed, near, self.line_height).min())

    def constants(self) -> dict[str, np.ndarray]:
        rule = self.task.catch_rule()
        out = {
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

    @staticmethod
    def robustness_success(row: dict) -> bool:
        """at least one strict forward grasp per 4 s of the run and the free hand never more
        than 5 cm above the line."""
        grasps, above, sim = row.get("grasps"), row.get("hand_above_line_max_m"), row.get("sim_time_s")
        if grasps is None or above is None or not sim:
            return False
        return grasps >= int(sim // 4.0) and above <= 0.05

    @classmethod
    def health(cls, metrics: dict) -> list[tuple[str, str]]:
        """A hand above the line (the line would stop it: the model is left) by over 5 cm
        (degraded) or 25 cm (failed); the theta2 stop passed by over 1 mrad (degraded)."""
        out = []
        above = metrics.get("hand_above_line_max_m", 0.0)
        if above > ABOVE_LINE_FAILED_M:
            out.append(("failed", f"a hand rose {above:.3g} m above the line"))
        elif above > ABOVE_LINE_DEGRADED_M:
            out.append(("degraded", f"a hand rose {above * 1e2:.3g} cm above the line"))
        if metrics.get("joint_limit_excess_max_rad", 0.0) > 1e-3:
            excess = metrics["joint_limit_excess_max_rad"]
            out.append(("degraded", f"theta2 passed its stop by {excess:.3g} rad"))
        return out

    @classmethod
    def figures(cls, trace, metrics: dict, out: Path) -> list[Path]:
        from cablesim.robots.brachiation.figures import brachiation_figures

        return brachiation_figures(trace, metrics, out)

    @classmethod
    def paper_figures(cls, trace, metrics: dict, out: Path) -> list[Path]:
        from cablesim.robots.brachiation.figures import paper_figures

        return paper_figures(trace, metrics, out)
