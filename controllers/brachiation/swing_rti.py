"""``swing-rti``: the brachiation robot's travelling controller. Each swing follows a plan made
offline by trajectory optimization (:mod:`controllers.brachiation.swing_plan`: one periodic gait per grasp
spacing, one entry swing from the start pose, cached: the swing source
:class:`~controllers.brachiation.gait_schedule.GaitSchedule`), tracked in real time by one real-time
iteration per tick of the swing OCP (:mod:`controllers.brachiation.swing_tracking`): the plan's states and
torque as the reference of the stages, the measured target point and "at rest" at the end. The
composition and its replanner: :mod:`controllers.brachiation.swing_controller`.

A new plan from the measured state (``replan``) is asked for when the state strays from the plan
by more than ``replan_error``, when a phase starts off the gait's start, or when the catch is
``late_after`` past the plan's end: in a worker process by default (``async``; the tick keeps
tracking the old plan and takes the new one at the first tick after it is ready, so when it lands
depends on wall time), or blocking (``sync``: deterministic), or never.

Real-time mode (``real_time``, on): a tick whose RTI step took longer than ``wall_time_cap`` (default
the control period) applies the plan's feed-forward plus the last QP's feedback gain instead,
as a robot would at its deadline; those ticks are counted (``extra_over_period``, metric
``ticks_over_period``). The time a tick waits for a plan in flight is recorded
(``extra_paced_s``): it is part of its wall time but not of its work.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from cablesim.robots.brachiation.dynamics import BrachiationModel
from cablesim.setting_fields import nested, setting
from controllers.brachiation.gait_schedule import GaitSchedule
from controllers.brachiation.mass_estimate import MassEstimateSettings
from controllers.brachiation.swing_controller import SwingController
from controllers.brachiation.swing_plan import PlannerSettings


@dataclass(frozen=True)
class SwingRtiSettings:
    horizon: int = setting(25, "N, RTI stages of one control period", "", 2, 200)
    substeps: int = setting(2, "RK4 steps per stage", "", 1, 10)
    q_angle: float = setting(10.0, "on each joint angle's error to the plan", "1/rad^2", 0.0, 1e8)
    q_rate: float = setting(0.1, "on each joint rate's error to the plan", "s^2/rad^2", 0.0, 1e8)
    r: float = setting(0.01, "on the torque's difference to the plan's", "1/(N m)^2", 0.0, 1e8, lo_open=True)
    q_hand: float = setting(
        2e4, "on the free hand's error to the plan's at the goal stage", "1/m^2", 0.0, 1e8
    )
    min_catch_stages: int = setting(
        5, "a late catch is asked for no sooner than this many stages", "", 1, 200
    )
    w_line: float = setting(1e4, "on the free hand's height above the line (soft)", "1/m^2", 0.0, 1e10)
    damping: float = setting(
        1.0, "Levenberg-Marquardt weight on each tick's change of the torque guess", "1/(N m)^2", 0.0, 1e8
    )
    no_early_catch: bool = setting(
        True, "the RTI keeps the hand below the catch band where the rule could close it short of its point"
    )
    real_time: bool = setting(True, "a tick over its wall-time cap applies feed-forward + the last feedback")
    wall_time_cap: float | None = setting(
        None,
        "real-time mode: RTI time allowed per tick (none: the control period)",
        "s",
        0.0,
        10.0,
        lo_open=True,
    )
    replan: Literal["async", "sync", "off"] = setting("async", "new plans: in a worker, blocking, or never")
    replan_error: float = setting(
        0.6, "weighted state error to the plan that asks for a new plan", "", 0.0, 1e6
    )
    late_after: float = setting(0.3, "past the plan's end without a catch: a new plan", "s", 0.0, 10.0)
    replan_lead: float = setting(
        0.2, "a replan starts from the state predicted this far ahead, its time then", "s", 0.0, 5.0
    )
    max_transitions: int = setting(
        3, "offline swings from the entry's grasp onto the gait, at most", "", 0, 20
    )
    plan_ahead: float = setting(
        0.35, "the next swing is planned this long before the catch, from the predicted grasp", "s", 0.0, 5.0
    )
    replan_interval: float = setting(0.3, "at least this long between two requests", "s", 0.0, 10.0)
    delay: float = setting(
        0.0, "loop delay to compensate: the state is predicted this far ahead (controllers/common/delay.py)",
        "s", 0.0, 1.0,
    )  # fmt: skip
    actuator_response: float = setting(
        1.0, "the shoulder motor's response k to compensate (controllers/common/actuator.py); 1: ideal",
        "", 0.0, 2.0, lo_open=True,
    )  # fmt: skip
    planner: PlannerSettings = nested(
        PlannerSettings, "the swing planner (controllers/brachiation/swing_plan.py)"
    )
    mass_estimate: MassEstimateSettings = nested(
        MassEstimateSettings, "the link masses' online estimate (controllers/brachiation/mass_estimate.py)"
    )


class SwingRtiController(SwingController):
    """The gait schedule tracked by RTI (the composition of the module docstring)."""

    Settings = SwingRtiSettings

    def __init__(self, model: BrachiationModel, settings: SwingRtiSettings, period: float):
        super().__init__(model, settings, period, GaitSchedule)
