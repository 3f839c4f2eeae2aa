"""The brachiation robot's grasp supervisor: which hand holds the line, the catch rule checked
after every physics step, the grasp switch (the impact's M-orthogonal projection, the release,
the joints' re-assignment to the new chain and the friction that follows the fixed hand), and
the refusals of catches on an obstacle. The plant binding (cablesim/robots/brachiation/adapter.py)
holds one and reads its phase."""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from cablesim.robots.brachiation import names
from cablesim.robots.brachiation.dynamics import switch_map, wrap_angle
from cablesim.robots.brachiation.obstacles import blocking
from cablesim.robots.brachiation.solid_line import SolidLine


@dataclass
class Phase:
    """The current support phase: the fixed hand, the offset that keeps its chain's angles
    continuous, the time of the last switch and the grasps made."""

    fixed_hand: int = 1
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    last_switch: float = 0.0
    grasps: int = 0


class GraspSupervisor:
    """``GraspSupervisor(model, task, obstacles, keep_out, line_end, line)``: ``reset(data)`` at
    the start (hand 1 takes the line), ``after_physics_step(data)`` after each physics step (its
    events), ``aim(x)`` for the grasp point a controller names (None: the task's). The catch
    rule is measured against the ``line`` where it is now (cablesim/robots/brachiation/lines.py):
    a grasp connects the hand to the body under it, at the point of the catch."""

    def __init__(self, model: mujoco.MjModel, task, obstacles, keep_out: np.ndarray, line_end: float, line):
        self.model, self.task, self.line = model, task, line
        self.obstacles, self.keep_out, self.line_end = obstacles, keep_out, line_end
        self._qadr = np.array([model.joint(n).qposadr[0] for n in names.THETA_JOINTS])
        self._dadr = np.array([model.joint(n).dofadr[0] for n in names.THETA_JOINTS])
        self._eq = {h: model.equality(names.grasp(h)).id for h in (1, 2)}
        self._site = {h: model.site(names.hand(h)).id for h in (1, 2)}
        self.line_height = line.height  # at the starting grasp
        self._obstacle_geoms = {
            g for g in range(model.ngeom) if model.geom(g).name.startswith(names.OBSTACLE_PREFIX)
        }
        self._damping_nominal = model.dof_damping.copy()
        self._tendon = {n: model.tendon(n).id for n in names.FRICTION_TENDONS}
        self._solid = SolidLine(model, task.catch_line_tolerance) if task.solid_line else None
        self.phase = Phase()
        self.events: list[dict] = []
        self.refused: set[tuple[int, int]] = set()  # (swing, obstacle) refusals counted
        self.contact_steps = 0
        self.named_target: float | None = None  # the controller's grasp point (x)
        self.window: tuple[float, float] | None = None  # and where its gripper may close
        self.declined: set[int] = set()  # the swings (grasps made before) with a catch declined

    def reset(self, data: mujoco.MjData) -> None:
        """Hand 1 takes the line where it is (no impact): the run's start."""
        self.phase = Phase()
        self.grasp(data, 1, release=None, project=False)
        self.phase.grasps = 0
        self.events = []
        self.refused = set()
        self.contact_steps = 0
        self.named_target = None
        self.window = None
        self.declined = set()

    def grasp_constraint(self, hand: int) -> int:
        """The id of the equality holding ``hand`` to the line."""
        return self._eq[hand]

    def aim(self, x: float | None, window: tuple[float, float] | None = None) -> None:
        """The grasp point the controller aims at this tick (None: the task's) and the interval of
        x where its gripper may close (None: anywhere the catch rule allows)."""
        self.named_target, self.window = x, window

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
        """The grasp point: the controller's (its command's ``grasp_x``) or the task's."""
        if self.named_target is not None:
            x = self.named_target
        else:
            x = float(data.site_xpos[self._site[self.phase.fixed_hand], 0] + self.task.grasp_step)
        return np.array([x, self.line.height_at(data, x)])

    def catch_ready(self, data: mujoco.MjData) -> bool:
        """The catch rule (scenario settings, written into the trace); cheapest tests first,
        since it runs after every physics step."""
        task, phase = self.task, self.phase
        if data.time - phase.last_switch < task.catch_min_interval or phase.grasps >= task.max_grasps:
            return False
        free = data.site_xpos[self._site[3 - phase.fixed_hand]]
        if abs(free[2] - self.line.height_at(data, free[0])) > task.catch_line_tolerance:
            return False
        fixed_x = data.site_xpos[self._site[phase.fixed_hand], 0]
        if free[0] - fixed_x < task.catch_min_advance:
            return False
        if task.catch_target_radius is not None:
            target_x = fixed_x + task.grasp_step if self.named_target is None else self.named_target
            dx = free[0] - target_x
            dz = free[2] - self.line.height_at(data, target_x)
            if dx * dx + dz * dz > task.catch_target_radius**2:
                return False
        if free[0] > self.line_end:
            return False
        if self.window is not None and not self.window[0] <= free[0] <= self.window[1]:
            self._decline(data)
            return False
        if self.obstacles and (k := blocking(self.keep_out, free[0])) is not None:
            self._refuse(data, k)
            return False
        return True

    def _decline(self, data: mujoco.MjData) -> None:
        """A catch outside the controller's window: its gripper stays open (an event once a swing)."""
        if self.phase.grasps not in self.declined:
            self.declined.add(self.phase.grasps)
            self._no_catch(data, "declined")

    def _refuse(self, data: mujoco.MjData, obstacle: int) -> None:
        """A catch on an obstacle or its margin: refused, and counted once per swing and obstacle."""
        key = (self.phase.grasps, obstacle)
        if key not in self.refused:
            self.refused.add(key)
            self._no_catch(data, "refused")

    def _no_catch(self, data: mujoco.MjData, kind: str) -> None:
        """The event of a catch not made: the free hand where it is, the rates as they are (no
        switch, no impact)."""
        hand = 3 - self.phase.fixed_hand
        free = data.site_xpos[self._site[hand]]
        event = {"t": float(data.time), "kind": kind, "hand": hand, "x": float(free[0]), "z": float(free[2])}
        self._line_z(data, event)
        _, rate = self.theta(data)
        for i in range(3):
            event[f"rate{i + 1}_before"] = event[f"rate{i + 1}_after"] = float(rate[i])
        self.events.append(event)

    def after_physics_step(self, data: mujoco.MjData) -> list[dict]:
        if data.ncon and self._touches_obstacle(data):
            self.contact_steps += 1
        if self._solid is not None:
            free = 3 - self.phase.fixed_hand
            hand = data.site_xpos[self._site[free]]
            self._solid.arm_when_clear(free, self.line.height_at(data, hand[0]) - float(hand[2]))
        before = len(self.events)
        if not self.catch_ready(data):
            return self.events[before:]
        self.grasp(data, 3 - self.phase.fixed_hand, release=self.phase.fixed_hand, project=True)
        return self.events[before:]

    def _line_z(self, data: mujoco.MjData, event: dict) -> None:
        """A moving line's height under the event's point (a rigid line's is a constant)."""
        if self.line.moves:
            event["line_z"] = self.line.height_at(data, event["x"])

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
        site = data.site_xpos[self._site[hand]]
        body = self.line.body_at(float(site[0]))
        m.eq_obj2id[self._eq[hand]] = body  # the line's body (a flexible line's segment) under the hand
        pos = site - data.xpos[body]
        m.eq_data[self._eq[hand], 3:6] = pos
        _, rate_before = self.theta(data)  # the old chain's rates, before the impact
        if project:
            self.project_impact(data, (hand,) if release is None else (hand, release))
        data.eq_active[self._eq[hand]] = 1
        grasp_event = {
            "t": float(data.time),
            "kind": "grasp",
            "hand": hand,
            "x": float(site[0]),
            "z": float(site[2]),
        }
        self._line_z(data, grasp_event)
        self.events.append(grasp_event)
        switch_events = [grasp_event]
        if release is not None:
            data.eq_active[self._eq[release]] = 0
            rp = data.site_xpos[self._site[release]]
            release_event = {"t": float(data.time), "kind": "release", "hand": release}
            release_event.update(x=float(rp[0]), z=float(rp[2]))
            self._line_z(data, release_event)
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
