"""The snapped-cable recovery as a supervisor (controllers/cable/recovery_supervisor.py): it
wraps a controller that knows nothing of cable failures and recovers a snapped cable; it hands
control back when no cable is reported slack; its tuning is ``controller.recovery.*`` with its
bounds under the one recovery criterion."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

import cablesim
from cablesim.errors import SettingsError
from cablesim.protocol import StepResult
from cablesim.registry import load_controller_class
from cablesim.robots.cable.recovery_criteria import RECOVERY
from controllers.cable import five_cable_recovery
from controllers.cable.hold import HoldController
from controllers.cable.recovery_settings import RecoverySettings
from controllers.cable.recovery_supervisor import RecoverySupervisor, supervised

FAILURE = {"plant.cable_failure": "2@1"}


def test_the_plain_hold_controller_knows_nothing_of_failures():
    assert not any("recover" in name for name in vars(HoldController))
    assert not hasattr(HoldController.Settings(), "recovery")
    installed = load_controller_class("hold")
    assert installed.wrapped is HoldController and installed.Settings().recovery == RecoverySettings()


@pytest.mark.slow  # a closed loop with the recovery's compiled path planner
def test_the_supervisor_wrapping_the_plain_hold_recovers_a_snapped_cable():
    """The plain controller keeps pulling on the snapped cable 2; supervised, the failed cable
    is commanded 0 from its detection on, the five-cable recovery drives, the intact tensions
    stay in [0, umax], and the platform comes to rest within the criterion."""
    cablesim.register_controller("plain-hold", HoldController)
    cablesim.register_controller("supervised-hold", supervised(HoldController))
    plain = cablesim.run("cable-seed", controller="plain-hold", duration=1.5, settings=FAILURE).trace
    detected = plain["failed_cables"][:, 1] > 0
    assert detected.any() and np.all(plain["command"][detected, 1] > 1.0)
    run = cablesim.run("cable-seed", controller="supervised-hold", duration=4.0, settings=FAILURE)
    trace, metrics = run.trace, run.metrics
    after = trace["failed_cables"][:, 1] > 0
    assert after.sum() > 200 and np.all(trace["command"][after, 1] == 0.0)
    assert np.all(np.char.find(trace["status_detail"][after].astype(str), "five-cable recovery") >= 0)
    assert metrics["failure_intact_tension_violation_ticks"] == 0 and metrics["failure_lost"] is False
    assert metrics["failure_tilt_max_deg"] <= RECOVERY.tilt_deg
    assert (
        metrics["failure_time_to_rest_s"] is not None and metrics["failure_time_to_rest_s"] <= RECOVERY.rest_s
    )


class _Inner:
    robot = "cable"

    def __init__(self):
        self.resets, self.steps = 0, 0

    def reset(self, observation) -> None:
        self.resets += 1

    def step(self, observation) -> StepResult:
        self.steps += 1
        return StepResult(command=np.full(6, 7.0))


class _Recovery:
    def __init__(self, dyn, period, failed, obs, step, path, settings):
        assert path == "the path"  # planned by the detection tick (compute takes no time)
        self.failed = failed.copy()

    def step(self, obs) -> StepResult:
        return StepResult(command=np.zeros(6), detail="recovery")


def test_the_supervisor_takes_over_on_a_slack_cable_and_hands_back(monkeypatch):
    monkeypatch.setattr(five_cable_recovery, "FiveCableRecovery", _Recovery)
    monkeypatch.setattr(
        RecoverySupervisor, "_prepare", lambda self, obs: setattr(self, "planner", lambda *args: "the path")
    )
    inner = _Inner()
    sup = RecoverySupervisor(inner, None, RecoverySettings(), 0.01)

    def obs(*failed):
        flags = np.zeros(6, bool)
        flags[list(failed)] = True
        return SimpleNamespace(failed_cables=flags, t=0.0, pose=np.zeros(6), pose_rate=np.zeros(6))

    sup.reset(obs())
    assert sup.step(obs()).command[0] == 7.0 and inner.steps == 1
    assert sup.step(obs(2)).detail == "recovery" and inner.steps == 1
    first = sup.recovery
    assert sup.step(obs(2)).detail == "recovery" and sup.recovery is first
    assert sup.step(obs()).command[0] == 7.0  # handed back, the inner controller reset first
    assert inner.resets == 2 and inner.steps == 2 and sup.recovery is None
    with pytest.raises(Exception, match="handles one"):
        sup.step(obs(1, 4))
    assert sup.step(SimpleNamespace(failed_cables=None)).command[0] == 7.0  # a robot that does not watch


def test_the_recovery_settings_are_bounded_by_the_one_criterion():
    s = RecoverySettings()
    assert s.tilt_max == pytest.approx(math.radians(14)) and s.path_tilt_max == pytest.approx(
        math.radians(14)
    )
    rows = {r["key"]: r for r in cablesim.settings("cable-seed", "iol-pd")["rows"]}
    assert rows["controller.recovery.horizon"]["value"] == "30"
    with pytest.raises(SettingsError, match="criterion"):
        cablesim.prepare(
            "cable-seed", controller="hold", settings={"controller.recovery.tilt_margin_deg": "16"}
        )


def test_plan_latency_is_compute_or_seconds():
    assert RecoverySettings().plan_delay() is None
    assert RecoverySettings(plan_latency="0.05").plan_delay() == 0.05
    for bad in ("-1", "nan", "later"):
        with pytest.raises(ValueError, match="plan_latency"):
            RecoverySettings(plan_latency=bad)
    with pytest.raises(SettingsError, match="plan_latency"):
        cablesim.prepare("cable-seed", settings={"controller.recovery.plan_latency": "-1"})


@pytest.mark.slow  # the recovery's planner, in its worker process
def test_where_compute_takes_time_the_detection_tick_only_asks_for_the_path(monkeypatch):
    """Under plant.compute_latency, no tick plans: the templates are planned before the run and
    every path in the worker (not one planner call in this process). The detection tick follows
    the failed cable's template, moved to where it snapped, with one real-time iteration of the
    recovery's MPC, as every tick after it (two where a diverging one is restarted); the path
    planned from the state at detection lands later."""
    from controllers.cable import five_cable_recovery, recovery_plan

    calls = {"plan": 0, "iterate": 0}
    per_tick: list[dict] = []
    plan, iterate, step = (
        recovery_plan.RecoveryPlanner.__call__,
        five_cable_recovery.FiveCableRecovery._iterate,
        five_cable_recovery.FiveCableRecovery.step,
    )

    def counted(name, f):
        def wrapper(*args, **kwargs):
            calls[name] += 1
            return f(*args, **kwargs)

        return wrapper

    def recorded(self, obs):
        before = dict(calls)
        result = step(self, obs)
        ticks = {k: calls[k] - before[k] for k in calls}
        per_tick.append(ticks | {"planned": self.planned, "in_flight": self.in_flight, "t": obs.t})
        return result

    monkeypatch.setattr(recovery_plan.RecoveryPlanner, "__call__", counted("plan", plan))
    monkeypatch.setattr(five_cable_recovery.FiveCableRecovery, "_iterate", counted("iterate", iterate))
    monkeypatch.setattr(five_cable_recovery.FiveCableRecovery, "step", recorded)
    run = cablesim.run("cable-seed", duration=2.0, settings={**FAILURE, "plant.compute_latency": "measured"})
    assert run.error is None
    warm_up = [tick for tick in per_tick if tick["t"] < 1.0]  # prepare's, on a template: first calls paid
    assert len(warm_up) == 1 and warm_up[0]["plan"] == 0
    per_tick = per_tick[1:]
    detection = per_tick[0]
    assert detection["plan"] == 0 and detection["iterate"] == 1 and detection["planned"] is False
    assert calls["plan"] == 0  # the templates and the path were planned in the worker
    landed = next(i for i, tick in enumerate(per_tick) if not tick["in_flight"])
    # one iteration a tick; two where a diverging one starts again from a plan that stays
    assert landed > 0 and all(tick["iterate"] in (1, 2) for tick in per_tick)
    in_flight = np.char.find(run.trace["status_detail"].astype(str), "its path in flight") >= 0
    assert in_flight.sum() == landed
    # the path that landed is followed, or the template kept where the platform is nearer it
    kept = np.char.find(run.trace["status_detail"].astype(str), "kept over the path") >= 0
    assert per_tick[landed]["planned"] or kept.any()


def test_a_template_moved_keeps_its_shape_and_starts_where_asked():
    from controllers.cable.recovery_plan import RecoveryPath

    rng = np.random.default_rng(0)
    path = RecoveryPath(0.0, 0.05, rng.normal(size=(21, 12)), rng.uniform(size=(20, 6)), 0.1)
    placed = path.moved(1.25, np.array([0.1, -0.2, 1.5]))
    assert placed.t0 == 1.25 and np.array_equal(placed.states[0, :3], [0.1, -0.2, 1.5])
    np.testing.assert_allclose(np.diff(placed.states, axis=0), np.diff(path.states, axis=0), atol=1e-12)
    assert np.array_equal(placed.states[:, 3:], path.states[:, 3:]) and placed.tensions is path.tensions


@pytest.mark.slow  # a closed loop with the recovery's planner in its worker
def test_the_hardest_battery_case_with_a_50_ms_plan_meets_every_criterion():
    """Cable 3 at 1 s (the battery's largest excursion), the path landing 50 ms after the
    detection (planned in the worker, the recovery following cable 3's template meanwhile)."""
    settings = {"plant.cable_failure": "3@1", "controller.recovery.plan_latency": 0.05}
    run = cablesim.run("cable-seed", duration=5.0, settings=settings)
    m = run.metrics
    assert m["failure_lost"] is False and m["failure_intact_tension_violation_ticks"] == 0
    assert m["failure_excursion_max_m"] <= RECOVERY.excursion_m
    assert m["failure_tilt_max_deg"] <= RECOVERY.tilt_deg
    assert m["failure_time_to_rest_s"] is not None and m["failure_time_to_rest_s"] <= RECOVERY.rest_s
    following = np.char.find(run.trace["status_detail"].astype(str), "its path in flight") >= 0
    t = run.trace["t"][following]
    assert t.size == 5 and t[0] == pytest.approx(1.01) and t[-1] == pytest.approx(1.05)


def test_the_templates_start_on_the_reference_every_template_every_seconds():
    """From the reference's start to where it has come to rest, on its own states."""
    from cablesim.robots.cable.reference import EndingReference, PaperReference
    from controllers.cable.recovery_supervisor import template_starts

    reference = EndingReference(PaperReference(), 1.0)
    obs = SimpleNamespace(t=0.0, pose=np.zeros(6), reference=reference)
    times, states = template_starts(obs, 0.25)
    np.testing.assert_allclose(times, 0.25 * np.arange(25), atol=1e-12)  # 0 .. 6 s: 5 s and its 1 s stop
    pose, rate, _ = reference.sample(times)
    assert np.array_equal(states, np.hstack([pose, rate]))
    bare = SimpleNamespace(t=0.5, pose=np.arange(6.0), reference=None)
    times, states = template_starts(bare, 0.25)
    assert times.tolist() == [0.5] and np.array_equal(states[0], np.r_[np.arange(6.0), np.zeros(6)])


def test_templates_are_cached_by_what_shapes_them_and_read_back_whole(monkeypatch, tmp_path):
    """A second call reads the first's entry (no planning); a setting of the ticks only shares
    it, one of the path does not; the paths read back equal those planned."""
    from controllers.cable import recovery_worker
    from controllers.cable.recovery_plan import RecoveryPath

    monkeypatch.setenv("CABLESIM_CACHE_DIR", str(tmp_path))
    rng = np.random.default_rng(1)
    planned: list[int] = []

    def fake_plan(dyn, settings, times, states):
        planned.append(len(times))
        return [
            (cable, RecoveryPath(float(t), 0.05, rng.normal(size=(21, 12)), rng.uniform(size=(20, 6)),
                                 0.1 * cable, rng.normal(size=(12, 12))))
            for cable in (0, 2) for t in times
        ]  # fmt: skip

    monkeypatch.setattr(recovery_worker, "_plan_templates", fake_plan)
    dyn = SimpleNamespace(params=SimpleNamespace(n_cables=6, tension_max=np.full(6, 100.0)))
    times, states = np.array([0.0, 0.25]), rng.normal(size=(2, 12))
    first = recovery_worker._templates(dyn, RecoverySettings(), times, states)
    again = recovery_worker._templates(dyn, RecoverySettings(plan_latency="0.05", horizon=20), times, states)
    assert planned == [2] and sorted(first) == list(range(6)) and first[1] == [] and len(first[2]) == 2
    for cable in (0, 2):
        for a, b in zip(first[cable], again[cable], strict=True):
            assert a.t0 == b.t0 and a.excursion == b.excursion
            arrays = ("states", "tensions", "terminal")
            assert all(np.array_equal(getattr(a, f), getattr(b, f)) for f in arrays)
    recovery_worker._templates(dyn, RecoverySettings(path_stages=10), times, states)
    recovery_worker._templates(dyn, RecoverySettings(), times, states + 1e-9)
    assert planned == [2, 2, 2]
