"""Pose reference trajectories for the cable robot: the paper's and one read from CSV."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cablesim.errors import SettingsError


class PaperReference:
    """X(t) = [0.2 sin t, 0.4 sin t, 1 + 0.2 t^2 - 0.03 t^3, 0, 0, 0] (paper 000, section 6)."""

    def sample(self, t: np.ndarray):
        """Pose, rate and acceleration at times ``t``; each of shape (len(t), 6)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        z = np.zeros((t.size, 6))
        pose, rate, acc = z.copy(), z.copy(), z.copy()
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


class CsvReference:
    """A reference read from a CSV with columns t, x, y, z, roll, pitch, yaw (SI units).

    Interpolated by a C2 cubic spline; held at its last sample after its end.
    """

    def __init__(self, path: str | Path):
        path = Path(path)
        try:
            data = np.loadtxt(path, delimiter=",", comments="#", ndmin=2)
        except (OSError, ValueError) as exc:
            raise SettingsError(f"reference CSV {path}: {exc}") from None
        if data.shape[1] != 7 or data.shape[0] < 4:
            raise SettingsError(f"reference CSV {path} needs >= 4 rows of 7 columns (t,x,y,z,roll,pitch,yaw)")
        if not np.all(np.diff(data[:, 0]) > 0) or not np.all(np.isfinite(data)):
            raise SettingsError(f"reference CSV {path}: times must be finite and increasing")
        self.t_end = data[-1, 0]
        self.t_start = data[0, 0]
        from scipy.interpolate import CubicSpline  # heavy: imported only when a CSV is used

        self._spline = CubicSpline(data[:, 0], data[:, 1:], axis=0, bc_type="natural")

    def sample(self, t: np.ndarray):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        tc = np.clip(t, self.t_start, self.t_end)
        outside = (t > self.t_end) | (t < self.t_start)
        pose = self._spline(tc)
        rate = self._spline(tc, 1)
        acc = self._spline(tc, 2)
        rate[outside] = 0.0
        acc[outside] = 0.0
        return pose, rate, acc

    def pose_at(self, t: float) -> np.ndarray:
        return self.sample(t)[0][0]


def make_reference(source: str):
    """``"paper"`` or a CSV path."""
    return PaperReference() if source == "paper" else CsvReference(source)
