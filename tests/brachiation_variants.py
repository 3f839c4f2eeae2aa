"""Model variants built with MjSpec for the brachiation tests."""

import mujoco

from cablesim.model_files import compile_spec, load_spec
from cablesim.robots.brachiation import BrachiationRobot


def fixed_hand_model(friction: float | None = None) -> mujoco.MjModel:
    """Hand 1 pinned to the line by the tree itself: theta1..3 are the only joints."""
    spec = load_spec(BrachiationRobot.model_path())
    for name in ("root_x", "root_z"):
        spec.delete(spec.joint(name))
    for eq in list(spec.equalities):
        spec.delete(eq)
    for tendon in list(spec.tendons):
        spec.delete(tendon)
    if friction is not None:
        for name in ("theta1", "theta2", "theta3"):
            spec.joint(name).damping = [friction, 0.0, 0.0]
    return compile_spec(spec)


def switchable_model(friction: float | None = None) -> mujoco.MjModel:
    """The shipped model, with every joint's friction set (the adapter moves the pivot and body
    values onto the hand-2 tendons when hand 2 grasps)."""
    spec = load_spec(BrachiationRobot.model_path())
    if friction is not None:
        for name in ("theta1", "theta2", "theta3"):
            spec.joint(name).damping = [friction, 0.0, 0.0]
    return compile_spec(spec)
