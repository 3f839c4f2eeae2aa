"""The metrics of a run with a snapped cable (``plant.cable_failure``), a pure function of its
trace, judged by the one definition of a recovery (:mod:`cablesim.robots.cable.recovery_criteria`)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from cablesim.robots.cable.recovery_criteria import RECOVERY

REACQUIRED_M = 0.01  # the reference is re-acquired after a failure once the platform is this close


def anchor_box(anchors: np.ndarray) -> np.ndarray:
    """Rows min and max of x, y, z: the anchors' bounding box, reaching down to the floor
    (z = 0) since the platform hangs below the anchors."""
    low, high = anchors.min(axis=0), anchors.max(axis=0)
    low[2] = min(low[2], 0.0)
    return np.array([low, high])


def tilt_deg(pose: np.ndarray) -> np.ndarray:
    """The angle between the platform's z axis and the vertical: cos = cos(roll) cos(pitch)."""
    return np.degrees(np.arccos(np.clip(np.cos(pose[:, 3]) * np.cos(pose[:, 4]), -1.0, 1.0)))


def failure_metrics(trace: Mapping[str, np.ndarray]) -> dict:
    """After ``plant.cable_failure``: the detection delay; the largest excursion from the
    position at the failure until at rest (to the end if never); the largest tilt; the time to
    rest (:data:`RECOVERY`'s still, held its ``rest_hold_s``); the intact cables' requests outside
    [0, umax]; whether the platform is lost (tilted beyond ``RECOVERY.lost_tilt_deg``, out of the
    anchors' box, or a non-finite state); the position RMS from rest to the end; and, when the controller
    reports the ticks it tracks the reference itself (``extra_recovery_on_reference``), the time
    until the platform is first within 1 cm of it there (``post_failure_reacquired_s``) and the
    position RMS of those ticks from then on (``post_failure_tracking_rms_m``). Empty without a
    failure."""
    kinds = trace.get("event_kind")
    if kinds is None or not np.any(kinds == "cable_failure"):
        return {}
    k = int(np.flatnonzero(kinds == "cable_failure")[0])
    t_fail, cable = float(trace["event_t"][k]), int(trace["event_cable"][k]) - 1
    t, pose = trace["t"], trace["pose"]
    after = t >= t_fail - 1e-9
    out: dict = {"failure_time_s": t_fail, "failure_cable": cable + 1}
    detected = (
        np.flatnonzero(after & (trace["failed_cables"][:, cable] > 0))
        if "failed_cables" in trace
        else np.zeros(0, int)
    )
    out["failure_detection_delay_s"] = float(t[detected[0]] - t_fail) if len(detected) else None
    if not after.any():
        return out
    p, start = pose[after], pose[after][0, :3]
    tilt = tilt_deg(p)
    box = np.asarray(trace["const_anchor_box"]).reshape(2, 3)
    finite = bool(np.isfinite(p).all())
    out["failure_tilt_max_deg"] = float(np.max(tilt))
    intact = np.delete(trace["command"][after], cable, axis=1)
    umax = np.delete(np.asarray(trace["const_umax"]), cable)
    umin = np.delete(
        np.asarray(trace["const_umin"]) if "const_umin" in trace else np.zeros(len(umax) + 1), cable
    )
    out["failure_intact_tension_violation_ticks"] = int(
        np.any((intact < umin - 1e-6) | (intact > umax + 1e-6), axis=1).sum()
    )
    outside = np.any((p[:, :3] < box[0]) | (p[:, :3] > box[1]))
    out["failure_lost"] = bool(not finite or np.max(tilt) > RECOVERY.lost_tilt_deg or outside)
    qvel = trace["qvel"][after]
    still = RECOVERY.still(qvel[:, :3], qvel[:, 3:6])
    ta = t[after]
    rest = None
    for i in np.flatnonzero(still):
        later = ta >= ta[i] + RECOVERY.rest_hold_s - 1e-9
        if later.any() and still[i : int(np.argmax(later)) + 1].all():
            rest = i
            break
    out["failure_time_to_rest_s"] = float(ta[rest] - t_fail) if rest is not None else None
    until = slice(None) if rest is None else slice(0, rest + 1)  # the failure's excursion: until rest
    out["failure_excursion_max_m"] = float(np.max(np.linalg.norm(p[until, :3] - start, axis=1)))
    errors = trace["position_error"][after][rest:] if rest is not None else None
    out["post_failure_position_rms_m"] = rms(errors) if errors is not None and errors.size else None
    if "extra_recovery_on_reference" in trace:  # tracking the reference itself again, from within 1 cm
        on = after & (np.nan_to_num(trace["extra_recovery_on_reference"]) > 0)
        near = np.flatnonzero(on & (trace["position_error"] <= REACQUIRED_M))
        out["post_failure_reacquired_s"] = float(t[near[0]] - t_fail) if near.size else None
        later = on & (t >= t[near[0]]) if near.size else None
        out["post_failure_tracking_rms_m"] = rms(trace["position_error"][later]) if near.size else None
    return out


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))
