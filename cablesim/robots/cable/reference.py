"""Pose reference trajectories for the cable robot: the paper's and one read from CSV."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cablesim.errors import SettingsError

PAPER_T_END = 5.0  # s: paper 000 section 6 runs its reference for 5 s


class PaperReference:
    """X(t) = [0.2 sin t, 0.4 sin t, 1 + 0.2 t^2 - 0.03 t^3, 0, 0, 0] (paper 000, section 6),
    defined over the paper's 5 s (:class:`EndingReference` says what follows)."""

    t_start = 0.0
    t_end = PAPER_T_END

    def sample(self, t: np.ndarray):
        """Pose, rate and acceleration at times ``t``; each of shape (len(t), 6)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        pose, rate, acc = np.zeros((3, t.size, 6))
        s, c = np.sin(t), np.cos(t)
        pose[:, 0], rate[:, 0], acc[:, 0] = 0.2 * s, 0.2 * c, -0.2 * s
        pose[:, 1], rate[:, 1], acc[:, 1] = 0.4 * s, 0.4 * c, -0.4 * s
        pose[:, 2] = 1.0 + 0.2 * t**2 - 0.03 * t**3
        rate[:, 2] = 0.4 * t - 0.09 * t**2
        acc[:, 2] = 0.4 - 0.18 * t
        return pose, rate, acc

    def pose_at(self, t: float) -> np.ndarray:
        """The pose at one time, without the array machinery of :meth:`sample`."""
        s = math.sin(t)
        return np.array([0.2 * s, 0.4 * s, 1.0 + 0.2 * t * t - 0.03 * t**3, 0.0, 0.0, 0.0])


class EndingReference:
    """A reference defined over [t_start, t_end], held outside it.

    Before ``t_start`` it holds its first pose at rest. After ``t_end`` it comes to rest over
    ``stop_s`` along the quartic that starts from its end pose p0, rate v0 and acceleration a0
    and ends with zero rate and acceleration,

        p(tau) = p0 + v0 tau + a0 tau^2 / 2 + c3 tau^3 + c4 tau^4,
        c3 = -(v0 / T^2 + 2 a0 / (3 T)),  c4 = (v0 + a0 T / 2) / (2 T^3),

    (it travels v0 T / 2 + a0 T^2 / 12 more), and then holds that final pose. ``stop_s`` 0
    holds the end pose at once: a step in rate that a controller previewing the reference
    brakes for before ``t_end``.
    """

    def __init__(self, defined, stop_s: float):
        self.defined = defined
        self.t_start, self.t_end = float(defined.t_start), float(defined.t_end)
        self.stop_s = float(stop_s)
        p0, v0, a0 = (x[0] for x in defined.sample(np.array([self.t_end])))
        self._start = defined.sample(np.array([self.t_start]))[0][0]
        if self.stop_s > 0:
            T = self.stop_s
            self._stop = (p0, v0, a0, -(v0 / T**2 + 2 * a0 / (3 * T)), (v0 + a0 * T / 2) / (2 * T**3))
        else:
            self._stop = (p0, 0 * v0, 0 * a0, 0 * v0, 0 * v0)
        self._final = self._stopping_pose(np.array([[self.stop_s]]))[0]  # held from rest_time on

    @property
    def rest_time(self) -> float:
        """From this time on the reference holds its final pose."""
        return self.t_end + self.stop_s

    def sample(self, t: np.ndarray):
        """Pose, rate and acceleration at times ``t``; each of shape (len(t), 6)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        inside = (t >= self.t_start) & (t <= self.t_end)
        if inside.all():
            return self.defined.sample(t)
        pose, rate, acc = np.zeros((3, t.size, 6))
        if inside.any():
            pose[inside], rate[inside], acc[inside] = self.defined.sample(t[inside])
        pose[t < self.t_start] = self._start
        after = t > self.t_end
        tau = np.minimum(t[after] - self.t_end, self.stop_s)[:, None]
        p0, v0, a0, c3, c4 = self._stop
        pose[after] = self._stopping_pose(tau)
        rate[after] = v0 + a0 * tau + 3 * c3 * tau**2 + 4 * c4 * tau**3
        acc[after] = a0 + 6 * c3 * tau + 12 * c4 * tau**2
        return pose, rate, acc

    def _stopping_pose(self, tau: np.ndarray) -> np.ndarray:
        """The quartic's pose at ``tau`` (n, 1) after ``t_end``."""
        p0, v0, a0, c3, c4 = self._stop
        return p0 + v0 * tau + a0 * tau**2 / 2 + c3 * tau**3 + c4 * tau**4

    def pose_at(self, t: float) -> np.ndarray:
        """The pose at one time (every tick asks): the defined reference's own, the start, or
        the quartic, without :meth:`sample`'s masks (the same arithmetic, to the bit)."""
        if self.t_start <= t <= self.t_end:
            return self.defined.pose_at(t)
        if t < self.t_start:
            return self._start.copy()
        if t - self.t_end >= self.stop_s:
            return self._final.copy()
        return self._stopping_pose(np.array([[t - self.t_end]]))[0]


COLUMNS = ("t", "x", "y", "z", "roll", "pitch", "yaw")
MIN_ROWS = 4


def read_reference_csv(path: str | Path) -> np.ndarray:
    """Rows of t, x, y, z, roll, pitch, yaw (s, m, rad) from a CSV file.

    Lines starting with ``#`` and blank lines are skipped; a first line of column names (``t,x,
    y,z,roll,pitch,yaw``, in that order) is accepted. Every value must be finite, the times
    strictly increasing, and there must be at least four rows. Errors name the row and column.
    """
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise SettingsError(f"reference CSV {path}: cannot read it ({exc})") from None
    rows: list[list[float]] = []
    for number, line in enumerate(lines, start=1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        cells = [c.strip() for c in text.split(",")]
        if not rows and [c.lower() for c in cells] == list(COLUMNS):
            continue  # the header line
        if len(cells) != len(COLUMNS):
            raise SettingsError(
                f"reference CSV {path} line {number}: {len(cells)} values, expected 7 ({','.join(COLUMNS)})"
            )
        try:
            values = [float(c) for c in cells]
        except ValueError:
            raise SettingsError(
                f"reference CSV {path} line {number}: not a number in {text!r} (a header "
                f"line must read {','.join(COLUMNS)})"
            ) from None
        for name, value in zip(COLUMNS, values, strict=True):
            if not np.isfinite(value):
                raise SettingsError(f"reference CSV {path} line {number}: {name} is {value}, not finite")
        if rows and values[0] <= rows[-1][0]:
            raise SettingsError(
                f"reference CSV {path} line {number}: time {values[0]:g} s does not "
                f"increase (previous {rows[-1][0]:g} s)"
            )
        rows.append(values)
    if len(rows) < MIN_ROWS:
        raise SettingsError(f"reference CSV {path} has {len(rows)} data rows; it needs at least {MIN_ROWS}")
    return np.array(rows)


class CsvReference:
    """A reference read from a CSV with columns t, x, y, z, roll, pitch, yaw (SI units), see
    :func:`read_reference_csv`, over its rows' time span. Interpolated by a C2 cubic spline.
    """

    def __init__(self, path: str | Path):
        data = read_reference_csv(path)
        self.t_end = data[-1, 0]
        self.t_start = data[0, 0]
        from scipy.interpolate import CubicSpline  # heavy: imported only when a CSV is used

        self._spline = CubicSpline(data[:, 0], data[:, 1:], axis=0, bc_type="natural")

    def sample(self, t: np.ndarray):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return self._spline(t), self._spline(t, 1), self._spline(t, 2)

    def pose_at(self, t: float) -> np.ndarray:
        return self._spline(t)


SHIPPED = {"circle": "cable_reference_circle.csv"}  # task.reference names of shipped CSVs (models/)


def defined_reference(source: str, model=None, task=None):
    """``"paper"``, ``"tour"`` (of ``model``'s workspace, :mod:`cablesim.robots.cable.tour`), the
    name of a shipped reference (``SHIPPED``) or a CSV path, over its span."""
    if source == "paper":
        return PaperReference()
    if source == "tour":
        from cablesim.robots.cable.dynamics import CableRobotParameters
        from cablesim.robots.cable.tour import workspace_tour

        if model is None:
            raise SettingsError("task.reference=tour needs the robot's model")
        if task is None:
            raise SettingsError("task.reference=tour needs the task")
        start = initial_pose(task, model)[:3]
        return workspace_tour(CableRobotParameters.from_model(model), start, task.tour_without)
    if source in SHIPPED:
        from cablesim.model_files import shipped_model

        return CsvReference(str(shipped_model(SHIPPED[source])))
    return CsvReference(source)


def make_reference(task, model=None) -> EndingReference:
    """The task's reference (``task.reference``) on the robot ``model`` (a tour needs it), held
    after its end as ``task.reference_stop`` says."""
    return EndingReference(defined_reference(task.reference, model, task), task.reference_stop)


def start_position(model) -> np.ndarray:
    """The platform frame's position at t = 0 (the compiled body's position: the description's
    start, at the centre of mass)."""
    from cablesim.robots.cable import names

    return np.array(model.body(names.PLATFORM).pos, dtype=float)


def initial_pose(task, model) -> np.ndarray:
    """``task.initial_pose``, or the description's start, level."""
    if task.initial_pose is not None:
        return np.asarray(task.initial_pose, dtype=float)
    return np.concatenate([start_position(model), np.zeros(3)])


def reference_positions(reference, duration: float) -> np.ndarray:
    """The reference's positions over [0, duration], 400 samples (n, 3)."""
    pose, _, _ = reference.sample(np.linspace(0.0, duration, 400))
    return pose[:, :3]
