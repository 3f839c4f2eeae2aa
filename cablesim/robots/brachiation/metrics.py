"""Metrics of a brachiation run, a pure function of its trace arrays."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from cablesim.robots.brachiation.settings import CATCH_RULE_KEYS
from cablesim.sinks.trace import events_from_trace


def catch_rule(trace: Mapping[str, np.ndarray]) -> dict:
    rule = {}
    for key in CATCH_RULE_KEYS:
        value = float(trace[f"const_{key}"])
        rule[key] = None if np.isnan(value) else value
    return rule


def grasp_events(events: list[dict]) -> list[dict]:
    """The grasps among a run's events (``events_from_trace``), less the first hand's at t = 0."""
    return [e for e in events if e["kind"] == "grasp" and e["t"] > 0]


def spacings(events: list[dict]) -> np.ndarray:
    """Each switch's grasp spacing: the caught hand's x less the released hand's (m)."""
    released = {e["t"]: e["x"] for e in events if e["kind"] == "release"}
    return np.array([e["x"] - released[e["t"]] for e in grasp_events(events) if e["t"] in released])


def obstacle_metrics(trace: Mapping[str, np.ndarray], events: list[dict]) -> dict:
    """Passing the line's obstacles: an obstacle is passed once the rearmost hand is beyond its
    far end; contacts are physics steps with any robot-obstacle contact."""
    obstacles = trace["const_obstacles"].reshape(-1, 4)
    rear = np.max(np.minimum(trace["hand_1"][:, 0], trace["hand_2"][:, 0]))
    clearance = trace["obstacle_clearance"][:, 0]
    return {
        "obstacles": int(obstacles.shape[0]),
        "obstacles_passed": int(np.sum(obstacles[:, 1] < rear)),
        "obstacle_contacts": int(trace["obstacle_contact_steps"][-1, 0]),
        "grasps_refused_on_obstacle": sum(e["kind"] == "refused" for e in events),
        "catches_declined": sum(e["kind"] == "declined" for e in events),
        "obstacle_clearance_min_m": float(np.nanmin(clearance)) if np.any(np.isfinite(clearance)) else None,
    }


def flexible_line_metrics(trace: Mapping[str, np.ndarray], grasps: list[dict]) -> dict:
    """A flexible line: its deflection under the fixed hand against its rest shape, the hand's
    distance from the line's axis where it is at each catch, and the line's energy."""
    catch = [abs(e["z"] - e["line_z"]) for e in grasps]
    return {
        "line_deflection_max_m": float(np.max(trace["line_deflection"])),
        "catch_line_distance_max_m": float(max(catch)) if catch else None,
        "line_energy_max_J": float(np.max(trace["line_energy"])),
        "line_tension_N": float(trace["const_line_tension"]),
    }


def brachiation_metrics(trace: Mapping[str, np.ndarray]) -> dict:
    t = trace["t"]
    if t.size == 0:
        return {}
    events = events_from_trace(trace)
    grasps = grasp_events(events)
    limit = float(trace["const_theta_max"])
    line: float | np.ndarray = float(trace["const_line_height"])
    physical_excess = np.max(np.abs(trace["joint_q"][:, 1])) - limit
    paper_excess = np.max(np.abs(trace["theta"])) - limit
    hands = np.stack([trace["hand_1"][:, 1], trace["hand_2"][:, 1]], axis=1)
    if "line_at_hands" in trace:  # a flexible line: where it is under each hand
        line = trace["line_at_hands"]
    dt = np.diff(t, append=t[-1] + (t[1] - t[0] if t.size > 1 else 0.0))
    torque = trace["ctrl"][:, 0]
    shoulder_rate = trace["theta_dot"][:, 1]
    start_x = trace["hand_1"][0, 0]
    all_x = np.concatenate([trace["hand_1"][:, 0], trace["hand_2"][:, 0]])
    swing_times = np.diff([0.0] + [e["t"] for e in grasps])
    gaps = spacings(events)
    last = grasps[-1] if grasps else None
    out = {
        "grasps": len(grasps),
        "time_to_first_grasp_s": grasps[0]["t"] if grasps else None,
        "forward_distance_m": float(max(e["x"] for e in grasps) - start_x) if grasps else 0.0,
        "hand_travel_max_m": float(all_x.max() - start_x),
        "mean_swing_time_s": float(np.mean(swing_times)) if grasps else None,
        "spacing_min_m": float(gaps.min()) if gaps.size else None,
        "spacing_max_m": float(gaps.max()) if gaps.size else None,
        "forward_speed_mps": float((last["x"] - start_x) / last["t"]) if last else 0.0,
        "torque_max_abs_Nm": float(np.max(np.abs(torque))),
        "torque_limit_Nm": float(trace["const_torque_limit"]),
        "torque_requested_max_abs_Nm": float(np.max(np.abs(trace["command"][:, 0]))),
        "joint_limit_excess_max_rad": float(max(physical_excess, 0.0)),
        "paper_theta_limit_excess_max_rad": float(max(paper_excess, 0.0)),
        "hand_above_line_max_m": float(np.max(hands - line)),
        "energy_J": float(np.sum(np.abs(torque * shoulder_rate) * dt)),
        "catch_rule": catch_rule(trace),
        "events": events,
    }
    if "const_obstacles" in trace and trace["const_obstacles"].size:
        out.update(obstacle_metrics(trace, events))
    if "line_z" in trace:
        out.update(flexible_line_metrics(trace, grasps))
    if "extra_over_period" in trace:  # a real-time controller (swing-rti): its deadline misses
        out["ticks_over_period"] = int(np.sum(trace["extra_over_period"]))
    if "extra_plan_cache_hit" in trace:  # its offline plans came from the cache
        out["plan_cache_hit"] = bool(trace["extra_plan_cache_hit"][0])
    if "extra_replans" in trace:
        out["replans"] = int(trace["extra_replans"][-1])
    if "extra_stranded_at_x" in trace:  # a controller that can be stranded short of the line's end
        stranded = trace["extra_stranded_at_x"][np.isfinite(trace["extra_stranded_at_x"])]
        out["stranded_at_m"] = float(stranded[0]) if stranded.size else None
    return out
