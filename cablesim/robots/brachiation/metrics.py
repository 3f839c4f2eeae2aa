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


def brachiation_metrics(trace: Mapping[str, np.ndarray]) -> dict:
    t = trace["t"]
    if t.size == 0:
        return {}
    events = events_from_trace(trace)
    grasps = grasp_events(events)
    limit = float(trace["const_theta_max"])
    line = float(trace["const_line_height"])
    physical_excess = np.max(np.abs(trace["joint_q"][:, 1])) - limit
    paper_excess = np.max(np.abs(trace["theta"])) - limit
    hands = np.stack([trace["hand_1"][:, 1], trace["hand_2"][:, 1]], axis=1)
    dt = np.diff(t, append=t[-1] + (t[1] - t[0] if t.size > 1 else 0.0))
    torque = trace["ctrl"][:, 0]
    shoulder_rate = trace["theta_dot"][:, 1]
    start_x = trace["hand_1"][0, 0]
    all_x = np.concatenate([trace["hand_1"][:, 0], trace["hand_2"][:, 0]])
    swing_times = np.diff([0.0] + [e["t"] for e in grasps])
    out = {
        "grasps": len(grasps),
        "time_to_first_grasp_s": grasps[0]["t"] if grasps else None,
        "forward_distance_m": float(max(e["x"] for e in grasps) - start_x) if grasps else 0.0,
        "hand_travel_max_m": float(all_x.max() - start_x),
        "mean_swing_time_s": float(np.mean(swing_times)) if grasps else None,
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
    if "extra_over_period" in trace:  # a real-time controller (swing-rti): its deadline misses
        out["ticks_over_period"] = int(np.sum(trace["extra_over_period"]))
    if "extra_plan_cache_hit" in trace:  # its offline plans came from the cache
        out["plan_cache_hit"] = bool(trace["extra_plan_cache_hit"][0])
    if "extra_replans" in trace:
        out["replans"] = int(trace["extra_replans"][-1])
    return out
