"""The cable robot's input-output map y'' = P(X) + W(X) u (paper 000 section 4, eq. 4) as a CasADi
expression of one state, for code generation; the numpy form is
:func:`cablesim.robots.cable.dynamics.output_affine_batch`, and the tests hold the two equal.

W = blockdiag(I / m, E^-1 I_w^-1) J (6 x m), so the mapping rows of section 5.1 come from
W_B^-1 = J_B^-1 blockdiag(m I, I_w E) for a base B of six cables: one 6 x 6 solve per state, no
inverse of W itself (:mod:`cablesim.robots.cable.wrench_zonotope` makes the facets from it).
"""

from __future__ import annotations

from cablesim.lazy import lazy_module
from cablesim.robots.cable.dynamics import CableRobotDynamics
from cablesim.robots.cable.wrench_zonotope import base_cables

ca = lazy_module("casadi")


def _rotation(eta):
    cr, sr = ca.cos(eta[0]), ca.sin(eta[0])
    cp, sp = ca.cos(eta[1]), ca.sin(eta[1])
    cy, sy = ca.cos(eta[2]), ca.sin(eta[2])
    return ca.vertcat(
        ca.horzcat(cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
        ca.horzcat(sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
        ca.horzcat(-sp, cp * sr, cp * cr),
    )


def _euler_maps(eta, eta_dot):
    """E (omega = E eta_dot), E^-1 and E_dot for Z-Y-X angles (cablesim.rotations)."""
    cp, sp = ca.cos(eta[1]), ca.sin(eta[1])
    cy, sy = ca.cos(eta[2]), ca.sin(eta[2])
    dp, dy = eta_dot[1], eta_dot[2]
    e = ca.vertcat(ca.horzcat(cp * cy, -sy, 0), ca.horzcat(cp * sy, cy, 0), ca.horzcat(-sp, 0, 1))
    e_inv = ca.vertcat(
        ca.horzcat(cy / cp, sy / cp, 0), ca.horzcat(-sy, cy, 0), ca.horzcat(cy * sp / cp, sy * sp / cp, 1)
    )
    e_dot = ca.vertcat(
        ca.horzcat(-sp * cy * dp - cp * sy * dy, -cy * dy, 0),
        ca.horzcat(-sp * sy * dp + cp * cy * dy, -sy * dy, 0),
        ca.horzcat(-cp * dp, 0, 0),
    )
    return e, e_inv, e_dot


def output_map(dyn: CableRobotDynamics, base=None):
    """CasADi function (pose 6, rate 6) -> (P 6, W 6 x m, W_B^-1 6 x 6) for the 6-subset ``base``
    of the cables (None: :func:`cablesim.robots.cable.wrench_zonotope.base_cables`; with six
    cables W^-1 itself)."""
    p = dyn.params
    pose, rate = ca.SX.sym("pose", 6), ca.SX.sym("rate", 6)
    pos, eta, eta_dot = pose[:3], pose[3:], rate[3:]
    rot = _rotation(eta)
    e, e_inv, e_dot = _euler_maps(eta, eta_dot)
    omega = e @ eta_dot
    columns = []
    for anchor, attach in zip(p.anchors.tolist(), p.attachments.tolist(), strict=True):
        arm = rot @ ca.DM(attach)
        vec = ca.DM(anchor) - arm - pos
        unit = vec / ca.norm_2(vec)
        columns.append(ca.vertcat(unit, ca.cross(arm, unit)))
    j = ca.horzcat(*columns)
    i_w = rot @ ca.DM(p.inertia_body) @ rot.T
    i_w_inv = rot @ ca.DM(dyn._inertia_body_inv) @ rot.T
    gyro = ca.cross(omega, i_w @ omega)
    drift = ca.vertcat(ca.DM(p.gravity), -e_inv @ (i_w_inv @ gyro) - e_inv @ (e_dot @ eta_dot))
    gain = ca.vertcat(j[:3, :] / p.mass, e_inv @ i_w_inv @ j[3:, :])
    scale = ca.diagcat(p.mass * ca.DM.eye(3), i_w @ e)
    base = base_cables(p) if base is None else base
    inverse = ca.solve(j[:, [int(c) for c in base]], scale)
    return ca.Function("cable_output_map", [pose, rate], [drift, gain, inverse])
