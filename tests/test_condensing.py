"""Condensing a linear prediction (controllers/common/condensing.py), against the stage-by-stage
simulation it replaces."""

import numpy as np

from controllers.common.condensing import condense


def _simulate(a, b, c, x0, inputs):
    x, out = x0, []
    for k in range(len(a)):
        x = a[k] @ x + b[k] @ inputs[k] + c[k]
        out.append(x)
    return np.array(out)


def test_condensed_states_equal_the_simulation_with_and_without_blocks():
    """x_(k+1) = Phi_k x0 + G_k U + h_k: U one input a stage, or one a block held over its stages."""
    rng = np.random.default_rng(5)
    n, nx, nu = 7, 4, 2
    a = 0.3 * rng.normal(size=(n, nx, nx)) + np.eye(nx)
    b, c, x0 = rng.normal(size=(n, nx, nu)), rng.normal(size=(n, nx)), rng.normal(size=nx)
    stage_inputs = rng.normal(size=(n, nu))
    plain = condense(a, b, c)
    got = np.einsum("kij,j->ki", plain.initial, x0) + plain.inputs @ stage_inputs.ravel() + plain.offset
    np.testing.assert_allclose(got, _simulate(a, b, c, x0, stage_inputs), atol=1e-10)
    blocks = np.array([0, 1, 1, 2, 2, 2, 2])
    block_inputs = rng.normal(size=(3, nu))
    blocked = condense(a, b, c, blocks)
    assert blocked.inputs.shape == (n, nx, 3 * nu)
    got = np.einsum("kij,j->ki", blocked.initial, x0) + blocked.inputs @ block_inputs.ravel() + blocked.offset
    np.testing.assert_allclose(got, _simulate(a, b, c, x0, block_inputs[blocks]), atol=1e-10)
