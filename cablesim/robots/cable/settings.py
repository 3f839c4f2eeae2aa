"""Settings of the cable robot (``--set plant.KEY`` / ``task.KEY``), their MjSpec edits, and its
scenarios (paper 000, section 6)."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from cablesim.protocol import Scenario
from cablesim.robots.cable.dynamics import N_CABLES
from cablesim.settings import require


@dataclass(frozen=True)
class CablePlant:
    """Perturbations of the simulated plant; the controller's model stays nominal."""

    mass: float | None = None  # kg; None keeps the MJCF value
    inertia: tuple[float, ...] | None = None  # principal moments (kg m^2)
    anchor_noise: float = 0.0  # std of a seeded random offset of each anchor, per axis (m)

    def __post_init__(self):
        require(self.mass is None or self.mass > 0, "mass must be > 0")
        require(
            self.inertia is None or (len(self.inertia) == 3 and min(self.inertia) > 0),
            "inertia needs three positive principal moments",
        )
        require(0.0 <= self.anchor_noise <= 0.5, "anchor_noise must be in [0, 0.5] m")


@dataclass(frozen=True)
class CableTask:
    """Initial pose and reference of a cable-robot run."""

    initial_pose: tuple[float, ...] = (-0.1, -0.1, 1.5, 0.002, 0.001, -0.001)
    reference: str = "paper"  # "paper" or a CSV path (t, x, y, z, roll, pitch, yaw)
    settle_time: float = 1.5  # s; metrics "settled" from here on
    umax: float | None = None  # tension limit of every cable (N); None keeps the MJCF ctrlrange

    def __post_init__(self):
        require(len(self.initial_pose) == 6, "initial_pose needs 6 numbers")
        require(self.umax is None or self.umax > 0, "umax must be > 0")
        require(self.settle_time >= 0, "settle_time must be >= 0")


def edit_plant(spec: mujoco.MjSpec, plant: CablePlant, rng: np.random.Generator) -> None:
    """Plant perturbations as MjSpec edits (mjlab style: typed config -> MjSpec edits)."""
    body = spec.body("platform")
    if plant.mass is not None:
        body.mass = plant.mass
    if plant.inertia is not None:
        body.inertia = list(plant.inertia)
    if plant.anchor_noise > 0:
        for i in range(N_CABLES):
            site = spec.site(f"anchor_{i + 1}")
            site.pos = np.asarray(site.pos) + rng.normal(0.0, plant.anchor_noise, 3)


def edit_task(spec: mujoco.MjSpec, task: CableTask) -> None:
    """Task settings that change the robot itself (plant and controller model alike)."""
    if task.umax is not None:
        for i in range(N_CABLES):
            spec.actuator(f"tension_{i + 1}").ctrlrange = [0.0, task.umax]


SCENARIOS = (
    Scenario(
        "cable-seed",
        "paper 000 section 6: X0 -> sinusoid/cubic reference, umax = 100 N, 5 s",
        "cable",
        5.0,
        "iol-lmpc",
        0.01,
        CableTask(),
        CablePlant(),
    ),
    Scenario(
        "cable-seed-tight",
        "cable-seed with umax = 50 N: the upper tension bound binds near t = 4.5 s",
        "cable",
        5.0,
        "iol-lmpc",
        0.01,
        CableTask(umax=50.0),
        CablePlant(),
    ),
)
