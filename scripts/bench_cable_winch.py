"""Elastic cables on motor winches, against their targets: the closed loops (``iol-lmpc`` on
``cable-seed``, ``cable-ipanema2``, ``cable-cogiro``, ``cable-robocrane`` and ``cable-tour``,
the IPAnema cables and ten times softer ones: settled RMS, slack, requests outside the bounds,
how closely the load cells follow the requests); the sensing loop from the encoders (network +
Newton FK, 0.1 mm of length noise) with the stretch corrected from the measured or the
requested tensions, or not; each cable controller on ever softer cables; and the inner tension
loop's step response with the platform held at its start (rise time, overshoot, settling),
against the bandwidth its gains give.

    python scripts/bench_cable_winch.py --out OUT

Writes ``OUT/bench_cable_winch.json`` and the table ``bench_cable_winch.md`` (docs/benchmarks).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from cablesim.blas_threads import prefer_one_blas_thread

prefer_one_blas_thread()  # as `cablesim run` does, before numpy loads

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_report import write_table  # noqa: E402

import cablesim  # noqa: E402
from cablesim.errors import CablesimError  # noqa: E402
from cablesim.robots.cable import CablePlant, CableRobot, winch  # noqa: E402
from cablesim.robots.cable.settings import CableTask, edit_plant  # noqa: E402

MOTOR = {"plant.cable_model": "elastic", "plant.winch": "motor"}
SENSING = {**MOTOR, "task.sensing": "lengths", "task.fk": "network+newton", "plant.length_noise": 1e-4}
LOOPS = ("cable-seed", "cable-ipanema2", "cable-cogiro", "cable-robocrane", "cable-tour")
EA_SCALES = (1.0, 0.1)
CORRECTIONS = ("measured", "requested", "off")
CONTROLLERS = ("iol-lmpc", "iol-pd", "ctc-tdqp")
SOFTER = (1.0, 0.1, 0.01, 1e-3, 1e-4)  # EA scales of the softness study
STEPS_N = (10.0, -10.0, 40.0)  # tension steps on cable 1, from its start tension
STEP_S = 0.05
TARGET_RMS_M, TARGET_SENSING_M = 5e-4, 1e-3


def closed_loop(scenario: str, settings: dict, controller: str | None = None) -> dict:
    try:
        run = cablesim.run(scenario, controller=controller, settings=settings)
    except CablesimError as error:  # reported, not hidden: the row says why
        return {"error": str(error)}
    m = run.metrics
    return {
        "settled_rms_m": m["position_rms_settled_m"],
        "settled_max_m": m["position_max_settled_m"],
        "slack_ticks": m["slack_ticks"],
        "violations": m["tension_violation_ticks"],
        "tracking_rms_N": m["tension_tracking_rms_settled_N"],
        "tracking_max_N": m["tension_tracking_max_settled_N"],
        "stretch_max_m": m["stretch_max_m"],
        "stretch_pose_error_max_m": m["stretch_pose_error_max_m"],
        "health": run.health["status"],
        "real_time_factor": m["real_time_factor"],
        "completed": m["completed"],
        "stopped": m["error"],
        "sim_time_s": m["sim_time_s"],
    }


def step_response(ea_scale: float, step: float) -> dict:
    """The seed robot held at its start, every cable at its start tension; cable 1's request
    steps by ``step`` at t = 0. The load cell's tension against time."""
    plant = CablePlant(cable_model="elastic", winch="motor", ea_scale=ea_scale)
    spec = CableRobot.model_spec(plant=plant)
    edit_plant(spec, plant, np.random.default_rng(0))
    model = spec.compile()
    data = mujoco.MjData(model)
    robot = CableRobot(model, CableTask(), plant)
    robot.reset(data)
    drive = robot.drive
    held_q, held_v = data.qpos[:7].copy(), np.zeros(6)
    start = drive.tensions(data).copy()
    request = start.copy()
    request[0] += step
    data.ctrl[drive.request] = request
    t, tension = [], []
    for _ in range(round(STEP_S / model.opt.timestep)):
        drive.before_step(data)
        mujoco.mj_step(model, data)
        data.qpos[:7], data.qvel[:6] = held_q, held_v  # held: an infinitely heavy platform
        mujoco.mj_forward(model, data)
        t.append(data.time)
        tension.append(drive.tensions(data)[0])
    t_arr, y = np.array(t), (np.array(tension) - start[0]) / step  # 0 -> 1
    rise = t_arr[np.argmax(y >= 0.9)] - t_arr[np.argmax(y >= 0.1)]
    outside = np.nonzero(np.abs(y - 1.0) > 0.02)[0]
    settle = float(t_arr[outside[-1] + 1]) if outside.size and outside[-1] + 1 < t_arr.size else math.nan
    w = drive.winches
    mass = w.inertia[0] / w.radius[0] ** 2
    c = drive.damping[0] / drive.paid_out(data.qpos[drive.qadr])[0]
    return {
        "ea_scale": ea_scale,
        "step_N": step,
        "start_N": float(start[0]),
        "rise_s": float(rise),
        "overshoot": float(max(0.0, y.max() - 1.0)),
        "settle_2pc_s": settle,
        "final_error_N": float(abs(y[-1] - 1.0) * abs(step)),
        "bandwidth_hz": c * (1 + winch.TENSION_KP) / mass / (2 * math.pi),
    }


def status(row: dict) -> str:
    """A run's health, or where and why it stopped."""
    return row["health"] if row["completed"] else f"stopped at {row['sim_time_s']:.2f} s: {row['stopped']}"


def mm(value) -> str:
    return "-" if value is None else f"{value * 1e3:.3f}"


def table(results: dict) -> list[str]:
    lines = [
        "Elastic cables on motor winches (`plant.cable_model=elastic`, `plant.winch=motor`), `iol-lmpc`, "
        "true pose. EA x 1 is IPAnema's cable (Tempel et al. 2015), EA x 0.1 ten times softer. Target: "
        "settled RMS <= 0.5 mm, 0 requests outside the bounds, no slack.",
        "",
        "| scenario | EA | settled RMS / max (mm) | slack ticks | requests outside | load cell - request, "
        "RMS / max (N) | stretch max (mm) | pose error if the stretch were ignored (mm) | x real time |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in results["loops"]:
        if "error" in row:
            lines.append(f"| `{row['scenario']}` | x {row['ea_scale']:g} | refused: {row['error']} |||||||")
            continue
        lines.append(
            f"| `{row['scenario']}` | x {row['ea_scale']:g} | {mm(row['settled_rms_m'])} / "
            f"{mm(row['settled_max_m'])} | {row['slack_ticks']} | {row['violations']} | "
            f"{row['tracking_rms_N']:.3f} / {row['tracking_max_N']:.2f} | {mm(row['stretch_max_m'])} | "
            f"{mm(row['stretch_pose_error_max_m'])} | {row['real_time_factor']:.2f} |"
        )
    lines += [
        "",
        "The sensing loop from the encoders (`task.sensing=lengths`, `task.fk=network+newton`, "
        "`plant.length_noise=0.0001`) on motor winches, the stretch corrected from the load cells "
        "(`measured`), from the requests, or not at all. Target with the correction: <= 1 mm.",
        "",
        "| scenario | stretch correction | settled RMS / max (mm) | slack ticks | pose error if the stretch "
        "were ignored, max (mm) | health |",
        "|---|---|---|---|---|---|",
    ]
    for row in results["sensing"]:
        if "error" in row:
            lines.append(f"| `{row['scenario']}` | `{row['correction']}` | refused: {row['error']} ||||")
            continue
        lines.append(
            f"| `{row['scenario']}` | `{row['correction']}` | {mm(row['settled_rms_m'])} / "
            f"{mm(row['settled_max_m'])} | {row['slack_ticks']} | {mm(row['stretch_pose_error_max_m'])} | "
            f"{status(row)} |"
        )
    lines += [
        "",
        "Softer cables: each cable controller on `cable-seed` with motor winches, EA scaled on the plant "
        "(`plant.ea_scale`; the controllers' model has no stretch). Each cell: settled RMS (mm), slack "
        "ticks (a cable slack while asked to pull above its lower bound), requests outside the bounds.",
        "",
        "| controller | " + " | ".join(f"EA x {scale:g}" for scale in SOFTER) + " |",
        "|---|" + "---|" * len(SOFTER),
    ]
    for controller in CONTROLLERS:
        cells = []
        for scale in SOFTER:
            row = results["softer"][f"{controller}@{scale:g}"]
            if "error" in row:
                cells.append(f"refused: {row['error']}")
            elif not row["completed"]:
                cells.append(status(row))
            else:
                cells.append(f"{mm(row['settled_rms_m'])}, {row['slack_ticks']}, {row['violations']}")
        lines.append(f"| `{controller}` | " + " | ".join(cells) + " |")
    lines += [
        "",
        f"The tension loop's step response: the seed robot held at its start, cable 1's request stepped at "
        f"t = 0, {STEP_S * 1e3:g} ms recorded (gains Kp = {winch.TENSION_KP:g}, Ki = {winch.TENSION_KI:g}/s, "
        f"Kv = {winch.SPEED_KV:g} N s/m; the bandwidth c (1 + Kp) / M of the module's docstring).",
        "",
        "| EA | step (N) | from (N) | rise 10-90 % (ms) | overshoot | settled to 2 % after (ms) | error at "
        f"{STEP_S * 1e3:g} ms (N) | bandwidth (Hz) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in results["steps"]:
        settle = "-" if math.isnan(s["settle_2pc_s"]) else f"{s['settle_2pc_s'] * 1e3:.1f}"
        lines.append(
            f"| x {s['ea_scale']:g} | {s['step_N']:+g} | {s['start_N']:.1f} | {s['rise_s'] * 1e3:.2f} | "
            f"{100 * s['overshoot']:.1f} % | {settle} | {s['final_error_N']:.3f} | {s['bandwidth_hz']:.0f} |"
        )
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("runs/bench"))
    args = parser.parse_args()
    results: dict = {"loops": [], "sensing": [], "steps": []}
    for scenario in LOOPS:
        for scale in EA_SCALES:
            print(f"{scenario} EA x {scale:g}", flush=True)
            row = closed_loop(scenario, {**MOTOR, "plant.ea_scale": scale})
            results["loops"].append({"scenario": scenario, "ea_scale": scale, **row})
    for scenario in ("cable-seed", "cable-ipanema2"):
        for correction in CORRECTIONS:
            print(f"{scenario} sensing, correction {correction}", flush=True)
            row = closed_loop(scenario, {**SENSING, "task.stretch_correction": correction})
            results["sensing"].append({"scenario": scenario, "correction": correction, **row})
    results["softer"] = {}
    for controller in CONTROLLERS:
        for scale in SOFTER:
            print(f"cable-seed {controller} EA x {scale:g}", flush=True)
            row = closed_loop("cable-seed", {**MOTOR, "plant.ea_scale": scale}, controller)
            results["softer"][f"{controller}@{scale:g}"] = row
    for scale in EA_SCALES:
        for step in STEPS_N:
            results["steps"].append(step_response(scale, step))
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_cable_winch.json").write_text(json.dumps(results, indent=2))
    print(write_table("bench_cable_winch", table(results), args.out))


if __name__ == "__main__":
    main()
