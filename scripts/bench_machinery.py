"""Speed of the bare machinery, as ratios measured in one run (medians over repeats):

* loop: the stepping loop with a trivial controller (``hold`` on the cable robot, ``zero`` on
  the brachiation robot) and the trace sink, as ``cablesim run`` drives it, against a bare
  Python ``mj_step`` loop on the same compiled model over the same simulated time, as a speed
  ratio (>= 0.7 is the aim);
* startup: ``cablesim list`` and ``cablesim run --help`` (the installed console script)
  against ``python -c "import mujoco, numpy"`` as whole processes (<= 1.3 is the aim). An
  editable install (``pip install -e``) adds its import hook's ~12 ms;
* first tick: for every shipped controller, in a fresh process (lazy imports, solver set-up
  and first calls not yet paid), the controller's wall time of the run's first tick against
  the median of the ten ticks after it (<= 3 is the aim: ``prepare`` warms every controller up
  before the clock). The ten ticks after it, not the run's median, because a run's first
  ticks can do more work than its later ones (``ctc-tdqp``'s QP, as the platform starts to
  move, takes 2x its median over ticks 1-8): what is left is the first tick's own cost. The
  run's median tick is in the table too.

Writes ``OUT/machinery.json`` and the tables (``bench_report``).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
from bench_report import write_table

from cablesim.api import assignments
from cablesim.blas_threads import BLAS_THREAD_VARIABLES
from cablesim.robots.brachiation.settings import PAPER_AS_WRITTEN
from cablesim.runs import prepare
from cablesim.sinks.trace import TraceSink

LOOP_CASES = (  # scenario, controller, with the trace sink
    ("cable-seed", "hold", True),
    ("cable-seed", "hold", False),
    ("brachiation-sim1", "zero", True),
    ("brachiation-traverse", "zero", True),
)
SCRIPT = Path(sys.executable).parent / "cablesim"  # the console script pip installed
CLI = [str(SCRIPT)] if SCRIPT.exists() else [sys.executable, "-m", "cablesim.cli"]
STARTUP_CASES = {"cablesim list": [*CLI, "list"], "cablesim run --help": [*CLI, "run", "--help"]}
BASELINE = [sys.executable, "-c", "import mujoco, numpy"]
FIRST_TICK_CASES = (  # scenario, controller: every shipped controller
    ("cable-seed", "hold"), ("cable-seed", "iol-lmpc"), ("cable-seed", "iol-pd"), ("cable-seed", "ctc-tdqp"),
    ("brachiation-traverse", "zero"), ("brachiation-sim1", "nmpc"), ("brachiation-traverse", "nmpc"),
    ("brachiation-traverse", "swing-rti"),
)  # fmt: skip
# brachiation-sim1 as these figures have always measured it: the default robot, T = 0.1 s, a
# solve every tick (the scenario's own defaults hold the torque over T = 0.4 s between solves).
ZERO_AS_WRITTEN = {k: v for k, v in PAPER_AS_WRITTEN.items() if not k.startswith("controller.")}


def case_settings(scenario: str, controller: str) -> dict:
    if scenario != "brachiation-sim1":
        return {}
    return PAPER_AS_WRITTEN if controller == "nmpc" else ZERO_AS_WRITTEN


FIRST_TICK = """
import json, sys
import numpy as np
import cablesim
run = cablesim.run(sys.argv[1], controller=sys.argv[2], duration=1.0, settings=json.loads(sys.argv[3]))
wall = run.trace["controller_wall_time_s"]
print(json.dumps({"first_ms": wall[0] * 1e3, "next_ms": float(np.median(wall[1:11])) * 1e3,
                  "median_ms": float(np.median(wall)) * 1e3}))
"""


def first_tick(scenario: str, controller: str) -> dict:
    """The controller wall time of a 1 s run's first tick, the median of the ten after it and
    the run's median tick, in a fresh process (one BLAS thread, as ``cablesim run``)."""
    env = {**os.environ, **{name: "1" for name in BLAS_THREAD_VARIABLES}}
    with tempfile.TemporaryDirectory() as folder:  # the installed cablesim, not a source tree here
        done = subprocess.run(
            [sys.executable, "-c", FIRST_TICK, scenario, controller,
             json.dumps(case_settings(scenario, controller))],
            capture_output=True, text=True, env=env, cwd=folder,
        )  # fmt: skip
    if done.returncode != 0:
        raise RuntimeError(f"{scenario} / {controller}: {done.stderr.strip().splitlines()[-1]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def bare_loop_s(model: mujoco.MjModel, seconds: float) -> float:
    data = mujoco.MjData(model)
    n = int(round(seconds / model.opt.timestep))
    start = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(model, data)
    return time.perf_counter() - start


def cablesim_loop_s(
    scenario: str, controller: str, seconds: float, trace: bool = True
) -> tuple[float, object]:
    """The loop as ``cablesim run`` drives it: with the trace sink (kept in memory), or alone."""
    sets = assignments(case_settings(scenario, controller))
    run = prepare(scenario, controller, seconds, sets=sets)
    sinks = [TraceSink(None, run.info())] if trace else []
    start = time.perf_counter()
    outcome = run.simulate(sinks)
    if outcome.error is not None:
        raise outcome.error
    return time.perf_counter() - start, run.model


def markdown(results: dict, repeats: int) -> list[str]:
    """The three tables: loop speed, start-up time, first tick."""

    def table(columns: list[str], rows: list[list[str]]) -> list[str]:
        return ["", "| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)] + [
            "| " + " | ".join(row) + " |" for row in rows
        ]

    loop, startup, first = results["loop"], results["startup"], results["first_tick"]
    return [
        f"Medians of {repeats} interleaved pairs (first tick: of {max(1, repeats // 2)} fresh processes).",
        *table(
            ["loop (scenario / controller)", "loop / bare `mj_step` speed", "aim", "loop (s)",
             "bare loop (s)"],
            [[k, f"{r['speed_ratio_median']:.2f}", ">= 0.7", f"{r['loop_s_median']:.3f}",
              f"{r['bare_mj_step_s_median']:.3f}"] for k, r in loop.items()],
        ),
        *table(
            ["start-up (whole process)", 'time / `python -c "import mujoco, numpy"`', "aim", "time (s)",
             "baseline (s)"],
            [[f"`{k}`", f"{r['time_ratio_median']:.2f}", "<= 1.3", f"{r['seconds_median']:.3f}",
              f"{r['import_mujoco_numpy_s_median']:.3f}"] for k, r in startup.items()],
        ),
        *table(
            ["first tick (scenario / controller)", "first tick / the next ten", "aim", "first tick (ms)",
             "the next ten's median (ms)", "median tick (ms)"],
            [[k, f"{r['ratio_median']:.2f}", "<= 3", f"{r['first_tick_ms_median']:.3f}",
              f"{r['next_ten_ms_median']:.3f}", f"{r['median_tick_ms_median']:.3f}"]
             for k, r in first.items()],
        ),
    ]  # fmt: skip


def process_s(cmd: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/bench", help="folder of machinery.json")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per loop run")
    args = parser.parse_args()
    results: dict = {"loop": {}, "startup": {}, "first_tick": {}}
    for scenario, controller, trace in LOOP_CASES:
        cablesim_loop_s(scenario, controller, 0.5)  # warm up: lazy imports, first solves
        ratios, loop_times, bare_times = [], [], []
        for _ in range(args.repeats):  # interleaved: the baseline is rerun beside each case
            loop_t, model = cablesim_loop_s(scenario, controller, args.seconds, trace)
            bare_t = bare_loop_s(model, args.seconds)
            loop_times.append(loop_t)
            bare_times.append(bare_t)
            ratios.append(bare_t / loop_t)
        results["loop"][f"{scenario} / {controller}{'' if trace else ' (no sinks)'}"] = {
            "loop_s_median": statistics.median(loop_times),
            "bare_mj_step_s_median": statistics.median(bare_times),
            "speed_ratio_median": statistics.median(ratios),
        }
    for name, cmd in STARTUP_CASES.items():
        ratios, times, base = [], [], []
        process_s(cmd)  # warm the file cache
        for _ in range(args.repeats):
            t_base = process_s(BASELINE)
            t_cmd = process_s(cmd)
            times.append(t_cmd)
            base.append(t_base)
            ratios.append(t_cmd / t_base)
        results["startup"][name] = {
            "seconds_median": statistics.median(times),
            "import_mujoco_numpy_s_median": statistics.median(base),
            "time_ratio_median": statistics.median(ratios),
        }
    for scenario, controller in FIRST_TICK_CASES:
        runs = [first_tick(scenario, controller) for _ in range(max(1, args.repeats // 2))]
        results["first_tick"][f"{scenario} / {controller}"] = {
            "first_tick_ms_median": statistics.median(r["first_ms"] for r in runs),
            "next_ten_ms_median": statistics.median(r["next_ms"] for r in runs),
            "median_tick_ms_median": statistics.median(r["median_ms"] for r in runs),
            "ratio_median": statistics.median(r["first_ms"] / r["next_ms"] for r in runs),
        }
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "machinery.json").write_text(json.dumps(results, indent=2))
    print(write_table("bench_machinery", markdown(results, args.repeats), out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
