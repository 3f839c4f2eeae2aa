"""References that end: held after their end, and refused before the run where they leave the
anchors' box or the wrench-feasible workspace."""

import json
import re

import numpy as np
import pytest

from cablesim.cli import main
from cablesim.errors import SettingsError
from cablesim.robots.cable.reference import EndingReference, PaperReference
from cablesim.runs import prepare


@pytest.mark.parametrize("stop_s", [0.5, 1.0, 2.0])
def test_the_stop_joins_the_reference_smoothly_and_travels_the_closed_form(stop_s):
    paper = PaperReference()
    ref = EndingReference(paper, stop_s)
    p0, v0, a0 = (x[0] for x in paper.sample(np.array([paper.t_end])))
    for got, want in zip(ref.sample(np.array([paper.t_end + 1e-9])), (p0, v0, a0), strict=True):
        np.testing.assert_allclose(got[0], want, atol=1e-7)  # pose, rate and acceleration continue
    rest = ref.sample(np.array([ref.rest_time, ref.rest_time + 3.0]))
    np.testing.assert_allclose(rest[0][0], p0 + v0 * stop_s / 2 + a0 * stop_s**2 / 12, atol=1e-12)
    np.testing.assert_array_equal(rest[0][0], rest[0][1])
    np.testing.assert_allclose(rest[1:], 0.0, atol=1e-12)
    t = np.linspace(paper.t_end, ref.rest_time, 9)[1:-1]  # rates are the poses' derivatives
    h = 1e-6
    (p1, r1, a1), (p2, r2, _) = ref.sample(t), ref.sample(t + h)
    np.testing.assert_allclose((p2 - p1) / h, r1, atol=1e-5)
    np.testing.assert_allclose((r2 - r1) / h, a1, atol=1e-5)


def test_a_stop_of_zero_holds_the_end_pose_at_once():
    paper = PaperReference()
    ref = EndingReference(paper, 0.0)
    pose, rate, acc = ref.sample(np.array([5.0 + 1e-6, 8.0]))
    np.testing.assert_array_equal(pose, np.tile(paper.pose_at(5.0), (2, 1)))
    assert not rate.any() and not acc.any()
    np.testing.assert_array_equal(ref.pose_at(8.0), paper.pose_at(5.0))


def test_a_run_past_the_papers_end_holds_its_last_pose(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "cable-seed", "--duration", "8", "--out", str(out), "--quiet"]) == 0
    trace = np.load(out / "trace.npz")
    t, ref = trace["t"], trace["pose_ref"]
    after = t >= PaperReference.t_end + 1.0
    np.testing.assert_array_equal(ref[after], np.tile(ref[after][0], (after.sum(), 1)))
    assert ref[:, 2].min() > 0.9  # the cubic alone is at z = -1.53 m by 8 s
    position = trace["qpos"][after, :3]
    assert np.abs(position[-1] - ref[-1, :3]).max() < 1e-3
    assert json.loads((out / "metrics.json").read_text())["health"]["status"] == "ok"


def test_a_reference_that_leaves_the_box_is_refused_in_one_line(tmp_path, capsys):
    path = tmp_path / "down.csv"
    t = np.linspace(0.0, 4.0, 41)
    z = 1.5 - 0.5 * t  # through the floor at t = 3 s
    np.savetxt(path, np.column_stack([t, 0 * t, 0 * t, z, 0 * t, 0 * t, 0 * t]), delimiter=",")
    code = main(["run", "cable-seed", "--set", f"task.reference={path}", "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "leaves the anchors' box at t = 3.01 s" in err[0] and "-0.005) m" in err[0]
    assert not (tmp_path / "r" / "trace.npz").exists()


def test_a_reference_that_leaves_the_box_after_its_end_is_refused_where_it_does():
    paper, stop = PaperReference(), 20.0
    p0, v0, a0 = (x[0][2] for x in paper.sample(np.array([paper.t_end])))
    c3, c4 = -(v0 / stop**2 + 2 * a0 / (3 * stop)), (v0 + a0 * stop / 2) / (2 * stop**3)
    roots = np.roots([c4, c3, a0 / 2, v0, p0])  # z(tau) = 0 on the way to rest
    tau = min(r.real for r in roots if abs(r.imag) < 1e-12 and 0 < r.real < stop)
    with pytest.raises(SettingsError, match=r"leaves the anchors' box at t = (\d+\.\d\d) s") as info:
        prepare("cable-seed", duration=20.0, sets=[f"task.reference_stop={stop:g}"])
    said = float(re.search(r"t = (\d+\.\d\d) s", str(info.value)).group(1))
    assert paper.t_end + tau <= said < paper.t_end + tau + 0.01 + 1e-9  # the first 10 ms sample below


def test_the_wrench_feasible_workspace_is_checked_as_the_task_says(capsys):
    with pytest.raises(SettingsError, match=r"wrench-feasible workspace at t = 3\.60 s.*0\.1 N outside"):
        prepare("cable-seed", sets=["task.umax=50"])
    prepare("cable-seed-tight")  # the scenario that shows the bound binding: warned of
    assert "warning: task.reference='paper' leaves the wrench-feasible" in capsys.readouterr().err
    prepare("cable-seed", sets=["task.umax=50", "task.workspace_check=off"])
    assert capsys.readouterr().err == ""
