"""A run is never lost and never ends in a traceback: bad input, bad outputs, signals, the
output policy, run health, the settings listing and the reference CSV."""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from net_helpers import free_port, port_open, web_run

from cablesim.errors import SettingsError
from cablesim.loop import simulate
from cablesim.robots.cable.reference import read_reference_csv
from cablesim.runs import all_scenarios, prepare, resolve
from cablesim.sinks.trace import TraceSink, metrics_from_trace


def cablesim(*args, timeout=120):
    return subprocess.run(
        [sys.executable, "-m", "cablesim.cli", *args], capture_output=True, text=True, timeout=timeout
    )


def one_line(proc) -> str:
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert "Traceback" not in proc.stderr
    assert len(lines) == 1, proc.stderr
    return lines[0]


@pytest.mark.parametrize(
    "args, needle",
    [
        (["run", "cable-seed", "--seed", "-1"], "--seed"),
        (["run", "cable-seed", "--set", "controller.q=inf"], "controller.q"),
        (["run", "cable-seed", "--set", "task.umax=inf"], "task.umax"),
        (["run", "cable-seed", "--set", "plant.mass=inf"], "plant.mass"),
        (["run", "cable-seed", "--set", "plant.mass=1e-6"], "out of range"),
        (["run", "brachiation-traverse", "--set", "task.grasp_step=inf"], "task.grasp_step"),
        (["run", "cable-seed", "--set", "task.initial_pose=nan,0,1,0,0,0"], "task.initial_pose"),
        (["run", "brachiation-sim1", "--set", "task.initial_theta=nan,0,0"], "task.initial_theta"),
        (["run", "cable-seed", "--duration", "0.004"], "shorter than one control period"),
        (["run", "cable-seed", "--duration", "nan"], "--duration"),
        (["run", "cable-seed", "--camera", "top"], "--video"),
        (["run", "cable-seed", "--width", "640"], "--video"),
        (["run", "cable-seed", "--rerun-web-port", "9999"], "--rerun-web"),
        (["run", "cable-seed", "--rerun-web", "--rerun-web-port", "70000"], "port"),
        (["run", "cable-seed", "--video", "v.mp4", "--fps", "inf"], "--fps"),
        (["run", "cable-seed", "--out", "/proc/cablesim-test/run"], "cannot be written"),
        (["run", "cable-seed", "--video", "/proc/cablesim-test.mp4"], "cannot be written"),
        (["run", "cable-seed", "--rerun", "/proc/cablesim-test.rrd"], "cannot be written"),
        (["settings", "nope"], "cable-seed"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args, needle, tmp_path, cablesim_cli):
    proc = cablesim_cli(*args)
    assert proc.returncode == 2
    assert needle in one_line(proc)


def test_an_out_that_is_a_file_is_refused_before_the_run(tmp_path):
    """A one-hour run would time out here if the check came after the simulation."""
    target = tmp_path / "afile"
    target.write_text("keep me")
    proc = cablesim("run", "brachiation-traverse", "--duration", "3600", "--out", str(target), timeout=60)
    assert proc.returncode == 2 and "not a folder" in one_line(proc)
    assert target.read_text() == "keep me"


def test_an_out_with_foreign_files_needs_force(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    proc = cablesim("run", "cable-seed", "--duration", "0.1", "--out", str(tmp_path), "--quiet")
    assert proc.returncode == 2 and "--force" in one_line(proc)
    assert (tmp_path / "notes.txt").exists()


def zero_tick_run(tmp_path):
    run = prepare("cable-seed", duration=0.1)
    sink = TraceSink(tmp_path, run.info())
    simulate(run.model, run.data, run.robot, run.controller, run.period, 0.0, [sink], run.disturbances)
    return sink


def test_zero_tick_run_is_failed_health(tmp_path):
    sink = zero_tick_run(tmp_path)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["ticks"] == 0 and metrics["health"]["status"] == "failed"
    assert "0 ticks ran" in metrics["health"]["reasons"][0]
    assert sink.metrics == metrics


def test_non_finite_figures_become_null_with_a_note(tmp_path):
    """A NaN in a trace column (here planted) gives null in metrics.json, named in a note."""
    run = prepare("cable-seed", duration=0.2)
    sink = TraceSink(None, run.info())
    run.simulate([sink])
    trace = dict(sink.arrays)
    trace["position_error"] = trace["position_error"].copy()
    trace["position_error"][3] = np.nan
    metrics = metrics_from_trace(trace)

    def refuse(name):
        raise AssertionError(f"{name} in metrics.json")

    text = json.dumps(metrics, allow_nan=False)
    assert json.loads(text, parse_constant=refuse)["position_rms_m"] is None
    assert "position_rms_m" in metrics["nonfinite_as_null"]


@pytest.mark.parametrize("case", ["file", "corrupt_npz", "corrupt_json", "zero_ticks", "bad_out", "empty"])
def test_plot_gives_one_line_on_bad_input(tmp_path, case, cablesim_cli):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    extra = []
    if case == "file":
        run_dir = tmp_path / "a_file"
        run_dir.write_text("x")
    elif case in ("corrupt_npz", "corrupt_json", "bad_out"):
        zero_tick_run(run_dir) if case != "bad_out" else None
        if case == "bad_out":
            done = cablesim_cli(
                "run", "cable-seed", "--duration", "0.1", "--out", run_dir, "--quiet", "--force"
            )
            assert done.returncode == 0
            extra = ["--out", "/proc/cablesim-figures"]
        elif case == "corrupt_npz":
            (run_dir / "trace.npz").write_bytes(b"not a zip")
        else:
            (run_dir / "metrics.json").write_text("{ nope")
    elif case == "zero_ticks":
        zero_tick_run(run_dir)
    proc = cablesim_cli("plot", str(run_dir), *extra)
    assert proc.returncode == 2
    one_line(proc)


def interrupt_run(tmp_path, args, sig, after_s):
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "cablesim.cli", "run", *args, "--out", str(out), "--quiet"],
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(after_s)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    return proc.returncode, err, out


@pytest.mark.slow
def test_ctrl_c_to_the_whole_process_group_of_a_run_with_a_planner_worker(tmp_path):
    """Ctrl+C on a terminal signals the run and its swing planner's worker process: one line,
    exit 130, no traceback from the worker, no worker left behind."""
    out = tmp_path / "run"
    args = [  # 600 s: still running at the signal however fast the machine and warm the plan cache
        "brachiation-traverse", "--duration", "600", "--set", "task.grasp_step=0.9",
        "--out", str(out), "--quiet",
    ]  # fmt: skip
    proc = subprocess.Popen(
        [sys.executable, "-m", "cablesim.cli", "run", *args],
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    time.sleep(8.0)  # plans made, the worker started and busy with replans
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "interrupted at t =" in lines[0] and "Traceback" not in err
    deadline = time.time() + 10.0
    while time.time() < deadline:  # the worker leaves with the run
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.2)
    else:
        pytest.fail("a process of the run's group outlived it by 10 s")


@pytest.mark.slow
def test_sigint_inside_a_brachiation_solve_stops_the_run_and_keeps_the_trace(tmp_path):
    """The traverse's swing solves take most of each tick: the signal lands inside IPOPT."""
    rc, err, out = interrupt_run(
        tmp_path, ["brachiation-traverse", "--controller", "nmpc"], signal.SIGINT, 6.0
    )
    assert rc == 130, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "interrupted at t =" in lines[0] and "Traceback" not in err
    trace = np.load(out / "trace.npz")
    metrics = json.loads((out / "metrics.json").read_text())
    assert 0 < trace["t"].size < 3000 and metrics["completed"] is False
    assert metrics["ticks"] == trace["t"].size and "SIGINT" in metrics["error"]
    assert metrics["health"]["status"] == "failed"


@pytest.mark.slow
def test_sigterm_stops_a_cable_run_and_keeps_the_trace(tmp_path):
    rc, err, out = interrupt_run(tmp_path, ["cable-seed", "--duration", "600"], signal.SIGTERM, 4.0)
    assert rc == 143, err
    assert "interrupted at t =" in err
    trace = np.load(out / "trace.npz")
    assert 0 < trace["t"].size < 60000
    assert "SIGTERM" in json.loads((out / "metrics.json").read_text())["error"]


BROKEN = ("--set", "plant.mass=1e-3", "--set", "controller.max_iter=50", "--duration", "2")  # 2 s, failed


def test_a_failed_run_never_replaces_a_good_one(tmp_path):
    out = tmp_path / "run"
    assert (
        cablesim(
            "run", "brachiation-sim1", "--duration", "0.5", "--out", str(out), "--plots", "--quiet"
        ).returncode
        == 0
    )
    assert (out / "figures" / "hand_path.png").exists()
    # a cable run into the same folder replaces everything: no brachiation figures stay behind
    assert cablesim("run", "cable-seed", "--duration", "0.5", "--out", str(out), "--quiet").returncode == 0
    assert not (out / "figures").exists()
    good = (out / "trace.npz").read_bytes()
    broken = cablesim("run", "cable-seed", *BROKEN, "--out", str(out), "--quiet")
    assert broken.returncode == 3 and "health failed" in one_line(broken)
    assert (out / "trace.npz").read_bytes() == good
    failed = json.loads((out.with_name("run.failed") / "metrics.json").read_text())
    assert failed["health"]["status"] == "failed"
    assert cablesim("run", "cable-seed", *BROKEN, "--out", str(out), "--quiet", "--force").returncode == 3
    assert json.loads((out / "metrics.json").read_text())["health"]["status"] == "failed"
    assert not any(p.name.startswith(".") for p in tmp_path.iterdir())  # no staging left behind


def test_health_of_a_deliberately_broken_run_and_strict(tmp_path):
    proc = cablesim("run", "cable-seed", *BROKEN, "--out", str(tmp_path / "a"), "--quiet")
    assert proc.returncode == 3
    metrics = json.loads((tmp_path / "a" / "metrics.json").read_text())
    assert metrics["completed"] is True and metrics["health"]["status"] == "failed"
    assert any("settled position error" in r for r in metrics["health"]["reasons"])
    # the tight scenario loses track where the bound binds: degraded, exit 3 only with --strict
    assert cablesim("run", "cable-seed-tight", "--out", str(tmp_path / "b"), "--quiet").returncode == 0
    tight = json.loads((tmp_path / "b" / "metrics.json").read_text())
    assert tight["health"]["status"] == "degraded"
    assert (
        cablesim("run", "cable-seed-tight", "--out", str(tmp_path / "c"), "--quiet", "--strict").returncode
        == 3
    )


@pytest.mark.parametrize("scenario", sorted(all_scenarios()))
def test_settings_lists_every_key(scenario, cablesim_cli):
    proc = cablesim_cli("settings", scenario)
    assert proc.returncode == 0, proc.stderr
    resolved = resolve(scenario)
    rows = {line.split()[0]: line for line in proc.stdout.splitlines()[2:]}

    def keys(obj, prefix):
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if dataclasses.is_dataclass(value):  # a group: section.group.key
                yield from keys(value, f"{prefix}.{f.name}")
            else:
                yield f"{prefix}.{f.name}"

    for section, obj in resolved.sections().items():
        for key in keys(obj, section):
            assert key in rows
    if scenario.startswith("brachiation-sim"):
        assert rows["controller.preset"].split()[1] == "paper"
    assert rows["run.period"].split()[1] == f"{all_scenarios()[scenario].period:g}"


def write_csv(tmp_path, lines):
    path = tmp_path / "ref.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


ROWS = [f"{t},{0.1 * t},0,1,0,0,0" for t in (0.0, 1.0, 2.0, 3.0, 4.0)]


def test_csv_with_a_plain_header_line_is_read(tmp_path):
    data = read_reference_csv(write_csv(tmp_path, ["t,x,y,z,roll,pitch,yaw", *ROWS]))
    assert data.shape == (5, 7) and data[-1, 1] == pytest.approx(0.4)
    assert read_reference_csv(write_csv(tmp_path, ["# comment", "", *ROWS])).shape == (5, 7)


@pytest.mark.parametrize(
    "lines, needle",
    [
        ([], "0 data rows"),
        (["t,x,y,z,roll,pitch,yaw"], "0 data rows"),
        ([*ROWS[:2], "2.0,nan,0,1,0,0,0", *ROWS[3:]], "x is nan"),
        ([*ROWS[:2], "0.5,0,0,1,0,0,0", *ROWS[3:]], "does not increase"),
        ([*ROWS[:2], "2.0,0,0,1,0,0"], "6 values"),
        (["time,x,y,z,roll,pitch,yaw", *ROWS], "not a number"),
    ],
)
def test_csv_errors_name_the_problem(tmp_path, lines, needle):
    with pytest.raises(SettingsError, match=needle):
        read_reference_csv(write_csv(tmp_path, lines))


def test_csv_error_from_the_cli_is_one_line(tmp_path):
    path = write_csv(tmp_path, [])
    proc = cablesim("run", "cable-seed", "--set", f"task.reference={path}", "--out", str(tmp_path / "r"))
    assert proc.returncode == 2 and "0 data rows" in one_line(proc)
    assert os.path.exists(path)


@pytest.mark.slow
def test_sigterm_stops_the_rerun_web_server_with_the_run(tmp_path):
    web, grpc = free_port(), free_port()
    proc = web_run("cable-seed", "600", tmp_path / "run", web, grpc, "--quiet", stderr=subprocess.PIPE)
    try:
        deadline = time.time() + 60
        while not (port_open(web) and port_open(grpc)) and time.time() < deadline:
            time.sleep(0.2)
        assert port_open(web) and port_open(grpc)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 143, err
    deadline = time.time() + 10
    while (port_open(web) or port_open(grpc)) and time.time() < deadline:
        time.sleep(0.2)
    assert not port_open(web) and not port_open(grpc)
    assert (tmp_path / "run" / "trace.npz").exists()


def test_plots_on_a_one_tick_run_say_so(tmp_path):
    proc = cablesim(
        "run", "cable-seed", "--duration", "0.01", "--plots", "--out", str(tmp_path / "r"), "--quiet"
    )
    assert proc.returncode == 0
    assert "no figures" in one_line(proc)
    assert np.load(tmp_path / "r" / "trace.npz")["t"].size == 1


def processes_mentioning(text: str) -> list[int]:
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/cmdline", "rb") as fh:
                    if text.encode() in fh.read():
                        found.append(int(entry))
            except OSError:
                continue
    return found


@pytest.mark.slow
def test_sigterm_takes_the_solver_workers_with_the_run(tmp_path):
    """fatrop runs in forked guard workers; none outlives a SIGTERM'd run."""
    out = tmp_path / "fatrop-run"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "cablesim.cli",
            "run",
            "brachiation-traverse",
            "--controller",
            "nmpc",
            "--set",
            "controller.solver=fatrop",
            "--out",
            str(out),
            "--quiet",
        ],
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.time() + 60
    while len(processes_mentioning(str(out))) < 2 and time.time() < deadline:  # parent + worker
        time.sleep(0.2)
    assert len(processes_mentioning(str(out))) >= 2
    time.sleep(1.0)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=60)
    assert proc.returncode == 143
    deadline = time.time() + 10
    while processes_mentioning(str(out)) and time.time() < deadline:
        time.sleep(0.2)
    assert processes_mentioning(str(out)) == []
