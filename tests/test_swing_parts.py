"""The parts the travelling controllers are composed of, each through its public methods: the
tracker (the RTI step and its deadline fallback), the replanner (plans in flight) and the
gait schedule (what to track per phase)."""

from dataclasses import replace

import numpy as np
import pytest

from cablesim.protocol import Status
from cablesim.runs import prepare
from controllers.brachiation.gait_schedule import GaitSchedule
from controllers.brachiation.replanner import Replanner
from controllers.brachiation.rti_tracker import RtiTracker, RtiWeights
from controllers.brachiation.swing_controller import state_error
from controllers.brachiation.swing_rti import SwingRtiSettings
from controllers.brachiation.swing_tracking import SwingTracker


@pytest.fixture(scope="module")
def traverse():
    run = prepare("brachiation-traverse", controller="swing-rti", sets=["controller.replan=sync"])
    run.robot.reset(run.data)
    return run, run.robot.observe(run.data)


def _reference(plan, period, n, t0=0.1):
    grid = t0 + period * np.arange(n + 2)
    xs, _ = plan.sample(grid)
    return xs, plan.mean_input(grid)


def test_the_tracker_takes_the_rti_step_and_falls_back_at_its_deadline(traverse):
    """Its step equals the RtiTracker's own on the same data; with a wall-time cap of 1 ns the
    torque is the closed form of the fallback: u_ref_0 + K (x - x_ref_0), K the feedback gain
    before the step, clipped to the motor's bound."""
    run, obs = traverse
    model, settings = run.controller.model, SwingRtiSettings()
    plan = run.controller.source.gaits[1]
    n, period = settings.horizon, run.period
    x_ref, u_ref = _reference(plan, period, n)
    x = x_ref[0] + np.array([0.02, -0.01, 0.01, 0.1, 0.0, -0.1])
    goal, tracked = np.array([0.7, -0.012]), np.ones(n)
    part = SwingTracker(model, settings, period)
    part.warm_start(1, x_ref, u_ref)
    weights = RtiWeights(settings.q_angle, settings.q_rate, settings.r, settings.q_hand, settings.w_line,
                         settings.damping)  # fmt: skip
    own = RtiTracker(model.chains[1], n, settings.substeps, model.torque_max, weights)
    own.warm_start(x_ref[: n + 1], u_ref[:n])
    done = part.step(1, x, x_ref, u_ref, goal, n, tracked, None)
    u, iterations, _ = own.step(x, x_ref[: n + 1], u_ref[:n], period, goal, n, tracked)
    assert done.status == Status.OK and done.u == u and done.iterations == iterations
    late = SwingTracker(model, replace(settings, wall_time_cap=1e-9), period)
    late.warm_start(1, x_ref, u_ref)
    gain = late.trackers[1].feedback.copy()
    fallback = late.step(1, x, x_ref, u_ref, goal, n, tracked, None)
    want = np.clip(u_ref[0] + gain @ (x - x_ref[0]), -model.torque_max, model.torque_max)
    assert (
        fallback.over and fallback.status == Status.FALLBACK and fallback.u == pytest.approx(want, abs=1e-12)
    )


def test_a_diverging_step_never_gives_a_nan_torque(traverse):
    """A non-finite guess (a diverged QP's iterate) or measured state makes the RTI step
    diverge: the fallback's torque is finite, the feed-forward where the feedback term is not
    finite, and 0 where the feed-forward is not either."""
    run, _ = traverse
    model, settings = run.controller.model, SwingRtiSettings()
    plan = run.controller.source.gaits[1]
    n, period = settings.horizon, run.period
    x_ref, u_ref = _reference(plan, period, n)
    part = SwingTracker(model, settings, period)
    part.warm_start(1, x_ref, u_ref)
    part.trackers[1].feedback[:] = np.nan  # the gain of a QP that diverged
    x = x_ref[0].copy()
    x[1] = np.nan
    done = part.step(1, x, x_ref, u_ref, np.array([0.7, -0.012]), n, np.ones(n), None)
    assert done.diverged and done.status == Status.FALLBACK and np.isfinite(done.u)
    assert done.u == pytest.approx(np.clip(u_ref[0], -model.torque_max, model.torque_max))
    assert part.fallback(np.nan, np.full(6, np.nan), np.zeros(6)) == 0.0
    assert part.fallback(1e9, np.zeros(6), np.zeros(6)) == model.torque_max


def test_the_replanner_hands_over_a_plan_and_keeps_its_interval(traverse):
    """sync: a request is planned at once and polled with the time its plan starts; a second
    request within ``replan_interval`` is not made; a plan asked before a catch is the one in
    flight of the phase it was for, and of no other."""
    run, obs = traverse
    settings = replace(SwingRtiSettings(), replan="sync")
    settings = replace(settings, planner=replace(settings.planner, wall_time_cap=60.0))  # not timed here
    schedule = run.controller.source
    error = state_error(np.array([settings.q_angle] * 3 + [settings.q_rate] * 3), settings.q_angle)
    part = Replanner(run.controller.model, settings, run.period, schedule.goal, error)
    x = np.concatenate([obs.theta, obs.theta_dot])
    part.request(obs, x)
    assert part.replans == 1 and part.pending is not None
    part.request(replace(obs, t=obs.t + 0.5 * settings.replan_interval), x)
    assert part.replans == 1  # too soon after the last
    part.pending[0].result()  # planned at once (a failed plan raises its SolverError here)
    plan, start = part.poll(0.0)
    assert plan.kind == "replan" and start == obs.t and part.pending is None
    np.testing.assert_allclose(plan.states[0], x, atol=1e-6)
    part.upcoming = ((2, 1), part.submit(2, schedule.goal(2)[0].states[0], 0.0))
    assert not part.enter_phase((2, 2), 1.0) and part.upcoming is None  # another phase's
    part.upcoming = ((2, 1), part.submit(2, schedule.goal(2)[0].states[0], 0.0))
    assert part.enter_phase((2, 1), 1.0) and part.pending[1] == 1.0
    off = Replanner(run.controller.model, replace(settings, replan="off"), run.period, schedule.goal, error)
    off.request(obs, x)
    assert off.replans == 0 and off.poll(0.0) is None


def test_the_gait_schedule_tracks_its_opening_then_its_gait(traverse):
    """Phase k of the run is the opening's swing k (an entry swing from the start state), then
    the gait of the task's spacing for the fixed hand; the grasp point is the task's."""
    run, obs = traverse
    settings = SwingRtiSettings()
    error = state_error(np.array([settings.q_angle] * 3 + [settings.q_rate] * 3), settings.q_angle)
    schedule = GaitSchedule(run.controller.model, settings, error)
    hand, start, line = schedule.prepare(obs)
    assert (
        schedule.spacing == pytest.approx(0.7) and hand == obs.fixed_hand and line == settings.planner.depth
    )
    x = np.concatenate([obs.theta, obs.theta_dot])
    first = schedule.phase_plan(obs, x, first=True)
    assert first is schedule.opening[0] and first.kind == "entry"
    np.testing.assert_allclose(first.states[0], x, atol=1e-9)
    later = replace(obs, grasps=len(schedule.opening), fixed_hand=2)
    assert schedule.phase_plan(later, x, first=False) is schedule.gaits[2]
    np.testing.assert_array_equal(schedule.target_relative(obs), obs.target_relative)
    assert schedule.grasp_x() is None and schedule.missed(obs, first, 0.0) is None
