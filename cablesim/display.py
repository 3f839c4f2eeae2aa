"""What the sinks show of a robot (:attr:`cablesim.protocol.Robot.display`): the rerun panels
and their series, the markers, the video overlay, and the 3-D framing."""

from __future__ import annotations

from dataclasses import dataclass

Color = tuple[int, int, int]


@dataclass(frozen=True)
class Series:
    """One time series at rerun ``path``: ``scale`` times element ``index`` of the tick column
    ``key`` (a trace constant's largest element when ``index`` is None), or the fixed ``value``."""

    path: str
    label: str
    key: str = ""
    index: int | None = None
    color: Color = (31, 119, 180)
    scale: float = 1.0
    value: float | None = None


@dataclass(frozen=True)
class Panel:
    """A time-series panel of the rerun blueprint."""

    origin: str
    name: str
    series: tuple[Series, ...]


@dataclass(frozen=True)
class Marker:
    """A 3-D point per tick: the first three entries (world x, y, z) of the tick column ``key``,
    optionally with its trail; ``video`` also draws it as a sphere in the video's frames."""

    path: str
    key: str
    color: Color
    radius: float = 0.02
    trail: bool = False
    video: bool = False


@dataclass(frozen=True)
class OverlayLine:
    """One line of the video overlay: ``template.format(value * scale)`` of a tick column."""

    template: str
    key: str
    index: int | None = None
    scale: float = 1.0
    reduce: str | None = None  # "min..max": the column's range, formatted as two values


@dataclass(frozen=True)
class Display:
    """What the sinks show of a robot: panels, markers, cameras, overlay, the 3-D framing."""

    panels: tuple[Panel, ...]
    markers: tuple[Marker, ...] = ()
    overlay: tuple[OverlayLine, ...] = ()
    video_camera: str | None = None  # a model camera; None: MuJoCo's free camera
    eye: tuple[float, float, float] = (3.0, -3.0, 2.0)  # rerun's 3-D view: camera position
    look_at: tuple[float, float, float] = (0.0, 0.0, 0.0)  # and the point it looks at
    tendon_tension: str | None = None  # tick column colouring the spatial tendons
    tension_limit: str | None = None  # trace constant giving their upper bound
    tendon_path: str = "/world/tendons"  # the rerun entity of the tendons
    tendon_slack_below: float = 0.0  # a tendon under this tension is drawn as slack (grey)
    prediction_color: Color = (230, 120, 20)
