"""Elastic cables on motor winches (``plant.cable_model=elastic``, ``plant.winch=motor``):
the MjSpec edit that builds them and the per-physics-step drive that turns each requested
tension into a motor torque (docs/robots/any-cable-robot.md, "Elastic cables and winches").

The model. Cable i runs from its platform attachment over its frame anchor (branch 1, the
geometric length L) and, through a pulley element of its spatial tendon, on to its drum
(branch 2, b0 + s): the drum is a body on a slide joint along a horizontal axis at the
anchor, whose coordinate s is the cable wound in (m; the drum angle is s / r). So the tendon's
length is L + b0 + s and the cable's stretch ``e = L - L0`` with ``L0 = L(0) - s`` the
unstretched length paid out (``s(0)`` is the start's stretch) is the tendon's length less a
constant rest length. The cable's force is a MuJoCo actuator on that tendon, its spring an
affine bias and its damper the actuator's ``damping`` (Kelvin-Voigt)

    T = k e + c de/dt   while taut (e > 0),  k = E A / L0,  c = d / L0  (d: damping per unit length),

its spring part clamped to k e >= 0 (``forcerange``), and 0 while slack: the drive zeroes the
damping when e <= 0, so no force acts below L0 and the force is continuous at L0. The
actuator's damping is integrated implicitly by ``implicitfast`` (the IPAnema cables' c / m is
~10^3 /s: an explicit damping force, even as an affine bias term, diverges at a 1 ms step); k
and c follow L0 at every physics step. A taut cable shortening faster than k e / c would push
by at most c de/dt - k e: the run counts those steps (``push_steps``; none in the shipped
scenarios).

The drum (radius r, inertia J at the drum) obeys J theta'' = tau - r T - b theta' - tau_c
sign(theta'), written on the slide as (J / r^2) s'' = tau / r - T - (b / r^2) s' - (tau_c / r)
sign(s'): the mass J / r^2, joint damping b / r^2 and ``frictionloss`` tau_c / r (MuJoCo's dry
friction) of the slide joint, and a motor of gear 1 / r whose control is the torque, limited
to +-``torque_max``.

The drive (per physics step, 1 kHz; :class:`WinchDrive`): the controllers still ask for
tensions, the request of each cable's ``tension_i`` actuator (gear 0 here: it only carries the
request). Each winch makes it by torque feed-forward plus a PI loop on the tension its load
cell measured at the last physics step, and friction compensation from its encoder's speed:

    tau = r (T* + Kp (T* - T) + Ki int (T* - T) dt) + b theta' + tau_c tanh(theta' / w_c),

saturated at the torque limit (the integral stops winding up there) and, at the speed limit,
at the torque that holds the speed. With the platform held, T / T* = (1 + Kp)(k + c s) /
(M s^2 + (c (1 + Kp) + b / r^2) s + k (1 + Kp)) (M = J / r^2): the cable's zero cancels its slow
pole, so the tension follows its request up to ~ c (1 + Kp) / M (~1 kHz for the defaults on the
seed robot's 2-3 m cables); Kp is bounded by the explicit loop's step, Kp c dt / M < 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from cablesim.errors import ModelError, SettingsError, SimulationDiverged
from cablesim.robots.cable import names
from cablesim.robots.cable.description import GRAVITY, WINCH_DEFAULTS

BRANCH_SPAN = 2.0  # the branch from an anchor to its drum at s = 0, in frame diameters (below)
WINCH_KEYS = tuple(WINCH_DEFAULTS)
USER_WINCH = slice(2, 2 + len(WINCH_KEYS))  # the winch's entries of a tendon's user data
TENSION_KP = 3.0  # the PI loop's proportional gain on the tension error
TENSION_KI = 300.0  # 1/s: its integral gain
SPEED_KV = 500.0  # N s/m: the drum's speed loop on the cable's rate of the last tick (M / Kv = 5 ms)
COULOMB_SPEED = 0.5  # rad/s: the width w_c of the Coulomb compensation's tanh
TIMESTEP = 1e-4  # s: the elastic plant's physics step, and its winch loops' period (10 kHz)
SLACK_FORCE_MAX = 1e7  # N: the spring actuators' force range is [0, this]


@dataclass(frozen=True)
class Winches:
    """Every cable's winch, from the tendons' user data (m,) each."""

    radius: np.ndarray
    inertia: np.ndarray
    viscous: np.ndarray
    coulomb: np.ndarray
    torque_max: np.ndarray
    speed_max: np.ndarray

    @classmethod
    def from_user(cls, user: np.ndarray) -> Winches:
        user = np.atleast_2d(user)
        if user.shape[1] < len(WINCH_KEYS):
            raise ModelError(
                "cable robot model lacks the winches in its tendons' user data: use a description"
            )
        return cls(*(user[:, k].astype(float).copy() for k in range(len(WINCH_KEYS))))


def add_winches(spec: mujoco.MjSpec, m: int) -> None:
    """Give each of the spec's m cables a drum, an elastic force and a winch motor (module
    docstring); the ``tension_i`` actuators keep only the request, the tension sensors read the
    elastic force, the length sensors each drum's slide (the encoder)."""
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    spec.option.timestep = TIMESTEP
    anchors = np.array([spec.site(names.anchor(i + 1)).pos for i in range(m)], dtype=float)
    centre = anchors.mean(axis=0)
    # b0 = 2 frame diameters: a cable paid out by s < -b0 would fold its branch back through its
    # anchor (the branch's length |b0 + s| grows again), and no cable inside the frame is as long
    branch = BRANCH_SPAN * float(np.max(np.linalg.norm(anchors[:, None] - anchors[None], axis=-1)))
    for i in range(1, m + 1):
        tendon = spec.tendon(names.cable(i))
        user = np.asarray(tendon.userdata, dtype=float)
        if len(user) < USER_WINCH.stop:
            raise ModelError(f"cable {i} has no winch in its tendon's user data: use a robot description")
        winch = dict(zip(WINCH_KEYS, user[USER_WINCH].tolist(), strict=True))
        r = winch["radius"]
        outward = anchors[i - 1, :2] - centre[:2]
        norm = float(np.linalg.norm(outward))
        axis = np.array([*(outward / norm), 0.0]) if norm > 1e-9 else np.array([1.0, 0.0, 0.0])
        base = spec.worldbody.add_site(name=f"winch_base_{i}", pos=anchors[i - 1].tolist(), size=[0.01, 0, 0])
        body = spec.worldbody.add_body(name=names.drum(i), pos=base.pos)
        body.mass = winch["inertia"] / r**2
        body.inertia = [1e-6, 1e-6, 1e-6]
        body.explicitinertial = True
        viscous, coulomb = winch["viscous"] / r**2, winch["coulomb"] / r
        body.add_joint(name=names.drum(i), type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis.tolist(),
                       damping=[viscous, 0, 0], frictionloss=coulomb)  # fmt: skip
        body.add_site(name=f"drum_site_{i}", pos=(branch * axis).tolist(), size=[0.02, 0, 0])
        tendon.wrap_pulley(1.0)
        tendon.wrap_site(f"winch_base_{i}")
        tendon.wrap_site(f"drum_site_{i}")
        request = spec.actuator(names.motor(i))
        request.gear = [0.0, 0, 0, 0, 0, 0]  # carries the request only
        add_elastic_force(spec, names.cable(i), names.spring(i))
        spec.add_actuator(name=names.winch_motor(i), target=names.drum(i), trntype=mujoco.mjtTrn.mjTRN_JOINT,
                          gear=[1.0 / r, 0, 0, 0, 0, 0], ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
                          ctrlrange=[-winch["torque_max"], winch["torque_max"]])  # fmt: skip
        sensor = spec.sensor(f"{names.TENSION_SENSORS}_{i}")
        sensor.objname = names.spring(i)
        encoder = spec.sensor(f"{names.LENGTH_SENSORS}_{i}")
        encoder.type = mujoco.mjtSensor.mjSENS_JOINTPOS
        encoder.objtype = mujoco.mjtObj.mjOBJ_JOINT
        encoder.objname = names.drum(i)


def add_elastic_force(spec: mujoco.MjSpec, tendon: str, name: str) -> None:
    """A tendon's Kelvin-Voigt force: an actuator of gear -1 (it pulls) whose affine bias is
    set by :func:`set_elastic_forces`, its force limited to [0, SLACK_FORCE_MAX]."""
    force = spec.add_actuator(name=name, target=tendon, trntype=mujoco.mjtTrn.mjTRN_TENDON,
                              gear=[-1.0, 0, 0, 0, 0, 0], forcelimited=mujoco.mjtLimited.mjLIMITED_TRUE,
                              forcerange=[0.0, SLACK_FORCE_MAX])  # fmt: skip
    force.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    force.gainprm = [0.0] * 10
    force.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    force.biasprm = [0.0] * 10


def set_elastic_forces(model, actuators, stiffness, damping, rest, stretch) -> None:
    """T = k (length - rest) + c d(length)/dt for the actuators' tendons, with the damping
    off where ``stretch`` (length - rest, at the last step) is not positive: a slack cable
    pulls with nothing (the force range clamps the rest at 0)."""
    bias = model.actuator_biasprm
    bias[actuators, 0] = -stiffness * rest
    bias[actuators, 1] = -stiffness
    bias[actuators, 2] = np.where(stretch > 0.0, -damping, 0.0)


def start_tensions(structure: np.ndarray, mass: float, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Tensions that hold the platform at rest, Pott's closed form u_m + J^+ (w - J u_m) for the
    weight, within the bounds: the cables' pretension at the start."""
    mid = 0.5 * (lo + hi)
    wrench = np.concatenate([-mass * GRAVITY, np.zeros(3)])
    u = mid + structure.T @ np.linalg.solve(structure @ structure.T, wrench - structure @ mid)
    return np.clip(u, lo, hi)


def check_torque_limits(winches: Winches, structure: np.ndarray, mass: float, lo: np.ndarray, hi: np.ndarray):
    """Refuse (SettingsError) winches whose torque limit cannot hold the platform at its start:
    no tensions within the bounds and below torque_max / r, less the Coulomb friction, hold it."""
    from cablesim.robots.cable.wrench_workspace import feasible_tensions

    held = (winches.torque_max + winches.coulomb) / winches.radius
    top = np.minimum(hi, held)
    wrench = np.concatenate([-mass * GRAVITY, np.zeros(3)])
    if np.any(top < lo) or feasible_tensions(structure, wrench, lo, top) is None:
        worst = int(np.argmin(held))
        raise SettingsError(
            f"winch.torque_max={winches.torque_max[worst]:g} N m cannot hold the platform at its start "
            f"(at most {held[worst]:.3g} N per cable through a {winches.radius[worst]:g} m drum)"
        )


class WinchDrive:
    """Each cable's elastic force and winch loop, stepped before every physics step."""

    def __init__(self, model: mujoco.MjModel, m: int):
        tendons = [model.tendon(names.cable(i + 1)).id for i in range(m)]
        user = np.asarray(model.tendon_user)[tendons]
        self.ea = user[:, 0].copy()
        self.damping = user[:, 1].copy()
        self.winches = w = Winches.from_user(user[:, USER_WINCH])
        self.model, self.m, self.dt = model, m, model.opt.timestep
        self.request = np.array([model.actuator(names.motor(i + 1)).id for i in range(m)])
        self.spring = np.array([model.actuator(names.spring(i + 1)).id for i in range(m)])
        self.motor = np.array([model.actuator(names.winch_motor(i + 1)).id for i in range(m)])
        joints = [model.joint(names.drum(i + 1)) for i in range(m)]
        self.qadr = np.array([j.qposadr[0] for j in joints])
        self.vadr = np.array([j.dofadr[0] for j in joints])
        self.tendon = np.array(tendons)
        self.branch = np.array([np.linalg.norm(model.site(f"drum_site_{i + 1}").pos) for i in range(m)])
        self.r = w.radius
        self.speed_limit = w.speed_max * w.radius  # m/s on the slide
        self.l_start = np.zeros(m)  # the geometric lengths at the start: the encoders' zero
        self.rest = np.zeros(m)  # the tendons' rest lengths L(0) + b0
        self.integral = np.zeros(m)  # N
        self.torque = np.zeros(m)
        self.cable_rate = np.zeros(m)  # dL/dt at the tick, from its observed twist, m/s
        self.cable_accel = np.zeros(m)  # d2L/dt2 over the tick, from the model and the request, m/s^2
        self.tick_time = 0.0

    def reset(self, data: mujoco.MjData, tensions: np.ndarray) -> None:
        """At the start pose (after mj_forward, drums at 0): wind each cable in by its stretch
        under ``tensions``, so the platform starts held."""
        self.l_start = data.ten_length[self.tendon] - self.branch
        self.rest = data.ten_length[self.tendon].copy()
        stretch = tensions * self.l_start / (self.ea + tensions)  # e = T L0 / EA with L0 = L - e
        data.qpos[self.qadr] = stretch
        self.integral[:] = 0.0
        self.cable_rate[:] = 0.0
        self.cable_accel[:] = 0.0
        self.torque = self.r * tensions
        self._set_springs(data, stretch)
        data.ctrl[self.motor] = self.torque

    def feed_forward(self, t: float, rate: np.ndarray, accel: np.ndarray) -> None:
        """The cables' motion the tick expects: dL/dt at ``t`` and d2L/dt2 over the tick."""
        self.tick_time, self.cable_rate, self.cable_accel = t, rate, accel

    def paid_out(self, s: np.ndarray) -> np.ndarray:
        """L0 from the drums' slides (the encoders)."""
        return self.l_start - s

    def _set_springs(self, data: mujoco.MjData, s: np.ndarray) -> np.ndarray:
        l0 = self.paid_out(s)
        intact = self.model.actuator_gainprm[self.request, 0] != 0.0  # plant.cable_failure zeroes it
        k = np.where(intact, self.ea / l0, 0.0)
        c = np.where(intact, self.damping / l0, 0.0)
        stretch = data.ten_length[self.tendon] - self.rest
        set_elastic_forces(self.model, self.spring, k, c, self.rest, stretch)
        return stretch

    def tensions(self, data: mujoco.MjData) -> np.ndarray:
        """Each cable's force k e + c de/dt at the last physics step (its load cell)."""
        return data.actuator_force[self.spring]

    def before_step(self, data: mujoco.MjData) -> None:
        s = data.qpos[self.qadr]
        v = data.qvel[self.vadr]
        if np.any(s <= -self.branch):
            i = int(np.argmin(s + self.branch))
            raise SimulationDiverged(
                f"cable {i + 1} paid out {-s[i]:.3g} m, past its drum's {self.branch[i]:.3g} m branch"
            )
        self._set_springs(data, s)
        w = self.winches
        wanted = data.ctrl[self.request]
        measured = self.tensions(data)  # the load cells, at the last step
        error = wanted - measured
        omega = v / self.r
        friction = w.viscous * omega + w.coulomb * np.tanh(omega / COULOMB_SPEED)
        integral = self.integral + TENSION_KI * error * self.dt
        rate = self.cable_rate + self.cable_accel * (data.time - self.tick_time)
        mass = w.inertia / self.r**2
        follow = SPEED_KV * (-rate - v) - mass * self.cable_accel  # wind in as the cable shortens
        torque = self.r * (wanted + TENSION_KP * error + integral + follow) + friction
        hold = self.r * measured  # at the speed limit: the torque that stops the drum's acceleration
        torque = np.where(v > self.speed_limit, np.minimum(torque, hold), torque)
        torque = np.where(v < -self.speed_limit, np.maximum(torque, hold), torque)
        limited = np.clip(torque, -w.torque_max, w.torque_max)
        self.integral = np.where(limited == torque, integral, self.integral)  # no wind-up at the limit
        self.torque = limited
        data.ctrl[self.motor] = limited

    def row(self, data: mujoco.MjData) -> dict:
        s = data.qpos[self.qadr]
        stretch = data.ten_length[self.tendon] - self.rest
        return {
            "winch_torque": self.torque.copy(),
            "drum_speed": data.qvel[self.vadr] / self.r,
            "stretch": stretch,
            "paid_out": self.paid_out(s),
        }
