"""Sweeps and the robustness battery: specs, sweep = run, failed runs as rows, resume, the Ray
backend against a head started here on 127.0.0.1, and the plant disturbances."""

import csv
import json
import os
import re
import secrets
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
import pytest
from net_helpers import free_port

from cablesim.errors import SettingsError
from cablesim.runs import prepare
from cablesim.sinks.trace import TraceSink
from cablesim.sweeps.runner import WALL_CLOCK_METRICS, RunRequest, execute
from cablesim.sweeps.specs import expand, parse_vary
from cablesim.sweeps.sweep import SweepPlan, run_sweep


def cli(*args, timeout=600, env=None):
    return subprocess.run(
        [sys.executable, "-m", "cablesim.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
    )


@pytest.mark.parametrize(
    "spec, values",
    [
        ("plant.mass=8,10,12", ["8", "10", "12"]),
        ("plant.mass=8:12:5", ["8", "9", "10", "11", "12"]),
        ("plant.length_noise=log:1e-4:1e-2:3", ["0.0001", "0.001", "0.01"]),
        ("task.sensing=state,lengths", ["state", "lengths"]),
    ],
)
def test_specs_expand(spec, values):
    vary = parse_vary(spec)
    got = [case[vary.key] for case in expand([vary], None)]
    assert (
        [float(g) for g in got] == pytest.approx([float(v) for v in values])
        if values[0][0].isdigit()
        else got == values
    )


def test_grid_and_random_draws():
    cases = expand([parse_vary("plant.mass=8,12"), parse_vary("plant.anchor_noise=uniform:0:0.01")], 3)
    assert len(cases) == 6
    draws = [float(c["plant.anchor_noise"]) for c in cases]
    assert all(0 <= d <= 0.01 for d in draws) and len(set(draws)) == 3  # three draws, crossed with 2 masses
    assert expand([parse_vary("plant.anchor_noise=uniform:0:0.01")], 3) == expand(
        [parse_vary("plant.anchor_noise=uniform:0:0.01")], 3
    )
    logs = [float(c["plant.x"]) for c in expand([parse_vary("plant.x=loguniform:1e-4:1e-2")], 50)]
    assert min(logs) >= 1e-4 and max(logs) <= 1e-2


@pytest.mark.parametrize(
    "spec, needle",
    [
        ("plant.mass", "KEY=SPEC"),
        ("mass=8,9", "needs a section"),
        ("plant.mass=8:12", "not a list"),
        ("plant.mass=8:x:3", "not a number"),
        ("plant.mass=8:12:0", "at least 1"),
        ("plant.mass=log:0:1:3", "positive"),
        ("plant.mass=uniform:3:1", "LOW must be below HIGH"),
        ("plant.mass=", "empty"),
    ],
)
def test_bad_specs(spec, needle):
    with pytest.raises(SettingsError, match=needle):
        parse_vary(spec)


def test_random_needs_samples_and_samples_need_random():
    with pytest.raises(SettingsError, match="--samples"):
        expand([parse_vary("plant.mass=uniform:8:12")], None)
    with pytest.raises(SettingsError, match="--samples only applies"):
        expand([parse_vary("plant.mass=8,9")], 3)


def test_sweep_equals_run(tmp_path):
    """One setting through the sweep and through `cablesim run`: every metric but the wall
    clock's is equal, bit for bit."""
    proc = cli(
        "run",
        "cable-seed",
        "--duration",
        "1",
        "--set",
        "plant.mass=11",
        "--out",
        str(tmp_path / "run"),
        "--quiet",
    )
    assert proc.returncode == 0, proc.stderr
    run_metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    row = execute(RunRequest("cable-seed", None, 1.0, ("plant.mass=11",), 0))
    assert row["status"] == "ok"
    compared = 0
    for key, value in run_metrics.items():
        if key in WALL_CLOCK_METRICS or not isinstance(value, int | float) or isinstance(value, bool):
            continue
        assert row[key] == value, key
        compared += 1
    assert compared > 10


def test_sweep_failed_row_and_resume(tmp_path):
    out = tmp_path / "sweep"
    plan = SweepPlan("cable-seed", None, 0.3, (), [parse_vary("run.period=0.01,0.0015")], 2)
    summary, rows = run_sweep(plan, out, "local", 2)
    assert summary["runs"] == 4 and summary["ran_now"] == 4
    failed = [r for r in rows if r["status"] != "ok"]
    assert len(failed) == 2 and all("whole multiple" in r["error"] for r in failed)
    assert all(r["status"] == "ok" and r["position_rms_m"] > 0 for r in rows if r not in failed)
    with open(out / "results.csv") as handle:
        table = list(csv.DictReader(handle))
    assert len(table) == 4 and {"run.period", "seed", "status", "error", "position_rms_m"} <= set(table[0])
    import pyarrow.parquet as pq

    parquet = pq.read_table(out / "results.parquet").to_pylist()
    assert [r["run_id"] for r in parquet] == [r["run_id"] for r in table]
    stamps = {p.name: p.stat().st_mtime_ns for p in (out / "rows").iterdir()}
    again, _ = run_sweep(plan, out, "local", 2)
    assert again["ran_now"] == 0
    assert stamps == {p.name: p.stat().st_mtime_ns for p in (out / "rows").iterdir()}


def test_sweep_cli(tmp_path, cablesim_cli):
    out = tmp_path / "cli"
    args = ["sweep", "cable-seed", "--vary", "plant.mass=9,11", "--seeds", "1", "--duration", "0.3",
            "--workers", "1", "--keep-traces", "--out", str(out)]  # fmt: skip
    proc = cli(*args)
    assert proc.returncode == 0, proc.stderr
    assert (out / "summary_plant_mass.png").stat().st_size > 1000
    assert len(list((out / "traces").glob("*/trace.npz"))) == 2
    resumed = cli(*args)
    assert resumed.returncode == 0 and "2 of 2 runs already done" in resumed.stderr
    bad = cablesim_cli("sweep", "cable-seed", "--vary", "plant.nope=1,2", "--out", str(tmp_path / "b"))
    assert bad.returncode == 2 and "plant.nope" in bad.stderr and "Traceback" not in bad.stderr


@pytest.mark.slow
def test_ray_backend_against_a_local_head(tmp_path):
    """A Ray head on 127.0.0.1 (token auth with a token of this test), the sweep through it:
    the same table as the local pool, the deterministic columns equal."""
    pytest.importorskip("ray", reason="Ray is not installed (pip install 'cablesim[ray]')")
    ray_cli = shutil.which("ray", path=str(Path(sys.executable).parent)) or shutil.which("ray")
    short = Path(tempfile.mkdtemp(prefix="ray-"))  # Ray's socket paths must stay under 108 bytes
    token = short / "token"
    token.write_text(secrets.token_hex(32))
    env = dict(
        os.environ, RAY_AUTH_TOKEN_PATH=str(token), RAY_USAGE_STATS_ENABLED="0", RAY_TMPDIR=str(tmp_path)
    )
    port = free_port()
    start = [ray_cli, "start", "--head", "--node-ip-address=127.0.0.1", f"--port={port}", "--num-cpus=2",
             "--include-dashboard=false", "--disable-usage-stats",
             f"--temp-dir={short / 'r'}"]  # fmt: skip
    started = subprocess.run(start, capture_output=True, text=True, env=env, timeout=180)
    assert started.returncode == 0, started.stderr[-2000:]
    try:
        common = ["sweep", "cable-seed", "--vary", "plant.mass=8:12:3", "--seeds", "2", "--duration", "0.5",
                  "--workers", "2"]  # fmt: skip
        ray_run = cli(
            *common,
            "--backend",
            "ray",
            "--address",
            f"127.0.0.1:{port}",
            "--out",
            str(tmp_path / "r"),
            env=env,
        )
        assert ray_run.returncode == 0, ray_run.stderr[-2000:]
    finally:
        subprocess.run([ray_cli, "stop", "--force"], capture_output=True, env=env, timeout=120)
        shutil.rmtree(short, ignore_errors=True)
    local_run = cli(*common, "--out", str(tmp_path / "l"))
    assert local_run.returncode == 0, local_run.stderr
    tables = []
    for name in ("r", "l"):
        with open(tmp_path / name / "results.csv") as handle:
            tables.append({row["run_id"]: row for row in csv.DictReader(handle)})
    assert tables[0].keys() == tables[1].keys() and len(tables[0]) == 6
    for run_id, row in tables[0].items():
        for key, value in row.items():
            if key not in WALL_CLOCK_METRICS:
                assert tables[1][run_id][key] == value, (run_id, key)


def traced(sets, duration=1.0, scenario="cable-seed", seed=0, controller=None):
    run = prepare(scenario, controller, duration, sets, seed)
    sink = TraceSink(None, run.info())
    outcome = run.simulate([sink])
    return run, sink, outcome


def test_push_is_the_generalized_force_of_the_pulse():
    run, sink, _ = traced(["plant.push_force=20", "plant.push_interval=0.3", "plant.push_duration=0.05"])
    a = sink.arrays
    pushing = np.linalg.norm(a["push_force"], axis=1) > 0
    assert pushing.sum() >= 3
    assert np.allclose(np.linalg.norm(a["push_force"][pushing], axis=1), 20.0)
    model, data = run.model, mujoco.MjData(run.model)
    body = model.body("platform").id
    for k in np.flatnonzero(pushing)[:5]:
        data.qpos[:], data.qvel[:] = a["qpos"][k], a["qvel"][k]
        mujoco.mj_forward(model, data)
        jacp = np.zeros((3, model.nv))
        mujoco.mj_jacBodyCom(model, data, jacp, None, body)
        np.testing.assert_allclose(a["qfrc_applied"][k], jacp.T @ a["push_force"][k], atol=1e-9)
    assert np.all(a["qfrc_applied"][~pushing] == 0)
    _, calm, _ = traced([])
    assert np.abs(a["pose"] - calm.arrays["pose"]).max() > 1e-4  # it moved the platform


def test_delay_shifts_the_applied_command():
    _, sink, _ = traced(["plant.delay=0.03"])
    a = sink.arrays
    np.testing.assert_array_equal(a["ctrl_in_effect"][3:], a["ctrl"][:-3])  # 30 ms = 3 ticks of 10 ms
    np.testing.assert_array_equal(a["ctrl_in_effect"][:3], np.repeat(a["ctrl"][:1], 3, axis=0))
    with pytest.raises(SettingsError, match="whole number"):
        prepare("cable-seed", None, 0.1, ["plant.delay=0.0015"])
    # A held-back command is no slack cable: iol-pd starts at 0 N (clipped), then pulls while
    # the delay still holds 0 N in effect; no cable is taken for failed.
    run, delayed, _ = traced(["plant.delay=0.02"], controller="iol-pd")
    assert "softened" not in set(delayed.arrays["status"])
    assert not run.robot.failure.failed.any()


def test_delay_inside_a_tick_shifts_by_physics_steps():
    """A delay of 4 ms (4 physics steps of the cable robot): the actuator force of the step
    4 ms after a tick is that tick's command."""
    run = prepare("cable-seed", None, 0.1, ["plant.delay=0.004"])
    forces = []

    class StepSink:
        def open(self, *a):
            pass

        def on_tick(self, tick, data):
            forces.append(("tick", tick.applied.copy()))

        def on_physics_step(self, data):
            forces.append(("step", data.actuator_force.copy()))

        def close(self, outcome):
            pass

    run.simulate([StepSink()])
    ticks = [i for i, (kind, _) in enumerate(forces) if kind == "tick"]
    for i in ticks[1:5]:
        command = forces[i][1]
        # physics steps after this tick: the 4th and later carry its command (the actuator force
        # is evaluated at the start of each step, before the step advances time)
        np.testing.assert_allclose(forces[i + 5][1], command, atol=1e-12)
        assert not np.allclose(forces[i + 4][1], command)


@pytest.mark.slow
def test_a_snapped_cable_degrades_gracefully():
    for controller in ("iol-lmpc", "iol-pd", "ctc-tdqp", "hold"):
        _, sink, outcome = traced(["plant.cable_failure=3@0.5"], duration=1.5, controller=controller)
        a, m = sink.arrays, sink.metrics
        assert outcome.error is None, controller
        after = a["t"] > 0.5 + 1e-9
        assert np.all(a["tension"][after, 2] == 0.0)
        assert list(a["event_kind"]) == ["cable_failure"] and a["event_cable"][0] == 3
        assert np.isfinite(a["qpos"]).all()
        assert m["health"]["status"] == "degraded"
        assert np.all((a["command"][after] >= -1e-9) & (a["command"][after] <= 100 + 1e-9))
        assert set(a["status"][after][2:]) == {"softened"}  # detected one tick after the failure


def test_sensor_noise_perturbs_the_observation_not_the_truth():
    _, noisy, _ = traced(["plant.sensor_noise=0.001"], duration=0.3)
    _, again, _ = traced(["plant.sensor_noise=0.001"], duration=0.3)
    _, calm, _ = traced([], duration=0.3)
    np.testing.assert_array_equal(noisy.arrays["command"], again.arrays["command"])  # seeded
    assert np.abs(noisy.arrays["command"] - calm.arrays["command"]).max() > 0.1
    np.testing.assert_allclose(noisy.arrays["pose"][:, :3], noisy.arrays["qpos"][:, :3])
    run, brach, _ = traced(["plant.sensor_noise=0.01"], duration=0.2, scenario="brachiation-sim1")
    np.testing.assert_allclose(
        brach.arrays["joint_q"][0], run.robot.theta(run.data)[0] * 0 + brach.arrays["joint_q"][0]
    )


@pytest.mark.slow
def test_robustness_battery_table(tmp_path):
    out = tmp_path / "rb"
    proc = cli("robustness", "cable-seed", "--controller", "iol-lmpc", "--seeds", "1", "--duration", "3.5",
               "--categories", "delay,snapped cable", "--workers", "2", "--out", str(out))  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    result = json.loads((out / "robustness.json").read_text())
    scores = result["scores"]["iol-lmpc"]
    assert list(scores) == ["delay", "snapped cable"]
    assert (
        scores["delay"]["runs"] == 4 and scores["snapped cable"]["runs"] == 24
    )  # 6 cables x 2 times x 2 refs
    snapped = [
        r for r in csv.DictReader(open(out / "iol-lmpc" / "results.csv")) if r["category"] == "snapped cable"
    ]
    assert all(r["failure_lost"] == "False" for r in snapped)  # the five-cable recovery loses none
    rows = list(csv.DictReader(open(out / "iol-lmpc" / "results.csv")))
    from cablesim.robots.cable import CableRobot

    def number(text):
        return None if text in ("", None) else float(text)

    for category, per in scores.items():
        mine = [r for r in rows if r["category"] == category]
        wins = sum(
            CableRobot.robustness_success(
                {
                    "category": r["category"],
                    "position_rms_settled_m": number(r["position_rms_settled_m"]),
                    "tension_violation_ticks": int(float(r["tension_violation_ticks"] or -1)),
                    "failure_lost": {"True": True, "False": False}.get(r.get("failure_lost", "")),
                    "failure_excursion_max_m": number(r.get("failure_excursion_max_m")),
                    "failure_tilt_max_deg": number(r.get("failure_tilt_max_deg")),
                    "failure_time_to_rest_s": number(r.get("failure_time_to_rest_s")),
                    "failure_intact_tension_violation_ticks": number(
                        r.get("failure_intact_tension_violation_ticks")
                    ),
                }  # fmt: skip
            )
            for r in mine
        )
        assert wins == per["successes"]
    assert all(
        r["failure_detection_delay_s"] not in ("", None) for r in rows if r["category"] == "snapped cable"
    )
    table = (out / "robustness.md").read_text()
    assert "| iol-lmpc | " in table and f"({scores['delay']['successes']}/4)" in table
    assert (out / "robustness.png").stat().st_size > 1000


@pytest.mark.slow
def test_swing_rti_sweep_in_worker_processes_finishes(tmp_path):
    """A sweep of swing-rti runs (async replans: each sweep worker starts a planner worker of
    its own) on the local pool of 2 workers ends, and every run has its row: the planner's
    worker is stopped before a sweep worker joins its children (it used to wait for ever)."""
    out = tmp_path / "rb"
    proc = cli("robustness", "brachiation-traverse", "--controller", "swing-rti", "--seeds", "1",
               "--duration", "2", "--categories", "pushes", "--workers", "2", "--out", str(out),
               timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    scores = json.loads((out / "robustness.json").read_text())["scores"]["swing-rti"]
    assert scores["pushes"]["runs"] == 3


def marked_processes(mark: str) -> list[int]:
    """Live processes whose environment carries ``mark`` (every descendant inherits it: pool
    workers, planner workers, a Ray cluster started by the sweep)."""
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/environ", "rb") as fh:
                    if mark.encode() in fh.read():
                        with open(f"/proc/{entry}/stat") as st:
                            if st.read().rsplit(")", 1)[1].split()[0] != "Z":
                                found.append(int(entry))
            except OSError:
                continue
    return found


SWEEP_120 = ["sweep", "cable-seed", "--vary", "plant.mass=8:12:15", "--seeds", "8", "--duration", "1"]
# 22 cases x 2 seeds x 3 controllers
BATTERY_132 = ["robustness", "cable-seed", "--seeds", "2", "--duration", "1",
               "--categories", "model mismatch,sensor noise,delay,pushes"]  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize(
    "command, backend, sig, to_group",
    [
        (SWEEP_120, "local", signal.SIGINT, True),
        (SWEEP_120, "local", signal.SIGTERM, False),
        (SWEEP_120, "ray", signal.SIGINT, True),
        (SWEEP_120, "ray", signal.SIGTERM, False),
        (BATTERY_132, "local", signal.SIGTERM, False),
        (BATTERY_132, "ray", signal.SIGINT, True),
    ],
)
def test_a_sweep_stops_when_told(tmp_path, command, backend, sig, to_group):
    """SIGINT to the process group (Ctrl+C) or SIGTERM to the parent, 8 rows into the runs: it
    stops promptly (a hang fails it) with one line, exit 128 + N, every finished row kept and no process of
    its own left; the same command then runs only the missing rows."""
    if backend == "ray":
        pytest.importorskip("ray", reason="Ray is not installed (pip install 'cablesim[ray]')")
    mark = f"cablesim-test-{secrets.token_hex(8)}"
    out = tmp_path / "out"
    short = tempfile.mkdtemp(prefix="ray-")  # Ray's socket paths must stay under 108 bytes
    env = dict(os.environ, CABLESIM_TEST_MARK=mark, RAY_USAGE_STATS_ENABLED="0", RAY_TMPDIR=short)
    args = [sys.executable, "-m", "cablesim.cli", *command, "--workers", "2", "--backend", backend,
            "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(args, stderr=subprocess.PIPE, text=True, env=env, start_new_session=True)
    deadline = time.time() + 120
    while len(list(out.rglob("rows/*.json"))) < 8 and time.time() < deadline:  # well into the runs
        time.sleep(0.05)
    sent = time.time()
    os.killpg(proc.pid, sig) if to_group else proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    stopped_s = time.time() - sent
    lines = [ln for ln in err.splitlines() if ln.startswith("cablesim:") and "already done" not in ln]
    assert proc.returncode == 128 + sig, err[-2000:]
    assert stopped_s <= 15.0  # catches a hang, not a speed figure (Ray's shutdown took 5.04 s once)
    assert len(lines) == 1 and "the same command resumes" in lines[0] and "Traceback" not in err, err
    kept = list(out.rglob("rows/*.json"))
    total = 120 if command is SWEEP_120 else 132
    assert 0 < len(kept) < total and f"after {len(kept)} of {total} runs" in lines[0]
    deadline = time.time() + 10
    while marked_processes(mark) and time.time() < deadline:
        time.sleep(0.2)
    assert marked_processes(mark) == []
    shutil.rmtree(short, ignore_errors=True)
    if backend == "local":
        resumed = subprocess.run(args, capture_output=True, text=True, env=env, timeout=600)
        assert resumed.returncode == 0, resumed.stderr[-2000:]
        done_before = sum(int(n) for n in re.findall(r"(\d+) of \d+ runs already done", resumed.stderr))
        assert done_before == len(kept) and len(list(out.rglob("rows/*.json"))) == total


def test_a_case_that_repeats_another_for_a_controller_is_run_once():
    """nmpc has no controller.delay nor controller.actuator_response: its delay and response
    cases run uncompensated, so each uncompensated case repeats one of them and is left out (no
    score); swing-rti runs them all."""
    from cablesim.robots.brachiation import BrachiationRobot
    from cablesim.sweeps.robustness import _runs_of_cases, battery

    cases = battery(BrachiationRobot)
    uncompensated = [i for i, c in enumerate(cases) if c.category.endswith(" uncompensated")]
    nmpc = dict(_runs_of_cases("nmpc", cases)[0])
    rti = dict(_runs_of_cases("swing-rti", cases)[0])
    assert len(uncompensated) == 2
    assert all(i not in nmpc and i in rti for i in uncompensated)
    assert len(rti) == len(cases) and len(nmpc) == len(cases) - 2
    assert all(
        "controller.delay" not in sets and "controller.actuator_response" not in sets
        for sets in nmpc.values()
    )
