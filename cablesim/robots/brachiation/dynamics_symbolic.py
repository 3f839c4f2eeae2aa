"""The brachiation robot's prediction model in CasADi: one stage of eq. (3) integrated by
explicit Euler (paper 001 eq. 18) or RK4, and the free hand's velocity, built on the same
expressions as the numpy model (:mod:`cablesim.robots.brachiation.dynamics`, evaluated with
``xp=casadi``), so the two cannot disagree."""

from __future__ import annotations

from cablesim.integrators import rk4_step
from cablesim.lazy import lazy_module
from cablesim.robots.brachiation.dynamics import (
    LinkChain,
    coriolis,
    free_hand_position,
    friction,
    gravity,
    mass_matrix,
    state_derivative,
)

NX = 6  # x = [theta (3); theta_dot (3)]
NX_PIVOT = NX + 2  # and the pivot's height above its equilibrium and its upward rate

ca = lazy_module("casadi")


def _mass_inputs(chain: LinkChain, masses: bool) -> tuple[LinkChain, list]:
    """The chain with its link masses as a symbolic input (``masses``), else as it is."""
    if not masses:
        return chain, []
    m = ca.SX.sym("masses", 3)
    return chain.with_masses(m[0], m[1], m[2]), [m]


def step_function(chain: LinkChain, integrator: str, substeps: int, masses: bool = False):
    """F(x, u, dt): one stage of the prediction model (eq. 18 for ``euler``); with ``masses``,
    F(x, u, dt, m) with the chain's three link masses m an input."""
    x = ca.SX.sym("x", NX)
    u = ca.SX.sym("u")
    dt = ca.SX.sym("dt")
    chain, extra = _mass_inputs(chain, masses)
    h = dt / substeps
    xk = x
    for _ in range(substeps):
        if integrator == "euler":
            xk = xk + h * state_derivative(chain, xk, u, ca)
        else:
            xk = rk4_step(lambda x_, u_: state_derivative(chain, x_, u_, ca), xk, u, h)
    return ca.Function("F", [x, u, dt, *extra], [xk])


def pivot_state_derivative(chain: LinkChain, x, u, line):
    r"""The chain hanging from a pivot that moves vertically on a spring (a flexible line under
    the fixed hand, ``line`` = its local stiffness k, damping c and mass m), x = [theta;
    theta_dot; z; z_dot], z above the pivot's equilibrium under the robot's weight. With M the
    robot's mass and z_c(theta) its centre of mass above the pivot (so G = g M J_c^T,
    J_c = dz_c / dtheta):

        D theta_dd + M J_c^T z_dd = P u - F_v - H - G
        M J_c theta_dd + (M + m) z_dd = -k z - c z_dot - M theta_dot^T (d^2 z_c / dtheta^2) theta_dot

    eliminated for theta_dd through the Schur complement D - M^2 / (M + m) J_c^T J_c."""
    stiffness, damping, line_mass = line
    theta, rate, z, z_dot = x[0:3], x[3:6], x[6], x[7]
    c = chain
    mass = c.m1 + c.m2 + c.m3
    p1, p2, p3 = theta[0], theta[0] + theta[1], theta[0] + theta[2]
    w1, w2, w3 = rate[0], rate[0] + rate[1], rate[0] + rate[2]
    a1, a2, a3 = c.m1 * c.r1 + (c.m2 + c.m3) * c.l1, c.m2 * c.r2, c.m3 * c.r3  # M z_c = sum a_i sin p_i
    jc = (
        ca.horzcat(a1 * ca.cos(p1) + a2 * ca.cos(p2) + a3 * ca.cos(p3), a2 * ca.cos(p2), a3 * ca.cos(p3))
        / mass
    )
    curvature = -(a1 * ca.sin(p1) * w1**2 + a2 * ca.sin(p2) * w2**2 + a3 * ca.sin(p3) * w3**2) / mass
    total = mass + line_mass
    drive = -stiffness * z - damping * z_dot - mass * curvature
    rhs = -friction(chain, rate, ca) - coriolis(chain, theta, rate, ca) - gravity(chain, theta, ca)
    rhs = rhs + ca.DM([0.0, 1.0, 0.0]) * u - jc.T * (mass / total * drive)
    schur = mass_matrix(chain, theta, ca) - mass**2 / total * ca.mtimes(jc.T, jc)
    theta_dd = ca.solve(schur, rhs)
    z_dd = (drive - mass * ca.mtimes(jc, theta_dd)) / total
    return ca.vertcat(rate, theta_dd, z_dot, z_dd)


def pivot_step_function(chain: LinkChain, substeps: int):
    """F(x, u, dt, k, c, m): one RK4 stage of :func:`pivot_state_derivative`."""
    x, u, dt = ca.SX.sym("x", NX_PIVOT), ca.SX.sym("u"), ca.SX.sym("dt")
    line = (ca.SX.sym("k"), ca.SX.sym("c"), ca.SX.sym("m"))
    h = dt / substeps
    xk = x
    for _ in range(substeps):
        xk = rk4_step(lambda x_, u_: pivot_state_derivative(chain, x_, u_, line), xk, u, h)
    return ca.Function("F_pivot", [x, u, dt, *line], [xk])


def hand_velocity(chain: LinkChain, theta, theta_dot):
    """The free hand's velocity relative to the fixed hand: J(theta) theta_dot."""
    return ca.jtimes(free_hand_position(chain, theta, ca), theta, theta_dot)
