"""Why the paper-like brachiation robot (``models/brachiation_paper.xml``) has the parameters it
has, against the default robot: the shoulder torque gravity asks for in the paper's poses, the
largest free-arm angle 30 N m can hold, and the natural periods of the hanging robot.

    python scripts/paper_robot.py --out OUT

Writes ``OUT/paper_robot.json`` and the table ``paper_robot.md`` (docs/benchmarks)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import mujoco
import numpy as np

from cablesim.robots.brachiation import BrachiationRobot, BrachiationTask
from cablesim.robots.brachiation.dynamics import BrachiationModel, gravity, mass_matrix
from cablesim.robots.brachiation.settings import SIM1_THETA, SIM2_THETA

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_report import write_table  # noqa: E402

HANGING = np.array([-np.pi / 2, 0.0, 0.0])  # every link straight down


def figures(robot_model: str) -> dict:
    path = BrachiationRobot.model_path(BrachiationTask(robot_model=robot_model))
    model = BrachiationModel.from_model(mujoco.MjModel.from_xml_path(str(path)))
    chain, u_max = model.chains[1], model.torque_max
    arm_weight_torque = chain.m2 * chain.g * chain.r2  # the free arm held horizontal
    held = float(np.degrees(np.arcsin(min(1.0, u_max / arm_weight_torque))))
    # passive small oscillations about the hanging pose: D th'' + K th = 0, K = dG/dth
    eps = 1e-6
    stiffness = np.column_stack(
        [
            (gravity(chain, HANGING + eps * e) - gravity(chain, HANGING - eps * e)) / (2 * eps)
            for e in np.eye(3)
        ]
    )
    rates = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(mass_matrix(chain, HANGING), stiffness)).real))
    return {
        "robot": robot_model,
        "arms_m_kg": (chain.l1, chain.m1),
        "body_m_kg": (2 * chain.r3, chain.m3),
        "friction": chain.damping,
        "free_arm_horizontal_Nm": arm_weight_torque,
        "free_arm_held_deg": held,
        "sim1_pose_Nm": float(gravity(chain, np.array(SIM1_THETA))[1]),
        "sim2_pose_Nm": float(gravity(chain, np.array(SIM2_THETA))[1]),
        "periods_s": [float(2 * np.pi / w) for w in rates],
        "torque_max_Nm": u_max,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, type=Path)
    args = parser.parse_args()
    rows = [figures("default"), figures("paper")]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "paper_robot.json").write_text(json.dumps(rows))
    lines = [
        "Gravity against the 30 N m motor, from the analytic model of each shipped MJCF: the "
        "shoulder torque G2 of eq. (1) that holds a pose, the largest angle from hanging at which "
        "the motor can hold the free arm, and the periods of the passive hanging robot's three "
        "modes (motor off, small swings).",
        "",
        "| robot | arms | body | Fv pivot / shoulder / body joint | free arm horizontal "
        "| free arm held at most | sim-1 pose | sim-2 pose | hanging periods |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        (la, ma), (lb, mb), fv = r["arms_m_kg"], r["body_m_kg"], r["friction"]
        periods = ", ".join(f"{p:.2f}" for p in r["periods_s"])
        lines.append(
            f"| {r['robot']} | {la:g} m, {ma:g} kg | {lb:g} m, {mb:g} kg "
            f"| {fv[0]:g} / {fv[1]:g} / {fv[2]:g} N m s/rad "
            f"| {r['free_arm_horizontal_Nm']:.1f} N m | {r['free_arm_held_deg']:.0f} deg from hanging "
            f"| {abs(r['sim1_pose_Nm']):.1f} N m | {abs(r['sim2_pose_Nm']):.1f} N m | {periods} s |"
        )
    print(write_table("paper_robot", lines, args.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
