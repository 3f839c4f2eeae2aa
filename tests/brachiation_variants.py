"""Model variants built with MjSpec for the brachiation tests."""

import mujoco

from cablesim.model_files import compile_spec, load_spec


def fixed_hand_model(friction: float | None = None) -> mujoco.MjModel:
    """Hand 1 pinned to the line by the tree itself: theta1..3 are the only joints."""
    spec = load_spec("brachiation")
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
    spec = load_spec("brachiation")
    if friction is not None:
        for name in ("theta1", "theta2", "theta3"):
            spec.joint(name).damping = [friction, 0.0, 0.0]
        for name in ("pivot_2", "body_2"):
            spec.tendon(name).damping = [friction, 0.0, 0.0]
    return compile_spec(spec)
