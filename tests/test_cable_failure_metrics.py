"""The per-run metrics of a snapped cable (cablesim/robots/cable/failure_metrics.py)
on a constructed trace whose answers are known, and on a real run."""

import numpy as np
import pytest

import cablesim
from cablesim.robots.cable.failure_metrics import failure_metrics
from cablesim.robots.cable.metrics import metrics, snapped


def constructed_trace():
    """Cable 2 fails at t = 1 s, detected one tick later; the platform moves 0.3 m along x
    over [1, 2) s with roll 20 deg, then rests at x = 0.3 from t = 2 s."""
    t = np.arange(0, 4, 0.01)
    x = np.clip(t - 1.0, 0.0, 1.0) * 0.3
    roll = np.where((t >= 1) & (t < 2), np.radians(20.0), 0.0)
    pose = np.zeros((t.size, 6))
    pose[:, 0], pose[:, 2], pose[:, 3] = x, 1.0, roll
    qvel = np.zeros((t.size, 6))
    qvel[(t >= 1) & (t < 2), 0] = 0.3
    failed = np.zeros((t.size, 6))
    failed[t >= 1.01, 1] = 1.0
    command = np.full((t.size, 6), 30.0)
    command[t >= 1.5, 4] = 120.0  # an intact cable asked for more than umax for 0.5 s
    command[t >= 2.0, 4] = 30.0
    command[t >= 1.0, 1] = -5.0  # the failed cable's request does not count
    return {
        "t": t, "pose": pose, "qvel": qvel, "failed_cables": failed, "command": command,
        "position_error": np.where(t >= 2, 0.02, 0.1),
        "const_umax": np.full(6, 100.0), "const_anchor_box": np.array([[-2, -2, 0], [2, 2, 3.0]]),
        "event_kind": np.array(["cable_failure"]), "event_t": np.array([1.0]), "event_cable": np.array([2]),
    }  # fmt: skip


def test_the_failure_metrics_of_a_constructed_trace():
    m = failure_metrics(constructed_trace())
    assert m["failure_cable"] == 2 and m["failure_time_s"] == 1.0
    assert m["failure_detection_delay_s"] == pytest.approx(0.01)
    assert m["failure_excursion_max_m"] == pytest.approx(0.3, abs=1e-12)
    assert m["failure_tilt_max_deg"] == pytest.approx(20.0)
    assert m["failure_intact_tension_violation_ticks"] == 50
    assert m["failure_lost"] is False
    assert m["failure_time_to_rest_s"] == pytest.approx(1.0)  # at rest from t = 2 s, held 0.5 s
    assert m["post_failure_position_rms_m"] == pytest.approx(0.02)


def test_a_snapped_cable_has_no_bounds_from_its_failure_on():
    """With lower bounds of 5 N, the failed cable's request (-5 N from t = 1 s) counts as outside
    its bounds only before the failure; the intact cable over umax counts throughout."""
    trace = {**constructed_trace(), "const_umin": np.full(6, 5.0)}
    mask = snapped(trace)
    assert mask[:, 1].sum() == np.count_nonzero(trace["t"] >= 1.0) and not mask[:, [0, 2, 3, 4, 5]].any()
    trace["command"][50, 1] = 1.0  # below 5 N before the failure: counts
    trace.update(
        orientation_error=np.zeros(trace["t"].size), const_settle_time=np.array(2.0), ctrl=trace["command"]
    )
    assert metrics(trace)["tension_violation_ticks"] == 1 + 50


def test_lost_when_tilted_past_30_degrees_or_out_of_the_anchors_box():
    trace = constructed_trace()
    trace["pose"][250, 4] = np.radians(40.0)
    assert failure_metrics(trace)["failure_lost"] is True
    trace = constructed_trace()
    trace["pose"][300, 2] = -0.5
    assert failure_metrics(trace)["failure_lost"] is True
    assert failure_metrics({**constructed_trace(), "event_kind": np.array([], dtype=str)}) == {}


@pytest.mark.slow
def test_a_snapped_cable_run_reports_its_failure_metrics():
    m = cablesim.run("cable-seed", settings={"plant.cable_failure": "3@2"}).metrics
    assert m["failure_cable"] == 3 and 0 < m["failure_detection_delay_s"] <= 0.02
    assert m["failure_excursion_max_m"] > 0 and m["failure_intact_tension_violation_ticks"] == 0
