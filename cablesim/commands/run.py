"""``cablesim run SCENARIO``: a run headless, its trace and metrics; rerun, video, figures on
request (the sinks: :mod:`cablesim.commands.run_sinks`)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from cablesim import interrupt
from cablesim.commands.common import (
    EXIT_RUN_FAILED,
    EXIT_UNHEALTHY,
    finite,
    port,
    scenario_arguments,
    seed_number,
    set_option,
    settings,
)
from cablesim.commands.run_sinks import check_sink_options, sink_factories
from cablesim.errors import RenderError, RunInterrupted

NAME = "run"


def add_parser(sub) -> None:
    run = sub.add_parser(NAME, help="run a scenario headless and write its trace and metrics")
    scenario_arguments(run, "simulated seconds (default: the scenario's)")
    run.add_argument("--out", default=None, help="output folder (default: runs/SCENARIO)")
    set_option(run, "override a setting (see `cablesim settings SCENARIO`)")
    run.add_argument("--seed", type=seed_number, default=0, help="seed of the random plant perturbations")
    run.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
    run.add_argument(
        "--force",
        action="store_true",
        help="replace --out even with a failed run, or when it holds other files",
    )
    run.add_argument("--strict", action="store_true", help="exit 3 unless the run's health is ok")
    _viewer_options(run)
    _video_options(run)
    run.add_argument("--plots", action="store_true", help="write the figures into OUT/figures")


def _viewer_options(run) -> None:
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
    viz.add_argument("--rerun-web-port", type=port, help="web viewer port (9090)")
    viz.add_argument("--rerun-grpc-port", type=port, help="gRPC port of the served or spawned viewer (9876)")
    viz.add_argument(
        "--no-rerun-prediction",
        action="store_true",
        help="do not draw the controller's predicted path each tick",
    )


def _video_options(run) -> None:
    vid = run.add_argument_group("video (offscreen, MUJOCO_GL=egl with an osmesa fallback)")
    vid.add_argument("--video", metavar="FILE.mp4", help="render an H.264 video")
    vid.add_argument("--fps", type=finite, help="frames per second (30)")
    vid.add_argument("--width", type=int, help="frame width in pixels (1280)")
    vid.add_argument("--height", type=int, help="frame height in pixels (720)")
    vid.add_argument("--camera", help="model camera (default: the robot's)")
    vid.add_argument("--no-overlay", action="store_true", help="no time and figures on frames")
    vid.add_argument(
        "--shadows",
        action="store_true",
        help="render shadows and reflections (about 3x slower on a CPU renderer)",
    )


def execute(args) -> int:
    from cablesim import api
    from cablesim.outputs import check_file

    check_sink_options(args)
    out = Path(args.out) if args.out else Path("runs") / args.scenario
    for flag, path in (("--video", args.video), ("--rerun", args.rerun)):
        if path:
            check_file(Path(path), flag)
    sets = settings(args.sets)
    extra: dict = {}
    try:
        with interrupt.handle_signals():  # a stop while it prepares ends the run after its first tick
            prepared = api.prepare(
                args.scenario,
                controller=args.controller,
                duration=args.duration,
                settings=sets,
                seed=args.seed,
            )
            run = api.run(
                prepared, out=out, sinks=sink_factories(args, extra), figures=args.plots, force=args.force
            )
            stopped = _outcome(args, run, extra)
            if stopped is not None:
                return stopped
            _serve_web_viewer(extra.get("rerun"))
    finally:
        if extra.get("rerun") is not None:
            extra["rerun"].shutdown()
    health = run.health["status"]
    if health == "failed" or (args.strict and health != "ok"):
        print(f"cablesim: run health {health}: {'; '.join(run.health['reasons'])}", file=sys.stderr)
        return EXIT_UNHEALTHY
    return 0


def _outcome(args, run, extra) -> int | None:
    """The summary; the exit status of a run that stopped midway (None: it ran to its end)."""
    where = run.folder
    report(args, run, extra, where)
    if isinstance(run.error, RunInterrupted):
        print(f"cablesim: {run.error} (the trace and metrics are in {where})", file=sys.stderr)
        return 128 + run.error.signum
    if run.error is not None:
        print(f"cablesim: error: {run.error} (the trace and metrics are in {where})", file=sys.stderr)
        return EXIT_RUN_FAILED
    if "video_error" in extra:
        raise RenderError(f"{extra['video_error']} (the trace and metrics were written)")
    return None


def _serve_web_viewer(rerun_sink) -> None:
    """With --rerun-web on a terminal: serve the recording until Ctrl+C."""
    if rerun_sink is not None and rerun_sink.web_url and sys.stdout.isatty():
        print(f"serving the recording at {rerun_sink.web_url}; Ctrl+C to stop", flush=True)
        while rerun_sink.web_process.poll() is None and interrupt.requested() is None:
            time.sleep(0.2)


def report(args, run, extra, where: Path) -> None:
    if args.quiet:
        return
    print_summary(run.metrics, where)
    if "video" in extra:
        video = extra["video"]
        fps = video.frames / video.render_s if video.render_s > 0 else float("nan")
        print(f"  {'video':28s} {args.video} ({video.frames} frames, {fps:.1f} rendered/s)")
    if args.rerun:
        print(f"  {'rerun recording':28s} {args.rerun}")
    if run.figures:
        print(f"  {'figures':28s} {', '.join(str(p) for p in run.figures)}")


LEADING_KEYS = ("scenario", "controller", "completed", "sim_time_s", "real_time_factor")
TRAILING_KEYS = ("controller_time_median_ms", "controller_time_p99_ms", "solver_failures")


def print_summary(metrics: dict, where: Path) -> None:
    """The loop's figures around the robot's own summary keys."""
    from cablesim.robots import load_robot

    robot_keys = load_robot(metrics["robot"]).summary_keys if metrics.get("robot") else ()
    if metrics.get("error"):
        print(f"  {'stopped':28s} {metrics['error']}")
    for key in (*LEADING_KEYS, *robot_keys, *TRAILING_KEYS):
        if key in metrics:
            value = metrics[key]
            text = f"{value:.6g}" if isinstance(value, float) else str(value)
            print(f"  {key:28s} {text}")
    health = metrics["health"]
    reasons = f" ({'; '.join(health['reasons'])})" if health["reasons"] else ""
    print(f"  {'health':28s} {health['status']}{reasons}")
    print(f"  {'written':28s} {where / 'trace.npz'}, {where / 'metrics.json'}")
