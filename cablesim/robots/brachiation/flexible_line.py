"""A flexible power line (``task.line=flexible``): a span between two towers that sags under
its own weight and under the robot, and swings when the robot pushes off.

The model is a taut string of lumped masses, in the robot's vertical plane. The span of length
L is cut into n segments of length h = L / n. Each of its n - 1 nodes is a body ``line_node_<k>``
of mass mu h on a vertical slide joint ``line_w_<k>`` (its deflection w_k below the towers'
chord), carrying a capsule ``line_<k>`` one segment long, along the rest shape's slope there:
the geom that the hands grasp and that the obstacles ride on. The towers hold w_0 = w_n = 0.
The line's energy is

    V = H / (2h) sum_k (w_(k+1) - w_k)^2 + EI / (2 h^3) sum_k (w_(k-1) - 2 w_k + w_(k+1))^2 + mu g h sum_k w_k

with H the horizontal tension, set from the sag at rest without the robot (a parabola,
sag = mu g L^2 / (8 H)), and EI the bending stiffness. Each sum is a set of MuJoCo fixed
tendons (``line_stretch_<k>``, ``line_bend_<k>``) with a spring of stiffness H / h or EI / h^3
and no rest length, so MuJoCo computes the forces. The damping is stiffness-proportional, chosen
to give the first mode ``line_damping_ratio``.

Why this model: a string of vertical nodes costs one degree of freedom per node and only
diagonal mass, so a 30 m span at 0.25 m runs faster than real time with the robot
(docs/robots/powerline.md, the three models measured). Its rest shape is the parabola exactly at
the nodes (lumped equal masses) and its modes are the taut string's. What it leaves out: the
line's horizontal motion and stretch (second order in the slope, 5 % at the towers for 0.4 m of
sag on 30 m), so H stays constant under the robot, and out-of-plane motion (the robot is planar).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

GRAVITY = 9.81
LINE_RADIUS = 0.01  # m, the rigid line's (models/brachiation.xml)
NODE_PREFIX = "line_node_"
JOINT_PREFIX = "line_w_"
GEOM_PREFIX = "line_"
TOWERS = ("tower_1", "tower_2")


@dataclass(frozen=True)
class Span:
    """The span's geometry and material, from the task's settings (the MJCF records them)."""

    first_tower_x: float  # m, world x of the first tower
    length: float  # m
    sag: float  # m, at mid-span at rest without the robot
    mass_per_m: float  # kg/m
    bending: float  # N m^2
    segment: float  # m, the target segment length (the span is cut into whole segments)
    damping_ratio: float  # of the first mode
    chord_height: float  # m, the towers' height

    @property
    def segments(self) -> int:
        return max(int(round(self.length / self.segment)), 4)

    @property
    def h(self) -> float:
        return self.length / self.segments

    def node_x(self) -> np.ndarray:
        """The n - 1 nodes' world x."""
        return self.first_tower_x + self.h * np.arange(1, self.segments)

    def node_at(self, x: float) -> int:
        """The node whose segment holds ``x`` (the nearest node)."""
        first = self.first_tower_x + self.h
        return int(np.clip(np.rint((x - first) / self.h), 0, self.segments - 2))

    def tension(self) -> float:
        """The horizontal tension H of the sag at rest: sag = mu g L^2 / (8 H)."""
        return self.mass_per_m * GRAVITY * self.length**2 / (8.0 * self.sag)

    def parabola(self, x: np.ndarray) -> np.ndarray:
        """The rest shape without the robot, as a deflection below the chord (negative down)."""
        s = np.asarray(x, dtype=float) - self.first_tower_x
        return -self.mass_per_m * GRAVITY * s * (self.length - s) / (2.0 * self.tension())

    def first_frequency(self) -> float:
        """The taut string's f_1 = (1 / 2L) sqrt(H / mu) (Hz)."""
        return np.sqrt(self.tension() / self.mass_per_m) / (2.0 * self.length)


def _tendon(spec: mujoco.MjSpec, name: str, joints: list[tuple[str, float]], k: float, c: float) -> None:
    tendon = spec.add_tendon()
    tendon.name = name
    tendon.stiffness = [k, 0.0, 0.0]  # linear (MuJoCo's polynomial's first coefficient)
    tendon.damping = [c, 0.0, 0.0]
    tendon.springlength = [0.0, 0.0]
    for joint, coef in joints:
        tendon.wrap_joint(joint, coef)


def add_flexible_line(spec: mujoco.MjSpec, span: Span) -> None:
    """The span's nodes, springs and towers, replacing the rigid line's geom (the ``line``
    body stays: its height is the starting grasp's, its x the run's origin)."""
    spec.delete(spec.geom("line"))
    n, h = span.segments, span.h
    slopes = np.gradient(span.parabola(span.node_x()), h)
    joints = []
    for k, x in enumerate(span.node_x()):
        body = spec.worldbody.add_body()
        body.name = f"{NODE_PREFIX}{k}"
        body.pos = [float(x), 0.0, span.chord_height]
        body.mass = span.mass_per_m * h
        body.inertia = [1e-4, 1e-4, 1e-4]
        body.explicitinertial = True
        joint = body.add_joint()
        joint.name = f"{JOINT_PREFIX}{k}"
        joint.type = mujoco.mjtJoint.mjJNT_SLIDE
        joint.axis = [0.0, 0.0, 1.0]
        joint.damping = [0.0, 0.0, 0.0]
        geom = body.add_geom()
        geom.name = f"{GEOM_PREFIX}{k}"
        geom.type = mujoco.mjtGeom.mjGEOM_CAPSULE
        rise = h / 2 * slopes[k]  # along the rest shape's slope there: the segments meet
        geom.fromto = [-h / 2, 0.0, -rise, h / 2, 0.0, rise]
        geom.size = [LINE_RADIUS, 0.0, 0.0]
        geom.mass = 0.0
        geom.material = "line"
        joints.append(joint.name)
    tension = span.tension()
    omega1 = 2.0 * np.pi * span.first_frequency()
    beta = 2.0 * span.damping_ratio / omega1  # stiffness-proportional: zeta_n = beta omega_n / 2
    stretch = tension / h
    padded: list[str | None] = [None, *joints, None]  # the towers: w = 0
    for k in range(n):
        pair = [(j, c) for j, c in ((padded[k + 1], 1.0), (padded[k], -1.0)) if j is not None]
        _tendon(spec, f"line_stretch_{k}", pair, stretch, beta * stretch)
    if span.bending > 0:
        bend = span.bending / h**3
        for k in range(1, n):
            triple = ((padded[k - 1], 1.0), (padded[k], -2.0), (padded[k + 1], 1.0))
            coefs = [(j, c) for j, c in triple if j is not None]
            _tendon(spec, f"line_bend_{k - 1}", coefs, bend, beta * bend)
    for name, x in zip(TOWERS, (span.first_tower_x, span.first_tower_x + span.length), strict=True):
        tower = spec.worldbody.add_geom()
        tower.name = name
        tower.type = mujoco.mjtGeom.mjGEOM_BOX
        tower.size = [0.08, 0.08, span.chord_height / 2]
        tower.pos = [x, 0.0, span.chord_height / 2]
        tower.rgba = [0.45, 0.45, 0.5, 1.0]


class FlexibleLine:
    """The span of a compiled model: the line's height under a point, the segment under a hand,
    its rest shapes and its energy."""

    def __init__(self, model: mujoco.MjModel, span: Span):
        self.model, self.span = model, span
        n = span.segments - 1
        self.bodies = np.array([model.body(f"{NODE_PREFIX}{k}").id for k in range(n)])
        self.qadr = np.array([model.joint(f"{JOINT_PREFIX}{k}").qposadr[0] for k in range(n)])
        self.dadr = np.array([model.joint(f"{JOINT_PREFIX}{k}").dofadr[0] for k in range(n)])
        self.x = span.node_x()
        self.xs = np.concatenate([[span.first_tower_x], self.x, [span.first_tower_x + span.length]])
        self.mass = model.body_mass[self.bodies].copy()
        self.chord = float(model.body_pos[self.bodies[0], 2])  # the towers' height
        self._stiffness = self._stiffness_matrix()
        compliance = np.linalg.inv(self._stiffness)
        self.flexibility = np.diag(compliance).copy()  # m/N at each node, loaded alone
        shapes = compliance / self.flexibility  # column j: the deflection under a load at j, 1 there
        self.rayleigh_mass = self.mass @ shapes**2  # the line's mass moving with node j
        self.node_of_body = {int(b): k for k, b in enumerate(self.bodies)}

    def _stiffness_matrix(self) -> np.ndarray:
        """K of V's springs, read from the compiled model's fixed tendons."""
        m, n = self.model, len(self.qadr)
        column = {int(self.dadr[k]): k for k in range(n)}
        stiffness = np.zeros((n, n))
        for t in range(m.ntendon):
            if not m.tendon(t).name.startswith(("line_stretch_", "line_bend_")):
                continue
            a = np.zeros(n)
            for w in range(m.tendon_adr[t], m.tendon_adr[t] + m.tendon_num[t]):
                a[column[int(m.jnt_dofadr[m.wrap_objid[w]])]] = m.wrap_prm[w]
            stiffness += m.tendon_stiffness[t] * np.outer(a, a)
        return stiffness

    def static_deflection(self, loads: dict[int, float] | None = None) -> np.ndarray:
        """The nodes' w at rest under gravity and vertical point ``loads`` (node -> N, up)."""
        force = -self.mass * float(-self.model.opt.gravity[2])
        for node, f in (loads or {}).items():
            force[node] += f
        return np.linalg.solve(self._stiffness, force)

    def height_at(self, data: mujoco.MjData, x: float) -> float:
        """The line's axis height at ``x`` (between the nodes, the straight segment's)."""
        xs = self.xs
        if x <= xs[0] or x >= xs[-1]:
            return self.chord
        i = min(int((x - xs[0]) / self.span.h), len(xs) - 2)
        a = (x - xs[i]) / self.span.h
        za = self.chord if i == 0 else data.xpos[self.bodies[i - 1], 2]
        zb = self.chord if i + 1 == len(xs) - 1 else data.xpos[self.bodies[i], 2]
        return float((1.0 - a) * za + a * zb)

    def energy(self, data: mujoco.MjData, rest: np.ndarray) -> float:
        """The line's kinetic and potential energy above its rest shape ``rest`` (J)."""
        w, v = data.qpos[self.qadr], data.qvel[self.dadr]
        g = float(-self.model.opt.gravity[2])
        potential = lambda q: 0.5 * q @ self._stiffness @ q + g * self.mass @ q  # noqa: E731
        return float(0.5 * self.mass @ v**2 + potential(w) - potential(rest))


@dataclass(frozen=True)
class Gust:
    """``task.wind_gust``: a vertical force FORCE (N, up positive, the whole span's) on the
    line's nodes, a half-sine from START over DURATION s."""

    force: float
    start: float
    duration: float

    @classmethod
    def parse(cls, text: str) -> Gust:
        try:
            head, _, rest = text.partition("@")
            start, _, duration = rest.partition(":")
            gust = cls(float(head), float(start), float(duration) if duration else 1.0)
        except ValueError:
            raise ValueError(f"task.wind_gust={text!r}: expected FORCE@START[:DURATION] (N, s, s)") from None
        if not (np.isfinite(gust.force) and np.isfinite(gust.start) and gust.start >= 0):
            raise ValueError(f"task.wind_gust={text!r}: a finite force and a start >= 0 s")
        if not 0 < gust.duration <= 60:
            raise ValueError(f"task.wind_gust={text!r}: its duration must be in (0, 60] s")
        return gust

    def at(self, t: float) -> float:
        s = (t - self.start) / self.duration
        return self.force * np.sin(np.pi * s) if 0.0 <= s <= 1.0 else 0.0
