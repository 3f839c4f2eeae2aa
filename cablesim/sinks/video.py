"""Video sink: offscreen frames through ``mujoco.Renderer`` at the video rate, written as H.264
(yuv420p, so common players open it) by imageio-ffmpeg, with a small overlay of the time and
the run's key figures, and the robot's video markers (the target grasp point, the reference
pose) drawn as spheres. Camera, overlay and markers come from the robot's Display.

Frame k shows the state at the first physics step with t >= k / fps (the sink renders from
the physics loop, not at control ticks), so a run of D seconds gives round(D * fps) frames.
Choose the GL backend (:mod:`cablesim.rendering`) before MuJoCo is first imported.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import imageio.v2 as imageio
import mujoco
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from cablesim.errors import SettingsError
from cablesim.loop import RunOutcome, Tick
from cablesim.outputs import temporary_name
from cablesim.protocol import Display, OverlayLine
from cablesim.rendering import open_renderer


@dataclass(frozen=True)
class VideoSettings:
    path: Path
    fps: float = 30.0
    width: int = 1280
    height: int = 720
    camera: str | None = None
    overlay: bool = True
    shadows: bool = False  # shadows and reflections: about 3x slower on a software renderer

    def __post_init__(self):
        if not 1 <= self.fps <= 240:
            raise SettingsError("--fps must be in [1, 240]")
        for name in ("width", "height"):
            value = getattr(self, name)
            if not 16 <= value <= 4096 or value % 16:
                raise SettingsError(f"--{name} must be a multiple of 16 in [16, 4096] (H.264 blocks)")


def overlay_text(frame: np.ndarray, lines: list[str]) -> np.ndarray:
    image = Image.fromarray(frame)
    draw = ImageDraw.Draw(image)
    size = max(12, frame.shape[0] // 36)
    font = ImageFont.load_default(size=size)
    x, y = size, size // 2
    for line in lines:
        draw.text((x + 1, y + 1), line, fill=(0, 0, 0), font=font)
        draw.text((x, y), line, fill=(255, 255, 255), font=font)
        y += int(size * 1.3)
    return np.asarray(image)


def overlay_line(line: OverlayLine, tick: Tick) -> str:
    column = np.ravel(tick.column(line.key)).astype(float) * line.scale
    if line.reduce == "min..max":
        return line.template.format(column.min(), column.max())
    return line.template.format(column[line.index if line.index is not None else 0])


class VideoSink:
    def __init__(self, settings: VideoSettings, info: dict):
        self.settings = settings
        self.info = info
        self.frames = 0
        self.render_s = 0.0

    def prepare(self, model, display: Display) -> None:
        """Check the camera and open the GL context now (a RenderError names the backends)."""
        s = self.settings
        self.display = display
        camera = s.camera or display.video_camera
        names = [model.camera(i).name for i in range(model.ncam)]
        if s.camera is not None and s.camera not in names:
            raise SettingsError(
                f"unknown camera '{s.camera}'; this model has: "
                f"{', '.join(names) or 'none (free camera only)'}"
            )
        self.camera = camera if camera in names else -1
        self.renderer = open_renderer(model, s.height, s.width)  # a RenderError names the backends
        if not s.shadows:
            self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0

    def open(self, model, data, robot, n_ticks, period):
        s = self.settings
        if not hasattr(self, "renderer"):
            self.prepare(model, robot.display)
        s.path.parent.mkdir(parents=True, exist_ok=True)
        self.partial = temporary_name(s.path)  # renamed to s.path once complete
        self.writer = imageio.get_writer(
            str(self.partial),
            fps=s.fps,
            codec="libx264",
            pixelformat="yuv420p",
            macro_block_size=16,
            ffmpeg_log_level="error",
        )
        self.n_frames = int(round(n_ticks * period * s.fps))
        self.label = f"{self.info['scenario']} / {self.info['controller']}"

    def render(self, data, tick: Tick | None = None) -> np.ndarray:
        self.renderer.update_scene(data, camera=self.camera)
        if tick is not None:
            self._draw_markers(tick)
        return self.renderer.render()

    def _draw_markers(self, tick: Tick) -> None:
        scene = self.renderer.scene
        for marker in self.display.markers:
            if not marker.video or scene.ngeom >= scene.maxgeom:
                continue
            pos = np.ravel(tick.column(marker.key))[:3].astype(float)
            rgba = np.array([*marker.color, 255], dtype=np.float32) / 255.0
            mujoco.mjv_initGeom(
                scene.geoms[scene.ngeom],
                mujoco.mjtGeom.mjGEOM_SPHERE,
                np.array([max(marker.radius, 0.02), 0.0, 0.0]),
                pos,
                np.eye(3).ravel(),
                rgba,
            )
            scene.ngeom += 1

    def _lines(self, tick: Tick) -> list[str]:
        return [self.label, f"t = {tick.t:6.2f} s"] + [overlay_line(o, tick) for o in self.display.overlay]

    def _render_due(self, data) -> None:
        while self.frames < self.n_frames and data.time >= self.frames / self.settings.fps - 1e-9:
            start = time.perf_counter()
            frame = self.render(data, self.tick)
            if self.settings.overlay:
                frame = overlay_text(frame, self._lines(self.tick))
            self.writer.append_data(frame)
            self.render_s += time.perf_counter() - start
            self.frames += 1

    def on_tick(self, tick: Tick, data) -> None:
        self.tick = tick
        self._render_due(data)

    def on_physics_step(self, data) -> None:
        self._render_due(data)

    def close(self, outcome: RunOutcome) -> None:
        if hasattr(self, "writer"):
            self.writer.close()
            self.partial.replace(self.settings.path)
        if hasattr(self, "renderer"):
            self.renderer.close()
