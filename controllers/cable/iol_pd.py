"""``iol-pd`` baseline: input-output linearization with a PID outer loop (paper 000 §4),
v = y_ref'' + Kd (y_ref' - y') + Kp (y_ref - y) + Ki int (y_ref - y) dt, and tensions with
W u = v - P (u = W^-1 (v - P) with six cables; ``tension_distribution`` with more) clipped to
the tension bounds. The integral removes the offset a constant model mismatch leaves."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cablesim.protocol import Status, StepResult
from cablesim.setting_fields import setting
from controllers.cable.in_flight import predicted_observation, tension_in_flight
from controllers.cable.tension_distribution import Method, distribute, distribution_setting
from controllers.common.actuator import ActuatorInverse


@dataclass(frozen=True)
class PidSettings:
    """The outer loop of both cable baselines (iol-pd, ctc-tdqp)."""

    natural_frequency: float = setting(
        8.0, "w of each closed-loop error (PD: Kp = w^2, Kd = 2 zeta w)", "rad/s", 0.0, 1e3, lo_open=True
    )
    damping_ratio: float = setting(1.0, "zeta of each closed-loop error (PD)", "", 0.0, 100.0, lo_open=True)
    ki: float = setting(
        512.0,
        "integral gain (0: PD); with ki > 0, Kp = 3 w^2 and Kd = 3 w, so ki = w^3 puts a triple pole at -w",
        "1/s^3",
        0.0,
        1e6,
    )
    integral_band: float = setting(
        0.1,
        "an error component is integrated only while smaller than this (anti-windup)",
        "m, rad",
        0.0,
        10.0,
        lo_open=True,
    )
    delay: float = setting(
        0.0, "loop delay to compensate: the state is predicted this far ahead (controllers/common/delay.py)",
        "s", 0.0, 1.0,
    )  # fmt: skip
    actuator_response: float = setting(
        1.0, "the actuators' response k to compensate (controllers/common/actuator.py); 1: ideal",
        "", 0.0, 2.0, lo_open=True,
    )  # fmt: skip
    tension_distribution: Method = distribution_setting()


@dataclass(frozen=True)
class IolPdSettings(PidSettings):
    pass


def pd_gains(natural_frequency: float, damping_ratio: float) -> tuple[float, float]:
    """(Kp, Kd) of a critically shaped second-order error: Kp = w^2, Kd = 2 zeta w."""
    return natural_frequency**2, 2.0 * damping_ratio * natural_frequency


def loop_gains(settings) -> tuple[float, float, float]:
    """(Kp, Kd, Ki): the PD of :func:`pd_gains` with ki = 0; with ki > 0 a PID whose error
    dynamics s^3 + Kd s^2 + Kp s + Ki have a triple pole at -w when ki = w^3 (Kp = 3 w^2,
    Kd = 3 w; zeta is not used)."""
    w = settings.natural_frequency
    if settings.ki == 0:
        return (*pd_gains(w, settings.damping_ratio), 0.0)
    return 3 * w**2, 3 * w, settings.ki


class ErrorIntegral:
    """The integral of an error, each component integrated only while it is inside the band
    (conditional integration: the start-up error does not wind it up)."""

    def __init__(self, size: int, band: float, period: float):
        self.band, self.period = band, period
        self.value = np.zeros(size)

    def reset(self) -> None:
        self.value = np.zeros_like(self.value)

    def add(self, error: np.ndarray) -> np.ndarray:
        self.value = self.value + np.where(np.abs(error) < self.band, error, 0.0) * self.period
        return self.value


class PidBaseline:
    """What both cable baselines share: the gains, the error integral and the loop-delay
    prediction (``controller.delay``, controllers/cable/in_flight.py)."""

    robot = "cable"
    compensates = {"delay": "delay", "actuator_response": "actuator_response"}  # for the battery

    def __init__(self, model, settings: PidSettings, period: float):
        self.dyn = model
        self.period = period
        self.kp, self.kd, self.ki = loop_gains(settings)
        self.integral = ErrorIntegral(6, settings.integral_band, period)
        self.in_flight = tension_in_flight(settings.delay, period)
        self.method = settings.tension_distribution
        self.umin, self.umax = model.params.tension_min, model.params.tension_max
        self.actuator = ActuatorInverse(settings.actuator_response, self.umin, self.umax)

    def reset(self, observation) -> None:
        self.integral.reset()
        self.in_flight.reset()
        self.actuator.reset()

    def predicted(self, obs):
        """(the tick's time, the observation at t + delay)."""
        return obs.t, predicted_observation(self.dyn, self.in_flight, obs)


class IolPdController(PidBaseline):
    Settings = IolPdSettings

    def step(self, obs) -> StepResult:
        t_tick, obs = self.predicted(obs)
        pose, rate, acc = (a[0] for a in obs.reference.sample(obs.t))
        error = pose - obs.pose
        integral = self.integral.add(error)
        v = acc + self.kd * (rate - obs.pose_rate) + self.kp * error + self.ki * integral
        drift, gain = self.dyn.output_affine(obs.pose, obs.pose_rate)
        raw = distribute(self.method, gain, v - drift, self.umin, self.umax).tensions
        u = np.clip(raw, self.umin, self.umax)
        self.in_flight.record(t_tick, u)
        clipped = bool(np.any(u != raw))
        return StepResult(
            command=self.actuator.command(u),
            status=Status.CLIPPED if clipped else Status.OK,
            extra={"clipped": float(clipped)},
        )
