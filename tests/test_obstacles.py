"""Obstacles on the brachiation line: the layouts and their checks, the geoms, the exact
capsule-obstacle distance against MuJoCo's, the supervisor's refusal, the swing library
against direct plans, its retries after a miss, and swing-line past obstacles in closed loop."""

import dataclasses

import mujoco
import numpy as np
import pytest

from cablesim.errors import ControllerError
from cablesim.robots.brachiation.clearance import LinkCapsules, clearance
from cablesim.robots.brachiation.command import BrachiationCommand
from cablesim.robots.brachiation.dynamics import free_hand_position
from cablesim.robots.brachiation.obstacles import parse_layout, random_layout
from cablesim.runs import prepare
from controllers.brachiation.swing_library import (
    INTERPOLATION_TOLERANCE,
    LibrarySettings,
    SwingLibrary,
    state_error,
)
from controllers.brachiation.swing_line import MISS_AFTER
from controllers.brachiation.swing_plan import PlannerSettings, plan_swing, post_grasp_state

THREE = ("task.line_length=6", "task.obstacles=1.6:0.15,2.75:0.2::sphere,3.9:0.12:0.05")


def line_run(*sets: str, controller: str = "zero"):
    return prepare("brachiation-line", controller=controller, sets=list(sets))


def test_geoms_follow_the_layout_and_collide_with_the_links_only():
    run = line_run()
    m, layout = run.model, run.robot.obstacles
    names = [m.geom(g).name for g in range(m.ngeom) if m.geom(g).name.startswith("obstacle_")]
    assert names == [f"obstacle_{k}" for k in range(len(layout))] and len(layout) == 12
    for k, o in enumerate(layout):
        g = m.geom(f"obstacle_{k}")
        assert g.pos[0] == pytest.approx(o.centre) and g.size[0] == pytest.approx(o.radius)
        for link in ("arm_1", "arm_2", "body"):
            lg = m.geom(link)
            assert (g.contype & lg.conaffinity) or (lg.contype & g.conaffinity)
        line = m.geom("line")
        assert not (g.contype & line.conaffinity or line.contype & g.conaffinity)
    assert "obstacle_11" in run.model_xml
    assert [o.text() for o in layout] == list(run.robot.task.obstacles)


def test_random_layouts_follow_the_distribution():
    """Lengths 0.10-0.25 m, gaps 0.6-1.8 m, all on the line short of its last metre."""
    for seed in range(1, 30):
        layout = random_layout(seed, 20.0)
        lengths = np.array([o.length for o in layout])
        gaps = np.array([b.start - a.end for a, b in zip(layout, layout[1:], strict=False)])
        assert np.all((lengths >= 0.1) & (lengths <= 0.25)) and np.all((gaps >= 0.6) & (gaps <= 1.8))
        assert layout[-1].end <= 19.0 and 1.2 <= layout[0].start <= 2.4
        assert parse_layout(tuple(o.text() for o in layout)) == layout


def test_capsule_obstacle_distance_equals_mujocos():
    """The planner's planar distance against mj_geomDistance on the compiled model, random
    poses near the obstacles (penetrating poses left out: there MuJoCo gives a depth)."""
    run = line_run("task.obstacles=1.0:0.2,1.6:0.16::sphere", "task.line_length=5")
    m, d, robot = run.model, run.data, run.robot
    capsules = LinkCapsules.from_model(m)
    rng = np.random.default_rng(3)
    compared = 0
    links = [m.geom(n).id for n in ("arm_1", "arm_2", "body")]
    for _ in range(300):
        d.qpos[:] = 0.0
        d.qpos[m.joint("root_x").qposadr[0]] = rng.uniform(0.3, 2.0)
        d.qpos[m.joint("root_z").qposadr[0]] = rng.uniform(-0.25, 0.05)
        robot.set_joints(d, q=rng.uniform(-np.pi, np.pi, 3))
        mujoco.mj_forward(m, d)
        hand = d.site_xpos[m.site("hand_1").id][[0, 2]]
        theta = d.qpos[robot._qadr]
        ours = clearance(capsules, theta[None], hand, robot.obstacles, robot.line_height)[0]
        for k in range(len(robot.obstacles)):
            g = m.geom(f"obstacle_{k}").id
            theirs = min(mujoco.mj_geomDistance(m, d, g, link, 10.0, None) for link in links)
            if theirs > 1e-6:
                assert ours[k] == pytest.approx(theirs, abs=1e-9)
                compared += 1
    assert compared > 300


def catch_pose(spacing: float, arm: float = 0.5) -> np.ndarray:
    """theta with hand 1 at x = 0 and hand 2 at x = spacing, both on the line."""
    depth = np.sqrt(arm * arm - spacing * spacing / 4)
    t1 = np.arctan2(-depth, spacing / 2)
    return np.array([t1, np.arctan2(depth, spacing / 2) - t1, -np.pi / 2 - t1])


@pytest.mark.parametrize(
    ("obstacle", "refused"),
    [("0.68:0.1", True), ("0.73:0.1", True), ("0.62:0.05", True), ("0.78:0.1", False), ("0.5:0.1", False)],
)
def test_a_catch_on_an_obstacle_or_its_margin_is_refused(obstacle, refused):
    """The free hand on the line at x = 0.7: refused when an obstacle or its 5 cm margin covers
    it (counted once however long it stays there), caught otherwise."""
    run = line_run(f"task.obstacles={obstacle}", "task.line_length=5")
    m, d, robot = run.model, run.data, run.robot
    robot.reset(d)
    robot.set_joints(d, q=catch_pose(0.7), dq=np.zeros(3))
    d.time = 1.0
    mujoco.mj_forward(m, d)
    assert robot.hand_position(d, 2) == pytest.approx([0.7, robot.line_height], abs=1e-9)
    events = robot.after_physics_step(d) + robot.after_physics_step(d)
    kinds = [e["kind"] for e in events]
    assert kinds == (["refused"] if refused else ["grasp", "release"])
    assert robot.trace_row(d, robot.observe(d))["grasps_refused"][0] == int(refused)


@pytest.mark.parametrize(
    ("window", "caught"), [(None, True), ((0.65, 0.75), True), ((0.71, 0.9), False), ((0.5, 0.69), False)]
)
def test_a_catch_outside_the_controllers_window_is_declined(window, caught):
    """The free hand on the line at x = 0.7, the command naming a catch window: caught inside it
    (or with none), declined outside it (an event once a swing, however long it stays there),
    the gripper open and the grasps unchanged."""
    run = line_run("task.obstacles=3.0:0.1", "task.line_length=5")
    m, d, robot = run.model, run.data, run.robot
    robot.reset(d)
    robot.set_joints(d, q=catch_pose(0.7), dq=np.zeros(3))
    d.time = 1.0
    mujoco.mj_forward(m, d)
    robot.apply(d, BrachiationCommand(0.0, 0.7, window))
    events = robot.after_physics_step(d) + robot.after_physics_step(d)
    assert [e["kind"] for e in events] == (["grasp", "release"] if caught else ["declined"])
    assert robot.phase.grasps == int(caught)


@pytest.mark.parametrize("window", [(0.8, 0.7), (np.nan, 0.8), (0.6, np.inf)])
def test_a_malformed_catch_window_is_an_unusable_command(window):
    run = line_run("task.obstacles=3.0:0.1", "task.line_length=5")
    run.robot.reset(run.data)
    with pytest.raises(ControllerError, match="unusable command"):
        run.robot.apply(run.data, BrachiationCommand(0.0, 0.7, window))


@pytest.mark.parametrize(
    ("sets", "message"),
    [
        (("task.obstacles=1.0:0.3,1.2:0.1",), "obstacles 0 (x 1 to 1.3 m) and 1 (x 1.2 to 1.3 m) overlap"),
        (("task.obstacles=-0.05:0.1",), "is over a starting grasp at x = 0 m"),
        (("task.obstacles=-0.75:0.1",), "is over a starting grasp at x = -0.707 m"),
        (("task.obstacles=3.0:0.5,3.6:0.5",), "no reachable spacing (0.4 to 0.9 m) gets past obstacles 0, 1"),
        (("task.obstacles=2:-0.1",), "its length must be positive"),
        (("task.obstacles=2:nan",), "every number must be finite"),
        (("task.obstacles=inf:0.1",), "every number must be finite"),
        (("task.obstacles=2:0.1:0.05:cube",), "shape 'cube' is not one of cylinder, sphere"),
        (("task.obstacles=19.95:0.1",), "beyond the line's end (20 m)"),
        (("task.line_length=none", "task.obstacle_seed=2"), "task.obstacle_seed needs task.line_length"),
        (("task.robot_model=paper",), "no measured reachable spacing"),
        (("controller.library.span=0.3,0.8",), "leaves the robot's reachable spacing 0.4-0.9 m"),
        (("task.obstacles=0.42:0.4",), "the opening's grasp 1 at x = 0.7 m"),
        (("task.obstacles=0.42:0.4",), "no opening of another library spacing (0.4 to 0.9 m) fits either"),
    ],
)
def test_bad_layouts_get_one_line_and_exit_2(sets, message, cablesim_cli):
    args = ["run", "brachiation-line", "--duration", "0.1"]
    for s in sets:
        args += ["--set", s]
    done = cablesim_cli(*args)
    assert done.returncode == 2, done.stderr
    lines = [line for line in done.stderr.splitlines() if line.startswith("cablesim: error")]
    assert len(lines) == 1 and message in lines[0], done.stderr


def test_an_opening_on_an_obstacle_takes_the_nearest_spacing_that_fits(cablesim_cli, tmp_path):
    """An obstacle over the task's opening grasp (0.7 m): 0.65, 0.75 and 0.8 m land in its keep-out
    and from 0.6 m no swing clears it (8 cm ahead), so the opening grasps 0.55 m apart, named to
    the robot as its target."""
    out = tmp_path / "r"
    done = cablesim_cli(
        "run", "brachiation-line", "--set", "task.obstacles=0.68:0.1", "--duration", "0.1", "--out", out
    )
    assert done.returncode == 0, done.stderr
    assert "the opening grasps 0.55 m apart (from task.grasp_step's 0.7 m" in done.stderr
    trace = np.load(out / "trace.npz")
    assert np.all(trace["target_xyz"][1:, 0] == pytest.approx(0.55)) and trace["const_grasp_step"] == 0.7


@pytest.fixture(scope="module")
def small_library():
    run = line_run(controller="zero")
    bm = run.robot.analytic_model(run.model)
    planner = PlannerSettings()
    args = (bm.chains[1], bm.torque_max, bm.theta_max, planner)
    return args, SwingLibrary.build(*args, (0.6, 0.8), LibrarySettings())


@pytest.mark.slow
@pytest.mark.parametrize(("made", "next_"), [(0.7, 0.725), (0.675, 0.625), (0.725, 0.775)])
def test_an_interpolated_swing_equals_a_direct_plan_to_the_stated_tolerance(small_library, made, next_):
    """Off the grid, the library's swing (bilinear over its four neighbours) against a direct
    plan for those spacings: the gaits of both planned directly (from the library's nearest
    gait), the transition from the one's start to the other's catch; angles at every node within
    INTERPOLATION_TOLERANCE, the swing's time within 1 %."""
    (chain, u_max, theta_max, planner), library = small_library

    def gait(s):
        return plan_swing(chain, s, u_max, theta_max, planner, kind="gait", guess=library.gait(s))

    start, goal = gait(made), gait(next_)
    direct = plan_swing(
        chain, next_, u_max, theta_max, planner, kind="transition", start=start.states[0],
        end_body=goal.states[0][[2, 5]], guess=goal.in_turns_of(start.states[0]), line=planner.depth,
    )  # fmt: skip
    swing = library.swing(made, next_)
    angles = direct.in_turns_of(swing.states[0]).states[:, :3]
    assert np.abs(swing.states[:, :3] - angles).max() <= INTERPOLATION_TOLERANCE
    assert swing.duration == pytest.approx(direct.duration, rel=0.01)


@pytest.mark.slow
def test_every_usable_swing_has_a_retry_that_lands_on_its_gait(small_library):
    """A retry starts where its swing ends (the hand at the grasp point), keeps the hand below
    the line at every node, ends with the hand at the same grasp point, and its grasp (the
    impact projection and the switch) lands on the gait's start within the library's tolerance."""
    (chain, _, _, planner), library = small_library
    usable = {ij for ij in library.swings if library.landing[ij] <= library.settings.landing_tolerance}
    assert set(library.retries) == usable
    for (i, j), retry in library.retries.items():
        np.testing.assert_allclose(retry.states[0], library.swings[i, j].states[-1], atol=1e-8)
        hand = np.array([free_hand_position(chain, x[:3]) for x in retry.states])
        assert hand[1:, 1].max() <= planner.depth + 1e-9  # the line is `depth` above the fixed hand
        np.testing.assert_allclose(hand[-1], [library.spacings[j], 0.0], atol=1e-6)
        landing = state_error(post_grasp_state(chain, retry.states[-1]), library.gaits[j].states[0])
        assert landing <= library.settings.landing_tolerance
        assert retry.duration > library.swings[i, j].duration  # it swings back first


@pytest.mark.slow
def test_a_missed_catch_is_followed_by_the_librarys_retry():
    """Past a swing's end without a catch: while the hand still rises (and not MISS_AFTER
    late) the swing stays; once it falls, the library's retry of that swing is tracked, its time
    from the swing's end."""
    run = line_run(
        *THREE, "controller.library.span=0.6,0.8", "controller.replan=off", controller="swing-line"
    )
    run.robot.reset(run.data)
    source, obs = run.controller.source, run.robot.observe(run.data)  # prepared: its library built
    library = source.libraries[obs.fixed_hand]
    swing = library.swing(0.7, 0.7)
    source.phase_plan(obs, np.concatenate([obs.theta, obs.theta_dot]), first=True)
    source.target_x, source.made = 0.7, 0.7  # a library phase: 0.7 m made, 0.7 m chosen
    source.current = ({hand: lib.gait(0.7) for hand, lib in source.libraries.items()}, 0.7)

    def tick(t: float, height: float):
        free = np.array([0.7, height])
        return source.missed(dataclasses.replace(obs, t=t, free_hand_position=free), swing, 0.0)

    assert tick(swing.duration - 0.02, 1.95) is None
    assert tick(swing.duration + 0.02, 1.96) is None  # late, still rising: no miss yet
    retry, start = tick(swing.duration + 0.04, 1.955)  # falling: missed
    assert source.retries == 1 and start == pytest.approx(swing.duration)
    np.testing.assert_allclose(retry.states, library.retry(0.7, 0.7).states)
    assert tick(swing.duration + MISS_AFTER + 0.02, 1.97) is not None  # rising, but too late
    assert source.retries == 2


@pytest.mark.slow
@pytest.mark.parametrize(("clearance", "taken"), [(0.015, True), (0.005, False)])
def test_a_retry_is_taken_where_it_keeps_the_retry_clearance(monkeypatch, clearance, taken):
    """After a miss the retry is taken where its clearance is at least ``retry_clearance`` (1 cm)
    however short of ``clearance_margin`` (4 cm): the late replan that follows otherwise knows
    no obstacles. A retry of 1.5 cm is taken, one of 5 mm is not."""
    run = line_run(
        *THREE, "controller.library.span=0.6,0.8", "controller.replan=off", controller="swing-line"
    )
    run.robot.reset(run.data)
    source, obs = run.controller.source, run.robot.observe(run.data)
    assert source.settings.retry_clearance == 0.01 and source.view.margin == 0.04
    swing = source.libraries[obs.fixed_hand].swing(0.7, 0.7)
    source.phase_plan(obs, np.concatenate([obs.theta, obs.theta_dot]), first=True)
    source.target_x, source.made = 0.7, 0.7
    source.current = ({hand: lib.gait(0.7) for hand, lib in source.libraries.items()}, 0.7)
    monkeypatch.setattr("controllers.brachiation.swing_line.swing_clearance", lambda *args: clearance)
    for t, height in ((swing.duration - 0.02, 1.95), (swing.duration + 0.04, 1.94)):
        free = np.array([0.7, height])
        got = source.missed(dataclasses.replace(obs, t=t, free_hand_position=free), swing, 0.0)
    assert (got is not None) == taken and source.retries == int(taken)


@pytest.mark.slow
def test_swing_line_passes_three_obstacles_without_contact():
    """A 6 m line with three obstacles (a cylinder, a marker ball, a thick clamp), 12 s, the
    library over 0.55-0.85 m, replans blocking: every obstacle passed, no contact step, no
    catch refused, the hand never 2 cm above the line, spacings inside the library's span."""
    import cablesim

    sets = dict(s.split("=", 1) for s in THREE)
    sets.update({"controller.library.span": "0.55,0.85", "controller.replan": "sync"})
    run = cablesim.run("brachiation-line", duration=12.0, settings=sets).check()
    m = run.metrics
    assert m["obstacles_passed"] == 3 and m["obstacle_contacts"] == 0
    assert m["grasps_refused_on_obstacle"] == 0 and m["hand_above_line_max_m"] <= 0.02
    assert 0.5 <= m["spacing_min_m"] and m["spacing_max_m"] <= 0.9
    assert m["obstacle_clearance_min_m"] > 0.0
    grasps = [e["x"] for e in m["events"] if e["kind"] == "grasp" and e["t"] > 0]
    keep_out = ((1.55, 1.8), (2.7, 3.0), (3.85, 4.07))  # each obstacle and its 5 cm margin
    assert grasps and not any(a <= x <= b for x in grasps for a, b in keep_out)


@pytest.mark.slow
def test_the_executed_swings_clearance_equals_mujocos_along_a_recorded_run():
    """The trace's obstacle_clearance (each tick, of the state the robot is in: the swing as
    flown, interpolated library swings and tracking error included) against mj_geomDistance on
    the recorded states, replayed in MuJoCo."""
    import cablesim

    sets = dict(s.split("=", 1) for s in THREE)
    run = cablesim.run("brachiation-line", duration=6.0, settings=sets).check()
    m, arrays = line_run(*THREE).model, run.trace  # the plant's model: the task's, unperturbed
    d = mujoco.MjData(m)
    links = [m.geom(n).id for n in ("arm_1", "arm_2", "body")]
    obstacles = [m.geom(f"obstacle_{k}").id for k in range(3)]
    compared = 0
    for qpos, recorded in zip(arrays["qpos"], arrays["obstacle_clearance"][:, 0], strict=True):
        d.qpos[:] = qpos
        mujoco.mj_forward(m, d)
        theirs = min(mujoco.mj_geomDistance(m, d, g, link, 10.0, None) for g in obstacles for link in links)
        if theirs > 1e-6 and np.isfinite(recorded):
            assert recorded == pytest.approx(theirs, abs=1e-9)
            compared += 1
    assert compared > 200
    assert run.metrics["obstacle_contacts"] == 0
    assert run.metrics["obstacle_clearance_min_m"] >= 0.0


def test_brachiation_line_layout_is_seed_0s_draw_written_out():
    from cablesim.robots.brachiation.obstacles import random_layout
    from cablesim.robots.brachiation.settings import LINE_LAYOUT, LINE_LENGTH

    assert LINE_LAYOUT == tuple(o.text() for o in random_layout(0, LINE_LENGTH))
