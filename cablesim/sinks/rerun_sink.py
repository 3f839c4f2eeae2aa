"""Rerun sink: the scene from the compiled model, body poses, cables coloured by tension,
task markers, time series and solver figures on a ``sim_time`` timeline, and a blueprint.

Targets (any combination): a ``.rrd`` file, a spawned native viewer, a running viewer's gRPC
address, and a web viewer served on localhost.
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
from cablesim.robots.rotations import orientation_error, rotation_from_euler
from cablesim.sinks.rerun_scene import body_name, log_scene, tendon_paths, xyzw

TRAIL_EVERY = 5  # ticks between trail updates
SERIES_FLUSH = 25  # ticks of per-tick data sent together (one column batch per entity)
TRAIL_POINTS = 600  # at most this many points per trail (older ones thinned)
SLACK_N = 0.5  # a cable under this tension is drawn as slack
CABLE_COLORS = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
                (140, 86, 75)]
JOINT_COLORS = [(31, 119, 180), (255, 127, 14), (44, 160, 44)]


@dataclass(frozen=True)
class RerunTargets:
    save: Path | None = None
    spawn: bool = False
    connect: str | None = None
    web: bool = False
    web_port: int = 9090
    grpc_port: int = 9876

    def any(self) -> bool:
        return bool(self.save or self.spawn or self.connect or self.web)


def tension_color(tension: float, umax: float) -> tuple[int, int, int]:
    """Blue (0) -> yellow -> red (umax); grey for a slack cable."""
    if tension < SLACK_N:
        return (150, 150, 150)
    s = float(np.clip(tension / umax, 0.0, 1.0))
    if s < 0.5:
        k = s / 0.5
        return (int(40 + 215 * k), int(90 + 140 * k), int(220 * (1 - k)))
    k = (s - 0.5) / 0.5
    return (255, int(230 * (1 - k)), 0)


def thinned(points: list[np.ndarray]) -> np.ndarray:
    pts = np.asarray(points)
    if len(pts) > TRAIL_POINTS:
        idx = np.linspace(0, len(pts) - 1, TRAIL_POINTS).round().astype(int)
        pts = pts[idx]
    return pts


def blueprint(kind: str) -> rrb.Blueprint:
    """The fixed layout: the 3-D view beside stacked time-series panels."""
    if kind == "cable":
        panels = [rrb.TimeSeriesView(origin="/tension", name="cable tensions (N)"),
                  rrb.TimeSeriesView(origin="/tracking", name="tracking error (m, rad)")]
    else:
        panels = [rrb.TimeSeriesView(origin="/joints", name="joint angles (rad)"),
                  rrb.TimeSeriesView(origin="/torque", name="shoulder torque (N m)")]
    panels += [rrb.TimeSeriesView(origin="/cost", name="MPC cost"),
               rrb.TimeSeriesView(origin="/solver", name="solver: time (ms), status")]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(rrb.Spatial3DView(origin="/world", name="scene"),
                         rrb.TextLogView(origin="/events", name="events"), row_shares=[4, 1]),
            rrb.Vertical(*panels),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def _port_open(port: int) -> bool:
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
        exe = Path(sys.executable).parent / "rerun"
        exe = str(exe) if exe.exists() else shutil.which("rerun")
        if exe is None:
            raise SettingsError("--rerun-web needs the 'rerun' executable of rerun-sdk on PATH")
        self.web_process = subprocess.Popen(
            [exe, "--serve-web", "--bind", "127.0.0.1", "--port", str(t.grpc_port),
             "--web-viewer-port", str(t.web_port), "--hide-welcome-screen"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        if _port_open(t.grpc_port) or _port_open(t.web_port):
            self.shutdown()
            raise SettingsError(f"port {t.grpc_port} or {t.web_port} is in use; choose others with "
                                "--rerun-grpc-port / --rerun-web-port")
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:
            if self.web_process.poll() is not None:
                raise SettingsError(f"the rerun web server exited at once (are ports {t.grpc_port} "
                                    f"and {t.web_port} free?)")
            if _port_open(t.grpc_port) and _port_open(t.web_port):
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
        sinks = []
        if t.save is not None:
            t.save.parent.mkdir(parents=True, exist_ok=True)
            sinks.append(rr.FileSink(str(t.save)))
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
        self.model, self.robot, self.kind = model, robot, robot.kind
        name = f"{self.info['scenario']}-{self.info['controller']}-seed{self.info['seed']}"
        self.rec = rr.RecordingStream("cablesim", recording_id=name)
        bp = blueprint(self.kind)
        self._connect(bp)  # each target gets the blueprint as its default layout
        self.moving = log_scene(self.rec, model, data)
        self.bodies = {b: f"/world/{body_name(model, b)}" for b in self.moving}
        self.trail: list[np.ndarray] = []
        self.series: dict[str, list[tuple[float, float]]] = {}
        self.batches: dict[str, dict] = {}
        self._series_styles()
        self._task_static(data)
        self._last_status = None

    def _style(self, path, name, color, width=1.5):
        self.rec.log(path, rr.SeriesLines(names=[name], colors=[color], widths=[width]), static=True)

    def _series_styles(self) -> None:
        if self.kind == "cable":
            for i, c in enumerate(CABLE_COLORS):
                self._style(f"/tension/cable_{i + 1}", f"cable {i + 1}", c)
            self._style("/tension/bound_min", "lower bound", (0, 0, 0), 1.0)
            self._style("/tension/bound_max", "upper bound", (0, 0, 0), 1.0)
            self._style("/tracking/position_error", "position error (m)", (214, 39, 40))
            self._style("/tracking/orientation_error", "orientation error (rad)", (31, 119, 180))
        else:
            for i, c in enumerate(JOINT_COLORS):
                self._style(f"/joints/theta_{i + 1}", f"theta {i + 1}", c)
            self._style("/torque", "shoulder torque", (214, 39, 40))
        self._style("/cost", "cost", (44, 160, 44))
        self._style("/solver/solve_time_ms", "controller time (ms)", (148, 103, 189))
        self._style("/solver/status", "failed / fallback (1)", (214, 39, 40))

    def _task_static(self, data) -> None:
        self.rec.log("/world/reference/pose", rr.Points3D.from_fields(radii=[0.02],
                                                                      colors=[(0, 0, 0)]), static=True)
        self.rec.log("/world/target", rr.Points3D.from_fields(radii=[0.03], colors=[(214, 39, 40)]),
                     static=True)
        if self.kind == "cable":
            t = np.linspace(0.0, self.info["duration_s"], 400)
            pose, _, _ = self.robot.reference.sample(t)
            self.rec.log("/world/reference/path", rr.LineStrips3D([pose[:, :3]], radii=[0.004],
                                                                 colors=[(40, 40, 40)]), static=True)

    # -- per tick --------------------------------------------------------------------------
    def _scalar(self, path: str, t: float, value: float) -> None:
        self.series.setdefault(path, []).append((t, float(value)))

    def _queue(self, path: str, t: float, archetype, per_row: int | None = None, **fields) -> None:
        """Buffer one tick of ``archetype`` fields (``per_row`` instances each) for a column send."""
        batch = self.batches.setdefault(path, {"archetype": archetype, "per_row": per_row,
                                               "t": [], "fields": {k: [] for k in fields}})
        batch["t"].append(t)
        for key, value in fields.items():
            batch["fields"][key].append(value)

    def _flush_series(self) -> None:
        for path, rows in self.series.items():
            if rows:
                times, values = zip(*rows, strict=True)
                self.rec.send_columns(path, indexes=[rr.TimeColumn("sim_time", duration=times)],
                                      columns=rr.Scalars.columns(scalars=values))
                rows.clear()
        for path, batch in self.batches.items():
            if not batch["t"]:
                continue
            n = batch["per_row"]
            fields = {k: ([item for row in v for item in row] if n else np.asarray(v))
                      for k, v in batch["fields"].items()}
            columns = batch["archetype"].columns(**fields)
            if n:
                columns = columns.partition([n] * len(batch["t"]))
            self.rec.send_columns(path, indexes=[rr.TimeColumn("sim_time", duration=batch["t"])],
                                  columns=columns)
            batch["t"].clear()
            for values in batch["fields"].values():
                values.clear()

    def on_tick(self, tick: Tick, data) -> None:
        rec = self.rec
        rec.set_time("sim_time", duration=tick.t)
        for b, path in self.bodies.items():
            self._queue(path, tick.t, rr.Transform3D, translation=data.xpos[b].copy(),
                        quaternion=xyzw(data.xquat[b]))
        row = tick.robot_row
        if self.kind == "cable":
            self._cable_tick(tick, data, row)
        else:
            self._brachiation_tick(tick, row)
        r = tick.result
        if np.isfinite(r.cost):
            self._scalar("/cost", tick.t, r.cost)
        self._scalar("/solver/solve_time_ms", tick.t, tick.wall_s * 1e3)
        self._scalar("/solver/status", tick.t, 1.0 if r.failed else 0.0)
        if tick.index % SERIES_FLUSH == SERIES_FLUSH - 1:
            self._flush_series()
        if r.status != self._last_status:
            rec.log("/events", rr.TextLog(f"solver status: {r.status}",
                                          level="WARN" if r.failed else "INFO"))
            self._last_status = r.status
        for event in tick.events:
            rec.log("/events", rr.TextLog(
                f"t = {event['t']:.3f} s: {event['kind']} hand {event['hand']} at "
                f"x = {event['x']:.3f} m, z = {event['z']:.3f} m", level="INFO"))

    def _cable_tick(self, tick, data, row) -> None:
        tension = row["tension"]
        umax = float(np.max(self.robot.umax))
        for i, value in enumerate(tension):
            self._scalar(f"/tension/cable_{i + 1}", tick.t, value)
        self._scalar("/tension/bound_min", tick.t, 0.0)
        self._scalar("/tension/bound_max", tick.t, umax)
        paths = tendon_paths(self.model, data)
        colors = [tension_color(float(v), umax) for v in tension]
        radii = [0.008 if v >= SLACK_N else 0.003 for v in tension]
        self._queue("/world/cables", tick.t, rr.LineStrips3D, per_row=len(paths),
                    strips=paths, colors=colors, radii=radii)
        pose, ref = row["pose"], row["pose_ref"]
        self._scalar("/tracking/position_error", tick.t, np.linalg.norm(pose[:3] - ref[:3]))
        self._scalar("/tracking/orientation_error", tick.t,
                     orientation_error(rotation_from_euler(pose[3:]), rotation_from_euler(ref[3:])))
        self._queue("/world/reference/pose", tick.t, rr.Points3D, per_row=1, positions=[ref[:3]])
        self._trail(tick, pose[:3], "/world/platform_trail", (214, 39, 40))

    def _brachiation_tick(self, tick, row) -> None:
        for i, value in enumerate(row["theta"]):
            self._scalar(f"/joints/theta_{i + 1}", tick.t, value)
        self._scalar("/torque", tick.t, tick.applied[0])
        target = row["target"]
        self._queue("/world/target", tick.t, rr.Points3D, per_row=1,
                    positions=[[target[0], 0.0, target[1]]])
        free = row["hand_2"] if row["fixed_hand"][0] == 1 else row["hand_1"]
        self._trail(tick, np.array([free[0], 0.0, free[1]]), "/world/free_hand_path",
                    (31, 119, 180))

    def _trail(self, tick, point, path, color) -> None:
        self.trail.append(np.asarray(point, dtype=float))
        if tick.index % TRAIL_EVERY == 0:
            self.rec.log(path, rr.LineStrips3D([thinned(self.trail)], radii=[0.004],
                                               colors=[color]))

    def close(self, outcome: RunOutcome) -> None:
        self._flush_series()
        if outcome.error is not None:
            self.rec.log("/events", rr.TextLog(f"run stopped: {outcome.error}", level="ERROR"))
        self.rec.flush()
