"""The claims of paper 001's section V, measured on a brachiation trace (pure functions of the
trace arrays and the robot's chains).

1. Sim 1: the grasp happens when the free hand reaches y = 0; at the switch the rates of joints
   1 and 2 are zero (both hands on the line) and joint 3 keeps its rate (Fig. 5).
2. Sim 1: the switches occur at minima of the objective (Fig. 7).
3. Sim 2: the robot swings to gain energy before it reaches the line (Fig. 8).
4. Sim 2: the objective has a minimum where the free hand crosses the line behind the fixed
   hand, and no switch happens there (Fig. 9).

The trace holds one row per control tick; line crossings between two ticks are interpolated.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from cablesim.robots.brachiation.dynamics import LinkChain, energy
from cablesim.robots.brachiation.metrics import grasp_events
from cablesim.sinks.trace import events_from_trace

COST_WINDOW_S = 1.0  # claim 2: the objective's local minimum over the surrounding second
COST_TOLERANCE = 0.05  # claim 2: the cost at a switch within 5 % of that minimum
MIN_SWING_TRAVEL_M = 0.3  # claim 3: a reversal counts after this much travel
RATE_TOLERANCE = 1e-6  # claim 1: rad/s, "zero"
KEEP_TOLERANCE = 0.1  # claim 1: joint 3 "keeps" its rate within 10 %


def relative_free_hand(trace: Mapping[str, np.ndarray]) -> np.ndarray:
    """The free hand relative to the fixed hand, (x along the line, y up), per tick."""
    one = trace["fixed_hand"][:, 0] == 1
    free = np.where(one[:, None], trace["hand_2"], trace["hand_1"])
    fixed = np.where(one[:, None], trace["hand_1"], trace["hand_2"])
    return free - fixed


def local_cost_minimum(trace: Mapping[str, np.ndarray], t_centre: float) -> float:
    """The least finite NMPC cost over the ticks within half ``COST_WINDOW_S`` of ``t_centre``
    that belong to the phase running at ``t_centre`` (a switch changes the target)."""
    t, cost, grasps = trace["t"], trace["cost"].astype(float), trace["grasps"][:, 0]
    k = int(np.clip(np.searchsorted(t, t_centre, side="right") - 1, 0, t.size - 1))
    near = (np.abs(t - t_centre) <= COST_WINDOW_S / 2) & (grasps == grasps[k]) & np.isfinite(cost)
    return float(cost[near].min()) if near.any() else float("nan")


def switches(trace: Mapping[str, np.ndarray]) -> list[dict]:
    """Claims 1 and 2 at each switch: the hand's gap to the line, the rates at the impact in
    the paper's coordinates (old chain before, new chain after), and the NMPC cost of the last
    tick before the switch against its local minimum."""
    t, cost = trace["t"], trace["cost"].astype(float)
    line = float(trace["const_line_height"])
    out = []
    for e in grasp_events(events_from_trace(trace)):
        k = max(int(np.searchsorted(t, e["t"], side="right")) - 1, 0)  # the tick that commanded it
        at_switch = float(cost[k])
        minimum = local_cost_minimum(trace, float(t[k]))
        out.append(
            {
                "t": e["t"],
                "gap_m": abs(e["z"] - line),
                "rates_before": [e[f"rate{i}_before"] for i in (1, 2, 3)],
                "rates_after": [e[f"rate{i}_after"] for i in (1, 2, 3)],
                "cost": at_switch,
                "cost_local_min": minimum,
                "cost_excess": at_switch / minimum - 1.0 if minimum > 0 else float("nan"),
            }
        )
    return out


def swings_before_first_grasp(trace: Mapping[str, np.ndarray], chain: LinkChain) -> list[dict]:
    """Claim 3: the reversals of the free hand's horizontal direction before the first grasp,
    each after at least ``MIN_SWING_TRAVEL_M`` of travel, with the robot's energy (kinetic plus
    potential, zero at the line, hand 1's chain) at the tick of the reversal."""
    grasps = grasp_events(events_from_trace(trace))
    t = trace["t"]
    end = np.searchsorted(t, grasps[0]["t"]) if grasps else t.size
    x = relative_free_hand(trace)[:end, 0]
    out: list = []
    direction = 0
    if x.size == 0:
        return out
    top = bottom = 0  # indices of the running extremes since the last reversal
    for k in range(1, x.size):
        top = k if x[k] > x[top] else top
        bottom = k if x[k] < x[bottom] else bottom
        turned_back = direction >= 0 and x[top] - x[k] >= MIN_SWING_TRAVEL_M
        turned_forward = direction <= 0 and x[k] - x[bottom] >= MIN_SWING_TRAVEL_M
        if turned_back or turned_forward:
            at = top if turned_back else bottom
            if direction != 0:
                theta, rate = trace["theta"][at], trace["theta_dot"][at]
                out.append({"t": float(t[at]), "x": float(x[at]), "energy_J": energy(chain, theta, rate)})
            direction = -1 if turned_back else 1
            top = bottom = k
    return out


def line_crossings_behind(trace: Mapping[str, np.ndarray]) -> list[dict]:
    """Claim 4: where the free hand rises through the line behind the fixed hand (interpolated
    between ticks), the NMPC cost there against its local minimum, and whether a switch
    happened within a second of it."""
    t, rel, grasps = trace["t"], relative_free_hand(trace), grasp_events(events_from_trace(trace))
    cost = trace["cost"].astype(float)
    same_phase = trace["grasps"][1:, 0] == trace["grasps"][:-1, 0]
    out = []
    for k in np.flatnonzero((rel[:-1, 1] < 0) & (rel[1:, 1] >= 0) & same_phase):
        s = -rel[k, 1] / (rel[k + 1, 1] - rel[k, 1])
        x = rel[k, 0] + s * (rel[k + 1, 0] - rel[k, 0])
        if x >= 0:
            continue
        tc = float(t[k] + s * (t[k + 1] - t[k]))
        nearest = k if s < 0.5 else k + 1
        minimum = local_cost_minimum(trace, float(t[nearest]))
        out.append(
            {
                "t": tc,
                "x": float(x),
                "cost": float(cost[nearest]),
                "cost_local_min": minimum,
                "cost_excess": float(cost[nearest]) / minimum - 1.0 if minimum > 0 else float("nan"),
                "switch_within_1s": any(abs(g["t"] - tc) <= 1.0 for g in grasps),
            }
        )
    return out


def rising(values: list[float]) -> bool:
    """At least two values, each above the one before."""
    return len(values) >= 2 and all(b > a for a, b in zip(values, values[1:], strict=False))


def claims(trace: Mapping[str, np.ndarray], chain: LinkChain) -> dict:
    """The four claims' figures and verdicts (``holds``) on one trace; ``chain``: hand 1's."""
    tolerance = float(trace["const_catch_line_tolerance"])
    sw = switches(trace)
    gap_max = max((s["gap_m"] for s in sw), default=float("nan"))
    rate12_max = max((max(abs(r) for r in s["rates_after"][:2]) for s in sw), default=float("nan"))
    keep = [
        abs(s["rates_after"][2] - s["rates_before"][2]) / max(abs(s["rates_before"][2]), 1e-9) for s in sw
    ]
    excess = [s["cost_excess"] for s in sw]
    swings = swings_before_first_grasp(trace, chain)
    energies = [s["energy_J"] for s in swings]
    crossings = line_crossings_behind(trace)
    at_minimum = [c for c in crossings if c["cost_excess"] <= COST_TOLERANCE and not c["switch_within_1s"]]
    return {
        "switches": len(sw),
        "1_gap_max_m": gap_max,
        "1_grasp_on_line": bool(sw) and gap_max <= tolerance,
        "1_rates_12_after_max": rate12_max,
        "1_rates_12_zero": bool(sw) and rate12_max <= RATE_TOLERANCE,
        "1_rate_3_change_median": float(np.median(keep)) if keep else float("nan"),
        "1_rate_3_kept": bool(keep) and max(keep) <= KEEP_TOLERANCE,
        "2_cost_excess_max": max(excess, default=float("nan")),
        "2_cost_excess_median": float(np.median(excess)) if excess else float("nan"),
        "2_switch_at_minimum_fraction": float(np.mean([x <= COST_TOLERANCE for x in excess]))
        if excess
        else 0.0,
        "2_holds": bool(excess) and max(excess) <= COST_TOLERANCE,
        "3_reversals": len(swings),
        "3_energies_J": energies,
        "3_holds": rising(energies),  # >= 2 reversals, each at more energy
        "4_crossings_behind": crossings,
        "4_holds": bool(at_minimum),
    }
