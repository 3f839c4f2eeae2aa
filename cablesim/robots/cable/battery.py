"""The cable robot's robustness battery (``cablesim robustness``, cablesim/sweeps/robustness.py):
its levels, its snapped-cable cases and its success criterion, the recovery's read from the one
recovery criterion."""

from __future__ import annotations

import numpy as np

from cablesim.protocol import RobustnessLevels
from cablesim.robots.cable.recovery_criteria import RECOVERY

SEED_CABLES = 6  # the battery runs on the seed robot (cable-seed)
REFERENCES = (("paper", ()), ("circle", ("task.reference=circle", "task.initial_pose=0,0,1.2,0,0,0")))


SNAPPED_CABLE_CASES = {  # every cable, early and late, on the paper's reference and the shipped circle
    f"snapped cable: cable {i} at {t:g} s, {name}": (f"plant.cable_failure={i}@{t:g}", *sets)
    for name, sets in REFERENCES
    for t in (1.0, 1.5)  # the battery runs 5 s: 3.5 s or more left to come to rest
    for i in range(1, SEED_CABLES + 1)
}


def snapped_cable_curve(k: int, t: float) -> list[tuple[str, tuple[str, ...]]]:
    """Level k of the snapped-cable curve: cable k mod 6 + 1 snaps at ``t``, on the paper's
    reference for even k // 6 and on the circle otherwise (every cable on both over 12 levels)."""
    name, sets = REFERENCES[(k // SEED_CABLES) % 2]
    cable = k % SEED_CABLES + 1
    return [(f"cable {cable} at {t:.3g} s, {name}", (f"plant.cable_failure={cable}@{t:.6g}", *sets))]


LEVELS = RobustnessLevels(
    controllers=("iol-lmpc", "iol-pd", "ctc-tdqp"),
    duration=5.0,
    model_parameters={"plant.mass": 10.0, "plant.inertia": (0.42, 0.42, 0.83)},
    sensor_noise=(1e-4, 3e-4, 1e-3),
    push_force=(10.0, 30.0, 60.0),
    push_duration=0.1,
    push_interval=1.0,
    actuator_noise=("plant.tension_noise", (0.5, 1.0, 2.0)),  # N, against tensions of 20-60 N
    actuator_response=("plant.tension_response", (0.1, 0.5, 1.5, 2.0)),
    extra=SNAPPED_CABLE_CASES,
    curves={"snapped cable": (1.0, 2.0, snapped_cable_curve, "failure time, s")},
)


CRITERION = (
    "settled position RMS <= 5 mm and no tension request outside [0, umax]; for a snapped cable, "
    f"the recovery: not lost, excursion <= {RECOVERY.excursion_m:g} m and tilt <= {RECOVERY.tilt_deg:g} "
    f"deg after the failure, at rest within {RECOVERY.rest_s:g} s of it, no intact cable's request "
    "outside [0, umax]."
)


def robustness_success(row: dict) -> bool:
    if row.get("category") == "snapped cable":
        rest = row.get("failure_time_to_rest_s")
        return (
            row.get("failure_lost") is False
            and (row.get("failure_excursion_max_m") or np.inf) <= RECOVERY.excursion_m
            and (row.get("failure_tilt_max_deg") or np.inf) <= RECOVERY.tilt_deg
            and rest is not None
            and rest <= RECOVERY.rest_s
            and row.get("failure_intact_tension_violation_ticks") == 0
        )
    settled = row.get("position_rms_settled_m")
    return settled is not None and settled <= 5e-3 and row.get("tension_violation_ticks") == 0


robustness_success.__doc__ = CRITERION  # the battery's table prints it
