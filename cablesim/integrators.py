"""The one Runge-Kutta step every prediction model uses (the brachiation OCPs, the cable
recovery's step and path, the delay compensation's prediction)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


def rk4_step(rate: Callable[[Any, Any], Any], x: Any, u: Any, h: Any) -> Any:
    """x after ``h`` of x' = rate(x, u) with u held: the classical fourth-order step. Works on
    numpy arrays and CasADi expressions alike (only +, * and calls of ``rate``)."""
    k1 = rate(x, u)
    k2 = rate(x + 0.5 * h * k1, u)
    k3 = rate(x + 0.5 * h * k2, u)
    k4 = rate(x + h * k3, u)
    return x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
