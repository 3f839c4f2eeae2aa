"""Brachiation on the flexible power line, against its targets: the line's models measured in
physics steps per second on this machine (the taut string that ``task.line=flexible`` builds,
with the robot on it, beside the rigid line; MuJoCo's 1D ``flexcomp`` of the same span; and
the ``cable`` composite where this MuJoCo accepts it), then ``brachiation-powerline`` (60 s) at
its defaults and with the line's mass halved and doubled, a sag of 0.2 and 0.8 m, and a 20 N
gust: grasps, distance, obstacles, contacts, catches against the moving line, deflection and
the tick's compute.

    python scripts/bench_powerline.py --out OUT [--repeats 5] [--duration 60]

Writes ``OUT/bench_powerline.json`` and the table ``bench_powerline.md`` (docs/benchmarks).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_report import write_table  # noqa: E402

from cablesim.blas_threads import prefer_one_blas_thread  # noqa: E402

prefer_one_blas_thread()  # as `cablesim run` does

import cablesim  # noqa: E402
from cablesim.errors import CablesimError  # noqa: E402
from cablesim.robots.brachiation.adapter import BrachiationRobot  # noqa: E402
from cablesim.robots.brachiation.settings import BrachiationTask  # noqa: E402

STEPS = 4000
FLEXCOMP = """<mujoco><option timestep="0.0005" integrator="RK4"/><worldbody>
<flexcomp name="line" type="grid" count="{n} 1 1" spacing="{h} 1 1" pos="12 0 2" radius="0.01" dim="1"
 mass="{mass}"><edge stiffness="{k}" damping="{c}"/><pin id="0 {last}"/></flexcomp></worldbody></mujoco>"""
COMPOSITE = """<mujoco><extension><plugin plugin="mujoco.elasticity.cable"/></extension>
<option timestep="0.0005" integrator="RK4"/><worldbody>
<composite type="cable" curve="s" count="{n} 1 1" size="30" offset="-3 0 2" initial="none">
<plugin plugin="mujoco.elasticity.cable"><config key="bend" value="1e5"/><config key="twist" value="1e7"/>
</plugin><joint kind="main" damping="0.05"/><geom type="capsule" size="0.01" density="4775"/></composite>
</worldbody></mujoco>"""
VARIANTS = {
    "defaults": {},
    "mass / 2": {"task.line_mass_per_m": 0.75},
    "mass x 2": {"task.line_mass_per_m": 3.0},
    "sag 0.2 m": {"task.sag_m": 0.2},
    "sag 0.8 m": {"task.sag_m": 0.8},
    "gust 20 N": {"task.wind_gust": "20@10:2"},
}


def brachiation_model(task: BrachiationTask) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(BrachiationRobot.model_path(task)))
    BrachiationRobot.edit_spec(spec, task, None, None)
    return spec.compile()


def line_models() -> dict[str, mujoco.MjModel | str]:
    """Each candidate model of a 30 m span at 0.25 m (121 nodes), or why it did not compile."""
    task = BrachiationTask(line="flexible")
    span = task.span(2.0)
    n, h = span.segments + 1, span.h
    out: dict[str, mujoco.MjModel | str] = {
        "rigid line + robot": brachiation_model(BrachiationTask()),
        "taut string (task.line=flexible) + robot": brachiation_model(task),
    }
    texts = {
        "flexcomp, 1D (line alone)": FLEXCOMP.format(
            n=n, h=h, mass=span.mass_per_m * span.length, k=1e6, c=1.0, last=n - 1
        ),
        "cable composite + elasticity plugin (line alone)": COMPOSITE.format(n=n),
    }
    for name, xml in texts.items():
        try:
            out[name] = mujoco.MjModel.from_xml_string(xml)
        except ValueError as error:
            out[name] = str(error).splitlines()[0]
    return out


def steps_per_second(models: dict, repeats: int) -> dict[str, dict]:
    """Medians of ``repeats`` interleaved rounds of STEPS steps each."""
    times: dict[str, list[float]] = {k: [] for k, m in models.items() if not isinstance(m, str)}
    for _ in range(repeats):
        for name in times:
            model = models[name]
            data = mujoco.MjData(model)
            start = time.perf_counter()
            for _ in range(STEPS):
                mujoco.mj_step(model, data)
            times[name].append(STEPS / (time.perf_counter() - start))
    out = {}
    for name, model in models.items():
        if isinstance(model, str):
            out[name] = {"error": model}
        else:
            out[name] = {"nv": int(model.nv), "steps_per_s": float(np.median(times[name]))}
    return out


def closed_loop(settings: dict, duration: float) -> dict:
    try:
        run = cablesim.run("brachiation-powerline", settings=settings, duration=duration)
    except CablesimError as error:
        return {"error": str(error)}
    m = run.metrics
    keys = (
        "grasps", "forward_distance_m", "obstacles", "obstacles_passed", "obstacle_contacts",
        "catch_line_distance_max_m", "line_deflection_max_m", "line_energy_max_J",
        "controller_time_median_ms", "controller_time_p99_ms", "real_time_factor", "health",
    )  # fmt: skip
    return {k: m.get(k) for k in keys}


def table(results: dict, duration: float) -> list[str]:
    lines = [
        "The line's models, physics steps per second (median of interleaved repeats, 0.5 ms RK4 steps; "
        "the robot's loop needs 2000 a second for real time):",
        "",
        "| model | degrees of freedom | steps per second |",
        "|---|---|---|",
    ]
    for name, row in results["models"].items():
        if "error" in row:
            lines.append(f"| {name} | | not compiled: {row['error']} |")
        else:
            lines.append(f"| {name} | {row['nv']} | {row['steps_per_s']:.0f} |")
    lines += [
        "",
        f"`brachiation-powerline`, {duration:g} s, `swing-line` (targets: >= 40 strict forward grasps, every "
        "obstacle in reach passed with 0 contact steps, catches within 2 cm of the moving line, tick median "
        "<= 2 ms):",
        "",
        "| line | grasps | distance (m) | obstacles passed | contact steps | catch distance max (cm) | "
        "deflection max (cm) | line energy max (J) | tick median / p99 (ms) | x real time | health |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in results["runs"].items():
        if "error" in r:
            lines.append(f"| {name} | {r['error']} |" + " |" * 9)
            continue
        catch = r["catch_line_distance_max_m"]
        catch_cm = "-" if catch is None else f"{catch * 100:.1f}"
        lines.append(
            f"| {name} | {r['grasps']} | {r['forward_distance_m']:.1f} | {r['obstacles_passed']} of "
            f"{r['obstacles']} | {r['obstacle_contacts']} | {catch_cm} | "
            f"{r['line_deflection_max_m'] * 100:.1f} | {r['line_energy_max_J']:.1f} | "
            f"{r['controller_time_median_ms']:.1f} / {r['controller_time_p99_ms']:.1f} | "
            f"{r['real_time_factor']:.2f} | {r['health']['status']} |"
        )
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("runs/bench"))
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--duration", type=float, default=60.0)
    args = parser.parse_args()
    results: dict = {"models": steps_per_second(line_models(), args.repeats), "runs": {}}
    for name, settings in VARIANTS.items():
        print(f"brachiation-powerline, {name}", flush=True)
        results["runs"][name] = closed_loop(settings, args.duration)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_powerline.json").write_text(json.dumps(results, indent=2, default=str))
    print(write_table("bench_powerline", table(results, args.duration), args.out))


if __name__ == "__main__":
    main()
