"""Robot adapter of the brachiation robot: paper coordinates, torque -> ctrl, and the grasp
supervisor (catch rule, grasp switch with impact projection, release, joint re-assignment)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import mujoco
import numpy as np

from cablesim.errors import ControllerError
from cablesim.robots.brachiation_dynamics import (
    LinkChain,
    chain_from_model,
    free_hand_position,
    wrap_angle,
)
from cablesim.settings import require

THETA_JOINTS = ("theta1", "theta2", "theta3")


@dataclass(frozen=True)
class BrachiationPlant:
    """Perturbations of the simulated plant; the controller's model stays nominal."""

    arm_mass: float | None = None  # kg, each arm
    body_mass: float | None = None  # kg
    friction: float | None = None  # N m s/rad, every viscous friction coefficient

    def __post_init__(self):
        require(self.arm_mass is None or self.arm_mass > 0, "arm_mass must be > 0")
        require(self.body_mass is None or self.body_mass > 0, "body_mass must be > 0")
        require(self.friction is None or self.friction >= 0, "friction must be >= 0")


@dataclass(frozen=True)
class BrachiationTask:
    """Initial pose, target and catch rule of a brachiation run."""

    initial_theta: tuple[float, ...] = (-3 * np.pi / 4, -np.pi / 2, np.pi / 4)
    grasp_step: float = 0.7  # m, target grasp point ahead of the fixed hand along the line
    catch_line_tolerance: float = 0.02  # m, free hand at most this far from the line
    catch_target_radius: float | None = None  # m, and this close to the target point (None: off)
    catch_min_advance: float = 0.3  # m, free hand at least this far ahead of the fixed hand
    catch_min_interval: float = 0.5  # s since the last switch
    max_grasps: int = 1000  # stop switching after this many grasps

    def __post_init__(self):
        require(len(self.initial_theta) == 3, "initial_theta needs 3 angles")
        require(self.grasp_step > 0, "grasp_step must be > 0")
        require(self.catch_line_tolerance > 0, "catch_line_tolerance must be > 0")
        require(self.catch_target_radius is None or self.catch_target_radius > 0,
                "catch_target_radius must be > 0")
        require(self.catch_min_advance >= 0, "catch_min_advance must be >= 0")
        require(self.catch_min_interval >= 0, "catch_min_interval must be >= 0")

    def catch_rule(self) -> dict:
        keys = ("catch_line_tolerance", "catch_target_radius", "catch_min_advance",
                "catch_min_interval", "grasp_step")
        return {k: asdict(self)[k] for k in keys}


def apply_plant(spec: mujoco.MjSpec, plant: BrachiationPlant, rng: np.random.Generator) -> None:
    if plant.arm_mass is not None:
        spec.body("arm_1").mass = plant.arm_mass
        spec.body("arm_2").mass = plant.arm_mass
    if plant.body_mass is not None:
        spec.body("body").mass = plant.body_mass
    if plant.friction is not None:
        for name in THETA_JOINTS:
            spec.joint(name).damping = [plant.friction, 0.0, 0.0]
        for name in ("pivot_2", "body_2"):
            spec.tendon(name).damping = [plant.friction, 0.0, 0.0]


def apply_task(spec: mujoco.MjSpec, task: BrachiationTask) -> None:
    """No task setting of the brachiation robot changes the robot itself."""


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


@dataclass
class _Phase:
    fixed_hand: int = 1
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    last_switch: float = 0.0
    grasps: int = 0


class BrachiationRobot:
    """Adapter between MjData and a brachiation controller (one motor, joint theta2)."""

    kind = "brachiation"
    model_name = "brachiation"
    Plant = BrachiationPlant
    Task = BrachiationTask

    def __init__(self, model: mujoco.MjModel, task: BrachiationTask):
        self.model = model
        self.task = task
        self.chains = {1: chain_from_model(model, 1), 2: chain_from_model(model, 2)}
        self._qadr = np.array([model.joint(n).qposadr[0] for n in THETA_JOINTS])
        self._dadr = np.array([model.joint(n).dofadr[0] for n in THETA_JOINTS])
        self._eq = {1: model.equality("grasp_1").id, 2: model.equality("grasp_2").id}
        self._site = {1: model.site("hand_1").id, 2: model.site("hand_2").id}
        self._line = model.body("line").id
        self._damping_nominal = model.dof_damping.copy()
        self._tendon_damping_nominal = model.tendon_damping.copy()
        self._tendon = {n: model.tendon(n).id for n in ("pivot_2", "body_2")}
        self.line_height = float(model.body("line").pos[2])
        self.torque_max = float(model.actuator("shoulder").ctrlrange[1])
        self.phase = _Phase()
        self.events: list[dict] = []

    # -- state -----------------------------------------------------------------------------
    def reset(self, data: mujoco.MjData) -> None:
        mujoco.mj_resetData(self.model, data)
        data.qpos[self._qadr] = self.task.initial_theta
        self.phase = _Phase()
        self.events = []
        mujoco.mj_forward(self.model, data)
        self._grasp(data, 1, release=None, project=False)
        self.phase.grasps = 0
        self.events = []

    def chain(self) -> LinkChain:
        return self.chains[self.phase.fixed_hand]

    def _raw_theta(self, data) -> tuple[np.ndarray, np.ndarray]:
        q = data.qpos[self._qadr]
        dq = data.qvel[self._dadr]
        if self.phase.fixed_hand == 1:
            return q.copy(), dq.copy()
        raw = np.array([q[0] + q[1] + np.pi, -q[1], q[2] - q[1] - np.pi])
        return raw, np.array([dq[0] + dq[1], -dq[1], dq[2] - dq[1]])

    def theta(self, data) -> tuple[np.ndarray, np.ndarray]:
        """Paper coordinates of the current fixed hand (eq. 1), continuous within a phase."""
        raw, rate = self._raw_theta(data)
        return raw + self.phase.offset, rate

    def hand_position(self, data, hand: int) -> np.ndarray:
        p = data.site_xpos[self._site[hand]]
        return np.array([p[0], p[2]])

    def target(self, data) -> np.ndarray:
        fixed = self.hand_position(data, self.phase.fixed_hand)
        return np.array([fixed[0] + self.task.grasp_step, self.line_height])

    def observe(self, data: mujoco.MjData) -> BrachiationObservation:
        theta, theta_dot = self.theta(data)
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
        )

    def apply(self, data: mujoco.MjData, command: np.ndarray) -> np.ndarray:
        """Torque on the paper's theta2 -> ctrl of the shoulder motor (sign flips with hand 2)."""
        command = np.atleast_1d(np.asarray(command, dtype=float))
        if command.shape != (1,) or not np.all(np.isfinite(command)):
            raise ControllerError(f"brachiation controller returned an unusable command: {command}")
        torque = float(np.clip(command[0], -self.torque_max, self.torque_max))
        data.ctrl[0] = torque if self.phase.fixed_hand == 1 else -torque
        return np.array([torque])

    # -- grasp supervisor ------------------------------------------------------------------
    def catch_ready(self, data: mujoco.MjData) -> bool:
        """The catch rule (scenario settings, written into metrics.json)."""
        task = self.task
        if self.phase.grasps >= task.max_grasps:
            return False
        if data.time - self.phase.last_switch < task.catch_min_interval:
            return False
        free = self.hand_position(data, 3 - self.phase.fixed_hand)
        fixed = self.hand_position(data, self.phase.fixed_hand)
        if abs(free[1] - self.line_height) > task.catch_line_tolerance:
            return False
        if free[0] - fixed[0] < task.catch_min_advance:
            return False
        if task.catch_target_radius is not None:
            if np.linalg.norm(free - self.target(data)) > task.catch_target_radius:
                return False
        return True

    def after_physics_step(self, data: mujoco.MjData) -> list[dict]:
        if not self.catch_ready(data):
            return []
        new = 3 - self.phase.fixed_hand
        before = len(self.events)
        self._grasp(data, new, release=self.phase.fixed_hand, project=True)
        return self.events[before:]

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

    def _grasp(self, data: mujoco.MjData, hand: int, release: int | None, project: bool) -> None:
        m = self.model
        pos = data.site_xpos[self._site[hand]] - data.xpos[self._line]
        m.eq_data[self._eq[hand], 3:6] = pos
        if project:
            self.project_impact(data, (hand,) if release is None else (hand, release))
        data.eq_active[self._eq[hand]] = 1
        self.events.append({"t": float(data.time), "kind": "grasp", "hand": hand,
                            "x": float(pos[0]), "z": float(data.site_xpos[self._site[hand]][2])})
        if release is not None:
            data.eq_active[self._eq[release]] = 0
            rp = data.site_xpos[self._site[release]]
            self.events.append({"t": float(data.time), "kind": "release", "hand": release,
                                "x": float(rp[0]), "z": float(rp[2])})
            self.phase.grasps += 1
        self.phase.fixed_hand = hand
        self.phase.last_switch = float(data.time)
        self._set_friction(hand)
        raw, _ = self._raw_theta(data)
        wrapped = np.array([wrap_angle(raw[0]), raw[1], wrap_angle(raw[2])])
        self.phase.offset = wrapped - raw
        mujoco.mj_forward(m, data)

    def _set_friction(self, hand: int) -> None:
        """Pivot and body-joint friction act in the fixed hand's chain (see the MJCF)."""
        m = self.model
        d1, d3 = self._dadr[0], self._dadr[2]
        m.dof_damping[:] = self._damping_nominal
        m.tendon_damping[:] = self._tendon_damping_nominal
        if hand == 1:
            m.tendon_damping[[self._tendon["pivot_2"], self._tendon["body_2"]]] = 0.0
        else:
            m.dof_damping[[d1, d3]] = 0.0

    # -- trace and metrics -----------------------------------------------------------------
    def trace_row(self, data: mujoco.MjData, obs: BrachiationObservation) -> dict:
        rel = obs.free_hand_position - obs.fixed_hand_position
        chain = self.chain()
        model_rel = free_hand_position(chain, obs.theta)
        return {
            "theta": obs.theta,
            "theta_dot": obs.theta_dot,
            "fixed_hand": np.array([obs.fixed_hand]),
            "hand_1": self.hand_position(data, 1),
            "hand_2": self.hand_position(data, 2),
            "target": obs.target,
            "free_hand_model_error": np.array([np.linalg.norm(rel - np.asarray(model_rel))]),
            "joint_q": data.qpos[self._qadr].copy(),
        }

    def metrics(self, trace: dict[str, np.ndarray]) -> dict:
        t = trace["t"]
        if t.size == 0:
            return {}
        grasps = [e for e in self.events if e["kind"] == "grasp" and e["t"] > 0]
        limit = 4 * np.pi / 3
        q = trace["joint_q"]
        physical_excess = np.max(np.abs(q[:, 1])) - limit
        paper_excess = np.max(np.abs(trace["theta"])) - limit
        hands = np.stack([trace["hand_1"][:, 1], trace["hand_2"][:, 1]], axis=1)
        dt = np.diff(t, append=t[-1] + (t[1] - t[0] if t.size > 1 else 0.0))
        torque = trace["ctrl"][:, 0]
        shoulder_rate = trace["theta_dot"][:, 1]
        start_x = trace["hand_1"][0, 0]
        all_x = np.concatenate([trace["hand_1"][:, 0], trace["hand_2"][:, 0]])
        swing_times = np.diff([0.0] + [e["t"] for e in grasps])
        return {
            "grasps": len(grasps),
            "time_to_first_grasp_s": grasps[0]["t"] if grasps else None,
            "forward_distance_m": float(max(e["x"] for e in grasps) - start_x) if grasps else 0.0,
            "hand_travel_max_m": float(all_x.max() - start_x),
            "mean_swing_time_s": float(np.mean(swing_times)) if grasps else None,
            "torque_max_abs_Nm": float(np.max(np.abs(torque))),
            "torque_limit_Nm": self.torque_max,
            "torque_requested_max_abs_Nm": float(np.max(np.abs(trace["command"][:, 0]))),
            "joint_limit_excess_max_rad": float(max(physical_excess, 0.0)),
            "paper_theta_limit_excess_max_rad": float(max(paper_excess, 0.0)),
            "hand_above_line_max_m": float(np.max(hands - self.line_height)),
            "energy_J": float(np.sum(np.abs(torque * shoulder_rate) * dt)),
            "catch_rule": self.task.catch_rule(),
            "events": self.events,
        }
