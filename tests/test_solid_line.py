"""A solid line (``task.solid_line``): the hands' contact spheres, massless, colliding with the
line only, and a free hand that cannot pass the line from below."""

import subprocess
import sys

import numpy as np

import cablesim
from cablesim.robots.brachiation.solid_line import HAND_RADIUS, LINE_BIT, contact_distance
from cablesim.runs import prepare


def test_the_hands_get_massless_spheres_that_touch_the_line_only():
    plain = prepare("brachiation-sim2", controller="zero").model
    solid = prepare("brachiation-sim2", controller="zero", sets=["task.solid_line=true"]).model
    assert np.isclose(solid.body_mass.sum(), plain.body_mass.sum())  # the robot's inertia unchanged
    np.testing.assert_allclose(solid.body_inertia, plain.body_inertia)
    for hand in (1, 2):
        sphere = solid.geom(f"hand_{hand}_contact")
        assert sphere.size[0] == HAND_RADIUS and sphere.conaffinity[0] == 0
        body = solid.site(f"hand_{hand}").bodyid[0]
        assert sphere.bodyid[0] == body
        np.testing.assert_allclose(sphere.pos, solid.site(f"hand_{hand}").pos)
    assert solid.geom("line").conaffinity[0] & LINE_BIT
    links = [solid.geom(n) for n in ("arm_1", "arm_2", "body")]
    assert all(not (g.contype[0] & LINE_BIT or g.conaffinity[0] & LINE_BIT) for g in links)


def test_a_solid_line_stops_the_free_hand_from_below():
    """Sim 2's second swing carries the free hand 11.6 cm above the line behind the fixed hand
    (2.6 s). On a solid line the hand's sphere meets the line: its centre stays the contact
    distance (line radius + hand radius) below the line, less at most 2 mm of the stiff
    contact's give, and it gets there (within 5 mm at the 20 ms ticks of the trace)."""
    plain = cablesim.run("brachiation-sim2", duration=3.0)
    assert plain.metrics["hand_above_line_max_m"] > 0.1
    solid = cablesim.run("brachiation-sim2", duration=3.0, settings={"task.solid_line": True})
    trace = solid.trace
    line = float(trace["const_line_height"])
    contact = contact_distance(prepare("brachiation-sim2").model)
    late = np.ravel(trace["t"]) > 0.5  # after the stretched start, where the hand lies on the line
    height = trace["free_hand_xyz"][late, 2] - line
    assert height.max() <= -contact + 0.002
    assert height.max() >= -contact - 0.005  # it reached the line


def test_a_solid_line_outside_the_catch_band_gets_one_line_and_exit_2():
    args = [sys.executable, "-m", "cablesim.cli", "run", "brachiation-sim1", "--duration", "0.1"]
    args += ["--set", "task.solid_line=true", "--set", "task.catch_line_tolerance=0.015"]
    done = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert done.returncode == 2, done.stderr
    lines = [line for line in done.stderr.splitlines() if line.startswith("cablesim: error")]
    assert len(lines) == 1 and "outside the catch band" in lines[0], done.stderr
