"""Settings of the brachiation robot (``--set plant.KEY`` / ``task.KEY``), their MjSpec edits,
and its scenarios (paper 001, section V)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import mujoco
import numpy as np

from cablesim.disturbances import PlantDisturbances
from cablesim.protocol import Scenario
from cablesim.robots.brachiation import names
from cablesim.robots.brachiation.flexible_line import Gust, Span
from cablesim.robots.brachiation.obstacles import Obstacle, parse_layout, random_layout
from cablesim.setting_fields import require, setting

CATCH_RULE_KEYS = (
    "catch_line_tolerance",
    "catch_target_radius",
    "catch_min_advance",
    "catch_min_interval",
    "grasp_step",
    "obstacle_margin",
)


@dataclass(frozen=True)
class BrachiationPlant(PlantDisturbances):
    """Perturbations of the simulated plant; the controller's model stays nominal."""

    arm_mass: float | None = setting(
        None, "mass of each arm of the plant (none: the MJCF's 1.2 kg)", "kg", 1e-3, 100.0
    )
    body_mass: float | None = setting(
        None, "body mass of the plant (none: the MJCF's 3 kg)", "kg", 1e-3, 100.0
    )
    friction: float | None = setting(
        None,
        "every viscous friction coefficient Fv of the plant (none: the MJCF's 0.05)",
        "N m s/rad",
        0.0,
        10.0,
    )
    torque_noise: float = setting(
        0.0, "std of white noise on the torque the motor delivers, per tick (seeded)", "N m", 0.0, 1e3
    )
    torque_response: float = setting(
        1.0,
        "motor response k per tick: level += k (command - level) (1: exact; below: lag; above: overshoot)",
        "",
        0.0,
        2.0,
        lo_open=True,
    )

    def actuator(self) -> tuple[float, float]:
        return self.torque_noise, self.torque_response


ROBOT_MODELS = {"default": "brachiation.xml", "paper": "brachiation_paper.xml"}


@dataclass(frozen=True)
class BrachiationTask:
    """The robot, its initial pose, target and catch rule of a brachiation run."""

    robot_model: Literal["default", "paper"] = setting(
        "default",
        "the robot: default (models/brachiation.xml) or paper, the heavier paper-like robot of "
        "the section V scenarios (models/brachiation_paper.xml); the plant and the controller's model",
    )
    initial_theta: tuple[float, ...] = setting(
        (-3 * np.pi / 4, -np.pi / 2, np.pi / 4),
        "initial theta1..3 (hand 1 grasping)",
        "rad",
        -2 * np.pi,
        2 * np.pi,
    )
    grasp_step: float = setting(
        0.7, "target grasp point ahead of the fixed hand along the line", "m", 0.0, 3.0, lo_open=True
    )
    catch_line_tolerance: float = setting(
        0.02, "catch rule: free hand at most this far from the line", "m", 0.0, 0.5, lo_open=True
    )
    catch_target_radius: float | None = setting(
        None, "catch rule: and this close to the target point (none: off)", "m", 0.0, 1.0, lo_open=True
    )
    catch_min_advance: float = setting(
        0.3, "catch rule: free hand at least this far ahead of the fixed hand", "m", 0.0, 1.0
    )
    catch_min_interval: float = setting(
        0.5, "catch rule: at least this long since the last switch", "s", 0.0, 60.0
    )
    max_grasps: int = setting(1000, "stop switching after this many grasps", "", 0, 100000)
    solid_line: bool = setting(
        False,
        "the line is a body: the free hand cannot pass it, it grasps it or bumps into it (solid_line.py)",
    )
    line_length: float | None = setting(
        None, "the line ends this far ahead of the starting grasp: no grasp beyond (none: no end)",
        "m", 0.0, 1000.0, lo_open=True,
    )  # fmt: skip
    obstacles: tuple[str, ...] = setting(
        (),
        "obstacles on the line, each X:LENGTH[:RADIUS[:cylinder|sphere]] (m from the starting grasp; "
        "radius default 0.04 m, a sphere's is half its length; cablesim/robots/brachiation/obstacles.py)",
    )
    obstacle_seed: int | None = setting(
        None,
        "draw the obstacles at random over the line's length instead (the brachiation-line distribution)",
        "", 0, 2**31 - 1,
    )  # fmt: skip
    obstacle_margin: float = setting(
        0.05, "catch rule: no grasp within this of an obstacle (the supervisor refuses it)", "m", 0.0, 0.5
    )
    line: Literal["rigid", "flexible"] = setting(
        "rigid",
        "the line: rigid (a fixed cylinder) or flexible, a sagging span between two towers that moves "
        "under the robot (cablesim/robots/brachiation/flexible_line.py)",
    )
    span_m: float = setting(30.0, "flexible line: the span between its towers", "m", 0.0, 500.0, lo_open=True)
    sag_m: float = setting(
        0.4, "flexible line: its sag at mid-span at rest without the robot (at most a tenth of the span)",
        "m", 0.0, 50.0, lo_open=True,
    )  # fmt: skip
    tower_distance_m: float = setting(
        3.0, "flexible line: the starting grasp's distance from the first tower", "m", 0.0, 500.0,
        lo_open=True,
    )  # fmt: skip
    line_mass_per_m: float = setting(
        1.5, "flexible line: its mass per metre (a transmission conductor: 1-2 kg/m)", "kg/m", 0.0, 50.0,
        lo_open=True,
    )  # fmt: skip
    line_bending_stiffness: float = setting(
        50.0, "flexible line: its bending stiffness EI (a conductor's strands slip: tens of N m^2)",
        "N m^2", 0.0, 1e6,
    )  # fmt: skip
    line_damping_ratio: float = setting(
        0.02, "flexible line: damping ratio of its first mode (stiffness-proportional)", "", 0.0, 1.0
    )
    line_segment_m: float = setting(0.25, "flexible line: its segment length (one node each)", "m", 0.02, 2.0)
    wind_gust: str | None = setting(
        None,
        "flexible line: a vertical gust FORCE@START[:DURATION] (N over the span, up positive; a half-sine, "
        "1 s by default)",
    )

    def __post_init__(self):
        require(len(self.initial_theta) == 3, "initial_theta needs 3 angles")
        if self.line == "flexible":
            self._check_span()
        else:
            require(
                self.wind_gust is None, "task.wind_gust needs task.line=flexible (a rigid line does not move)"
            )
        require(
            self.obstacle_seed is None or self.line_length is not None,
            "task.obstacle_seed needs task.line_length (the obstacles are drawn over the line)",
        )
        self.layout()  # a malformed or overlapping obstacle is refused here

    def _check_span(self) -> None:
        require(
            self.sag_m <= self.span_m / 10,
            f"task.sag_m={self.sag_m:g} m is over a tenth of the {self.span_m:g} m span (the line's "
            "model holds for small sags)",
        )
        require(
            self.tower_distance_m < self.span_m,
            f"task.tower_distance_m={self.tower_distance_m:g} m puts the start outside the "
            f"{self.span_m:g} m span",
        )
        free = self.span_m - self.tower_distance_m
        if self.line_length is not None:
            require(
                self.line_length <= free,
                f"task.line_length={self.line_length:g} m runs past the second tower, {free:g} m from "
                "the start",
            )
        require(not self.solid_line, "task.solid_line needs task.line=rigid")
        self.gust()  # a malformed gust is refused here

    def span(self, chord_height: float) -> Span:
        """The flexible line's span, the towers' tops at ``chord_height``."""
        return Span(
            first_tower_x=-self.tower_distance_m,
            length=self.span_m,
            sag=self.sag_m,
            mass_per_m=self.line_mass_per_m,
            bending=self.line_bending_stiffness,
            segment=self.line_segment_m,
            damping_ratio=self.line_damping_ratio,
            chord_height=chord_height,
        )

    def gust(self) -> Gust | None:
        return None if self.wind_gust is None else Gust.parse(self.wind_gust)

    def layout(self) -> tuple[Obstacle, ...]:
        """The obstacles along the line, in order (drawn when ``obstacle_seed`` is set)."""
        if self.obstacle_seed is not None:
            assert self.line_length is not None  # __post_init__: a seed needs a line length
            return random_layout(self.obstacle_seed, self.line_length)
        return parse_layout(self.obstacles)

    def catch_rule(self) -> dict:
        return {k: getattr(self, k) for k in CATCH_RULE_KEYS}


def edit_plant(spec: mujoco.MjSpec, plant: BrachiationPlant) -> None:
    """Plant perturbations as MjSpec edits (the joints' damping is the friction, see the MJCF)."""
    if plant.arm_mass is not None:
        spec.body("arm_1").mass = plant.arm_mass
        spec.body("arm_2").mass = plant.arm_mass
    if plant.body_mass is not None:
        spec.body("body").mass = plant.body_mass
    if plant.friction is not None:
        for name in names.THETA_JOINTS:
            spec.joint(name).damping = [plant.friction, 0.0, 0.0]


SIM1_THETA = (-3 * np.pi / 4, -np.pi / 2, np.pi / 4)
SIM2_THETA = (-np.pi, 0.0, np.pi / 2)

# What the paper leaves out and its section V experiments need (docs/robots/brachiation.md,
# "Paper 001's section V"): the sampling time T = 0.4 s, a solve every 20 ticks and at each
# switch (N = 4 stages then span 1.6 s, three quarters of the hanging robot's slowest period,
# 2.2 s); RK4 in 4 steps a stage in the prediction model (eq. 18's explicit Euler at that T
# misses the swing); the target after each grasp 1.6 arm lengths ahead of the fixed hand
# ("in a position as far as possible", short of the 1.8 m reach); and three cold starts besides
# the warm start at each sample, the torque held at -u_max, 0 and +u_max over the horizon (from
# the warm start alone the NMPC settles in a fold, a local minimum of its cost).
PAPER_PERIOD = 0.02  # the loop's tick, which the trace records; the NMPC solves every T
PAPER_GRASP_STEP = 1.44
PAPER_CONTROLLER = {
    "preset": "paper",
    "sample_time": "0.4",
    "integrator": "rk4",
    "substeps": "4",
    "cold_starts": "-1,0,1",
}
# The paper's problem as written on the default robot (T = 0.1 s, Euler, the 0.7 m target): the
# paper scenarios' defaults before the paper-like robot, which the NMPC machinery's tests and
# benchmarks keep measuring (``--set`` keys).
PAPER_AS_WRITTEN = {
    "task.robot_model": "default",
    "task.grasp_step": 0.7,
    "run.period": 0.1,
    "controller.sample_time": 0.1,
    "controller.integrator": "euler",
    "controller.substeps": 1,
    "controller.cold_starts": (),
}

# brachiation-line's layout: task.obstacle_seed=0's draw over the 20 m line, written out so that
# it reads here and stays as it is if the distribution changes (docs/robots/brachiation.md).
LINE_LENGTH = 20.0
# Its catch rule: the hand closes within 15 cm of the grasp point the controller names (5 cm,
# traverse's, turns a swing that ends a few cm short into a miss with no catch; none lets a light
# robot catch wherever it first meets the line, 0.37 m into a 0.7 m swing at -20 % mass).
LINE_CATCH_RADIUS = 0.15
LINE_LAYOUT = (  # random_layout(0, LINE_LENGTH), as text (tests/test_obstacles.py checks it)
    "1.964:0.14::sphere", "2.724:0.222:0.04", "4.274:0.209:0.04", "6.205:0.222::sphere",
    "8.056:0.105:0.04", "8.972:0.229:0.04", "10.161:0.163::sphere", "11.073:0.201:0.04",
    "12.612:0.158:0.04", "14.547:0.203:0.04", "16.176:0.158::sphere", "17.8:0.179:0.04",
)  # fmt: skip

# brachiation-powerline: a 30 m span, 0.4 m of sag at rest, the robot 3 m from the first tower,
# grasps up to a reach short of the second (26 m); brachiation-line's obstacles spread over it,
# each at its place scaled by 26 / 20, its length kept.
POWERLINE_SPAN, POWERLINE_START = 30.0, 3.0
POWERLINE_LENGTH = 26.0
POWERLINE_LAYOUT = tuple(
    replace(o, start=round(o.start * POWERLINE_LENGTH / LINE_LENGTH, 3)).text()
    for o in parse_layout(LINE_LAYOUT)
)

SCENARIOS = (
    Scenario(
        name="brachiation-sim1",
        description=(
            "paper 001 section V, simulation 1: theta = (-3pi/4, -pi/2, pi/4), paper NMPC, paper-like robot"
        ),
        robot="brachiation",
        duration=60.0,
        default_controller="nmpc",
        period=PAPER_PERIOD,
        task=BrachiationTask(robot_model="paper", initial_theta=SIM1_THETA, grasp_step=PAPER_GRASP_STEP),
        plant=BrachiationPlant(),
        controller_overrides=PAPER_CONTROLLER,
    ),
    Scenario(
        name="brachiation-sim2",
        description=(
            "paper 001 section V, simulation 2: stretched, theta = (-pi, 0, pi/2), paper NMPC, "
            "paper-like robot"
        ),
        robot="brachiation",
        duration=60.0,
        default_controller="nmpc",
        period=PAPER_PERIOD,
        task=BrachiationTask(robot_model="paper", initial_theta=SIM2_THETA, grasp_step=PAPER_GRASP_STEP),
        plant=BrachiationPlant(),
        controller_overrides=PAPER_CONTROLLER,
    ),
    Scenario(
        name="brachiation-line",
        description=(
            "60 s along a 20 m line with 12 obstacles (0.10-0.25 m, irregular gaps, mean 1.2 m), "
            "grasp points chosen around them"
        ),
        robot="brachiation",
        duration=60.0,
        default_controller="swing-line",
        period=0.02,
        task=BrachiationTask(
            initial_theta=SIM1_THETA,
            catch_target_radius=LINE_CATCH_RADIUS,
            line_length=LINE_LENGTH,
            obstacles=LINE_LAYOUT,
        ),
        plant=BrachiationPlant(),
    ),
    Scenario(
        name="brachiation-powerline",
        description=(
            "60 s along a flexible 30 m span sagging 0.4 m between towers, from 3 m off the first, "
            "brachiation-line's obstacles spread over it"
        ),
        robot="brachiation",
        duration=60.0,
        default_controller="swing-line",
        period=0.02,
        task=BrachiationTask(
            initial_theta=SIM1_THETA,
            catch_target_radius=LINE_CATCH_RADIUS,
            line="flexible",
            span_m=POWERLINE_SPAN,
            tower_distance_m=POWERLINE_START,
            line_length=POWERLINE_LENGTH,
            obstacles=POWERLINE_LAYOUT,
        ),
        plant=BrachiationPlant(),
    ),
    Scenario(
        name="brachiation-traverse",
        description=(
            "continuous brachiation for 60 s from the sim-1 pose, strict catch rule (5 cm), planned swings"
        ),
        robot="brachiation",
        duration=60.0,
        default_controller="swing-rti",
        period=0.02,
        task=BrachiationTask(initial_theta=SIM1_THETA, catch_target_radius=0.05),
        plant=BrachiationPlant(),
    ),
)
