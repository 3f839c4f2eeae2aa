"""The MJCF of a cable robot, generated with MjSpec from its description
(:mod:`cablesim.robots.cable.description`): the platform as a free body whose frame is its
centre of mass, one site per anchor (world frame) and per attachment (platform frame), one
spatial tendon per cable, one pull-only motor per cable (``gear = -1``: a control u >= 0 pulls
with u newtons) whose ``ctrlrange`` is the cable's tension bounds, and a tension and a length
sensor per cable; each tendon's user data holds the cable's E A and damping per unit length
and its winch (:data:`TENDON_USER`, read by the stiffness analysis and the elastic plant,
:mod:`cablesim.robots.cable.winch`). Posts, lights, a floor and cameras are
drawn from the anchors' extent.

Units: metres, kilograms, seconds, newtons, radians. The physics step is 1 ms with RK4.
"""

from __future__ import annotations

import mujoco
import numpy as np

from cablesim.robots.cable import names
from cablesim.robots.cable.description import GRAVITY, WINCH_DEFAULTS, CableRobotDescription

TIMESTEP = 0.001  # s
# each cable tendon's user data: E A (N), damping per unit length (N s), then its winch
# (description.WINCH_DEFAULTS' keys: m, kg m^2, N m s/rad, N m, N m, rad/s)
TENDON_USER = ("ea", "damping", *WINCH_DEFAULTS)
PLATE_THICKNESS = 0.02  # m, the drawn plate (massless)


def build_spec(desc: CableRobotDescription) -> mujoco.MjSpec:
    """The robot's MjSpec; its body frame is the COM, so attachments are ``b_i - com``."""
    spec = mujoco.MjSpec()
    spec.modelname = desc.name
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    spec.option.gravity = GRAVITY.tolist()
    glob = spec.visual.global_
    glob.offwidth, glob.offheight, glob.azimuth, glob.elevation = 1920, 1080, 120.0, -20.0
    spec.visual.quality.shadowsize = 4096
    spec.visual.map.znear = 0.01
    _materials(spec)
    low, high = desc.anchors.min(axis=0), desc.anchors.max(axis=0)
    centre, span = 0.5 * (low + high), float(np.max(high - low))
    world = spec.worldbody
    side = [centre[0] + span, centre[1] - span, 1.7 * high[2]]
    world.add_light(
        pos=[centre[0], centre[1], 2 * high[2]], dir=[0, 0, -1], diffuse=[0.8] * 3, castshadow=True
    )
    world.add_light(pos=side, dir=[-1, 1, -1], diffuse=[0.4] * 3, castshadow=False)
    floor_half = 0.5 * span + 1.0
    world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[floor_half, floor_half, 0.05],
                   pos=[centre[0], centre[1], 0.0], material="floor", contype=0, conaffinity=0)  # fmt: skip
    for k, anchor in enumerate(_distinct(desc.anchors), start=1):
        if anchor[2] > 0:
            world.add_geom(name=f"post_{k}", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                           fromto=[anchor[0], anchor[1], 0.0, *anchor], size=[0.04, 0, 0],
                           material="frame", contype=0, conaffinity=0)  # fmt: skip
    for i, anchor in enumerate(desc.anchors, start=1):
        world.add_site(name=names.anchor(i), pos=anchor.tolist(), size=[0.025, 0, 0], rgba=[0.9, 0.9, 0.1, 1])
    eye = centre + np.array([1.0, -1.0, 0.0]) * 1.05 * span + np.array([0.0, 0.0, 0.25 * high[2]])
    _look_at(world, names.CAMERA, eye, desc.start_com)
    top = world.add_camera(name="top", pos=[centre[0], centre[1], high[2] + 1.5 * span], fovy=55.0)
    top.quat = [1.0, 0.0, 0.0, 0.0]
    body = world.add_body(name=names.PLATFORM, pos=desc.start_com.tolist())
    body.add_freejoint(name=names.PLATFORM)
    body.mass = desc.mass
    body.ipos = [0.0, 0.0, 0.0]
    inertia = desc.inertia
    if np.count_nonzero(inertia - np.diag(np.diag(inertia))):
        (ixx, ixy, ixz), (_, iyy, iyz), (_, _, izz) = inertia.tolist()
        body.fullinertia = [ixx, iyy, izz, ixy, ixz, iyz]
    else:  # principal axes along the platform's: MuJoCo keeps the moments as given
        body.inertia = np.diag(inertia).tolist()
    body.explicitinertial = True
    arms = desc.attachments - desc.com
    radius = max(float(np.max(np.linalg.norm(arms[:, :2], axis=1))), 0.05)
    plate = [radius, PLATE_THICKNESS, 0]
    body.add_geom(name="plate", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=plate, pos=[0.0, 0.0, -desc.com[2]],
                  material="platform", mass=0.0, contype=0, conaffinity=0)  # fmt: skip
    body.add_geom(name="marker_x", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[0.015, 0, 0],
                  fromto=[0, 0, 0.03 - desc.com[2], 0.5 * radius, 0, 0.03 - desc.com[2]],
                  rgba=[0.85, 0.1, 0.1, 1], mass=0.0, contype=0, conaffinity=0)  # fmt: skip
    for k, arm in enumerate(arms, start=1):
        body.add_site(name=names.attachment(k), pos=arm.tolist(), size=[0.025, 0, 0], rgba=[0.9, 0.9, 0.1, 1])
    spec.nuser_tendon = len(TENDON_USER)
    for k in range(1, desc.n_cables + 1):
        tendon = spec.add_tendon(name=names.cable(k), width=0.006, material="cable")
        tendon.wrap_site(names.anchor(k))
        tendon.wrap_site(names.attachment(k))
        winch = [float(desc.winch_value(key)) for key in WINCH_DEFAULTS]
        tendon.userdata = [float(desc.ea[k - 1]), float(desc.damping[k - 1]), *winch]
    for k, (lo, hi) in enumerate(zip(desc.tension_min, desc.tension_max, strict=True), start=1):
        spec.add_actuator(name=names.motor(k), target=names.cable(k), trntype=mujoco.mjtTrn.mjTRN_TENDON,
                          gear=[-1.0, 0, 0, 0, 0, 0], ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
                          ctrlrange=[float(lo), float(hi)])  # fmt: skip
    for k in range(1, desc.n_cables + 1):
        spec.add_sensor(name=names.motor(k), type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
                        objtype=mujoco.mjtObj.mjOBJ_ACTUATOR, objname=names.motor(k))  # fmt: skip
    for k in range(1, desc.n_cables + 1):
        spec.add_sensor(name=f"{names.LENGTH_SENSORS}_{k}", type=mujoco.mjtSensor.mjSENS_TENDONPOS,
                        objtype=mujoco.mjtObj.mjOBJ_TENDON, objname=names.cable(k))  # fmt: skip
    return spec


def _materials(spec: mujoco.MjSpec) -> None:
    checker = mujoco.mjtBuiltin.mjBUILTIN_CHECKER
    spec.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=checker,
                     rgb1=[0.82, 0.84, 0.86], rgb2=[0.72, 0.74, 0.77], width=512, height=512)  # fmt: skip
    floor = spec.add_material(name="floor", texrepeat=[6, 6], reflectance=0.05)
    floor.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
    spec.add_material(name="frame", rgba=[0.35, 0.38, 0.42, 1])
    spec.add_material(name="platform", rgba=[0.15, 0.45, 0.75, 1])
    spec.add_material(name="cable", rgba=[0.85, 0.35, 0.1, 1])


def _distinct(points: np.ndarray) -> list[np.ndarray]:
    out: list[np.ndarray] = []
    for p in points:
        if not any(np.allclose(p, q) for q in out):
            out.append(p)
    return out


def _look_at(world, name: str, eye: np.ndarray, target: np.ndarray) -> None:
    forward = target - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    world.add_camera(name=name, pos=eye.tolist(), xyaxes=[*right, *up], fovy=55.0)
