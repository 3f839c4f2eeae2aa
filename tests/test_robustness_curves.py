"""Robustness as curves (``cablesim robustness --levels N``): the levels of each category, the
scores from the rows, and the bad input refused in one line."""

import json

import numpy as np
import pytest

from cablesim.cli import main
from cablesim.robots.brachiation import BrachiationRobot
from cablesim.robots.cable import CableRobot
from cablesim.sweeps import robustness_curves as rc
from cablesim.sweeps.robustness import _runs_of_cases


def _levels(cases, category):
    return sorted({c.level for c in cases if c.category == category})


@pytest.mark.parametrize("robot", [CableRobot, BrachiationRobot])
def test_each_category_runs_from_its_nominal_value_to_its_largest_in_even_steps(robot):
    spec = robot.robustness
    cases = rc.curve_cases(robot, 21, timestep=0.001)
    np.testing.assert_allclose(_levels(cases, "pushes"), np.linspace(0, max(spec.push_force), 21))
    np.testing.assert_allclose(_levels(cases, "sensor noise"), np.linspace(0, max(spec.sensor_noise), 21))
    mismatch = _levels(cases, "model mismatch")
    np.testing.assert_allclose(mismatch, np.linspace(-0.3, 0.3, 21), atol=1e-15)
    assert sum(c.category == "model mismatch" for c in cases) == 21 * len(spec.model_parameters)
    np.testing.assert_allclose(_levels(cases, "delay"), np.arange(0, 0.0401, 0.002), atol=1e-12)
    key, response = spec.actuator_response
    np.testing.assert_allclose(
        _levels(cases, "actuator response"), np.linspace(min(response), max(response), 21)
    )
    compensated = [c for c in cases if c.category == "delay"]
    assert all(dict(c.compensate)["delay"] == c.level for c in compensated)
    assert not any(c.compensate for c in cases if c.category == "delay uncompensated")


def test_delays_are_whole_physics_steps():
    cases = rc.curve_cases(CableRobot, 21, timestep=0.003)
    delays = _levels(cases, "delay")
    np.testing.assert_allclose(np.round(np.array(delays) / 0.003) * 0.003, delays, atol=1e-15)
    assert delays[0] == 0 and abs(delays[-1] - 0.039) < 1e-12  # 40 ms to the nearest 3 ms step


def test_every_cable_snaps_on_both_references_along_the_curve():
    cases = [c for c in rc.curve_cases(CableRobot, 12, timestep=0.001) if c.category == "snapped cable"]
    failures = {(c.sets[0].split("=")[1].split("@")[0], "circle" in c.label) for c in cases}
    assert len(failures) == 12  # 6 cables x 2 references
    np.testing.assert_allclose([c.level for c in cases], np.linspace(1.0, 2.0, 12))


def test_the_scores_are_the_mean_success_over_the_levels():
    """Rows written by hand: success per level and its mean, against what the curve says."""
    cases = [c for c in rc.curve_cases(CableRobot, 5, timestep=0.001) if c.category in ("pushes", "delay")]
    kept, kept_of = _runs_of_cases("iol-lmpc", cases)
    # 45 N of pushes fails both seeds; every delay fails its second seed; 5 mm is the criterion
    rows = []
    for j, (i, _) in enumerate(kept):
        case = cases[i]
        for seed in range(2):
            bad = case.category == "pushes" and case.level == 45.0 or (case.category == "delay" and seed == 1)
            row = {"case": j, "status": "ok", "category": case.category, "tension_violation_ticks": 0}
            rows.append({**row, "position_rms_settled_m": 6e-3 if bad else 1e-4})
    curves = rc.curves(CableRobot, cases, rows, kept_of)
    pushes, delay = curves["pushes"], curves["delay"]
    assert pushes["success"] == [1.0, 1.0, 1.0, 0.0, 1.0] and pushes["runs"] == [2] * 5
    assert pushes["score"] == pytest.approx(0.8) and pushes["breaks_at"] == 45.0
    assert delay["success"] == [0.5] * 5 and delay["breaks_at"] == 0.0


def test_a_category_whose_runs_are_all_another_categorys_has_no_curve():
    cases = [c for c in rc.curve_cases(CableRobot, 3, timestep=0.001) if c.category.startswith("delay")]
    kept, kept_of = _runs_of_cases("hold", cases)  # hold declares no delay compensation
    assert len(kept) == 3
    rows = [
        {"case": j, "status": "ok", "position_rms_settled_m": 0.0, "tension_violation_ticks": 0}
        for j in range(3)
    ]
    curves = rc.curves(CableRobot, cases, rows, kept_of)
    assert curves["delay"]["score"] == 1.0 and curves["delay uncompensated"]["score"] is None


@pytest.mark.parametrize("levels", ["1", "102", "0", "-3"])
def test_levels_out_of_range_are_refused_in_one_line(levels, tmp_path, capsys):
    assert main(["robustness", "cable-seed", "--levels", levels, "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"cablesim: error: --levels must be an integer in [2, 101], got {levels}"]


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "cable-seed", "--set", "plant.sensor_noise=-1"],
        ["run", "cable-seed", "--set", "plant.length_noise=nan"],
        ["run", "cable-seed", "--set", "plant.tension_noise=inf"],
        ["run", "brachiation-line", "--set", "task.obstacle_seed=1.5"],
        ["run", "brachiation-line", "--set", "task.obstacle_seed=seven"],
    ],
)
def test_bad_noise_levels_and_layout_seeds_are_refused_in_one_line(argv, tmp_path, capsys):
    assert main([*argv, "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cablesim: error: ")


@pytest.mark.slow
def test_a_curve_from_real_runs(tmp_path):
    out = tmp_path / "curves"
    argv = ["robustness", "cable-seed", "--controller", "iol-lmpc", "--levels", "3", "--seeds", "1"]
    code = main([*argv, "--duration", "2.5", "--categories", "pushes", "--workers", "2", "--out", str(out)])
    assert code == 0
    result = json.loads((out / "robustness.json").read_text())
    curve = result["curves"]["iol-lmpc"]["pushes"]
    assert curve["levels"] == [0.0, 30.0, 60.0] and curve["runs"] == [1, 1, 1]
    rows = [json.loads(p.read_text()) for p in (out / "iol-lmpc" / "rows").glob("*.json")]
    assert sorted(r["seed"] for r in rows) == [rc.EVALUATION_SEED] * 3
    by_force = {float(r["plant.push_force"]): r for r in rows}
    for level, success in zip(curve["levels"], curve["success"], strict=True):
        assert success == float(CableRobot.robustness_success(by_force[level]))
    assert curve["score"] == pytest.approx(np.mean(curve["success"]))
    assert (out / "curve_pushes.png").stat().st_size > 1000
    assert "| iol-lmpc | " in (out / "robustness.md").read_text()
