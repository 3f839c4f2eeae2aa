"""Obstacles on the brachiation robot's line (dampers, spacers, clamps, marker balls): their
settings text, the layouts (the shipped one and seeded random ones), the checks a layout must
pass before a run, and their MjSpec geoms.

An obstacle is written ``X:LENGTH[:RADIUS[:SHAPE]]``: it starts ``X`` m along the line from the
starting grasp (hand 1 at x = 0) and covers ``LENGTH`` m of it. A ``cylinder`` (the default) is
coaxial with the line, of ``RADIUS`` (default :data:`CYLINDER_RADIUS`); a ``sphere`` is centred
on the line, its diameter the length (a radius, if given, must be half the length). They are
geoms ``obstacle_<k>`` of the line's body (a flexible line's segment under their centre), k from
0 in order along the line, and they collide with the robot's links (contype / conaffinity bit
:data:`OBSTACLE_BIT`, nothing else changed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from cablesim.robots.brachiation import names
from cablesim.robots.brachiation.flexible_line import NODE_PREFIX, Span

CYLINDER_RADIUS = 0.04  # m: a Stockbridge damper's clamp and a spacer's body are 3-5 cm
SHAPES = ("cylinder", "sphere")
OBSTACLE_BIT = 2  # contype of the obstacles, conaffinity of the robot's link geoms
ROBOT_GEOMS = names.LINK_GEOMS

# The random layouts (task.obstacle_seed) and the shipped brachiation-line layout: lengths
# uniform in [0.10, 0.25] m, gaps (end to next start) uniform in [0.6, 1.8] m (mean 1.2 m), one
# obstacle in four a marker ball, the first starting 1.2-2.4 m ahead of the starting grasp, the
# line's last metre clear (a robot that passes the last obstacle has the line to hold on to).
LENGTH_RANGE = (0.10, 0.25)
GAP_RANGE = (0.6, 1.8)
SPHERE_SHARE = 0.25
FIRST_START = (1.2, 2.4)
END_CLEAR = 1.0
MIN_FOOTHOLD = 1e-3  # m: a free stretch of the line narrower than this holds no grasp


@dataclass(frozen=True)
class Obstacle:
    """One obstacle: it covers x in [start, start + length] along the line."""

    start: float
    length: float
    radius: float
    shape: str = "cylinder"

    @property
    def end(self) -> float:
        return self.start + self.length

    @property
    def centre(self) -> float:
        return self.start + 0.5 * self.length

    def text(self) -> str:
        """As the task's settings write it."""
        if self.shape == "sphere":
            return f"{self.start:.6g}:{self.length:.6g}::sphere"
        return f"{self.start:.6g}:{self.length:.6g}:{self.radius:.6g}"


def parse_obstacle(text: str) -> Obstacle:
    """``X:LENGTH[:RADIUS[:SHAPE]]`` -> Obstacle; ValueError (one line) on anything else."""
    parts = [p.strip() for p in text.split(":")]
    if not 2 <= len(parts) <= 4:
        raise ValueError(f"obstacle {text!r}: write X:LENGTH[:RADIUS[:cylinder|sphere]]")
    shape = parts[3] if len(parts) == 4 else "cylinder"
    if shape not in SHAPES:
        raise ValueError(f"obstacle {text!r}: shape {shape!r} is not one of {', '.join(SHAPES)}")
    try:
        numbers = [float(p) for p in parts[:3] if p.lower() not in ("", "none")]
    except ValueError:
        raise ValueError(f"obstacle {text!r}: X, LENGTH and RADIUS are numbers (m)") from None
    start, length = numbers[0], numbers[1]
    if not all(math.isfinite(v) for v in numbers):
        raise ValueError(f"obstacle {text!r}: every number must be finite")
    if length <= 0:
        raise ValueError(f"obstacle {text!r}: its length must be positive, not {length:g} m")
    radius = numbers[2] if len(numbers) == 3 else None
    if shape == "sphere":
        if radius is not None and abs(radius - length / 2) > 1e-9:
            raise ValueError(f"obstacle {text!r}: a sphere's radius is half its length ({length / 2:g} m)")
        radius = length / 2
    elif radius is None:
        radius = CYLINDER_RADIUS
    if not 0 < radius <= 0.3:
        raise ValueError(f"obstacle {text!r}: its radius must be in (0, 0.3] m, not {radius:g}")
    return Obstacle(start, length, radius, shape)


def parse_layout(items: tuple[str, ...]) -> tuple[Obstacle, ...]:
    """The task's obstacle texts, in their order along the line; overlapping ones refused."""
    obstacles = tuple(sorted((parse_obstacle(t) for t in items), key=lambda o: o.start))
    for k, (a, b) in enumerate(zip(obstacles, obstacles[1:], strict=False)):
        if b.start < a.end:
            raise ValueError(
                f"obstacles {k} (x {a.start:g} to {a.end:g} m) and {k + 1} "
                f"(x {b.start:g} to {b.end:g} m) overlap"
            )
    return obstacles


def random_layout(seed: int, line_length: float) -> tuple[Obstacle, ...]:
    """A layout drawn from the module's distribution over ``line_length`` m (seeded)."""
    rng = np.random.default_rng(seed)
    out: list[Obstacle] = []
    x = rng.uniform(*FIRST_START)
    while True:
        length = round(float(rng.uniform(*LENGTH_RANGE)), 3)
        sphere = rng.random() < SPHERE_SHARE
        if x + length > line_length - END_CLEAR:
            return tuple(out)
        radius = length / 2 if sphere else CYLINDER_RADIUS
        out.append(Obstacle(round(x, 3), length, radius, "sphere" if sphere else "cylinder"))
        x = out[-1].end + float(rng.uniform(*GAP_RANGE))


def keep_out(obstacles: tuple[Obstacle, ...], margin: float) -> np.ndarray:
    """(k, 2): the x intervals of the line where no grasp may be made (each obstacle and
    ``margin`` either side)."""
    if not obstacles:
        return np.zeros((0, 2))
    return np.array([[o.start - margin, o.end + margin] for o in obstacles])


def blocking(intervals: np.ndarray, x: float) -> int | None:
    """The index of the keep-out interval holding ``x``, or None."""
    inside = np.nonzero((intervals[:, 0] <= x) & (x <= intervals[:, 1]))[0]
    return int(inside[0]) if inside.size else None


def check_layout(
    obstacles: tuple[Obstacle, ...],
    margin: float,
    spacing: tuple[float, float],
    hands_at_start: tuple[float, ...],
    line_end: float,
) -> None:
    """Refuse (ValueError, one line) a layout the robot cannot start on or travel along: an
    obstacle over a hand at the start, or beyond the line's end, or a stretch that no grasp
    spacing in ``spacing`` (the robot's reachable range) can bridge."""
    zones = keep_out(obstacles, margin)
    for x in hands_at_start:
        k = blocking(zones, x)
        if k is not None:
            o = obstacles[k]
            raise ValueError(
                f"obstacle {k} (x {o.start:g} to {o.end:g} m, margin {margin:g} m) is over a starting "
                f"grasp at x = {x:.3g} m"
            )
    for k, o in enumerate(obstacles):
        if o.end + margin > line_end:
            raise ValueError(
                f"obstacle {k} (x {o.start:g} to {o.end:g} m) is beyond the line's end ({line_end:g} m)"
            )
    lo, hi = spacing
    reach = [(0.0, 0.0)]  # the grasp points reachable so far, as intervals
    while max(b for _, b in reach) + hi < line_end:
        ahead = _merge([(a + lo, b + hi) for a, b in reach])
        nxt = _subtract(ahead, zones, line_end)
        if not nxt:
            last = max(b for _, b in reach)
            ks = [i for i, (za, zb) in enumerate(zones) if zb > last and za < last + hi]
            names = ", ".join(str(i) for i in ks)
            raise ValueError(
                f"no reachable spacing ({lo:g} to {hi:g} m) gets past obstacle{'s' * (len(ks) > 1)} {names} "
                f"(x {obstacles[ks[0]].start:g} to {obstacles[ks[-1]].end:g} m, margin {margin:g} m) from "
                f"x = {last:.3g} m, the last grasp point reachable"
            )
        reach = nxt


def _merge(intervals: list[tuple[float, float]]) -> list[tuple[float, float]]:
    out: list[tuple[float, float]] = []
    for a, b in sorted(intervals):
        if out and a <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], b))
        else:
            out.append((a, b))
    return out


def _subtract(intervals, zones: np.ndarray, line_end: float) -> list[tuple[float, float]]:
    """``intervals`` less the keep-out ``zones``, cut at the line's end."""
    out = []
    for a, b in intervals:
        pieces = [(a, min(b, line_end))]
        for za, zb in zones:
            pieces = [
                p for lo_, hi_ in pieces for p in ((lo_, min(hi_, za)), (max(lo_, zb), hi_)) if p[1] > p[0]
            ]
        out += [p for p in pieces if p[1] - p[0] >= MIN_FOOTHOLD]
    return out


def add_obstacles(
    spec: mujoco.MjSpec, obstacles: tuple[Obstacle, ...], line_end: float | None, span: Span | None = None
) -> None:
    """The obstacles as geoms of the line's body, colliding with the robot's links only; the
    line drawn to ``line_end`` when it is set. On a flexible ``span`` each rides on the segment
    under its centre, moving with it."""
    line = spec.body("line")
    if line_end is not None and span is None:
        spec.geom("line").fromto = [-1.5, 0, 0, line_end, 0, 0]
    for k, o in enumerate(obstacles):
        body, x0 = line, 0.0
        if span is not None:
            node = span.node_at(o.centre)
            body, x0 = spec.body(f"{NODE_PREFIX}{node}"), float(span.node_x()[node])
        geom = body.add_geom()
        geom.name = f"obstacle_{k}"
        if o.shape == "cylinder":
            geom.type = mujoco.mjtGeom.mjGEOM_CYLINDER
            geom.fromto = [o.start - x0, 0, 0, o.end - x0, 0, 0]
            geom.size = [o.radius, 0, 0]
        else:
            geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
            geom.pos = [o.centre - x0, 0, 0]
            geom.size = [o.radius, 0, 0]
        geom.contype, geom.conaffinity = OBSTACLE_BIT, 0
        geom.rgba = [0.55, 0.55, 0.6, 1.0]
    if obstacles:
        for name in ROBOT_GEOMS:
            spec.geom(name).conaffinity = OBSTACLE_BIT


def obstacles_from_model(model: mujoco.MjModel) -> tuple[Obstacle, ...]:
    """The obstacles of a compiled model (geoms ``obstacle_<k>``), as the controller sees them."""
    out = []
    for g in range(model.ngeom):
        name = model.geom(g).name
        if not name.startswith("obstacle_"):
            continue
        centre = float(model.body_pos[model.geom_bodyid[g], 0] + model.geom_pos[g, 0])
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE:
            r = float(model.geom_size[g, 0])
            out.append((int(name.split("_")[1]), Obstacle(centre - r, 2 * r, r, "sphere")))
        else:
            r, half = float(model.geom_size[g, 0]), float(model.geom_size[g, 1])
            out.append((int(name.split("_")[1]), Obstacle(centre - half, 2 * half, r, "cylinder")))
    return tuple(o for _, o in sorted(out, key=lambda p: p[0]))
