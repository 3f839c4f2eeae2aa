"""Settings of the cable robot (``--set plant.KEY`` / ``task.KEY``), their MjSpec edits, and its
scenarios (paper 000, section 6)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np

from cablesim.disturbances import PlantDisturbances
from cablesim.errors import SettingsError
from cablesim.protocol import Scenario
from cablesim.robots.cable import names
from cablesim.setting_fields import require, setting


@dataclass(frozen=True)
class CablePlant(PlantDisturbances):
    """The robot (``robot``: a shipped description's name or a description file's path) and
    the perturbations of the simulated plant; the controller's model is the same robot, nominal."""

    robot: str = setting(
        "seed",
        "the cable robot: a shipped one (seed, ipanema2, cogiro, robocrane) or a description file "
        "(.toml, docs/robots/any-cable-robot.md)",
    )

    mass: float | None = setting(
        None, "platform mass of the plant (none: the robot description's; the seed's 10 kg)", "kg", 1e-3, 1e3
    )
    inertia: tuple[float, ...] | None = setting(
        None,
        "moments of inertia of the plant along the platform's axes, no products (none: the description's)",
        "kg m^2",
        0.0,
        1e3,
        lo_open=True,
    )
    anchor_noise: float = setting(
        0.0, "std of a seeded random offset of each anchor, per axis", "m", 0.0, 0.5
    )
    length_noise: float = setting(0.0, "std of the white noise on each measured cable length", "m", 0.0, 0.1)
    length_bias: tuple[float, ...] = setting(
        (0.0,), "bias of the measured cable lengths: one for all, or one per cable", "m", -0.5, 0.5
    )
    encoder_resolution: float = setting(
        0.0, "quantization step of the measured cable lengths (0: none)", "m", 0.0, 0.1
    )
    cable_failure: str = setting("", "I@T: cable I (1..m) goes slack at time T s (empty: none)")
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

    cable_model: Literal["ideal", "elastic"] = setting(
        "ideal",
        "the cables: ideal (massless, inextensible) or elastic (Kelvin-Voigt, the description's ea and "
        "damping, slack below their unstretched length; docs/robots/any-cable-robot.md)",
    )
    winch: Literal["ideal", "motor"] = setting(
        "ideal",
        "the winches: ideal (each applies the requested tension exactly) or motor (a drum with inertia, "
        "friction and limits from the description's [winch], and its tension loop; needs elastic cables)",
    )
    ea_scale: float = setting(
        1.0, "the plant's cables' E A against the description's (0.1: 10x softer)", "", 0.0, 1e6, lo_open=True
    )

    def actuator(self) -> tuple[float, float]:
        return self.tension_noise, self.tension_response

    @property
    def elastic(self) -> bool:
        return self.cable_model == "elastic"

    def __post_init__(self):
        super().__post_init__()
        require(
            self.winch == "ideal" or self.elastic,
            "winch=motor needs cable_model=elastic: an inextensible cable would tie its drum rigidly "
            "to the platform",
        )
        require(self.elastic or self.ea_scale == 1.0, "ea_scale needs cable_model=elastic")
        require(self.inertia is None or len(self.inertia) == 3, "inertia needs three principal moments")
        require(bool(self.robot), "robot needs a shipped robot's name or a description file")
        self.failure()  # validates its form; the robot checks the cable's number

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
            sep == "@" and 1 <= index and t >= 0,
            f"cable_failure={self.cable_failure!r} is not I@T with a cable I >= 1, T >= 0 s",
        )
        return index - 1, t


@dataclass(frozen=True)
class CableTask:
    """Initial pose and reference of a cable-robot run."""

    initial_pose: tuple[float, ...] | None = setting(
        None,
        "initial pose x, y, z, roll, pitch, yaw (none: the robot description's start, level)",
        "m, rad",
        -100.0,
        100.0,
    )
    reference: str = setting(
        "paper",
        "'paper' (paper 000 section 6), 'circle' (shipped: a 0.25 m circle, 6 s), 'tour' (a 10 s "
        "closed tour of the robot's own workspace from its start) or a CSV file "
        "(docs/reliability.md, 'Reference CSV')",
    )
    tour_without: tuple[int, ...] = setting(
        (),
        "reference=tour: it also stays where the robot without these cables (1..m) holds the platform "
        "(a tour that survives their failure; empty: the intact robot's workspace)",
        "", 1, 1000,
    )  # fmt: skip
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
    stretch_correction: Literal["measured", "requested", "off"] = setting(
        "measured",
        "with elastic cables and sensing=lengths: the FK adds each cable's stretch T L0 / E A to its "
        "encoder length, from the measured (load cells) or the requested tensions, or not at all",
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
        require(self.initial_pose is None or len(self.initial_pose) == 6, "initial_pose needs 6 numbers")
        require(len(self.fk_layers) >= 1, "fk_layers needs at least one layer size")


def edit_plant(spec: mujoco.MjSpec, plant: CablePlant, rng: np.random.Generator) -> None:
    """Plant perturbations as MjSpec edits (mjlab style: typed config -> MjSpec edits)."""
    body = spec.body(names.PLATFORM)
    if plant.mass is not None:
        body.mass = plant.mass
    if plant.inertia is not None:  # along the platform's axes: products of inertia dropped
        body.fullinertia = [math.nan] * 6
        body.inertia = list(plant.inertia)
        body.iquat = [1.0, 0.0, 0.0, 0.0]
    if plant.anchor_noise > 0:
        for i in range(spec_cables(spec)):
            site = spec.site(names.anchor(i + 1))
            site.pos = np.asarray(site.pos) + rng.normal(0.0, plant.anchor_noise, 3)
    if plant.ea_scale != 1.0:  # the plant's cables' E A, in their tendons' user data
        for i in range(spec_cables(spec)):
            tendon = spec.tendon(names.cable(i + 1))
            user = list(tendon.userdata)
            tendon.userdata = [user[0] * plant.ea_scale, *user[1:]]
    if plant.winch == "motor":
        from cablesim.robots.cable.winch import add_winches  # only then: startup time

        add_winches(spec, spec_cables(spec))


def edit_task(spec: mujoco.MjSpec, task: CableTask) -> None:
    """Task settings that change the robot itself (plant and controller model alike)."""
    if task.umax is not None:
        for i in range(spec_cables(spec)):
            motor = spec.actuator(names.motor(i + 1))
            if motor.ctrlrange[0] >= task.umax:
                low = motor.ctrlrange[0]
                raise SettingsError(
                    f"task.umax={task.umax:g} N is not above cable {i + 1}'s lower bound {low:g} N"
                )
            motor.ctrlrange = [motor.ctrlrange[0], task.umax]


def spec_cables(spec: mujoco.MjSpec) -> int:
    """m: the tendons ``cable_1`` .. ``cable_m`` of a spec."""
    m = 0
    while spec.tendon(names.cable(m + 1)) is not None:
        m += 1
    return m


PAPER_X0 = (-0.1, -0.1, 1.5, 0.002, 0.001, -0.001)  # paper 000 section 6's initial pose


def _tour(robot: str, what: str, task: CableTask | None = None) -> Scenario:
    """A tour's scenario: iol-lmpc with R = 0.1 (the paper's R = 1 on the input's increments
    lags a tour's faster changes of acceleration: 0.39 mm against 0.035 mm on IPAnema 2)."""
    return Scenario(
        name=f"cable-{robot}" if robot != "seed" else "cable-tour",
        description=f"{what}: a 10 s closed tour of its own workspace from its start, back to rest",
        robot="cable",
        duration=10.0,  # the tour's (cablesim/robots/cable/tour.py), ending at rest
        default_controller="iol-lmpc",
        period=0.01,
        task=task or CableTask(reference="tour"),
        plant=CablePlant(robot=robot),
        controller_overrides={"r": "0.1"},
    )


SCENARIOS = (
    Scenario(
        name="cable-seed",
        description="paper 000 section 6: X0 -> sinusoid/cubic reference, umax = 100 N, 5 s",
        robot="cable",
        duration=5.0,
        default_controller="iol-lmpc",
        period=0.01,
        task=CableTask(initial_pose=PAPER_X0),
        plant=CablePlant(),
    ),
    Scenario(
        name="cable-seed-tight",
        description="cable-seed with umax = 50 N: the upper tension bound binds near t = 4.5 s",
        robot="cable",
        duration=5.0,
        default_controller="iol-lmpc",
        period=0.01,
        task=CableTask(
            initial_pose=PAPER_X0, umax=50.0, workspace_check="warn"
        ),  # its point: the bound binds
        plant=CablePlant(),
    ),
    _tour("seed", "any cable robot (plant.robot; the seed's by default)"),
    _tour(
        "ipanema2",
        "IPAnema 2 (8 cables, CASPR's model), from (-1, 1, 2) m, where it also holds with cable 3 lost",
        CableTask(reference="tour", initial_pose=(-1.0, 1.0, 2.0, 0.0, 0.0, 0.0), tour_without=(3,)),
    ),
    _tour("cogiro", "CoGiRo (8 cables, suspended, CASPR's model)"),
    _tour("robocrane", "NIST RoboCrane (6 cables, suspended, CASPR's model)"),
)
