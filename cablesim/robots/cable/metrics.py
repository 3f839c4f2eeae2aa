"""The cable robot's metrics, a pure function of its trace, its run-health criteria read from
the metrics, and its trace's columns (``TRACE_SCHEMA``)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from cablesim.robots.cable.failure_metrics import failure_metrics, rms

SETTLED_ERROR_DEGRADED_M = 0.01  # run health: settled position error over this is "degraded"
SETTLED_ERROR_FAILED_M = 1.0  # and over this "failed"
SUMMARY_KEYS = (
    "position_rms_m", "position_rms_settled_m", "position_max_settled_m", "orientation_rms_rad",
    "tension_requested_min_N", "tension_requested_max_N", "tension_violation_ticks",
    "tension_applied_min_N", "tension_applied_max_N",
)  # fmt: skip
SWEEP_METRICS = (  # what a sweep's summary figures show
    "position_rms_settled_m",
    "position_max_settled_m",
    "orientation_rms_rad",
    "tension_violation_ticks",
    "controller_time_median_ms",
)
WALL_CLOCK_METRICS = ("fk_time_median_ms", "fk_time_p99_ms")

TRACE_SCHEMA = {
    "pose": "true platform pose [x, y, z, roll, pitch, yaw] (m, rad), Z-Y-X Euler angles",
    "pose_ref": "reference pose at the tick (m, rad)",
    "position_error": "|position - reference position| (m)",
    "orientation_error": "angle of the rotation from the reference orientation (rad)",
    "tension": "cable tensions from the tendon force sensors (N)",
    "lengths": "cable lengths as measured: the tendon length sensors with the plant's faults (m); "
    "recorded with task.sensing=lengths or any plant length fault",
    "pose_estimate": "with task.sensing=lengths: the filter's pose, what the controller sees (m, rad)",
    "fk_pose": "with task.sensing=lengths: the forward kinematics' pose of the measured lengths",
    "fk_error": "fk_pose minus the true pose (m, rad)",
    "estimate_error": "pose_estimate minus the true pose (m, rad)",
    "fk_iterations": "Newton iterations of the tick's forward kinematics (0: the network alone)",
    "fk_ok": "the forward kinematics found a pose that fits the lengths (else the filter predicted)",
    "fk_time_s": "wall time of the tick's forward kinematics (s)",
    "fk_error_norm": "position part of fk_error, its length (m)",
    "estimate_error_norm": "position part of estimate_error, its length (m)",
    "stretch": "with plant.cable_model=elastic: each cable's stretch L - L0 (m)",
    "stretch_pose_error": "with elastic cables: the position error an FK that took the paid-out lengths for "
    "the geometric ones would make, first order (m)",
    "winch_torque": "with plant.winch=motor: each drum's motor torque (N m; positive winds in)",
    "drum_speed": "with plant.winch=motor: each drum's speed (rad/s; positive winds in)",
    "paid_out": "with plant.winch=motor: each cable's unstretched length L0 from its encoder (m)",
    "tension_request": "with plant.winch=motor: the tension each winch was asked for (N); 'tension' is "
    "what its load cell measured",
    "failed_cables": "with plant.cable_failure: the cables the robot has detected slack (1 each)",
    "const_umax": "upper tension bound of each cable (N), the motors' ctrlrange",
    "const_umin": "lower tension bound of each cable (N), the motors' ctrlrange",
    "const_anchor_box": "the anchors' box, rows min and max of x, y, z (m): z from the floor (0) up",
    "const_settle_time": "settled metrics count from this time on (s)",
}


def tension_floor(trace: Mapping[str, np.ndarray]) -> np.ndarray:
    """Each cable's lower tension bound (a trace written before robots had one: 0)."""
    return np.asarray(trace["const_umin"]) if "const_umin" in trace else np.zeros_like(trace["const_umax"])


def snapped(trace: Mapping[str, np.ndarray]) -> np.ndarray:
    """(ticks, cables): True for a cable from the tick of its failure on (``plant.cable_failure``):
    a snapped cable has no bounds left to respect, and a controller asks it for nothing."""
    out = np.zeros(trace["command"].shape, dtype=bool)
    kinds = trace.get("event_kind")
    if kinds is None:
        return out
    for k in np.flatnonzero(kinds == "cable_failure"):
        cable = int(trace["event_cable"][k]) - 1
        out[trace["t"] >= float(trace["event_t"][k]) - 1e-9, cable] = True
    return out


def metrics(trace: Mapping[str, np.ndarray]) -> dict:
    """Tracking, tension and, where they apply, sensing and failure metrics of a trace."""
    t = trace["t"]
    if t.size == 0:
        return {}
    pos_err = trace["position_error"]
    settled = t >= float(trace["const_settle_time"])
    cmd = trace["command"]
    umax, umin = trace["const_umax"], tension_floor(trace)
    outside = (cmd < umin - 1e-6) | (cmd > umax + 1e-6)
    violations = np.any(outside & ~snapped(trace), axis=1)
    return {
        "position_rms_m": rms(pos_err),
        "position_rms_settled_m": rms(pos_err[settled]) if settled.any() else None,
        "position_max_settled_m": float(pos_err[settled].max()) if settled.any() else None,
        "orientation_rms_rad": rms(trace["orientation_error"]),
        "tension_requested_min_N": float(cmd.min()),
        "tension_requested_max_N": float(cmd.max()),
        "tension_violation_ticks": int(violations.sum()),
        "tension_applied_min_N": float(trace["ctrl"].min()),
        "tension_applied_max_N": float(trace["ctrl"].max()),
        "umax_N": float(umax.max()),
        "cable_failures": int(np.count_nonzero(trace["event_kind"] == "cable_failure"))
        if "event_kind" in trace
        else 0,
        **sensing_metrics(trace),
        **elastic_metrics(trace, settled),
        **failure_metrics(trace),
    }


def health(metrics: dict) -> list[tuple[str, str]]:
    """Tension requests outside the bounds (clamped by the plant); a settled position error
    over 1 cm (degraded) or 1 m (failed); a cable failure (degraded, and the error after
    it counts as degraded only: five cables cannot hold six degrees of freedom)."""
    out = []
    if metrics.get("tension_violation_ticks"):
        ticks = metrics["tension_violation_ticks"]
        out.append(("degraded", f"{ticks} ticks requested tensions outside their bounds (clamped)"))
    if metrics.get("cable_failures"):
        out.append(("degraded", f"{metrics['cable_failures']} cable(s) failed during the run"))
    if metrics.get("fk_failures"):
        out.append(("degraded", f"{metrics['fk_failures']} ticks found no pose that fits the lengths"))
    worst = metrics.get("position_max_settled_m")
    if worst is not None and worst > SETTLED_ERROR_DEGRADED_M and metrics.get("cable_failures"):
        out.append(("degraded", f"settled position error up to {worst:.3g} m after the cable failure"))
    elif worst is not None and worst > SETTLED_ERROR_FAILED_M:
        out.append(("failed", f"settled position error up to {worst:.3g} m"))
    elif worst is not None and worst > SETTLED_ERROR_DEGRADED_M:
        out.append(("degraded", f"settled position error up to {worst * 1e3:.3g} mm"))
    return out


def elastic_metrics(trace: Mapping[str, np.ndarray], settled: np.ndarray) -> dict:
    """With elastic cables: the stretch, the pose error ignoring it would make, the ticks on
    which a cable asked to pull above its lower bound is slack (one at its bound may be: the
    seed's is 0 N); with motor winches the settled tension tracking error (measured minus
    requested)."""
    if "stretch" not in trace:
        return {}
    m = trace["stretch"].shape[1]
    request = trace["tension_request"] if "tension_request" in trace else trace["ctrl"][:, :m]
    pulling = request > tension_floor(trace) + 1e-6
    out = {
        "stretch_max_m": float(np.max(trace["stretch"])),
        "stretch_pose_error_max_m": float(np.max(trace["stretch_pose_error"])),
        "stretch_pose_error_median_m": float(np.median(trace["stretch_pose_error"])),
        "slack_ticks": int(np.count_nonzero(np.any((trace["stretch"] <= 0.0) & pulling, axis=1))),
    }
    if "tension_request" in trace and settled.any():
        error = trace["tension"][settled] - trace["tension_request"][settled]
        out["tension_tracking_rms_settled_N"] = rms(error.ravel())
        out["tension_tracking_max_settled_N"] = float(np.max(np.abs(error)))
    return out


def sensing_metrics(trace: Mapping[str, np.ndarray]) -> dict:
    """FK and filter error (estimate minus truth), RMS and max, with task.sensing=lengths."""
    if "fk_error" not in trace:
        return {}
    out = {}
    for name, key in (("fk", "fk_error"), ("estimate", "estimate_error")):
        err = trace[key]
        position = np.linalg.norm(err[:, :3], axis=1)
        angle = np.linalg.norm(err[:, 3:], axis=1)
        out[f"{name}_position_rms_m"] = rms(position)
        out[f"{name}_position_max_m"] = float(position.max())
        out[f"{name}_orientation_rms_rad"] = rms(angle)
        out[f"{name}_orientation_max_rad"] = float(angle.max())
    fk_time = trace["fk_time_s"]
    out["fk_failures"] = int(np.count_nonzero(~trace["fk_ok"].astype(bool)))
    out["fk_iterations_mean"] = float(trace["fk_iterations"].mean())
    out["fk_iterations_max"] = int(trace["fk_iterations"].max())
    out["fk_time_median_ms"] = float(np.median(fk_time) * 1e3)
    out["fk_time_p99_ms"] = float(np.percentile(fk_time, 99) * 1e3)
    return out
