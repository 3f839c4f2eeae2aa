"""Video sink: offscreen frames through ``mujoco.Renderer`` at the video rate, written as H.264
(yuv420p, so common players open it) by imageio-ffmpeg, with a small overlay of the time and
the run's key figures.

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

from cablesim.errors import RenderError, SettingsError
from cablesim.loop import RunOutcome, Tick

DEFAULT_CAMERAS = {"cable": "workspace", "brachiation": "track"}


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


class VideoSink:
    def __init__(self, settings: VideoSettings, info: dict):
        self.settings = settings
        self.info = info
        self.frames = 0
        self.render_s = 0.0

    def prepare(self, model, robot_kind: str) -> None:
        """Check the camera and open the GL context now (a RenderError names the backends)."""
        s = self.settings
        camera = s.camera or DEFAULT_CAMERAS.get(robot_kind)
        names = [model.camera(i).name for i in range(model.ncam)]
        if s.camera is not None and s.camera not in names:
            raise SettingsError(f"unknown camera '{s.camera}'; this model has: "
                                f"{', '.join(names) or 'none (free camera only)'}")
        self.camera = camera if camera in names else -1
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, s.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, s.height)
        try:
            self.renderer = mujoco.Renderer(model, s.height, s.width)
        except Exception as exc:  # the GL libraries raise their own types
            raise RenderError(f"could not open an offscreen GL context for the video "
                              f"({type(exc).__name__}: {exc}); tried MUJOCO_GL=egl, then osmesa") from None
        if not s.shadows:
            self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0

    def open(self, model, data, robot, n_ticks, period):
        s = self.settings
        self.robot = robot
        if not hasattr(self, "renderer"):
            self.prepare(model, robot.kind)
        s.path.parent.mkdir(parents=True, exist_ok=True)
        self.writer = imageio.get_writer(str(s.path), fps=s.fps, codec="libx264",
                                         pixelformat="yuv420p", macro_block_size=16,
                                         ffmpeg_log_level="error")
        self.n_frames = int(round(n_ticks * period * s.fps))
        self.label = f"{self.info['scenario']} / {self.info['controller']}"

    def render(self, data) -> np.ndarray:
        self.renderer.update_scene(data, camera=self.camera)
        return self.renderer.render()

    def _lines(self, tick: Tick) -> list[str]:
        row = tick.robot_row
        lines = [self.label, f"t = {tick.t:6.2f} s"]
        if self.robot.kind == "cable":
            err = np.linalg.norm(row["pose"][:3] - row["pose_ref"][:3])
            lines.append(f"position error {err * 1e3:7.2f} mm")
            lines.append(f"tensions {row['tension'].min():5.1f} .. {row['tension'].max():5.1f} N")
        else:
            lines.append(f"torque {tick.applied[0]:+6.1f} N m   grasps {tick.observation.grasps}")
        return lines

    def _render_due(self, data) -> None:
        while self.frames < self.n_frames and data.time >= self.frames / self.settings.fps - 1e-9:
            start = time.perf_counter()
            frame = self.render(data)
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
        if hasattr(self, "renderer"):
            self.renderer.close()
