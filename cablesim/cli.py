"""``cablesim`` command line: list, run, plot."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from cablesim.errors import CablesimError


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cablesim",
        description="Simulate a 6-cable robot and a brachiation robot in MuJoCo under MPC.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="name the scenarios and controllers")

    run = sub.add_parser("run", help="run a scenario headless and write its trace and metrics")
    run.add_argument("scenario")
    run.add_argument("--controller", help="controller plugin (default: the scenario's)")
    run.add_argument("--duration", type=float, help="simulated seconds (default: the scenario's)")
    run.add_argument("--out", default=None, help="output folder (default: runs/SCENARIO)")
    run.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                     help="override a setting: controller.KEY, plant.KEY, task.KEY or run.period")
    run.add_argument("--seed", type=int, default=0, help="seed of the plant perturbations")
    run.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
    return parser


def _cmd_list() -> int:
    from cablesim.registry import available_controllers, load_controller_class
    from cablesim.scenarios import SCENARIOS

    print("scenarios:")
    for s in SCENARIOS.values():
        print(f"  {s.name:24s} [{s.robot}, {s.duration:g} s, default {s.default_controller}] "
              f"{s.description}")
    print("controllers:")
    for name in sorted(available_controllers()):
        try:
            robot = load_controller_class(name).robot
        except CablesimError as exc:
            robot = f"unavailable: {exc}"
        print(f"  {name:24s} [{robot}]")
    return 0


def _cmd_run(args) -> int:
    from cablesim.loop import simulate
    from cablesim.scenarios import prepare
    from cablesim.sinks.trace import TraceSink

    run = prepare(args.scenario, args.controller, args.duration, args.sets, args.seed)
    out = Path(args.out) if args.out else Path("runs") / args.scenario
    trace = TraceSink(out, run.info())
    sinks = [trace]
    outcome = simulate(run.model, run.data, run.robot, run.controller, run.period,
                       run.duration, sinks)
    if not args.quiet:
        _print_summary(trace.metrics, out)
    if outcome.error is not None:
        raise outcome.error
    return 0


_SUMMARY_KEYS = (
    "scenario", "controller", "completed", "sim_time_s", "real_time_factor",
    "position_rms_m", "position_rms_settled_m", "position_max_settled_m", "orientation_rms_rad",
    "tension_requested_min_N", "tension_requested_max_N", "tension_violation_ticks",
    "tension_applied_min_N", "tension_applied_max_N",
    "grasps", "time_to_first_grasp_s", "forward_distance_m", "torque_max_abs_Nm",
    "joint_limit_excess_max_rad", "energy_J",
    "solve_time_median_ms", "solve_time_p99_ms", "solver_failures",
)


def _print_summary(metrics: dict, out: Path) -> None:
    for key in _SUMMARY_KEYS:
        if key in metrics:
            value = metrics[key]
            text = f"{value:.6g}" if isinstance(value, float) else str(value)
            print(f"  {key:28s} {text}")
    print(f"  {'written':28s} {out / 'trace.npz'}, {out / 'metrics.json'}")


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco

    mujoco.set_mju_user_warning(lambda msg: None)  # the loop turns MuJoCo warnings into errors
    args = _build_parser().parse_args(argv)
    try:
        if args.command == "list":
            return _cmd_list()
        if args.command == "run":
            return _cmd_run(args)
    except CablesimError as exc:
        print(f"cablesim: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. `cablesim list | head`
        sys.stdout = open(os.devnull, "w")
        return 0
    except KeyboardInterrupt:
        print("cablesim: interrupted", file=sys.stderr)
        return 130
    return 1


if __name__ == "__main__":
    sys.exit(main())
