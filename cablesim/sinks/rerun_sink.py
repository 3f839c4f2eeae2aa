"""Rerun sink: the scene from the compiled model, body poses, spatial tendons coloured by
tension, the robot's markers and the controller's predicted path, time series and solver
figures on a ``sim_time`` timeline, and a blueprint framed on the robot.

What is shown comes from the robot's :class:`~cablesim.protocol.Display`; this module names no
robot. Targets (any combination): a ``.rrd`` file, a spawned native viewer, a running viewer's
gRPC address, and a web viewer served on localhost. Colours are chosen to read on rerun's
dark and light themes alike.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from cablesim.errors import SettingsError
from cablesim.loop import RunOutcome, Tick
from cablesim.outputs import temporary_name
from cablesim.protocol import Display
from cablesim.sinks.rerun_scene import body_name, log_scene, tendon_paths, xyzw

TRAIL_EVERY = 5  # ticks between trail updates
SERIES_FLUSH = 25  # ticks of per-tick data sent together (one column batch per entity)
TRAIL_POINTS = 600  # at most this many points per trail (older ones thinned)
SLACK_COLOR = (150, 150, 150)
LOW, HIGH = np.array([50.0, 110.0, 240.0]), np.array([235.0, 50.0, 40.0])  # blue -> red
COST_COLOR = (60, 180, 90)
TIME_COLORS = ((170, 120, 220), (40, 190, 200))
FLAG_COLOR = (230, 80, 70)


@dataclass(frozen=True)
class RerunTargets:
    save: Path | None = None
    spawn: bool = False
    connect: str | None = None
    web: bool = False
    web_port: int = 9090
    grpc_port: int = 9876
    prediction: bool = True  # draw the controller's predicted path every tick

    def any(self) -> bool:
        return bool(self.save or self.spawn or self.connect or self.web)


def tension_color(tension: float, umax: float, slack_below: float) -> tuple[int, int, int]:
    """Blue (0 N) -> red (umax), linearly; grey for a slack tendon (under ``slack_below``)."""
    if tension < slack_below:
        return SLACK_COLOR
    s = float(np.clip(tension / umax, 0.0, 1.0))
    r, g, b = (int(c) for c in np.round(LOW + s * (HIGH - LOW)))
    return r, g, b


def thinned(points: list[np.ndarray]) -> np.ndarray:
    pts = np.asarray(points)
    if len(pts) > TRAIL_POINTS:
        idx = np.linspace(0, len(pts) - 1, TRAIL_POINTS).round().astype(int)
        pts = pts[idx]
    return pts


def blueprint(display: Display) -> rrb.Blueprint:
    """The 3-D view framed on the robot beside stacked time-series panels: the robot's own,
    then the MPC cost, the controller's times and the failure flag (own panel, 0 / 1)."""
    legend = rrb.PlotLegend(corner="RightTop", visible=True)
    panels = [rrb.TimeSeriesView(origin=p.origin, name=p.name, plot_legend=legend) for p in display.panels]
    panels += [
        rrb.TimeSeriesView(origin="/cost", name="MPC cost"),
        rrb.TimeSeriesView(origin="/solver/time", name="controller time (ms)", plot_legend=legend),
        rrb.TimeSeriesView(
            origin="/solver/flags", name="failed / fallback (0 / 1)", axis_y=rrb.ScalarAxis(range=(-0.1, 1.1))
        ),
    ]
    view = rrb.Spatial3DView(
        origin="/world",
        name="scene",
        eye_controls=rrb.EyeControls3D(
            position=display.eye, look_target=display.look_at, eye_up=(0.0, 0.0, 1.0)
        ),
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(view, rrb.TextLogView(origin="/events", name="event log"), row_shares=[4, 1]),
            rrb.Vertical(*panels, row_shares=[2.8] * len(display.panels) + [0.9, 1.0, 0.7]),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def port_open(port: int) -> bool:
    """Whether something listens on 127.0.0.1:port."""
    try:
        socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
        return True
    except OSError:
        return False


class RerunSink:
    def __init__(self, targets: RerunTargets, info: dict, announce=print):
        if not targets.any():
            raise SettingsError("no rerun target given")
        self.targets = targets
        self.info = info
        self.announce = announce
        self.web_url: str | None = None
        self.web_process: subprocess.Popen | None = None

    # -- set-up ----------------------------------------------------------------------------
    def _serve_web(self) -> str:
        """Start rerun's own server bound to 127.0.0.1 (the SDK's binds every interface), wait
        for its gRPC port, and return the address to stream to."""
        t = self.targets
        beside = Path(sys.executable).parent / "rerun"
        exe = str(beside) if beside.exists() else shutil.which("rerun")
        if exe is None:
            raise SettingsError("--rerun-web needs the 'rerun' executable of rerun-sdk on PATH")
        if port_open(t.grpc_port) or port_open(t.web_port):  # before the server: not its own ports
            raise SettingsError(
                f"port {t.grpc_port} or {t.web_port} is in use; choose others with "
                "--rerun-grpc-port / --rerun-web-port"
            )
        self.web_process = subprocess.Popen(
            [
                exe,
                "--serve-web",
                "--bind",
                "127.0.0.1",
                "--port",
                str(t.grpc_port),
                "--web-viewer-port",
                str(t.web_port),
                "--hide-welcome-screen",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:
            if self.web_process.poll() is not None:
                raise SettingsError(
                    f"the rerun web server exited at once (are ports {t.grpc_port} and {t.web_port} free?)"
                )
            if port_open(t.grpc_port) and port_open(t.web_port):
                break
            time.sleep(0.1)
        else:
            self.shutdown()
            raise SettingsError("the rerun web server did not start within 30 s")
        url = f"rerun+http://127.0.0.1:{t.grpc_port}/proxy"
        self.web_url = f"http://localhost:{t.web_port}/?url={url}"
        self.announce(f"rerun web viewer: {self.web_url}")
        return url

    def _connect(self, bp: rrb.Blueprint) -> None:
        t = self.targets
        sinks: list[rr.FileSink | rr.GrpcSink] = []
        if t.save is not None:
            t.save.parent.mkdir(parents=True, exist_ok=True)
            self.partial = temporary_name(t.save)  # renamed to t.save once complete
            sinks.append(rr.FileSink(str(self.partial)))
        if t.connect:
            sinks.append(rr.GrpcSink(t.connect))
        if t.spawn:
            port = t.grpc_port + (1 if t.web else 0)
            rr.spawn(port=port, connect=False, hide_welcome_screen=True)
            sinks.append(rr.GrpcSink(f"rerun+http://127.0.0.1:{port}/proxy"))
        if t.web:
            sinks.append(rr.GrpcSink(self._serve_web()))
        self.rec.set_sinks(*sinks, default_blueprint=bp)

    def shutdown(self) -> None:
        """Stop the web server started by ``--rerun-web`` (if any)."""
        if self.web_process is not None and self.web_process.poll() is None:
            os.killpg(self.web_process.pid, signal.SIGTERM)  # the launcher and its viewer
            self.web_process.wait(timeout=10)

    def open(self, model, data, robot, n_ticks, period):
        self.model, self.robot, self.display = model, robot, robot.display
        name = f"{self.info['scenario']}-{self.info['controller']}-seed{self.info['seed']}"
        self.rec = rr.RecordingStream("cablesim", recording_id=name)
        self._connect(blueprint(self.display))  # each target gets it as its default layout
        self.moving = log_scene(self.rec, model, data)
        self.bodies = {b: f"/world/{body_name(model, b)}" for b in self.moving}
        self.constants = robot.constants()
        self.trails: dict[str, list[np.ndarray]] = {}
        self.series: dict[str, list[tuple[float, float]]] = {}
        self.batches: dict[str, dict] = {}
        self._series_styles()
        for path, points in robot.static_paths(self.info["duration_s"]).items():
            self.rec.log(path, rr.LineStrips3D([points], radii=[0.004], colors=[(250, 200, 40)]), static=True)
        self._last_status = None
        self._unlogged_events: list[dict] = []

    def _style(self, path, name, color, width=1.5):
        self.rec.log(path, rr.SeriesLines(names=[name], colors=[color], widths=[width]), static=True)

    def _series_styles(self) -> None:
        for panel in self.display.panels:
            for s in panel.series:
                self._style(s.path, s.label, s.color, 1.0 if s.value is not None else 1.5)
        self._style("/cost", "objective", COST_COLOR)
        self._style("/solver/time/controller", "controller step", TIME_COLORS[0])
        self._style("/solver/time/solver", "solver's own", TIME_COLORS[1])
        self._style("/solver/flags/failed", "failed / fallback", FLAG_COLOR)

    # -- per tick --------------------------------------------------------------------------
    def _scalar(self, path: str, t: float, value: float) -> None:
        self.series.setdefault(path, []).append((t, float(value)))

    def _queue(self, path: str, t: float, archetype, per_row: int | None = None, **fields) -> None:
        """Buffer one tick of ``archetype`` fields (``per_row`` instances each) for a column send."""
        batch = self.batches.setdefault(
            path, {"archetype": archetype, "per_row": per_row, "t": [], "fields": {k: [] for k in fields}}
        )
        batch["t"].append(t)
        for key, value in fields.items():
            batch["fields"][key].append(value)

    def _flush_series(self) -> None:
        for path, rows in self.series.items():
            if rows:
                times, values = zip(*rows, strict=True)
                self.rec.send_columns(
                    path,
                    indexes=[rr.TimeColumn("sim_time", duration=times)],
                    columns=rr.Scalars.columns(scalars=values),
                )
                rows.clear()
        for path, batch in self.batches.items():
            if not batch["t"]:
                continue
            n = batch["per_row"]
            if n:
                fields = {k: [item for row in v for item in row] for k, v in batch["fields"].items()}
                columns = batch["archetype"].columns(**fields).partition([n] * len(batch["t"]))
            else:
                arrays = {k: np.asarray(v) for k, v in batch["fields"].items()}
                columns = batch["archetype"].columns(**arrays)
            self.rec.send_columns(
                path, indexes=[rr.TimeColumn("sim_time", duration=batch["t"])], columns=columns
            )
            batch["t"].clear()
            for values in batch["fields"].values():
                values.clear()

    def _value(self, tick: Tick, key: str, index: int | None) -> float:
        column = np.ravel(self.constants[key] if key in self.constants else tick.column(key))
        return float(column[index] if index is not None else column.max())

    def on_tick(self, tick: Tick, data) -> None:
        self._log_events()
        t = tick.t
        for b, path in self.bodies.items():
            self._queue(
                path, t, rr.Transform3D, translation=data.xpos[b].copy(), quaternion=xyzw(data.xquat[b])
            )
        for panel in self.display.panels:
            for s in panel.series:
                value = s.value if s.value is not None else self._value(tick, s.key, s.index)
                self._scalar(s.path, t, s.scale * value)
        for marker in self.display.markers:
            point = np.ravel(tick.column(marker.key))[:3].astype(float)
            self._queue(
                marker.path,
                t,
                rr.Points3D,
                per_row=1,
                positions=[point],
                radii=[marker.radius],
                colors=[marker.color],
            )
            if marker.trail:
                self._trail(tick, point, f"{marker.path}/trail", marker.color)
        if self.display.tendon_tension is not None:
            self._tendons(tick, data)
        r = tick.result
        if self.targets.prediction and r.prediction is not None:
            points = self.robot.prediction_points(tick.observation, r.prediction)
            self._queue(
                "/world/prediction",
                t,
                rr.LineStrips3D,
                per_row=1,
                strips=[points],
                colors=[self.display.prediction_color],
                radii=[0.006],
            )
        if np.isfinite(r.cost):
            self._scalar("/cost", t, r.cost)
        self._scalar("/solver/time/controller", t, tick.wall_s * 1e3)
        if np.isfinite(r.solver_time_s):
            self._scalar("/solver/time/solver", t, r.solver_time_s * 1e3)
        self._scalar("/solver/flags/failed", t, 1.0 if r.failed else 0.0)
        if tick.index % SERIES_FLUSH == SERIES_FLUSH - 1:
            self._flush_series()
        if r.status != self._last_status:
            detail = f" ({r.detail})" if r.detail else ""
            self.rec.log(
                "/events",
                rr.TextLog(
                    f"t = {t:.3f} s: solver status {r.status}{detail}", level="WARN" if r.failed else "INFO"
                ),
            )
            self._last_status = r.status
        self._unlogged_events = tick.events  # complete after this tick's physics interval

    def _log_events(self) -> None:
        for event in self._unlogged_events:
            fields = ", ".join(
                f"{k} = {v:.3f}" if isinstance(v, float) else f"{k} {v}"
                for k, v in event.items()
                if k not in ("t", "kind")
            )
            self.rec.set_time("sim_time", duration=event["t"])
            self.rec.log(
                "/events", rr.TextLog(f"t = {event['t']:.3f} s: {event['kind']}, {fields}", level="INFO")
            )
        self._unlogged_events = []

    def _tendons(self, tick: Tick, data) -> None:
        tension = np.ravel(tick.column(self.display.tendon_tension))
        umax = float(np.max(self.constants[self.display.tension_limit]))
        paths = tendon_paths(self.model, data)
        slack = self.display.tendon_slack_below
        colors = [tension_color(float(v), umax, slack) for v in tension]
        radii = [0.008 if v >= slack else 0.003 for v in tension]
        self._queue(
            self.display.tendon_path,
            tick.t,
            rr.LineStrips3D,
            per_row=len(paths),
            strips=paths,
            colors=colors,
            radii=radii,
        )

    def _trail(self, tick, point, path, color) -> None:
        trail = self.trails.setdefault(path, [])
        trail.append(np.asarray(point, dtype=float))
        if tick.index % TRAIL_EVERY == 0:
            self.rec.set_time("sim_time", duration=tick.t)
            self.rec.log(path, rr.LineStrips3D([thinned(trail)], radii=[0.004], colors=[color]))

    def close(self, outcome: RunOutcome) -> None:
        self._flush_series()
        self._log_events()
        if outcome.error is not None:
            self.rec.log("/events", rr.TextLog(f"run stopped: {outcome.error}", level="ERROR"))
        self.rec.flush()
        if self.targets.save is not None:
            self.rec.disconnect()  # closes the file
            self.partial.replace(self.targets.save)
