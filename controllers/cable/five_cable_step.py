"""One RK4 step of the cable robot's model and its Jacobians, for the five-cable recovery
(controllers/cable/five_cable_recovery.py): ``x+ = F(x, u)`` over ``h`` for x = [y; y'],
x' = [y'; P(y, y') + W(y) u] (paper 000 eq. 4) with all six tensions as the input (a failed
cable's column is dropped by the caller), and ``dF/dx`` (12 x 12), ``dF/du`` (12 x 6).

Built from the CasADi form of eq. (4) (:mod:`cablesim.robots.cable.dynamics_symbolic`),
mapped over the horizon's stages and compiled to C (:mod:`cablesim.codegen`, cached);
without a C compiler the same figures come from numpy: the RK4 step of ``output_affine_batch``
and central differences (:func:`numpy_step`)."""

from __future__ import annotations

import numpy as np

from cablesim.codegen import compile_function
from cablesim.integrators import rk4_step
from cablesim.lazy import lazy_module
from cablesim.robots.cable.dynamics import output_affine_batch
from cablesim.robots.cable.dynamics_symbolic import output_map

ca = lazy_module("casadi")

FD_STEP = 1e-6  # the numpy path's central differences


def _symbolic(dyn, n: int, h: float):
    """The mapped step as MX calls of one SX rate function and its Jacobian (small C code)."""
    one = output_map(dyn)
    xs, us = ca.SX.sym("x", 12), ca.SX.sym("u", 6)
    drift, gain, _ = one(xs[:6], xs[6:])
    rate = ca.Function("rate", [xs, us], [ca.vertcat(xs[6:], drift + gain @ us)], {"cse": True})
    x, u = ca.MX.sym("x", 12), ca.MX.sym("u", 6)
    moved = rk4_step(rate, x, u, h)
    outputs = [moved, ca.vec(ca.jacobian(moved, x)), ca.vec(ca.jacobian(moved, u))]
    stage = ca.Function("stage", [x, u], outputs)
    states, inputs = ca.MX.sym("states", 12, n), ca.MX.sym("inputs", 6, n)
    return ca.Function(f"cable_rk4_step_{n}", [states, inputs], stage.map(n, "serial")(states, inputs))


def numpy_step(dyn, states: np.ndarray, inputs: np.ndarray, h: float):
    """F and its Jacobians for stacks (n, 12), (n, 6): (n, 12), (n, 12, 12), (n, 12, 6)."""
    n = states.shape[0]
    directions = np.eye(18) * FD_STEP
    steps = np.concatenate([np.zeros((1, 18)), directions, -directions])
    probes = (np.concatenate([states, inputs], axis=1)[:, None, :] + steps[None]).reshape(-1, 18)
    moved = _rk4(dyn, probes[:, :12], probes[:, 12:], h).reshape(n, steps.shape[0], 12)
    jac = np.transpose((moved[:, 1:19] - moved[:, 19:]) / (2 * FD_STEP), (0, 2, 1))
    return moved[:, 0], jac[:, :, :12], jac[:, :, 12:]


def _rk4(dyn, states: np.ndarray, inputs: np.ndarray, h: float) -> np.ndarray:
    def rate(x, u):
        drift, gain = output_affine_batch(dyn, x[:, :6], x[:, 6:])
        return np.concatenate([x[:, 6:], drift + np.einsum("nij,nj->ni", gain, u)], axis=1)

    return rk4_step(rate, states, inputs, h)


class Rk4Step:
    """``Rk4Step(dyn, n, h)(states (n, 12), inputs (n, 6))`` -> F, dF/dx, dF/du per stage."""

    def __init__(self, dyn, n: int, h: float, codegen: bool = True):
        self.dyn, self.n, self.h = dyn, n, h
        self.compiled = compile_function(_symbolic(dyn, n, h)) if codegen else None

    def __call__(self, states: np.ndarray, inputs: np.ndarray):
        if self.compiled is None or states.shape[0] != self.n:
            return numpy_step(self.dyn, states, inputs, self.h)
        moved, ad, bd = self.compiled.call_flat(states.reshape(-1), inputs.reshape(-1))
        n = self.n  # column-major (12, n) is the C-order (n, 12) buffer; each Jacobian column-major
        return (
            moved.reshape(n, 12).copy(),
            ad.reshape(n, 12, 12).transpose(0, 2, 1).copy(),
            bd.reshape(n, 6, 12).transpose(0, 2, 1).copy(),
        )
