"""``cablesim run``'s sinks beyond the trace (rerun, video, progress) from its options, and the
options that would do nothing without them refused."""

from __future__ import annotations

import sys
from pathlib import Path

from cablesim.errors import RenderError, SettingsError

VIDEO_DEFAULTS = {"fps": 30.0, "width": 1280, "height": 720}
RERUN_DEFAULTS = {"rerun_web_port": 9090, "rerun_grpc_port": 9876}


def check_sink_options(args) -> None:
    """Options that would do nothing are refused (before anything runs); defaults filled in."""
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


def sink_factories(args, extra: dict) -> list:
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
