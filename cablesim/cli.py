"""``cablesim`` command line: list, run, plot, settings, workspace, train-fk, sweep, robustness.
Each command parses its arguments, calls one function of the Python API (:mod:`cablesim.api`)
and prints.

Exit statuses (docs/reliability.md, "Exit statuses"): 0 done; 1 the run failed midway (its trace is kept);
2 bad input or an output that cannot be written (nothing ran); 3 health ``failed``, or
``degraded`` with ``--strict``; 128 + N stopped by signal N (130 SIGINT, 143 SIGTERM).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

from cablesim import interrupt
from cablesim.blas_threads import prefer_one_blas_thread
from cablesim.errors import (
    CablesimError,
    RenderError,
    RunInterrupted,
    SettingsError,
    SweepInterrupted,
)

EXIT_RUN_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_UNHEALTHY = 3
VIDEO_DEFAULTS = {"fps": 30.0, "width": 1280, "height": 720}
RERUN_DEFAULTS = {"rerun_web_port": 9090, "rerun_grpc_port": 9876}


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage block), exit status 2."""

    def error(self, message: str):
        sys.stderr.write(f"cablesim: error: {message}\n")
        sys.exit(EXIT_BAD_INPUT)


def _finite(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def _seed(text: str) -> int:
    value = int(text)
    if not 0 <= value < 2**32:
        raise argparse.ArgumentTypeError(f"{text} is not in [0, 2^32)")
    return value


def _port(text: str) -> int:
    value = int(text)
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"{text} is not a port in [1, 65535]")
    return value


def _build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="cablesim",
        description="Simulate tendon-actuated and constraint-switched robots in MuJoCo under MPC "
        "(`cablesim list` names the installed scenarios and controllers).",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="name the scenarios and controllers")

    run = sub.add_parser("run", help="run a scenario headless and write its trace and metrics")
    run.add_argument("scenario")
    run.add_argument("--controller", help="controller plugin (default: the scenario's)")
    run.add_argument("--duration", type=_finite, help="simulated seconds (default: the scenario's)")
    run.add_argument("--out", default=None, help="output folder (default: runs/SCENARIO)")
    _set_option(run, "override a setting (see `cablesim settings SCENARIO`)")
    run.add_argument("--seed", type=_seed, default=0, help="seed of the random plant perturbations")
    run.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
    run.add_argument(
        "--force",
        action="store_true",
        help="replace --out even with a failed run, or when it holds other files",
    )
    run.add_argument("--strict", action="store_true", help="exit 3 unless the run's health is ok")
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
    viz.add_argument("--rerun-web-port", type=_port, help="web viewer port (9090)")
    viz.add_argument("--rerun-grpc-port", type=_port, help="gRPC port of the served or spawned viewer (9876)")
    viz.add_argument(
        "--no-rerun-prediction",
        action="store_true",
        help="do not draw the controller's predicted path each tick",
    )
    vid = run.add_argument_group("video (offscreen, MUJOCO_GL=egl with an osmesa fallback)")
    vid.add_argument("--video", metavar="FILE.mp4", help="render an H.264 video")
    vid.add_argument("--fps", type=_finite, help="frames per second (30)")
    vid.add_argument("--width", type=int, help="frame width in pixels (1280)")
    vid.add_argument("--height", type=int, help="frame height in pixels (720)")
    vid.add_argument("--camera", help="model camera (default: the robot's)")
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
    plot.add_argument(
        "--paper",
        action="store_true",
        help="draw the run as its paper's figures (brachiation: paper 001 Figs. 3-9, switches marked)",
    )

    settings = sub.add_parser("settings", help="list every --set key of a scenario's run")
    settings.add_argument("scenario")
    settings.add_argument("--controller", help="controller plugin (default: the scenario's)")

    ws = sub.add_parser(
        "workspace",
        help="wrench-feasible workspace of a cable robot: where tensions in [0, umax] hold the platform",
    )
    ws.add_argument(
        "scenario", nargs="?", help="a scenario of a robot with the analysis (default: the first)"
    )
    ws.add_argument(
        "--orientation",
        type=_floats(3),
        default=(0.0, 0.0, 0.0),
        metavar="R,P,Y",
        help="fixed platform orientation, Z-Y-X Euler angles in rad (default: level)",
    )
    ws.add_argument(
        "--wrench",
        type=_floats(6),
        default=(0.0,) * 6,
        metavar="FX,FY,FZ,MX,MY,MZ",
        help="extra external wrench on the platform besides gravity (N, N m)",
    )
    ws.add_argument(
        "--resolution", type=int, metavar="M", help="M x M x M grid cells (40; 16 with --failed-cable)"
    )
    ws.add_argument(
        "--failed-cable", type=int, metavar="I",
        help="the post-failure workspace: where the other cables can hold the platform at rest",
    )  # fmt: skip
    ws.add_argument(
        "--max-tilt", type=float, default=15.0, metavar="DEG",
        help="with --failed-cable: the largest tilt of those orientations (15 deg)",
    )  # fmt: skip
    _set_option(ws, "override a task setting (e.g. task.umax=50)")
    ws.add_argument("--rerun", metavar="FILE.rrd", help="also save the feasible cells as a rerun recording")
    ws.add_argument("--out", required=True, help="output folder (workspace.json and figures)")

    sw = sub.add_parser(
        "sweep", help="run a scenario over a grid of settings and seeds; one table row per run"
    )
    sw.add_argument("scenario")
    sw.add_argument("--controller", help="controller plugin (default: the scenario's)")
    sw.add_argument(
        "--duration", type=_finite, help="simulated seconds of each run (default: the scenario's)"
    )
    sw.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="KEY=SPEC",
        required=True,
        help="a list 8,10,12; a range LOW:HIGH:COUNT or log:LOW:HIGH:COUNT; a draw "
        "uniform:LOW:HIGH or loguniform:LOW:HIGH (with --samples)",
    )
    _set_option(sw, "a fixed setting of every run")
    sw.add_argument("--samples", type=int, help="random draws of the uniform / loguniform keys")
    sw.add_argument("--seeds", type=int, default=1, help="seeds 0..N-1 per case (1)")
    _backend_options(sw)
    sw.add_argument("--keep-traces", action="store_true", help="keep each run's trace in OUT/traces/RUN_ID")
    sw.add_argument("--out", required=True, help="output folder; rerunning the same command resumes it")

    rb = sub.add_parser("robustness", help="score controllers on a fixed battery of disturbances")
    rb.add_argument("scenario")
    rb.add_argument(
        "--controller",
        dest="controllers",
        action="append",
        default=None,
        metavar="NAME",
        help="a controller to score (repeatable; default: the robot's set)",
    )
    rb.add_argument("--duration", type=_finite, help="simulated seconds of each run (default: the robot's)")
    rb.add_argument("--seeds", type=int, default=2, help="seeds per case (2)")
    rb.add_argument("--categories", help="comma-separated subset of the battery's categories")
    _backend_options(rb)
    rb.add_argument("--out", required=True, help="output folder; rerunning the same command resumes it")

    fk = sub.add_parser("train-fk", help="train the forward-kinematics network of a scenario's task")
    fk.add_argument("scenario", nargs="?", help="a scenario of a robot with FK training (default: the first)")
    fk.add_argument("--samples", type=int, help="training poses (task.fk_samples)")
    fk.add_argument("--layers", help="hidden layer sizes, e.g. 64,64 (task.fk_layers)")
    fk.add_argument("--seed", type=_seed, help="seed of the poses and the weights (task.fk_seed)")
    fk.add_argument("--iterations", type=int, help="L-BFGS iterations (task.fk_iterations)")
    _set_option(fk, "override a task setting (the workspace box: task.fk_span, task.fk_margin, ...)")
    fk.add_argument("--retrain", action="store_true", help="train even when the cache holds the network")
    fk.add_argument("--quiet", action="store_true", help="no progress bar")
    return parser


def _set_option(parser, help: str) -> None:
    parser.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE", help=help)


def _backend_options(parser) -> None:
    parser.add_argument(
        "--workers", type=int, default=os.cpu_count() or 1, help="parallel runs (the CPU count)"
    )
    parser.add_argument(
        "--backend",
        choices=("local", "ray"),
        default="local",
        help="local process pool, or Ray tasks (pip install 'cablesim[ray]')",
    )
    parser.add_argument("--address", help="with --backend ray: a running cluster, e.g. 127.0.0.1:6379")


def _floats(n: int):
    def parse(text: str) -> tuple[float, ...]:
        try:
            values = tuple(float(v) for v in text.split(","))
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {n} comma-separated numbers") from None
        if len(values) != n or not all(math.isfinite(v) for v in values):
            raise argparse.ArgumentTypeError(f"{text!r} is not {n} comma-separated finite numbers")
        return values

    return parse


def _cmd_list() -> int:
    from cablesim import api

    print("scenarios:")
    for sc in api.scenarios().values():
        where = f"[{sc.robot}, {sc.duration:g} s, default {sc.default_controller}]"
        print(f"  {sc.name:24s} {where} {sc.description}")
    print("controllers:")
    for name, robot in api.controllers().items():
        print(f"  {name:24s} [{robot}]")
    return 0


def _cmd_settings(args) -> int:
    from cablesim import api

    listing = api.settings(args.scenario, args.controller)
    print(f"scenario {listing['scenario']}, robot {listing['robot']}, controller {listing['controller']}")
    print(f"{'key':32s} {'value':>20s}  {'unit':10s} {'allowed':28s} meaning")
    for row in listing["rows"]:
        cells = (
            f"{row['key']:32s}",
            f"{row['value']:>20s} ",
            f"{row['unit']:10s}",
            f"{row['allowed']:28s}",
        )
        print(" ".join(cells), row["meaning"])
    return 0


def _check_options(args) -> None:
    """Options that would do nothing are refused (before anything runs)."""
    if not args.video:
        given = [
            f"--{n.replace('_', '-')}"
            for n in ("fps", "width", "height", "camera")
            if getattr(args, n) is not None
        ]
        given += [flag for flag, on in (("--no-overlay", args.no_overlay), ("--shadows", args.shadows)) if on]
        if given:
            raise SettingsError(f"{given[0]} only applies to a video: add --video FILE.mp4")
    for key, default in VIDEO_DEFAULTS.items():
        if getattr(args, key) is None:
            setattr(args, key, default)
    if args.rerun_web_port is not None and not args.rerun_web:
        raise SettingsError("--rerun-web-port only applies with --rerun-web")
    if args.rerun_grpc_port is not None and not (args.rerun_web or args.rerun_spawn):
        raise SettingsError("--rerun-grpc-port only applies with --rerun-web or --rerun-spawn")
    any_rerun = args.rerun or args.rerun_spawn or args.rerun_connect or args.rerun_web
    if args.no_rerun_prediction and not any_rerun:
        raise SettingsError("--no-rerun-prediction only applies with a rerun target (--rerun, ...)")
    for key, default in RERUN_DEFAULTS.items():
        if getattr(args, key) is None:
            setattr(args, key, default)


def _sink_factories(args, extra: dict) -> list:
    """The run's sinks beyond the trace, as factories of the prepared run: rerun, video,
    progress. A video that cannot open a GL context is dropped and its error kept
    (``extra["video_error"]``): the run still goes on."""

    def rerun(run, place):
        from cablesim.sinks.rerun_sink import RerunSink, RerunTargets

        targets = RerunTargets(
            place(Path(args.rerun)) if args.rerun else None,
            args.rerun_spawn,
            args.rerun_connect,
            args.rerun_web,
            args.rerun_web_port,
            args.rerun_grpc_port,
            prediction=not args.no_rerun_prediction,
        )
        if not targets.any():
            return None
        extra["rerun"] = RerunSink(targets, run.info(), announce=lambda m: print(m, flush=True))
        return extra["rerun"]

    def video(run, place):
        if not args.video:
            return None
        from cablesim.rendering import choose_gl_backend
        from cablesim.sinks.video import VideoSettings, VideoSink

        settings = VideoSettings(
            place(Path(args.video)),
            args.fps,
            args.width,
            args.height,
            args.camera,
            overlay=not args.no_overlay,
            shadows=args.shadows,
        )
        sink = VideoSink(settings, run.info())
        try:
            choose_gl_backend(announce=lambda m: print(m, file=sys.stderr))
            sink.prepare(run.model, run.robot.display)
        except RenderError as exc:
            extra["video_error"] = exc
            return None
        extra["video"] = sink
        return sink

    def progress(run, place):
        from cablesim.sinks.progress import ProgressSink

        return ProgressSink() if not args.quiet and ProgressSink.wanted() else None

    return [rerun, video, progress]


def _cmd_run(args) -> int:
    from cablesim import api
    from cablesim.outputs import check_file

    _check_options(args)
    out = Path(args.out) if args.out else Path("runs") / args.scenario
    for flag, path in (("--video", args.video), ("--rerun", args.rerun)):
        if path:
            check_file(Path(path), flag)
    settings = _settings(args.sets)
    extra: dict = {}
    try:
        with interrupt.handle_signals():  # a stop while it prepares ends the run after its first tick
            prepared = api.prepare(
                args.scenario, controller=args.controller, duration=args.duration, settings=settings,
                seed=args.seed,
            )  # fmt: skip
            run = api.run(
                prepared, out=out, sinks=_sink_factories(args, extra), figures=args.plots, force=args.force
            )
            where = run.folder
            _report(args, run, extra, where)
            if isinstance(run.error, RunInterrupted):
                print(f"cablesim: {run.error} (the trace and metrics are in {where})", file=sys.stderr)
                return 128 + run.error.signum
            if run.error is not None:
                print(f"cablesim: error: {run.error} (the trace and metrics are in {where})", file=sys.stderr)
                return EXIT_RUN_FAILED
            if "video_error" in extra:
                raise RenderError(f"{extra['video_error']} (the trace and metrics were written)")
            rerun_sink = extra.get("rerun")
            if rerun_sink is not None and rerun_sink.web_url and sys.stdout.isatty():
                print(f"serving the recording at {rerun_sink.web_url}; Ctrl+C to stop", flush=True)
                while rerun_sink.web_process.poll() is None and interrupt.requested() is None:
                    time.sleep(0.2)
    finally:
        if extra.get("rerun") is not None:
            extra["rerun"].shutdown()
    health = run.health["status"]
    if health == "failed" or (args.strict and health != "ok"):
        print(f"cablesim: run health {health}: {'; '.join(run.health['reasons'])}", file=sys.stderr)
        return EXIT_UNHEALTHY
    return 0


def _settings(items: list[str]) -> dict[str, str]:
    """``--set KEY=VALUE`` items as the API's ``{"section.key": value}``; a malformed one is
    refused with the setting parser's words."""
    from cablesim.setting_fields import split_assignments

    split_assignments(items)
    return dict(item.split("=", 1) for item in items)


def _report(args, run, extra, where: Path) -> None:
    if args.quiet:
        return
    _print_summary(run.metrics, where)
    if "video" in extra:
        video = extra["video"]
        fps = video.frames / video.render_s if video.render_s > 0 else float("nan")
        print(f"  {'video':28s} {args.video} ({video.frames} frames, {fps:.1f} rendered/s)")
    if args.rerun:
        print(f"  {'rerun recording':28s} {args.rerun}")
    if run.figures:
        print(f"  {'figures':28s} {', '.join(str(p) for p in run.figures)}")


def _print_report(report) -> None:
    for label, text in report.lines:
        print(f"  {label:28s} {text}")


def _cmd_workspace(args) -> int:
    from cablesim import api

    scenario, _ = api.analysis_scenario(args.scenario, "workspace")
    start = time.perf_counter()
    settings = _settings(args.sets)
    if args.failed_cable is not None and args.orientation != (0.0, 0.0, 0.0):
        raise SettingsError("--failed-cable takes no --orientation: the platform rests at whichever it can")
    n = args.resolution if args.resolution is not None else (40 if args.failed_cable is None else 16)
    report = api.workspace(
        scenario.name, out=args.out, orientation=args.orientation, wrench=args.wrench,
        resolution=n, settings=settings, rerun=args.rerun, failed_cable=args.failed_cable,
        max_tilt_deg=args.max_tilt,
    )  # fmt: skip
    print(f"  {'scenario':28s} {scenario.name}")
    print(f"  {'grid':28s} {n} x {n} x {n} cells ({time.perf_counter() - start:.2f} s)")
    _print_report(report)
    return 0


def _cmd_sweep(args) -> int:
    from cablesim import api
    from cablesim.outputs import check_dir
    from cablesim.sweeps.specs import parse_vary

    check_dir(Path(args.out), "--out")
    vary = {}
    for text in args.vary:
        spec = parse_vary(text)  # checked here: the CLI's words for a bad spec
        vary[spec.key] = text.split("=", 1)[1]
    result = api.sweep(
        args.scenario, vary=vary, out=args.out, controller=args.controller, duration=args.duration,
        settings=_settings(args.sets), seeds=args.seeds, samples=args.samples,
        keep_traces=args.keep_traces, backend=args.backend, workers=args.workers, address=args.address,
    )  # fmt: skip
    _print_sweep(result.summary, Path(args.out), result.figures)
    return 0


def _print_sweep(summary: dict, out: Path, figures: list[Path]) -> None:
    eff = summary["parallel_efficiency"]
    print(f"  {'runs':28s} {summary['runs']} ({summary['ran_now']} now, {summary['failed']} failed)")
    print(f"  {'backend':28s} {summary['backend']}, {summary['workers']} workers")
    print(f"  {'wall time':28s} {summary['wall_s']:.1f} s (the runs' own: {summary['run_wall_sum_s']:.1f} s)")
    if eff is not None:
        print(f"  {'parallel efficiency':28s} {eff * 100:.0f} %")
    print(f"  {'written':28s} {', '.join(summary['tables'])}, {out / 'sweep.json'}")
    if figures:
        print(f"  {'figures':28s} {', '.join(str(p) for p in figures)}")


def _cmd_robustness(args) -> int:
    from cablesim import api

    categories = [c.strip() for c in args.categories.split(",")] if args.categories else None
    result = api.robustness(
        args.scenario, out=args.out, controllers=args.controllers, seeds=args.seeds, duration=args.duration,
        categories=categories, backend=args.backend, workers=args.workers, address=args.address,
    )  # fmt: skip
    print((Path(args.out) / "robustness.md").read_text(), end="")
    print(f"  {'written':28s} {Path(args.out) / 'robustness.json'}, {Path(args.out) / 'robustness.md'}, "
          f"{result['figure']}")  # fmt: skip
    return 0


def _cmd_train_fk(args) -> int:
    from cablesim import api

    scenario, robot_cls = api.analysis_scenario(args.scenario, "train-fk")
    options = robot_cls.analysis_options.get("train-fk", {})
    sets = list(args.sets)
    for option in ("samples", "layers", "seed", "iterations"):
        value = getattr(args, option)
        if value is not None:
            if option not in options:
                raise SettingsError(f"--{option} does not apply to the {scenario.robot} robot's FK network")
            sets.append(f"{options[option]}={value}")
    bar = None if args.quiet else _TrainingBar()
    report = api.train_fk(scenario.name, settings=_settings(sets), progress=bar, retrain=args.retrain)
    if bar is not None:
        bar.close()
    _print_report(report)
    return 0


class _TrainingBar:
    """Training progress on stderr: iterations done, loss, ETA (redrawn on a terminal; one line
    per tenth of the iterations otherwise, for logs)."""

    def __init__(self):
        self.start = time.perf_counter()
        self.shown = False
        self.tty = sys.stderr.isatty()
        self.next_tenth = 1

    def __call__(self, done: int, total: int, loss: float) -> None:
        elapsed = time.perf_counter() - self.start
        eta = elapsed * (total - done) / done if done else float("inf")
        from cablesim.sinks.progress import bar

        text = f"{bar(done / total)} {done}/{total} iterations  loss {loss:.3e}  ETA {eta:6.1f} s"
        if self.tty:
            sys.stderr.write(f"\r{text} ")
            self.shown = True
        elif done * 10 >= self.next_tenth * total:
            sys.stderr.write(text + "\n")
            self.next_tenth = done * 10 // total + 1
        sys.stderr.flush()

    def close(self) -> None:
        if self.shown:
            sys.stderr.write("\n")


def _cmd_plot(args) -> int:
    from cablesim import api

    for path in api.plot(args.run_dir, args.out, args.paper):
        print(path)
    return 0


LEADING_KEYS = ("scenario", "controller", "completed", "sim_time_s", "real_time_factor")
TRAILING_KEYS = ("controller_time_median_ms", "controller_time_p99_ms", "solver_failures")


def _print_summary(metrics: dict, where: Path) -> None:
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


def main(argv: list[str] | None = None) -> int:
    args = _build_parser().parse_args(argv)
    if args.command == "run":
        prefer_one_blas_thread()  # before numpy loads (cablesim/blas_threads.py)
    try:
        if getattr(args, "video", None):  # MuJoCo reads MUJOCO_GL on its first import
            from cablesim.rendering import choose_gl_backend

            os.environ.setdefault("MUJOCO_GL", "egl")
            try:
                choose_gl_backend(announce=lambda m: print(m, file=sys.stderr))
            except RenderError:
                pass  # reported after the run, whose results are still written
        import mujoco

        mujoco.set_mju_user_warning(lambda msg: None)  # the loop turns bad states into errors
        commands = {
            "list": lambda: _cmd_list(),
            "run": lambda: _cmd_run(args),
            "plot": lambda: _cmd_plot(args),
            "settings": lambda: _cmd_settings(args),
            "workspace": lambda: _cmd_workspace(args),
            "sweep": lambda: _cmd_sweep(args),
            "robustness": lambda: _cmd_robustness(args),
            "train-fk": lambda: _cmd_train_fk(args),
        }
        return commands[args.command]()
    except SweepInterrupted as exc:
        print(f"cablesim: {exc}", file=sys.stderr)
        return 128 + exc.signum
    except RunInterrupted as exc:
        print(f"cablesim: {exc} (trace and metrics written)", file=sys.stderr)
        return 128 + exc.signum
    except CablesimError as exc:  # found before the run: unknown names, bad models
        print(f"cablesim: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # e.g. `cablesim list | head`
        sys.stdout = open(os.devnull, "w")
        return 0
    except KeyboardInterrupt:  # a second Ctrl+C, or one outside a run
        print("cablesim: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
