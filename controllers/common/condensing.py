"""Condensing a linear(ized) prediction: the states of

    x_(k+1) = A_k x_k + B_k u_k + c_k,   k = 0 .. N-1

as affine functions of the initial state and the stacked inputs U = [u_0; ...; u_(N-1)]:
x_(k+1) = Phi_k x_0 + G_k U + h_k. Computed stage by stage as S_(k+1) = A_k S_k + [0, B_k e_k, c_k]
on S = [Phi | G | h] (one product a stage), which is what an MPC's QP in the inputs alone
(the condensed form) is built from: the LMPC's (paper 000 eq. 10), the brachiation RTI step's
and the five-cable recovery's."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Condensed:
    initial: np.ndarray  # (N, nx, nx): Phi_k, d x_(k+1) / d x_0
    inputs: np.ndarray  # (N, nx, N nu): G_k, d x_(k+1) / d U (block-lower-triangular)
    offset: np.ndarray  # (N, nx): h_k, x_(k+1) at x_0 = 0 and U = 0

    @property
    def n(self) -> int:
        return self.offset.shape[0]


def condense(
    a: np.ndarray, b: np.ndarray, c: np.ndarray | None = None, blocks: np.ndarray | None = None
) -> Condensed:
    """The prediction of ``a`` (N, nx, nx), ``b`` (N, nx, nu) and ``c`` (N, nx; None: zero).
    ``blocks`` (N,), non-decreasing from 0: stage k's input is block blocks[k]'s, held over its
    stages (move blocking; U stacks one input a block). None: one a stage."""
    n, nx, nu = b.shape
    block = np.arange(n) if blocks is None else np.asarray(blocks, int)
    width = nx + (int(block[-1]) + 1) * nu + 1
    s = np.zeros((nx, width))
    s[:, :nx] = np.eye(nx)
    rows = np.empty((n, nx, width))
    for k in range(n):
        s = a[k] @ s
        j = nx + int(block[k]) * nu
        s[:, j : j + nu] += b[k]
        if c is not None:
            s[:, -1] += c[k]
        rows[k] = s
    return Condensed(rows[:, :, :nx], rows[:, :, nx:-1], rows[:, :, -1])
