"""The 3-D scene of a compiled MuJoCo model as rerun archetypes.

Every visible geom becomes one entity ``/world/<body>/<geom>`` holding its shape, its colour
and its (static) pose in the body frame; each body is an entity ``/world/<body>`` whose pose is
logged per tick for moving bodies and once for fixed ones. MuJoCo quaternions are w-x-y-z,
rerun's x-y-z-w.
"""

from __future__ import annotations

import mujoco
import numpy as np
import rerun as rr

GEOM = mujoco.mjtGeom
VISIBLE_GROUPS = 3  # MuJoCo shows geom groups 0-2 by default
PLANE_HALF_SIZE = 5.0  # m, drawn extent of an infinite plane
FLOOR_COLOR = (105, 110, 120)  # planes: mid grey, neither glaring in the dark theme nor lost in the light one


def xyzw(quat_wxyz: np.ndarray) -> np.ndarray:
    """MuJoCo's (w, x, y, z) quaternion in rerun's order (x, y, z, w)."""
    return np.array([quat_wxyz[1], quat_wxyz[2], quat_wxyz[3], quat_wxyz[0]])


def quaternion(quat_wxyz: np.ndarray) -> rr.Quaternion:
    return rr.Quaternion(xyzw=xyzw(quat_wxyz))


def body_name(model: mujoco.MjModel, body: int) -> str:
    return model.body(body).name or f"body_{body}"


def geom_name(model: mujoco.MjModel, geom: int) -> str:
    return model.geom(geom).name or f"geom_{geom}"


def geom_rgba(model: mujoco.MjModel, geom: int) -> np.ndarray:
    """The colour MuJoCo draws: the material's when the geom has one."""
    mat = model.geom_matid[geom]
    return model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[geom]


def moving_bodies(model: mujoco.MjModel) -> list[int]:
    """Bodies with a joint on their path to the world (mocap bodies included)."""
    moving = np.zeros(model.nbody, dtype=bool)
    for b in range(1, model.nbody):
        parent = model.body_parentid[b]
        moving[b] = model.body_jntnum[b] > 0 or model.body_mocapid[b] >= 0 or moving[parent]
    return [b for b in range(model.nbody) if moving[b]]


def geom_archetype(model: mujoco.MjModel, geom: int):
    """The rerun archetype of one geom, in the geom's own frame (None: not drawable)."""
    kind = model.geom_type[geom]
    size = model.geom_size[geom]
    rgba = (np.clip(geom_rgba(model, geom), 0, 1) * 255).astype(np.uint8)
    if kind == GEOM.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], colors=[rgba], fill_mode="solid")
    if kind == GEOM.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(radii=[size[0]], colors=[rgba], fill_mode="solid")
    if kind == GEOM.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size], colors=[rgba], fill_mode="solid")
    if kind == GEOM.mjGEOM_CAPSULE:  # rerun: from (0, 0, 0) to (0, 0, length)
        return rr.Capsules3D(
            lengths=[2 * size[1]], radii=[size[0]], translations=[[0, 0, -size[1]]], colors=[rgba]
        )
    if kind == GEOM.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=[rgba], fill_mode="solid")
    if kind == GEOM.mjGEOM_PLANE:
        half = [size[0] or PLANE_HALF_SIZE, size[1] or PLANE_HALF_SIZE, 1e-3]
        return rr.Boxes3D(half_sizes=[half], centers=[[0, 0, -1e-3]], colors=[FLOOR_COLOR], fill_mode="solid")
    if kind == GEOM.mjGEOM_MESH:
        mesh = model.geom_dataid[geom]
        va, vn = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        fa, fn = model.mesh_faceadr[mesh], model.mesh_facenum[mesh]
        return rr.Mesh3D(
            vertex_positions=model.mesh_vert[va : va + vn],
            triangle_indices=model.mesh_face[fa : fa + fn],
            albedo_factor=rgba,
        )
    return None


def log_scene(rec: rr.RecordingStream, model: mujoco.MjModel, data: mujoco.MjData) -> list[int]:
    """Log every visible geom (static) and the fixed bodies' poses; return the moving bodies."""
    moving = moving_bodies(model)
    for g in range(model.ngeom):
        if model.geom_group[g] >= VISIBLE_GROUPS or geom_rgba(model, g)[3] == 0:
            continue
        archetype = geom_archetype(model, g)
        if archetype is None:
            continue
        path = f"/world/{body_name(model, model.geom_bodyid[g])}/{geom_name(model, g)}"
        rec.log(
            path,
            rr.Transform3D(translation=model.geom_pos[g], quaternion=quaternion(model.geom_quat[g])),
            static=True,
        )
        rec.log(path, archetype, static=True)
    for b in range(model.nbody):
        if b not in moving:
            rec.log(f"/world/{body_name(model, b)}", body_transform(data, b), static=True)
    return moving


def body_transform(data: mujoco.MjData, body: int) -> rr.Transform3D:
    return rr.Transform3D(translation=data.xpos[body], quaternion=quaternion(data.xquat[body]))


def tendon_paths(model: mujoco.MjModel, data: mujoco.MjData) -> list[np.ndarray]:
    """The path points of each spatial tendon, world frame."""
    paths = []
    for t in range(model.ntendon):
        adr, num = data.ten_wrapadr[t], data.ten_wrapnum[t]
        paths.append(data.wrap_xpos[adr : adr + num].reshape(-1, 3).copy())
    return paths
