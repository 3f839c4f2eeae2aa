"""The snapped-cable recovery's tuning (``controller.recovery.*`` of every cable controller the
recovery supervisor wraps). Its bounds sit under the one recovery criterion
(:data:`cablesim.robots.cable.recovery_criteria.RECOVERY`) by margins, so that the criterion,
the metrics and the recovery can never disagree on what is required."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from cablesim.robots.cable.recovery_criteria import RECOVERY
from cablesim.setting_fields import keyword_or_seconds, require, setting

TICK_ONLY = (  # RecoverySettings read by the MPC's ticks or the landing only, never by the path's plan
    "horizon", "tilt_margin_deg", "correction_weight", "input_blocks", "first_iterations", "approach_speed",
    "retarget_ticks", "target_tilt_step_deg", "target_tilt_cost", "template_every", "plan_latency",
)  # fmt: skip


@dataclass(frozen=True)
class RecoverySettings:
    # the MPC (controllers/cable/five_cable_recovery.py, 2. and 3.)
    horizon: int = setting(30, "the recovery MPC's stages", "", 2, 500)
    stage: float = setting(0.05, "seconds per MPC stage (horizon x stage: its look-ahead)", "s", 1e-3, 1.0)
    tilt_margin_deg: float = setting(
        1.0, "the MPC's tilt bound this far under the recovery criterion's tilt", "deg", 0.0, 10.0
    )
    position_weight: float = setting(3e3, "MPC weight on the position error", "1/m^2", 0.0, 1e9)
    tilt_weight: float = setting(3e3, "MPC weight on roll and pitch", "1/rad^2", 0.0, 1e9)
    yaw_weight: float = setting(500.0, "MPC weight on yaw", "1/rad^2", 0.0, 1e9)
    velocity_weight: float = setting(1e3, "MPC weight on the linear velocity", "s^2/m^2", 0.0, 1e9)
    rate_weight: float = setting(30.0, "MPC weight on the Euler-angle rates", "s^2/rad^2", 0.0, 1e9)
    tension_weight: float = setting(
        1e-3, "MPC weight on the tensions' distance to the path's", "1/N^2", 0.0, 1e3
    )
    correction_weight: float = setting(
        1e-4, "MPC weight on each iteration's correction of the plan's tensions", "1/N^2", 0.0, 1e3
    )
    input_blocks: tuple[int, ...] = setting(
        (1, 1, 1, 1, 2, 2, 2, 4, 4, 4),
        "the MPC's tension corrections held over blocks of this many stages from the first, the "
        "stages after them one block (empty: one a stage)", "", 1, 500,
    )  # fmt: skip
    first_iterations: int = setting(10, "real-time iterations on the first tick, from the path", "", 1, 100)
    approach_speed: float = setting(
        0.2, "the tracking target's speed towards the reference", "m/s", 0.0, 10.0
    )
    retarget_ticks: int = setting(5, "the tracking target moves every this many ticks", "", 1, 1000)
    target_tilt_step_deg: float = setting(
        2.5, "the tracking targets' search: (roll, pitch) within this of the last", "deg", 0.1, 30.0
    )
    target_tilt_cost: float = setting(
        2.0, "a tracking target's score: its rotation from the last plus this times its tilt", "", 0.0, 100.0
    )
    # the path to rest (controllers/cable/recovery_plan.py, 1.)
    path_times: tuple[float, ...] = setting(
        (1.0, 1.5, 2.0), "the path's durations from detection to rest, tried in turn", "s", 0.05, 60.0
    )
    template_every: float = setting(
        0.25, "where compute takes time: a template planned from the reference every this often", "s",
        0.01, 60.0,
    )  # fmt: skip
    path_stages: int = setting(20, "the path's stages", "", 2, 500)
    path_tilt_margin_deg: float = setting(
        1.0,
        "the path's tilt bound this far under the recovery criterion's (kept for tracking)",
        "deg",
        0.0,
        10.0,
    )
    excursion_accept: float = setting(
        0.15, "a path's excursion that ends the search of durations", "m", 0.0, 10.0
    )
    tension_margin: float = setting(1.0, "the resting tensions' distance from each bound", "N", 0.0, 1e4)
    path_guess_tensions: tuple[float, ...] = setting(
        (0.4, 0.5, 0.3), "the path solver's first guesses: tensions as fractions of umax, tried in turn",
        "", 0.0, 1.0,
    )  # fmt: skip
    path_max_iter: int = setting(150, "IPOPT iterations per path solve", "", 1, 100000)
    plan_latency: str = setting(
        "compute",
        "when the path lands: compute (after its compute time under plant.compute_latency; at "
        "once under none) or SECONDS after the detection (planned in a worker, the recovery "
        "holding until then)",
        "s",
    )

    def __post_init__(self):
        require(len(self.path_times) > 0, "recovery.path_times needs at least one duration")
        require(len(self.path_guess_tensions) > 0, "recovery.path_guess_tensions needs at least one guess")
        self.plan_delay()  # validates plan_latency
        require(
            self.tilt_margin_deg < RECOVERY.tilt_deg and self.path_tilt_margin_deg < RECOVERY.tilt_deg,
            f"the recovery's tilt margins must stay under the criterion's {RECOVERY.tilt_deg:g} deg",
        )

    def path_shaping(self) -> dict:
        """The settings that shape a planned path and its terminal weight (what a cached template
        is keyed by): all but those of the MPC's ticks and of when a path lands."""
        return {k: v for k, v in dataclasses.asdict(self).items() if k not in TICK_ONLY}

    def block_lengths(self) -> np.ndarray:
        """The stages of each block of the MPC's tension corrections: ``input_blocks`` cut at
        the horizon, the stages after them one more block."""
        if not self.input_blocks:
            return np.ones(self.horizon, int)
        ends = np.minimum(np.cumsum(self.input_blocks), self.horizon)
        ends = np.unique(np.append(ends, self.horizon))
        return np.diff(ends, prepend=0)

    def plan_delay(self) -> float | None:
        """``plan_latency`` parsed: None (``compute``) or the seconds after the detection."""
        parsed = keyword_or_seconds(self.plan_latency, ("compute",), "recovery.plan_latency")
        return None if parsed == "compute" else float(parsed)

    @property
    def tilt_max(self) -> float:
        """rad: the MPC's tilt bound."""
        return math.radians(RECOVERY.tilt_deg - self.tilt_margin_deg)

    @property
    def path_tilt_max(self) -> float:
        """rad: the path's tilt bound."""
        return math.radians(RECOVERY.tilt_deg - self.path_tilt_margin_deg)

    def state_weights(self) -> np.ndarray:
        """The diagonal of Q on x = [position, roll, pitch, yaw, velocity, Euler rates]."""
        return np.array(
            [self.position_weight] * 3
            + [self.tilt_weight] * 2
            + [self.yaw_weight]
            + [self.velocity_weight] * 3
            + [self.rate_weight] * 3
        )
