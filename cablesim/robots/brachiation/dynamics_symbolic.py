"""The brachiation robot's prediction model in CasADi: one stage of eq. (3) integrated by
explicit Euler (paper 001 eq. 18) or RK4, and the free hand's velocity, built on the same
expressions as the numpy model (:mod:`cablesim.robots.brachiation.dynamics`, evaluated with
``xp=casadi``), so the two cannot disagree."""

from __future__ import annotations

from cablesim.integrators import rk4_step
from cablesim.lazy import lazy_module
from cablesim.robots.brachiation.dynamics import LinkChain, free_hand_position, state_derivative

NX = 6  # x = [theta (3); theta_dot (3)]

ca = lazy_module("casadi")


def step_function(chain: LinkChain, integrator: str, substeps: int):
    """F(x, u, dt): one stage of the prediction model (eq. 18 for ``euler``)."""
    x = ca.SX.sym("x", NX)
    u = ca.SX.sym("u")
    dt = ca.SX.sym("dt")
    h = dt / substeps
    xk = x
    for _ in range(substeps):
        if integrator == "euler":
            xk = xk + h * state_derivative(chain, xk, u, ca)
        else:
            xk = rk4_step(lambda x_, u_: state_derivative(chain, x_, u_, ca), xk, u, h)
    return ca.Function("F", [x, u, dt], [xk])


def hand_velocity(chain: LinkChain, theta, theta_dot):
    """The free hand's velocity relative to the fixed hand: J(theta) theta_dot."""
    return ca.jtimes(free_hand_position(chain, theta, ca), theta, theta_dot)
