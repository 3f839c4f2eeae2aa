"""Faults of a measured vector: bias, seeded white noise and quantization (an encoder's
resolution), applied in that order: ``z = q * round((y + b + n) / q)``, ``n ~ N(0, sigma^2)``."""

from __future__ import annotations

import numpy as np

from cablesim.errors import SettingsError


class SensorFaults:
    """Bias (one value for all channels or one per channel), noise std and resolution."""

    def __init__(self, n: int, noise_std: float, bias, resolution: float, rng: np.random.Generator):
        bias = np.atleast_1d(np.asarray(bias, dtype=float))
        if bias.size == 1:
            bias = np.full(n, bias[0])
        if bias.shape != (n,):
            raise SettingsError(f"a sensor bias needs one value or {n} values, got {bias.size}")
        self.n = n
        self.noise_std = float(noise_std)
        self.bias = bias
        self.resolution = float(resolution)
        self.rng = rng
        self.active = self.noise_std > 0 or self.resolution > 0 or bool(np.any(bias))

    def apply(self, values: np.ndarray) -> np.ndarray:
        """The measurement of the true ``values``."""
        if not self.active:
            return np.array(values, dtype=float)
        out = values + self.bias
        if self.noise_std > 0:
            out = out + self.rng.normal(0.0, self.noise_std, self.n)
        if self.resolution > 0:
            out = self.resolution * np.round(out / self.resolution)
        return out
