"""``nmpc``'s settings and its two presets (``paper``, ``swing``; controllers/brachiation/nmpc.py)."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Literal

from cablesim.setting_fields import require, setting

PRESETS = {
    "paper": {
        "horizon": 4,
        "integrator": "euler",
        "q": 30.0,
        "r": 0.15,
        "terminal_weight": 0.0,
        "terminal_velocity_weight": 0.0,
        "max_iter": 100,
        "limit_margin": 0.0,
        "substeps": 1,
        "hessian": "exact",
        "convexify": "cold-start",
    },
    "swing": {
        "horizon": 30,
        "integrator": "rk4",
        "q": 0.0,
        "r": 0.1,
        "terminal_weight": 2000.0,
        "terminal_velocity_weight": 20.0,
        "max_iter": 100,
        "limit_margin": 0.15,
        "substeps": 2,
        "hessian": "exact",
        "convexify": "always",
    },
}


@dataclass(frozen=True)
class NmpcSettings:
    """None: the preset's value (``PRESETS``)."""

    preset: Literal["swing", "paper"] = setting(
        "swing", "paper: eq. (18)-(19) as written; swing: whole-swing"
    )
    horizon: int | None = setting(None, "N, prediction stages", "", 1, 200)
    integrator: Literal["euler", "rk4"] | None = setting(None, "prediction model: eq. (18) Euler or RK4")
    substeps: int | None = setting(None, "integrator steps per stage", "", 1, 20)
    q: float | None = setting(None, "Q = q I on the free hand's position error (eq. 19)", "1/m^2", 0.0, 1e8)
    r: float | None = setting(None, "R on the torque (eq. 19)", "1/(N m)^2", 0.0, 1e8)
    terminal_weight: float | None = setting(None, "on the hand error at stage N", "1/m^2", 0.0, 1e8)
    terminal_velocity_weight: float | None = setting(
        None, "on the hand velocity at stage N", "s^2/m^2", 0.0, 1e8
    )
    soft_weight: float = setting(
        1e4, "on squared violations of the soft joint / line bounds", "", 0.0, 1e12, lo_open=True
    )
    limit_margin: float | None = setting(
        None, "kept from the joint bound theta_max in predictions", "rad", 0.0, 1.0, hi_open=True
    )
    sample_time: float | None = setting(
        None,
        "the sampling interval T (eq. 18; the paper preset's stage length), a multiple of the run "
        "period: a solve every T and at each grasp, the torque held between (none: the run period)",
        "s",
        0.0,
        10.0,
        lo_open=True,
    )
    swing_time: float = setting(2.5, "swing preset: catch planned this long after a grasp", "s", 0.1, 10.0)
    min_horizon_time: float = setting(
        0.3, "swing preset: shortest horizon once the time is up", "s", 0.0, 10.0, lo_open=True
    )
    retry_after: float = setting(
        0.5, "past a missed catch before a new swing is planned", "s", 0.0, 60.0, lo_open=True
    )
    reset_after_failures: int = setting(5, "failed solves in a row before a cold start", "", 1, 10000)
    cold_starts: tuple[float, ...] = setting(
        (),
        "extra solves each sample from the measured state, the torque held at each of these "
        "fractions of u_max; the lowest-cost converged solution is applied (empty: the warm start only)",
        "",
        -1.0,
        1.0,
    )
    solver: Literal["ipopt", "fatrop", "sqpmethod"] = setting("ipopt", "NLP solver")
    hessian: Literal["exact", "gauss-newton"] | None = setting(None, "Hessian of the Lagrangian")
    convexify: Literal["always", "cold-start"] | None = setting(
        None, "sqpmethod: eigen-clip the Hessian on every solve, or on cold starts only"
    )
    max_iter: int | None = setting(None, "solver iterations per solve", "", 1, 100000)
    tol: float = setting(1e-6, "solver tolerance", "", 1e-12, 0.1)
    wall_time_cap: float | None = setting(
        None, "wall time per solve; over it, the last plan (none: no cap)", "s", 0.0, 60.0, lo_open=True
    )
    kill_after: float = setting(
        5.0, "fatrop runs in a worker killed after this long (0: off)", "s", 0.0, 600.0
    )
    codegen: bool = setting(False, "sqpmethod: the whole solver as generated C code (cached)")

    def __post_init__(self):
        require(self.min_horizon_time <= self.swing_time, "min_horizon_time must be <= swing_time")
        require(not self.codegen or self.solver == "sqpmethod", "codegen needs solver=sqpmethod")

    def resolved(self) -> ResolvedNmpcSettings:
        """The settings with every None filled from the preset."""
        values: dict[str, Any] = {f.name: getattr(self, f.name) for f in fields(self)}
        for key, value in PRESETS[self.preset].items():
            if values[key] is None:
                values[key] = value
        return ResolvedNmpcSettings(**values)


@dataclass(frozen=True)
class ResolvedNmpcSettings(NmpcSettings):
    """:class:`NmpcSettings` with the preset's values filled in: what the controller reads.
    Made by :meth:`NmpcSettings.resolved` only; the defaults below are never used."""

    horizon: int = 0
    integrator: Literal["euler", "rk4"] = "rk4"
    substeps: int = 0
    q: float = 0.0
    r: float = 0.0
    terminal_weight: float = 0.0
    terminal_velocity_weight: float = 0.0
    max_iter: int = 0
    limit_margin: float = 0.0
    hessian: Literal["exact", "gauss-newton"] = "exact"
    convexify: Literal["always", "cold-start"] = "always"
