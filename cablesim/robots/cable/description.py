"""A cable robot as data: the robot description file (TOML) that names its platform and its
cables, read and validated before anything runs (docs/robots/any-cable-robot.md, "The description file").

```toml
name = "my-robot"
source = "where the numbers come from"
[platform]
mass = 10.0                            # kg
inertia = [0.42, 0.42, 0.83, 0, 0, 0]  # Ixx Iyy Izz Ixy Ixz Iyz about the COM, platform frame, kg m^2
com = [0.0, 0.0, 0.0]                  # COM in the platform frame, m
start = [0.0, 0.0, 1.0]                # the platform frame's position at t = 0 (level), m
[[cable]]                              # one table per cable, in actuator order
anchor = [-2.0, 1.5, 3.0]              # on the frame, world coordinates, m
attachment = [-0.1, 0.1, 0.0]          # on the platform, platform frame, m
tension = [1.0, 100.0]                 # N: the bounds every controller respects
ea = 563005.0                          # optional, N: axial stiffness E A (default IPAnema's)
damping = 11260.0                      # optional, N s: damping per unit length (default IPAnema's)
[winch]                                # optional: every cable's winch (plant.winch=motor), defaults below
radius = 0.04                          # m, the drum's
inertia = 0.004                        # kg m^2, drum, gear and motor reflected at the drum
viscous = 0.01                         # N m s/rad, viscous friction at the drum
coulomb = 0.05                         # N m, Coulomb friction at the drum
torque_max = 8.0                       # N m, the motor's torque limit at the drum
speed_max = 60.0                       # rad/s, the drum's speed limit
```

Every error names the file and the key, as one line (:class:`DescriptionError`).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cablesim.errors import ModelError

DOF = 6  # a spatial platform's degrees of freedom
GRAVITY = np.array([0.0, 0.0, -9.81])  # m/s^2, every generated model's
TOP_KEYS = {"name", "source", "platform", "cable", "winch"}
PLATFORM_KEYS = {"mass", "inertia", "com", "start"}
CABLE_KEYS = {"anchor", "attachment", "tension"}
ELASTIC_KEYS = {"ea", "damping"}  # optional: the cable's axial stiffness and damping
# IPAnema's cables as identified by Tempel et al. (2015): c = 112601 N/m and d = 2252 N s/m at
# 5 m of length, so E A = c L and the damping per unit length d L (k = E A / L0, c = d L / L0).
IPANEMA_EA = 112601.0 * 5.0  # N
IPANEMA_DAMPING = 2252.0 * 5.0  # N s
# A winch of IPAnema's class when a description names none (docs/robots/any-cable-robot.md,
# "Elastic cables and winches"): a 40 mm drum behind a 1:5 gear, so 0.004 kg m^2 at the drum
# (a 1.2e-4 kg m^2 rotor x 25 plus the drum); its torque limit holds twice the seed's 100 N.
WINCH_DEFAULTS = {
    "radius": 0.04,  # m
    "inertia": 0.004,  # kg m^2
    "viscous": 0.01,  # N m s/rad
    "coulomb": 0.05,  # N m
    "torque_max": 8.0,  # N m
    "speed_max": 60.0,  # rad/s
}
WINCH_POSITIVE = {"radius", "inertia", "torque_max", "speed_max"}  # the rest may be 0


class DescriptionError(ModelError):
    """A robot description that cannot describe a robot: the message names the file and key."""


@dataclass(frozen=True)
class CableRobotDescription:
    """A validated description; arrays in SI units, cables in actuator order."""

    name: str
    source: str
    mass: float
    inertia: np.ndarray  # (3, 3) about the COM, platform frame
    com: np.ndarray  # (3,) platform frame
    start: np.ndarray  # (3,) the platform frame's position at t = 0
    anchors: np.ndarray  # (m, 3) world frame
    attachments: np.ndarray  # (m, 3) platform frame
    tension_min: np.ndarray  # (m,)
    tension_max: np.ndarray  # (m,)
    ea: np.ndarray  # (m,) N, axial stiffness E A
    damping: np.ndarray  # (m,) N s, damping per unit length
    winch: tuple[tuple[str, float], ...] = tuple(WINCH_DEFAULTS.items())  # every cable's, by key
    path: str = ""

    def winch_value(self, key: str) -> float:
        return dict(self.winch)[key]

    @property
    def n_cables(self) -> int:
        return len(self.anchors)

    @property
    def start_com(self) -> np.ndarray:
        """The COM's position at t = 0 (level platform): the generated body's frame."""
        return self.start + self.com

    def to_toml(self) -> str:
        """The description as a file (what ``cablesim import-caspr`` writes)."""
        i = self.inertia
        lines = [
            f"name = {_quote(self.name)}",
            f"source = {_quote(self.source)}",
            "",
            "[platform]",
            f"mass = {_num(self.mass)}  # kg",
            f"inertia = {_vec([i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]])}"
            "  # Ixx Iyy Izz Ixy Ixz Iyz about the COM, platform frame, kg m^2",
            f"com = {_vec(self.com)}  # COM in the platform frame, m",
            f"start = {_vec(self.start)}  # the platform frame's position at t = 0 (level), m",
        ]
        cables = zip(
            self.anchors,
            self.attachments,
            self.tension_min,
            self.tension_max,
            self.ea,
            self.damping,
            strict=True,
        )
        for a, b, lo, hi, ea, damping in cables:
            lines += [
                "",
                "[[cable]]",
                f"anchor = {_vec(a)}",
                f"attachment = {_vec(b)}",
                f"tension = {_vec([lo, hi])}",
                f"ea = {_num(ea)}",
                f"damping = {_num(damping)}",
            ]
        lines += ["", "[winch]"] + [f"{key} = {_num(value)}" for key, value in self.winch]
        return "\n".join(lines) + "\n"


def read_description(path: str | Path) -> CableRobotDescription:
    """Read and validate a description file (:class:`DescriptionError` on any fault)."""
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError) as exc:
        raise DescriptionError(
            f"robot description {path}: cannot read it ({exc.__class__.__name__})"
        ) from None
    except tomllib.TOMLDecodeError as exc:
        raise DescriptionError(f"robot description {path}: not TOML ({exc})") from None
    return parse_description(raw, str(path))


def parse_description(raw: dict, where: str = "<description>") -> CableRobotDescription:
    """Validate a parsed description (``where`` names it in errors)."""
    check = _Checker(where)
    check.keys(raw, TOP_KEYS, "", required={"name", "platform", "cable"})
    name = check.text(raw, "name")
    source = check.text(raw, "source") if "source" in raw else ""
    platform = check.table(raw, "platform")
    check.keys(platform, PLATFORM_KEYS, "platform.", required=PLATFORM_KEYS)
    mass = check.number(platform, "mass", "platform.mass")
    if mass <= 0:
        check.fail("platform.mass", f"is {mass:g}; a mass must be > 0 kg")
    moments = check.vector(platform, "inertia", 6, "platform.inertia")
    inertia = np.array(
        [
            [moments[0], moments[3], moments[4]],
            [moments[3], moments[1], moments[5]],
            [moments[4], moments[5], moments[2]],
        ]
    )
    if np.linalg.eigvalsh(inertia).min() <= 0:
        check.fail("platform.inertia", "is not positive definite")
    com = check.vector(platform, "com", 3, "platform.com")
    start = check.vector(platform, "start", 3, "platform.start")
    cables = raw["cable"]
    if not isinstance(cables, list) or not all(isinstance(c, dict) for c in cables):
        check.fail("cable", "must be [[cable]] tables")
    if len(cables) < DOF:
        check.fail("cable", f"has {len(cables)} cables; a {DOF}-DoF platform needs at least {DOF}")
    anchors, attachments, lo, hi, eas, dampings = [], [], [], [], [], []
    for k, cable in enumerate(cables, start=1):
        key = f"cable[{k}]"
        check.keys(cable, CABLE_KEYS | ELASTIC_KEYS, f"{key}.", required=CABLE_KEYS)
        ea = check.number(cable, "ea", f"{key}.ea") if "ea" in cable else IPANEMA_EA
        if ea <= 0:
            check.fail(f"{key}.ea", f"is {ea:g} N; an axial stiffness must be > 0")
        damping = check.number(cable, "damping", f"{key}.damping") if "damping" in cable else IPANEMA_DAMPING
        if damping < 0:
            check.fail(f"{key}.damping", f"is {damping:g} N s; a damping must be >= 0")
        eas.append(ea)
        dampings.append(damping)
        anchors.append(check.vector(cable, "anchor", 3, f"{key}.anchor"))
        attachments.append(check.vector(cable, "attachment", 3, f"{key}.attachment"))
        t_lo, t_hi = check.vector(cable, "tension", 2, f"{key}.tension")
        if t_lo < 0:
            check.fail(f"{key}.tension", f"lower bound {t_lo:g} N is below 0: a cable cannot push")
        if t_lo >= t_hi:
            check.fail(f"{key}.tension", f"lower bound {t_lo:g} N is not below the upper bound {t_hi:g} N")
        lo.append(t_lo)
        hi.append(t_hi)
    winch = dict(WINCH_DEFAULTS)
    if "winch" in raw:
        table = check.table(raw, "winch")
        check.keys(table, set(WINCH_DEFAULTS), "winch.", required=set())
        for key in table:
            value = check.number(table, key, f"winch.{key}")
            if value < 0 or (key in WINCH_POSITIVE and value == 0):
                check.fail(
                    f"winch.{key}", f"is {value:g}; it must be {'> 0' if key in WINCH_POSITIVE else '>= 0'}"
                )
            winch[key] = value
    desc = CableRobotDescription(
        name=name,
        source=source,
        mass=mass,
        inertia=inertia,
        com=np.asarray(com),
        start=np.asarray(start),
        anchors=np.array(anchors),
        attachments=np.array(attachments),
        tension_min=np.array(lo),
        tension_max=np.array(hi),
        ea=np.array(eas),
        damping=np.array(dampings),
        winch=tuple(winch.items()),
        path=where,
    )
    _check_start(desc, check)
    return desc


def _check_start(desc: CableRobotDescription, check: _Checker) -> None:
    """The level platform at ``start``: inside the anchors' hull (the hull of the anchors and
    their feet on the floor, z = 0, so that a suspended robot's platform may hang below them),
    and held at rest by bounded tensions (an LP,
    :func:`~cablesim.robots.cable.wrench_workspace.feasible_tensions`)."""
    from scipy.spatial import ConvexHull, QhullError

    from cablesim.robots.cable.wrench_workspace import feasible_tensions

    c = desc.start_com
    floor = desc.anchors.copy()
    floor[:, 2] = min(0.0, float(desc.anchors[:, 2].min()))  # a suspended robot hangs below its anchors
    try:
        hull = ConvexHull(np.vstack([desc.anchors, floor]))
        outside = bool(np.any(hull.equations[:, :3] @ c + hull.equations[:, 3] > 1e-9))
    except (QhullError, ValueError):  # anchors in one vertical plane: no volume to stand in
        outside = True
    if outside:
        check.fail("platform.start", f"{_vec(desc.start)} lies outside the anchors' hull")
    jac = structure_at_rest(desc)
    wrench = np.concatenate([-desc.mass * GRAVITY, np.zeros(3)])
    if feasible_tensions(jac, wrench, desc.tension_min, desc.tension_max) is None:
        check.fail(
            "platform.start", f"{_vec(desc.start)}: no tensions within the bounds hold the platform there"
        )


def structure_at_rest(desc: CableRobotDescription) -> np.ndarray:
    """J (paper 000 eq. 2) of the level platform at its start, (6, m), about the COM."""
    arms = desc.attachments - desc.com
    vec = desc.anchors - arms - desc.start_com
    unit = vec / np.linalg.norm(vec, axis=1, keepdims=True)
    return np.vstack([unit.T, np.cross(arms, unit).T])


class _Checker:
    def __init__(self, where: str):
        self.where = where

    def fail(self, key: str, why: str):
        raise DescriptionError(f"robot description {self.where}: {key} {why}")

    def keys(self, table: dict, allowed: set[str], prefix: str, required: set[str]) -> None:
        for key in sorted(required - set(table)):
            self.fail(f"{prefix}{key}", "is missing")
        for key in sorted(set(table) - allowed):
            self.fail(f"{prefix}{key}", f"is not a key here (known: {', '.join(sorted(allowed))})")

    def text(self, table: dict, key: str) -> str:
        if not isinstance(table[key], str):
            self.fail(key, "must be a string")
        return table[key]

    def table(self, table: dict, key: str) -> dict:
        if not isinstance(table[key], dict):
            self.fail(key, f"must be a [{key}] table")
        return table[key]

    def number(self, table: dict, key: str, full: str) -> float:
        value = table[key]
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            self.fail(full, f"must be a finite number, got {value!r}")
        return float(value)

    def vector(self, table: dict, key: str, n: int, full: str) -> list[float]:
        value = table[key]
        if not isinstance(value, list) or len(value) != n:
            got = f"{len(value)} values" if isinstance(value, list) else repr(value)
            self.fail(full, f"needs {n} numbers, got {got}")
        out = []
        for x in value:
            if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
                self.fail(full, f"needs {n} finite numbers, got {x!r}")
            out.append(float(x))
        return out


def _num(x: float) -> str:
    return repr(float(x))


def _vec(values) -> str:
    return "[" + ", ".join(_num(v) for v in values) + "]"


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'
