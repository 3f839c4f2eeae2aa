"""``cablesim`` command line: list, run, plot."""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from cablesim.errors import CablesimError, RenderError
from cablesim.rendering import choose_gl_backend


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
    run.add_argument(
        "--set",
        dest="sets",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a setting: controller.KEY, plant.KEY, task.KEY or run.period",
    )
    run.add_argument("--seed", type=int, default=0, help="seed of the plant perturbations")
    run.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
    viz = run.add_argument_group("rerun (any combination)")
    viz.add_argument("--rerun", metavar="FILE.rrd", help="save a rerun recording")
    viz.add_argument("--rerun-spawn", action="store_true", help="open rerun's native viewer")
    viz.add_argument(
        "--rerun-connect",
        metavar="URL",
        help="stream to a running viewer, e.g. rerun+http://127.0.0.1:9876/proxy",
    )
    viz.add_argument(
        "--rerun-web", action="store_true", help="serve the web viewer on localhost and print its address"
    )
    viz.add_argument("--rerun-web-port", type=int, default=9090, help="web viewer port (9090)")
    viz.add_argument(
        "--rerun-grpc-port", type=int, default=9876, help="gRPC port of the served or spawned viewer (9876)"
    )
    viz.add_argument(
        "--no-rerun-prediction",
        action="store_true",
        help="do not draw the controller's predicted path each tick",
    )
    vid = run.add_argument_group("video (offscreen, MUJOCO_GL=egl with an osmesa fallback)")
    vid.add_argument("--video", metavar="FILE.mp4", help="render an H.264 video")
    vid.add_argument("--fps", type=float, default=30.0, help="frames per second (30)")
    vid.add_argument("--width", type=int, default=1280, help="frame width in pixels (1280)")
    vid.add_argument("--height", type=int, default=720, help="frame height in pixels (720)")
    vid.add_argument("--camera", help="model camera (default: workspace / track)")
    vid.add_argument("--no-overlay", action="store_true", help="no time and figures on frames")
    vid.add_argument(
        "--shadows",
        action="store_true",
        help="render shadows and reflections (about 3x slower on a CPU renderer)",
    )
    run.add_argument("--plots", action="store_true", help="write the figures into OUT/figures")

    plot = sub.add_parser("plot", help="write the figures of a run folder as PNGs")
    plot.add_argument("run_dir", help="a folder with trace.npz and metrics.json")
    plot.add_argument("--out", default=None, help="figure folder (default: RUN_DIR/figures)")
    return parser


def _cmd_list() -> int:
    from cablesim.registry import available_controllers, load_controller_class
    from cablesim.scenarios import all_scenarios

    print("scenarios:")
    for s in all_scenarios().values():
        print(f"  {s.name:24s} [{s.robot}, {s.duration:g} s, default {s.default_controller}] {s.description}")
    print("controllers:")
    for name in sorted(available_controllers()):
        try:
            robot = load_controller_class(name).robot
        except CablesimError as exc:
            robot = f"unavailable: {exc}"
        print(f"  {name:24s} [{robot}]")
    return 0


def _sinks(args, run) -> tuple[list, dict]:
    """The run's sinks beyond the trace: rerun, video, progress. A video that cannot open a GL
    context is dropped and its error kept (``extra["video_error"]``): the run still goes on."""
    extra: dict = {}
    sinks = []
    from cablesim.sinks.rerun_sink import RerunSink, RerunTargets

    targets = RerunTargets(
        Path(args.rerun) if args.rerun else None,
        args.rerun_spawn,
        args.rerun_connect,
        args.rerun_web,
        args.rerun_web_port,
        args.rerun_grpc_port,
        prediction=not args.no_rerun_prediction,
    )
    if targets.any():
        extra["rerun"] = RerunSink(targets, run.info(), announce=lambda m: print(m, flush=True))
        sinks.append(extra["rerun"])
    if args.video:
        from cablesim.sinks.video import VideoSettings, VideoSink

        settings = VideoSettings(
            Path(args.video),
            args.fps,
            args.width,
            args.height,
            args.camera,
            overlay=not args.no_overlay,
            shadows=args.shadows,
        )
        video = VideoSink(settings, run.info())
        try:
            choose_gl_backend(announce=lambda m: print(m, file=sys.stderr))
            video.prepare(run.model, run.robot.display)
            extra["video"] = video
            sinks.append(video)
        except RenderError as exc:
            extra["video_error"] = exc
    from cablesim.sinks.progress import ProgressSink

    if not args.quiet and ProgressSink.wanted():
        sinks.append(ProgressSink())
    return sinks, extra


def _cmd_run(args) -> int:
    from cablesim.loop import simulate
    from cablesim.scenarios import prepare
    from cablesim.sinks.trace import TraceSink

    run = prepare(args.scenario, args.controller, args.duration, args.sets, args.seed)
    out = Path(args.out) if args.out else Path("runs") / args.scenario
    trace = TraceSink(out, run.info())
    sinks, extra = _sinks(args, run)
    rerun_sink = extra.get("rerun")
    try:
        outcome = simulate(
            run.model, run.data, run.robot, run.controller, run.period, run.duration, [trace, *sinks]
        )
        _report(args, trace, extra, out, outcome)
        if outcome.error is not None:
            raise outcome.error
        if "video_error" in extra:
            raise RenderError(f"{extra['video_error']} (the trace and metrics were written)")
        if rerun_sink is not None and rerun_sink.web_url and sys.stdout.isatty():
            print(f"serving the recording at {rerun_sink.web_url}; Ctrl+C to stop", flush=True)
            while rerun_sink.web_process.poll() is None:
                time.sleep(0.5)
    finally:
        if rerun_sink is not None:
            rerun_sink.shutdown()
    return 0


def _report(args, trace, extra, out: Path, outcome) -> None:
    if not args.quiet:
        _print_summary(trace.metrics, out)
        if "video" in extra:
            video = extra["video"]
            fps = video.frames / video.render_s if video.render_s > 0 else float("nan")
            print(f"  {'video':28s} {args.video} ({video.frames} frames, {fps:.1f} rendered/s)")
        if args.rerun:
            print(f"  {'rerun recording':28s} {args.rerun}")
    if args.plots and outcome.ticks >= 2:
        from cablesim.figures import write_figures

        paths = write_figures(out)
        if not args.quiet:
            print(f"  {'figures':28s} {', '.join(str(p) for p in paths)}")


def _cmd_plot(args) -> int:
    from cablesim.figures import write_figures

    for path in write_figures(args.run_dir, args.out):
        print(path)
    return 0


_SUMMARY_KEYS = (
    "scenario",
    "controller",
    "completed",
    "sim_time_s",
    "real_time_factor",
    "position_rms_m",
    "position_rms_settled_m",
    "position_max_settled_m",
    "orientation_rms_rad",
    "tension_requested_min_N",
    "tension_requested_max_N",
    "tension_violation_ticks",
    "tension_applied_min_N",
    "tension_applied_max_N",
    "grasps",
    "time_to_first_grasp_s",
    "forward_distance_m",
    "torque_max_abs_Nm",
    "joint_limit_excess_max_rad",
    "energy_J",
    "controller_time_median_ms",
    "controller_time_p99_ms",
    "solver_failures",
)


def _print_summary(metrics: dict, out: Path) -> None:
    for key in _SUMMARY_KEYS:
        if key in metrics:
            value = metrics[key]
            text = f"{value:.6g}" if isinstance(value, float) else str(value)
            print(f"  {key:28s} {text}")
    print(f"  {'written':28s} {out / 'trace.npz'}, {out / 'metrics.json'}")


def main(argv: list[str] | None = None) -> int:
    args = _build_parser().parse_args(argv)
    try:
        os.environ.setdefault("MUJOCO_GL", "egl")
        if getattr(args, "video", None):  # MuJoCo reads MUJOCO_GL on its first import
            try:
                choose_gl_backend(announce=lambda m: print(m, file=sys.stderr))
            except RenderError:
                pass  # reported after the run, whose results are still written
        import mujoco

        mujoco.set_mju_user_warning(lambda msg: None)  # the loop turns bad states into errors
        if args.command == "list":
            return _cmd_list()
        if args.command == "run":
            return _cmd_run(args)
        if args.command == "plot":
            return _cmd_plot(args)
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
