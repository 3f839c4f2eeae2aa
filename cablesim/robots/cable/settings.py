"""Settings of the cable robot (``--set plant.KEY`` / ``task.KEY``), their MjSpec edits, and its
scenarios (paper 000, section 6)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np

from cablesim.disturbances import PlantDisturbances
from cablesim.protocol import Scenario
from cablesim.robots.cable import names
from cablesim.robots.cable.dynamics import N_CABLES
from cablesim.setting_fields import require, setting


@dataclass(frozen=True)
class CablePlant(PlantDisturbances):
    """Perturbations of the simulated plant; the controller's model stays nominal."""

    mass: float | None = setting(None, "platform mass of the plant (none: the MJCF's 10 kg)", "kg", 1e-3, 1e3)
    inertia: tuple[float, ...] | None = setting(
        None, "principal moments of inertia of the plant (none: the MJCF's)", "kg m^2", 0.0, 1e3, lo_open=True
    )
    anchor_noise: float = setting(
        0.0, "std of a seeded random offset of each anchor, per axis", "m", 0.0, 0.5
    )
    length_noise: float = setting(0.0, "std of the white noise on each measured cable length", "m", 0.0, 0.1)
    length_bias: tuple[float, ...] = setting(
        (0.0,), "bias of the measured cable lengths: one for all, or six", "m", -0.5, 0.5
    )
    encoder_resolution: float = setting(
        0.0, "quantization step of the measured cable lengths (0: none)", "m", 0.0, 0.1
    )
    cable_failure: str = setting("", "I@T: cable I (1-6) goes slack at time T s (empty: none)")
    tension_noise: float = setting(
        0.0, "std of white noise on the tension each winch delivers, per tick (seeded)", "N", 0.0, 1e4
    )
    tension_response: float = setting(
        1.0,
        "winch response k per tick: level += k (command - level) (1: exact; below: lag; above: overshoot)",
        "",
        0.0,
        2.0,
        lo_open=True,
    )

    def actuator(self) -> tuple[float, float]:
        return self.tension_noise, self.tension_response

    def __post_init__(self):
        super().__post_init__()
        require(self.inertia is None or len(self.inertia) == 3, "inertia needs three principal moments")
        require(len(self.length_bias) in (1, N_CABLES), f"length_bias needs one value or {N_CABLES}")
        self.failure()  # validates

    def failure(self) -> tuple[int, float] | None:
        """(cable index from 0, time) of ``cable_failure``, or None."""
        if not self.cable_failure:
            return None
        cable, sep, when = self.cable_failure.partition("@")
        try:
            index, t = int(cable), float(when)
        except ValueError:
            index, t = 0, float("nan")
        require(
            sep == "@" and 1 <= index <= N_CABLES and t >= 0,
            f"cable_failure={self.cable_failure!r} is not I@T with I in 1..{N_CABLES}, T >= 0 s",
        )
        return index - 1, t


@dataclass(frozen=True)
class CableTask:
    """Initial pose and reference of a cable-robot run."""

    initial_pose: tuple[float, ...] = setting(
        (-0.1, -0.1, 1.5, 0.002, 0.001, -0.001),
        "initial pose x, y, z, roll, pitch, yaw",
        "m, rad",
        -10.0,
        10.0,
    )
    reference: str = setting(
        "paper",
        "'paper' (paper 000 section 6), 'circle' (shipped: a 0.25 m circle, 6 s) or a CSV file "
        "(docs/reliability.md, 'Reference CSV')",
    )
    reference_stop: float = setting(
        1.0,
        "after its end (the paper's 5 s, a CSV's last row) the reference comes to rest over this "
        "time and holds its final pose; 0: it holds its end pose at once",
        "s",
        0.0,
        60.0,
    )
    workspace_check: Literal["refuse", "warn", "off"] = setting(
        "refuse",
        "before the run: a reference that leaves the wrench-feasible workspace is refused, "
        "warned of, or not checked (leaving the anchors' box is always refused)",
    )
    settle_time: float = setting(1.5, "the 'settled' metrics count from this time on", "s", 0.0, 3600.0)
    umax: float | None = setting(
        None,
        "tension limit of every cable, plant and controller (none: the MJCF's 100 N)",
        "N",
        0.0,
        1e5,
        lo_open=True,
    )

    sensing: Literal["state", "lengths"] = setting(
        "state", "what the controller sees: MuJoCo's true state, or the estimate from the cable lengths"
    )
    fk: Literal["newton", "network", "network+newton"] = setting(
        "newton", "forward kinematics of the measured lengths (with sensing=lengths)"
    )
    fk_samples: int = setting(20000, "FK network: training poses", "", 50, 10_000_000)
    fk_layers: tuple[int, ...] = setting((64, 64), "FK network: hidden layer sizes", "", 1, 4096)
    fk_seed: int = setting(0, "FK network: seed of the training poses and weights", "", 0, 2**32 - 1)
    fk_iterations: int = setting(800, "FK network: L-BFGS iterations", "", 1, 100_000)
    fk_span: float = setting(
        5.0, "FK network: the reference over [0, span] bounds its training workspace", "s", 0.0, 3600.0
    )
    fk_margin: float = setting(0.05, "FK network: workspace margin around the reference", "m", 0.0, 5.0)
    fk_angle_margin: float = setting(
        0.02, "FK network: orientation margin around the reference", "rad", 0.0, 1.0
    )
    estimator_position_noise: float | None = setting(
        None,
        "Kalman filter: std of the FK position it fuses (none: the length noise through the FK)",
        "m", 0.0, 1.0, lo_open=True,
    )  # fmt: skip
    estimator_angle_noise: float | None = setting(
        None,
        "Kalman filter: std of the FK angles it fuses (none: the length noise through the FK)",
        "rad", 0.0, 1.0, lo_open=True,
    )  # fmt: skip
    estimator_accel_noise: float = setting(
        2.0, "Kalman filter: std of the unmodelled linear acceleration", "m/s^2", 0.0, 1e4, lo_open=True
    )
    estimator_angular_accel_noise: float = setting(
        5.0, "Kalman filter: std of the unmodelled angular acceleration", "rad/s^2", 0.0, 1e4, lo_open=True
    )

    def __post_init__(self):
        require(len(self.initial_pose) == 6, "initial_pose needs 6 numbers")
        require(len(self.fk_layers) >= 1, "fk_layers needs at least one layer size")


def edit_plant(spec: mujoco.MjSpec, plant: CablePlant, rng: np.random.Generator) -> None:
    """Plant perturbations as MjSpec edits (mjlab style: typed config -> MjSpec edits)."""
    body = spec.body(names.PLATFORM)
    if plant.mass is not None:
        body.mass = plant.mass
    if plant.inertia is not None:
        body.inertia = list(plant.inertia)
    if plant.anchor_noise > 0:
        for i in range(N_CABLES):
            site = spec.site(names.anchor(i + 1))
            site.pos = np.asarray(site.pos) + rng.normal(0.0, plant.anchor_noise, 3)


def edit_task(spec: mujoco.MjSpec, task: CableTask) -> None:
    """Task settings that change the robot itself (plant and controller model alike)."""
    if task.umax is not None:
        for i in range(N_CABLES):
            spec.actuator(names.motor(i + 1)).ctrlrange = [0.0, task.umax]


SCENARIOS = (
    Scenario(
        name="cable-seed",
        description="paper 000 section 6: X0 -> sinusoid/cubic reference, umax = 100 N, 5 s",
        robot="cable",
        duration=5.0,
        default_controller="iol-lmpc",
        period=0.01,
        task=CableTask(),
        plant=CablePlant(),
    ),
    Scenario(
        name="cable-seed-tight",
        description="cable-seed with umax = 50 N: the upper tension bound binds near t = 4.5 s",
        robot="cable",
        duration=5.0,
        default_controller="iol-lmpc",
        period=0.01,
        task=CableTask(umax=50.0, workspace_check="warn"),  # its point: the bound binds
        plant=CablePlant(),
    ),
)
