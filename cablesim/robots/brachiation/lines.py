"""The line the hands grasp, as the grasp supervisor and the binding see it: its height under a
point and the body a grasp connects to. A rigid line is one body at one height; a flexible one
(cablesim/robots/brachiation/flexible_line.py) moves, and a grasp connects to the segment under
the hand."""

from __future__ import annotations

import mujoco
import numpy as np

from cablesim.robots.brachiation import names
from cablesim.robots.brachiation.flexible_line import NODE_PREFIX, TOWERS, FlexibleLine, Span


class RigidLine:
    """The fixed cylinder of models/brachiation.xml."""

    moves = False

    def __init__(self, model: mujoco.MjModel):
        self.body = model.body(names.LINE).id
        self.height = float(model.body(names.LINE).pos[2])

    def height_at(self, data: mujoco.MjData, x: float) -> float:
        return self.height

    def body_at(self, x: float) -> int:
        return self.body


class MovingLine:
    """A flexible span: a grasp connects to the node whose segment holds the hand."""

    moves = True

    def __init__(self, model: mujoco.MjModel, span: Span):
        self.span = FlexibleLine(model, span)
        self.height = float(model.body(names.LINE).pos[2])

    def height_at(self, data: mujoco.MjData, x: float) -> float:
        return self.span.height_at(data, x)

    def body_at(self, x: float) -> int:
        return int(self.span.bodies[self.span.span.node_at(x)])


def line_of(model: mujoco.MjModel, task) -> RigidLine | MovingLine:
    """The task's line on its compiled model."""
    if task.line == "flexible":
        return MovingLine(model, task.span(chord_height(model)))
    return RigidLine(model)


def chord_height(model: mujoco.MjModel) -> float:
    """The towers' height of a flexible line: its nodes' bodies sit on the chord."""
    return float(model.body(f"{NODE_PREFIX}0").pos[2])


def level_start(spec: mujoco.MjSpec, span: Span) -> None:
    """Raise the towers so that the line, settled with the robot hanging at its start grasp,
    passes through the start grasp (the ``line`` body's point): the robot starts where it would
    on the rigid line. One compile of ``spec`` to read the springs and the masses."""
    model = spec.compile()
    line = FlexibleLine(model, span)
    start = model.body(names.LINE).pos
    w = np.concatenate([[0.0], settled_deflection(line, model, float(start[0])), [0.0]])
    lift = float(start[2]) - (span.chord_height + float(np.interp(start[0], line.xs, w)))
    for k in range(len(line.x)):
        body = spec.body(f"{NODE_PREFIX}{k}")
        body.pos = [body.pos[0], body.pos[1], body.pos[2] + lift]
    for tower in TOWERS:
        geom = spec.geom(tower)
        geom.size = [geom.size[0], geom.size[1], geom.size[2] + lift / 2]
        geom.pos = [geom.pos[0], geom.pos[1], geom.pos[2] + lift / 2]


def robot_mass(model: mujoco.MjModel) -> float:
    """The whole robot's mass (its root link's subtree)."""
    return float(model.body_subtreemass[model.body(names.ARM_1).id])


def settled_deflection(line: FlexibleLine, model: mujoco.MjModel, x: float) -> np.ndarray:
    """The nodes' w at rest with the robot's weight on the node under ``x`` (its start grasp)."""
    weight = robot_mass(model) * float(-model.opt.gravity[2])
    return line.static_deflection({line.span.node_at(x): -weight})
