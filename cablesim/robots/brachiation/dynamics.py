r"""Lagrangian model of the 3-link brachiation robot, paper 001 eq. (1)-(3):

$$
D(\theta)\, \ddot\theta + H(\theta, \dot\theta) + G(\theta) = P u - F_v,
\qquad P = [0\ 1\ 0]^T, \quad F_v = \mathrm{diag}(b)\, \dot\theta.
$$

Coordinates of the fixed hand's chain: $\theta_1$ the absolute angle of the fixed arm
(hand to shoulder), $\theta_2$ the free arm relative to it, $\theta_3$ the body relative to
it; angles counter-clockwise from the line's +x axis, y up (MuJoCo's z).

The same functions build numpy arrays or CasADi expressions: pass ``xp=numpy`` (default) or
``xp=casadi``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import mujoco
import numpy as np

from cablesim.errors import ModelError
from cablesim.robots.brachiation.clearance import LinkCapsules
from cablesim.robots.brachiation.obstacles import Obstacle, obstacles_from_model
from cablesim.rotations import body_inertia

P_INPUT = np.array([0.0, 1.0, 0.0])


@dataclass(frozen=True)
class LinkChain:
    """Parameters of the chain seen from the fixed hand (link 1 = fixed arm)."""

    l1: float  # fixed arm length, hand -> shoulder (m)
    l2: float  # free arm length, shoulder -> hand (m)
    r1: float  # centre of mass of the fixed arm, from the fixed hand (m)
    r2: float  # centre of mass of the free arm, from the shoulder (m)
    r3: float  # centre of mass of the body, from the shoulder (m)
    m1: float
    m2: float
    m3: float
    i1: float  # moments of inertia about each centre of mass, normal to the plane (kg m^2)
    i2: float
    i3: float
    damping: tuple[float, float, float]  # Fv coefficients (N m s/rad) of theta1..3
    g: float = 9.81

    def with_masses(self, m1, m2, m3) -> LinkChain:
        """The chain with other link masses (numbers or CasADi symbols), each link's centre of
        mass and inertia about it kept: eq. (1)-(3) are affine in them."""
        return replace(self, m1=m1, m2=m2, m3=m3)

    @property
    def masses(self) -> tuple[float, float, float]:
        return (self.m1, self.m2, self.m3)

    def mirrored(self) -> LinkChain:
        """The chain with the roles of the two arms exchanged (other hand fixed)."""
        return replace(
            self,
            l1=self.l2,
            l2=self.l1,
            r1=self.l2 - self.r2,
            r2=self.l1 - self.r1,
            m1=self.m2,
            m2=self.m1,
            i1=self.i2,
            i2=self.i1,
        )


def _damping(model, joint: int) -> float:
    """The MJCF's damping of joint ``theta<joint>`` (N m s/rad)."""
    return float(model.joint(f"theta{joint}").damping[0])


def _inertia_about_y(model: mujoco.MjModel, body: str) -> float:
    """Moment of inertia normal to the x-z plane of motion."""
    return float(body_inertia(model, body)[1, 1])


def chain_from_model(model: mujoco.MjModel, fixed_hand: int = 1) -> LinkChain:
    """Read the chain of ``fixed_hand`` (1 or 2) from the compiled brachiation model."""
    try:
        l1 = float(model.body("arm_2").pos[0])
        l2 = float(model.site("hand_2").pos[0])
        chain = LinkChain(
            l1=l1,
            l2=l2,
            r1=float(model.body("arm_1").ipos[0]),
            r2=float(model.body("arm_2").ipos[0]),
            r3=float(model.body("body").ipos[0]),
            m1=float(model.body("arm_1").mass[0]),
            m2=float(model.body("arm_2").mass[0]),
            m3=float(model.body("body").mass[0]),
            i1=_inertia_about_y(model, "arm_1"),
            i2=_inertia_about_y(model, "arm_2"),
            i3=_inertia_about_y(model, "body"),
            damping=(_damping(model, 1), _damping(model, 2), _damping(model, 3)),
            g=float(-model.opt.gravity[2]),
        )
    except KeyError as exc:
        raise ModelError(f"brachiation model lacks an element: {exc}") from exc
    if fixed_hand not in (1, 2):
        raise ValueError("fixed_hand must be 1 or 2")
    return chain if fixed_hand == 1 else chain.mirrored()


@dataclass(frozen=True)
class BrachiationModel:
    """What a brachiation controller knows: both hands' chains and the limits, all read from
    the compiled model (the shoulder motor's torque range, the theta2 joint stop), and for
    travelling along the line its obstacles, the links' capsules and the robot's reachable
    grasp spacing (the MJCF's ``reachable_spacing``; None where the model has none)."""

    chains: dict[int, LinkChain]
    torque_max: float
    theta_max: float
    obstacles: tuple[Obstacle, ...] = ()
    capsules: LinkCapsules | None = None
    reachable_spacing: tuple[float, float] | None = None

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> BrachiationModel:
        try:
            torque_max = float(model.actuator("shoulder").ctrlrange[1])
            theta_max = float(model.joint("theta2").range[1])
            capsules = LinkCapsules.from_model(model)
        except KeyError as exc:
            raise ModelError(f"brachiation model lacks an element: {exc}") from exc
        return cls(
            {1: chain_from_model(model, 1), 2: chain_from_model(model, 2)},
            torque_max,
            theta_max,
            obstacles_from_model(model),
            capsules,
            reachable_spacing(model),
        )


def reachable_spacing(model: mujoco.MjModel) -> tuple[float, float] | None:
    """The MJCF's measured range of grasp spacings (custom numeric ``reachable_spacing``)."""
    try:
        lo, hi = (float(v) for v in model.numeric("reachable_spacing").data)
    except KeyError:
        return None
    return lo, hi


def _backend(xp):
    if xp is np:
        return np.sin, np.cos, lambda rows: np.array(rows, dtype=float), lambda v: np.array(v, dtype=float)
    return xp.sin, xp.cos, lambda rows: xp.vertcat(*[xp.horzcat(*r) for r in rows]), lambda v: xp.vertcat(*v)


def mass_matrix(chain: LinkChain, theta, xp=np):
    r"""$D(\theta)$ of eq. (1), the 3 x 3 mass matrix."""
    sin, cos, mat, _ = _backend(xp)
    c = chain
    a11 = c.i1 + c.m1 * c.r1**2 + (c.m2 + c.m3) * c.l1**2
    a22 = c.i2 + c.m2 * c.r2**2
    a33 = c.i3 + c.m3 * c.r3**2
    k12 = c.m2 * c.l1 * c.r2 * cos(theta[1])  # cos(phi1 - phi2), phi = absolute angles
    k13 = c.m3 * c.l1 * c.r3 * cos(theta[2])
    # D = T^T M_phi T with phi = (t1, t1 + t2, t1 + t3)
    d11 = a11 + a22 + a33 + 2 * k12 + 2 * k13
    d12 = a22 + k12
    d13 = a33 + k13
    return mat([[d11, d12, d13], [d12, a22, 0.0], [d13, 0.0, a33]])


def coriolis(chain: LinkChain, theta, theta_dot, xp=np):
    r"""$H(\theta, \dot\theta)$ of eq. (1), the Coriolis and centrifugal terms."""
    sin, _, _, vec = _backend(xp)
    c = chain
    w1 = theta_dot[0]
    w2 = theta_dot[0] + theta_dot[1]
    w3 = theta_dot[0] + theta_dot[2]
    s12 = c.m2 * c.l1 * c.r2 * sin(theta[1])  # a12 sin(phi2 - phi1)
    s13 = c.m3 * c.l1 * c.r3 * sin(theta[2])
    h1 = -s12 * w2**2 - s13 * w3**2
    h2 = s12 * w1**2
    h3 = s13 * w1**2
    return vec([h1 + h2 + h3, h2, h3])


def gravity(chain: LinkChain, theta, xp=np):
    r"""$G(\theta)$ of eq. (1), the gravity terms."""
    _, cos, _, vec = _backend(xp)
    c = chain
    p1, p2, p3 = theta[0], theta[0] + theta[1], theta[0] + theta[2]
    g1 = c.g * (c.m1 * c.r1 + (c.m2 + c.m3) * c.l1) * cos(p1)
    g2 = c.g * c.m2 * c.r2 * cos(p2)
    g3 = c.g * c.m3 * c.r3 * cos(p3)
    return vec([g1 + g2 + g3, g2, g3])


def friction(chain: LinkChain, theta_dot, xp=np):
    r"""$F_v = \mathrm{diag}(b)\, \dot\theta$, the joints' viscous friction."""
    _, _, _, vec = _backend(xp)
    b = chain.damping
    return vec([b[0] * theta_dot[0], b[1] * theta_dot[1], b[2] * theta_dot[2]])


def acceleration(chain: LinkChain, theta, theta_dot, u, xp=np):
    r"""$\ddot\theta = D^{-1}(P u - F_v - H - G)$, the lower half of eq. (3)."""
    rhs_terms = (
        -friction(chain, theta_dot, xp) - coriolis(chain, theta, theta_dot, xp) - gravity(chain, theta, xp)
    )
    if xp is np:
        rhs = rhs_terms + P_INPUT * u
        return np.linalg.solve(mass_matrix(chain, theta), rhs)
    return _solve_arrow(chain, theta, rhs_terms + xp.DM(P_INPUT) * u, xp)


def _solve_arrow(chain: LinkChain, theta, rhs, xp):
    """D^-1 rhs in closed form: D has zeros at (2, 3) and (3, 2), so one Schur complement on
    the first row solves it (a far smaller expression graph than a symbolic factorization)."""
    d = mass_matrix(chain, theta, xp)
    d11, d12, d13, a22, a33 = d[0, 0], d[0, 1], d[0, 2], d[1, 1], d[2, 2]
    x1 = (rhs[0] - d12 * rhs[1] / a22 - d13 * rhs[2] / a33) / (d11 - d12**2 / a22 - d13**2 / a33)
    return xp.vertcat(x1, (rhs[1] - d12 * x1) / a22, (rhs[2] - d13 * x1) / a33)


def state_derivative(chain: LinkChain, q, u, xp=np):
    r"""$f(q, u)$ of eq. (3) with $q = [\theta; \dot\theta]$."""
    acc = acceleration(chain, q[0:3], q[3:6], u, xp)
    if xp is np:
        return np.concatenate([np.asarray(q[3:6]), acc])
    return xp.vertcat(q[3:6], acc)


def free_hand_position(chain: LinkChain, theta, xp=np):
    """Free hand relative to the fixed hand, (x along the line, y up)."""
    sin, cos, _, vec = _backend(xp)
    p1, p2 = theta[0], theta[0] + theta[1]
    return vec([chain.l1 * cos(p1) + chain.l2 * cos(p2), chain.l1 * sin(p1) + chain.l2 * sin(p2)])


def energy(chain: LinkChain, theta, theta_dot) -> float:
    """Kinetic plus potential energy (numpy), the potential zero at the line."""
    kinetic = 0.5 * theta_dot @ mass_matrix(chain, theta) @ theta_dot
    c = chain
    p1, p2, p3 = theta[0], theta[0] + theta[1], theta[0] + theta[2]
    potential = c.g * (
        c.m1 * c.r1 * np.sin(p1)
        + c.m2 * (c.l1 * np.sin(p1) + c.r2 * np.sin(p2))
        + c.m3 * (c.l1 * np.sin(p1) + c.r3 * np.sin(p3))
    )
    return float(kinetic + potential)


def wrap_angle(a: float) -> float:
    """Wrap to (-pi, pi]."""
    return float(np.pi - np.mod(np.pi - a, 2 * np.pi))


def switch_map(theta, theta_dot):
    """The other hand's chain coordinates of the same configuration (paper 001, section V):
    theta1' = theta1 + theta2 + pi, theta2' = -theta2, theta3' = theta3 - theta2 - pi. Its own
    inverse up to multiples of 2 pi; the robot adapter reads hand 2's chain through it."""
    t1, t2, t3 = theta
    d1, d2, d3 = theta_dot
    return np.array([t1 + t2 + np.pi, -t2, t3 - t2 - np.pi]), np.array([d1 + d2, -d2, d3 - d2])


def switch_coordinates(theta, theta_dot):
    """Re-assign the joints at a grasp: :func:`switch_map` with theta1' and theta3' wrapped to
    (-pi, pi]; the shoulder angle theta2 is never wrapped."""
    new, rate = switch_map(theta, theta_dot)
    return np.array([wrap_angle(new[0]), new[1], wrap_angle(new[2])]), rate
