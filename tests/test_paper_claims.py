"""Paper 001's section V claims: the measurements on traces with known answers, the impact in
the paper's coordinates against MuJoCo's own velocities, and the claims table of the docs
against fresh runs of the two paper scenarios (slow)."""

import re
from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy.optimize import brentq

import cablesim
from cablesim.robots.brachiation import BrachiationRobot, BrachiationTask
from cablesim.robots.brachiation.dynamics import chain_from_model, energy, free_hand_position
from cablesim.robots.brachiation.paper_claims import (
    claims,
    line_crossings_behind,
    local_cost_minimum,
    swings_before_first_grasp,
)

TABLE = Path(__file__).resolve().parents[1] / "docs" / "benchmarks" / "paper_claims.md"
PAPER = BrachiationTask(robot_model="paper")


def paper_chain():
    model = mujoco.MjModel.from_xml_path(str(BrachiationRobot.model_path(PAPER)))
    return chain_from_model(model, 1)


def synthetic_trace(t, free_rel, cost, theta=None, events=()):
    """A trace of hand 1 fixed at (0, 2) and hand 2 at ``free_rel`` from it."""
    n = t.size
    trace = {
        "t": t,
        "fixed_hand": np.ones((n, 1)),
        "grasps": np.zeros((n, 1)),
        "hand_1": np.tile([0.0, 2.0], (n, 1)),
        "hand_2": free_rel + [0.0, 2.0],
        "cost": cost,
        "theta": np.zeros((n, 3)) if theta is None else theta,
        "theta_dot": np.zeros((n, 3)),
        "const_line_height": np.array(2.0),
        "const_catch_line_tolerance": np.array(0.02),
    }
    if events:
        for key in events[0]:
            trace[f"event_{key}"] = np.array([e[key] for e in events])
    return trace


def test_reversals_and_their_energy_on_a_pumped_pendulum():
    """The chain hanging with the arms stretched (theta2 = 0, body straight down) swinging as
    theta1 = -pi/2 + a(t) sin(w t), a = a0 + c t: the free hand reverses at every extreme of
    theta1 (the roots of c sin(w t) + a(t) w cos(w t) near w t = pi/2 + k pi) that 0.3 m of
    travel follows, and the energy there is the potential of that pose."""
    chain = paper_chain()
    t = np.arange(0, 12.0, 0.01)
    w, a0, c = 2.0, 0.4, 0.05
    amp = a0 + c * t  # the amplitude grows: the robot pumps
    theta1 = -np.pi / 2 + amp * np.sin(w * t)
    theta = np.column_stack([theta1, np.zeros_like(t), -theta1 - np.pi / 2])  # body hanging
    rel = np.array([free_hand_position(chain, th) for th in theta])
    trace = synthetic_trace(t, rel, np.ones_like(t), theta)
    swings = swings_before_first_grasp(trace, chain)

    def slope(x):
        return c * np.sin(w * x) + (a0 + c * x) * w * np.cos(w * x)

    guesses = (np.pi / 2 + np.pi * np.arange(8)) / w
    extremes = [brentq(slope, g - 0.3, g + 0.3) for g in guesses if g < t[-1] - 0.5]
    assert len(swings) == len(extremes) == 7
    for s, te in zip(swings, extremes, strict=True):
        assert abs(s["t"] - te) <= 0.011
        k = int(round(s["t"] / 0.01))
        assert s["energy_J"] == pytest.approx(energy(chain, theta[k], np.zeros(3)))
    assert all(b["energy_J"] > a["energy_J"] for a, b in zip(swings, swings[1:], strict=False))


def test_line_crossing_is_interpolated_between_ticks():
    """Hand moving along a straight line through y = 0 at x = -0.5 at t = 1.25 s; the cost has
    its minimum there; no grasp."""
    t = np.arange(0.0, 3.0, 0.1)
    rel = np.column_stack([-0.5 + 0.2 * (t - 1.25), 0.4 * (t - 1.25)])
    cost = 100 + (t - 1.3) ** 2  # least at the tick nearest the crossing
    crossings = line_crossings_behind(synthetic_trace(t, rel, cost))
    assert len(crossings) == 1
    c = crossings[0]
    assert c["t"] == pytest.approx(1.25) and c["x"] == pytest.approx(-0.5)
    assert c["cost_excess"] == pytest.approx(0.0) and not c["switch_within_1s"]
    ahead = line_crossings_behind(synthetic_trace(t, rel + [1.0, 0.0], cost))
    assert ahead == []  # a crossing ahead of the fixed hand is not claim 4's


def test_local_cost_minimum_keeps_to_the_phase():
    t = np.arange(0.0, 2.0, 0.1)
    trace = synthetic_trace(t, np.zeros((t.size, 2)), 10.0 + t)
    trace["grasps"][t >= 1.0] = 1  # a switch at 1 s: the later phase's costs do not count
    assert local_cost_minimum(trace, 0.9) == pytest.approx(10.4)
    assert local_cost_minimum(trace, 1.0) == pytest.approx(11.0)


def test_impact_rates_in_the_paper_coordinates_against_mujoco():
    """A forced switch of the paper-like robot mid-swing: after the impact the new chain's rates
    of joints 1 and 2 are zero (both hands on the line) and its joint-3 rate is MuJoCo's own
    angular velocity of the body (arm 2 at rest)."""
    model = mujoco.MjModel.from_xml_path(str(BrachiationRobot.model_path(PAPER)))
    robot = BrachiationRobot(model, BrachiationTask(robot_model="paper", grasp_step=1.44))
    data = mujoco.MjData(model)
    robot.reset(data)
    mirrored = (-np.pi / 4, np.pi / 2, -np.pi / 4)  # hand 2 on the line 1.27 m ahead
    robot.set_joints(data, mirrored, dq=(0.6, -0.9, 1.3))
    mujoco.mj_forward(model, data)
    robot.supervisor.grasp(data, 2, release=1, project=True)
    event = robot.supervisor.events[-2]
    assert event["kind"] == "grasp"
    assert abs(event["rate1_after"]) < 1e-9 and abs(event["rate2_after"]) < 1e-9
    assert (event["rate1_before"], event["rate2_before"], event["rate3_before"]) == pytest.approx(
        (0.6, -0.9, 1.3)
    )
    body_rate = -data.cvel[model.body("body").id][1]  # about -y: the joints' axis
    assert event["rate3_after"] == pytest.approx(body_rate, abs=1e-9)


def documented_verdicts() -> dict[tuple[str, str], bool]:
    rows = {}
    for line in TABLE.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 6 and cells[5] in ("holds", "does not hold"):
            rows[(cells[0], cells[3])] = cells[5] == "holds"
    return rows


@pytest.mark.slow
def test_claims_table_matches_fresh_runs():
    """scripts/paper_claims.py's table in the docs says what a fresh run measures, claim by
    claim; the grasp on the line and the zero rates at a switch hold."""
    chain = paper_chain()
    measured = {}
    for sim in ("sim1", "sim2"):
        run = cablesim.run(f"brachiation-{sim}")
        c, m = claims(run.trace, chain), run.metrics
        aim = m["grasps"] >= 5 and m["hand_above_line_max_m"] <= 0.05
        if sim == "sim1":
            measured |= {("1a", "sim 1"): c["1_grasp_on_line"], ("1b", "sim 1"): c["1_rates_12_zero"],
                         ("1c", "sim 1"): c["1_rate_3_kept"], ("2", "sim 1"): c["2_holds"]}  # fmt: skip
            assert c["1_grasp_on_line"] and c["1_rates_12_zero"]
        else:
            measured |= {("3", "sim 2"): c["3_holds"], ("4", "sim 2"): c["4_holds"]}
        measured[("aim", re.sub("sim", "sim ", sim))] = aim
    assert documented_verdicts() == measured
