"""Any cable robot: descriptions, the MJCF generated from them, the exact mapping of m >= 6
cables, the tension distributions and the CASPR import, each against an independent answer
(the description's numbers, today's hand-written seed MJCF, a linear program)."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from cablesim.robots.cable import CablePlant, CableRobot
from cablesim.robots.cable.description import DescriptionError, read_description
from cablesim.robots.cable.dynamics import CableRobotDynamics, output_affine_batch
from cablesim.robots.cable.robots import SHIPPED, description_path
from cablesim.robots.cable.wrench_workspace import feasible_tensions
from cablesim.robots.cable.wrench_zonotope import base_cables, facets, subset_inverses, tableau_facets
from controllers.cable.tension_distribution import METHODS, distribute

PAPER_MJCF = Path(__file__).parent / "data" / "cable_robot_paper.xml"  # the seed's MJCF as written by hand


def compiled(robot: str) -> mujoco.MjModel:
    return CableRobot.model_spec(plant=CablePlant(robot=robot)).compile()


@pytest.mark.parametrize("robot", SHIPPED)
def test_generated_model_holds_the_descriptions_numbers(robot):
    desc = read_description(description_path(robot))
    model = compiled(robot)
    assert model.nu == model.ntendon == desc.n_cables
    body = model.body("platform")
    np.testing.assert_allclose(body.pos, desc.start + desc.com, atol=1e-12)  # the body frame is the COM
    assert body.mass[0] == pytest.approx(desc.mass, rel=1e-12)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, body.iquat)
    rot = rot.reshape(3, 3)
    np.testing.assert_allclose(rot @ np.diag(body.inertia) @ rot.T, desc.inertia, atol=1e-9)
    for k in range(desc.n_cables):
        np.testing.assert_allclose(model.site(f"anchor_{k + 1}").pos, desc.anchors[k], atol=1e-12)
        np.testing.assert_allclose(
            model.site(f"attach_{k + 1}").pos, desc.attachments[k] - desc.com, atol=1e-12
        )
        motor = model.actuator(f"tension_{k + 1}")
        assert motor.trnid[0] == model.tendon(f"cable_{k + 1}").id
        np.testing.assert_allclose(motor.ctrlrange, [desc.tension_min[k], desc.tension_max[k]])
        assert motor.gear[0] == -1.0  # a positive control pulls


def test_seed_description_compiles_to_the_hand_written_mjcf():
    """Same qacc and sensors at random states and controls, to 1e-12."""
    generated, written = compiled("seed"), mujoco.MjModel.from_xml_path(str(PAPER_MJCF))
    rng = np.random.default_rng(0)
    a, b = mujoco.MjData(generated), mujoco.MjData(written)
    for _ in range(20):
        quat = rng.normal(size=4)
        qpos = np.concatenate([rng.uniform([-0.5, -0.5, 0.8], [0.5, 0.5, 2.2]), quat / np.linalg.norm(quat)])
        qvel, ctrl = rng.normal(size=6), rng.uniform(0.0, 100.0, 6)
        for model, data in ((generated, a), (written, b)):
            data.qpos[:], data.qvel[:], data.ctrl[:] = qpos, qvel, ctrl
            mujoco.mj_forward(model, data)
        np.testing.assert_allclose(a.qacc, b.qacc, atol=1e-12)
        np.testing.assert_allclose(a.sensordata, b.sensordata, atol=1e-12)


def _boundary_samples(w, p, lo, hi, rng, n=40):
    """Points just inside and just outside {P + W t, lo <= t <= hi} along random directions
    from a point inside, the boundary found by bisection on the LP."""
    centre = p + w @ (0.5 * (lo + hi))
    points, inside = [], []
    for _ in range(n):
        d = rng.normal(size=6)
        d /= np.linalg.norm(d)
        low, high = 0.0, 1e4
        for _ in range(60):
            mid = 0.5 * (low + high)
            ok = feasible_tensions(w, centre + mid * d - p, lo, hi) is not None
            low, high = (mid, high) if ok else (low, mid)
        for s, flag in ((1 - 1e-4, True), (1 + 1e-4, False)):
            points.append(centre + s * low * d)
            inside.append(flag)
    return np.array(points), np.array(inside)


@pytest.mark.parametrize("robot", SHIPPED)
def test_exact_mapping_is_feasible_iff_the_lp_finds_tensions(robot):
    """Both H-representations (every 6-subset's inverse; one base inverse, the controller's)
    against the LP, on points 1e-4 inside and outside the boundary."""
    dyn = CableRobotDynamics.from_model(compiled(robot))
    p = dyn.params
    rng = np.random.default_rng(7)
    base = base_cables(p)
    for _ in range(3):
        pose = np.concatenate([p.home + rng.uniform(-0.2, 0.2, 3), rng.uniform(-0.1, 0.1, 3)])
        drift, gain = output_affine_batch(dyn, pose[None], rng.normal(scale=0.2, size=(1, 6)))
        v, inside = _boundary_samples(gain[0], drift[0], p.tension_min, p.tension_max, rng)
        for rows, f_lo, f_hi in (
            facets(gain, subset_inverses(gain), drift, p.tension_min, p.tension_max),
            tableau_facets(
                gain, np.linalg.inv(gain[:, :, list(base)]), drift, p.tension_min, p.tension_max, base
            ),
        ):
            value = v @ rows[0].T
            scale = np.abs(rows[0]).sum(
                axis=1
            )  # the rows' own size: 1e-4 of the distance is well above rounding
            ok = np.all((value >= f_lo[0] - 1e-9 * scale) & (value <= f_hi[0] + 1e-9 * scale), axis=1)
            np.testing.assert_array_equal(ok, inside)


@pytest.mark.parametrize("robot", ["ipanema2", "cogiro"])
def test_distributions_meet_the_wrench_and_the_bounds_where_the_lp_does(robot):
    dyn = CableRobotDynamics.from_model(compiled(robot))
    p = dyn.params
    rng = np.random.default_rng(3)
    rot = np.eye(3)
    jac = dyn.structure_matrix(p.home, rot)
    weight = dyn.bias(rot, np.zeros(3))
    found = {m: 0 for m in METHODS}
    feasible = 0
    for _ in range(150):
        w = weight + rng.normal(size=6) * np.abs(weight).max() * rng.uniform(0.05, 2.0)
        lp = feasible_tensions(jac, w, p.tension_min, p.tension_max) is not None
        feasible += lp
        for method in METHODS:
            d = distribute(method, jac, w, p.tension_min, p.tension_max)
            if d.feasible:
                assert lp, method  # never claims tensions where none exist
                np.testing.assert_allclose(jac @ d.tensions, w, atol=1e-9 * np.abs(w).max())
                assert np.all(d.tensions >= p.tension_min - 1e-9) and np.all(
                    d.tensions <= p.tension_max + 1e-9
                )
                found[method] += 1
    assert 20 < feasible < 130  # both kinds of wrench were tried
    assert found["qp"] == feasible  # the QP finds tensions wherever the LP says they exist
    assert found["closed-form"] <= found["improved-closed-form"] <= found["qp"]


def test_six_cables_give_every_method_the_one_candidate():
    dyn = CableRobotDynamics.from_model(compiled("seed"))
    p, rot = dyn.params, np.eye(3)
    jac = dyn.structure_matrix(p.home, rot)
    w = dyn.bias(rot, np.zeros(3))
    expected = np.linalg.solve(jac, w)
    for method in METHODS:
        found = distribute(method, jac, w, p.tension_min, p.tension_max)
        np.testing.assert_allclose(found.tensions, expected, atol=1e-9)


def _xyz(v) -> str:
    return " ".join(map(str, v))


def _write_caspr(tmp_path, desc):
    """A CASPR bodies and cables pair of the description (CASPR's layout, by hand)."""
    i = desc.inertia
    bodies = tmp_path / "Robot_bodies.xml"
    bodies.write_text(
        '<?xml version="1.0" encoding="utf-8"?>\n<bodies_system><links>'
        f'<link_rigid num="1" name="{desc.name}">'
        f'<joint type="SPATIAL_EULER_XYZ" q_initial="{" ".join(map(str, desc.start))} 0 0 0"/>'
        f"<physical><mass>{desc.mass}</mass><com_location>{' '.join(map(str, desc.com))}</com_location>"
        '<end_location>0 0 0</end_location><inertia ref="com">'
        f"<Ixx>{i[0, 0]}</Ixx><Iyy>{i[1, 1]}</Iyy><Izz>{i[2, 2]}</Izz>"
        f"<Ixy>{i[0, 1]}</Ixy><Ixz>{i[0, 2]}</Ixz><Iyz>{i[1, 2]}</Iyz></inertia></physical>"
        "<parent><num>0</num><location>0 0 0</location></parent></link_rigid></links></bodies_system>"
    )
    cables = "".join(
        f'<cable_ideal name="cable {k + 1}" attachment_reference="joint"><properties>'
        f"<force_min>{desc.tension_min[k]}</force_min><force_max>{desc.tension_max[k]}</force_max></properties>"
        f"<attachments><attachment><link>0</link><location>{_xyz(desc.anchors[k])}</location></attachment>"
        f"<attachment><link>1</link><location>{_xyz(desc.attachments[k])}</location></attachment>"
        "</attachments></cable_ideal>"
        for k in range(desc.n_cables)
    )
    cables_file = tmp_path / "Robot_cables.xml"
    cables_file.write_text(
        '<?xml version="1.0" encoding="utf-8"?>\n<cables default_cable_set="original">'
        f'<cable_set id="other"></cable_set><cable_set id="original">{cables}</cable_set></cables>'
    )
    return bodies, cables_file


def test_import_caspr_reproduces_the_description(tmp_path, cablesim_cli):
    desc = read_description(description_path("cogiro"))
    bodies, cables = _write_caspr(tmp_path, desc)
    out = tmp_path / "robot.toml"
    proc = cablesim_cli("import-caspr", str(bodies), str(cables), "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    back = read_description(out)
    for field in ("mass", "inertia", "com", "start", "anchors", "attachments", "tension_min", "tension_max"):
        np.testing.assert_allclose(getattr(back, field), getattr(desc, field), rtol=1e-12, err_msg=field)
    assert back.name == desc.name


BAD_DESCRIPTIONS = {
    "no mass": (
        "[platform]\ninertia = [1, 1, 1, 0, 0, 0]\ncom = [0, 0, 0]\nstart = [0, 0, 1]",
        "platform.mass",
    ),
    "short anchor": ("anchor = [1.0, 2.0]", "cable[1].anchor"),
    "five cables": (None, "at least 6"),
    "bounds crossed": ("tension = [100.0, 10.0]", "cable[1].tension"),
    "negative bound": ("tension = [-1.0, 10.0]", "cable[1].tension"),
    "mass": ("mass = -2.0", "platform.mass"),
    "inertia": ("inertia = [1.0, 1.0, -1.0, 0, 0, 0]", "platform.inertia"),
    "start outside": ("start = [0.0, 0.0, 9.0]", "platform.start"),
    "start unheld": ("mass = 900.0", "platform.start"),
    "stiffness": ("ea = -5.0", "cable[1].ea"),
    "damping": ("damping = -1.0", "cable[1].damping"),
}


def _bad_file(tmp_path, case: str) -> Path:
    text = description_path("seed").read_text()
    edit, _ = BAD_DESCRIPTIONS[case]
    if case == "no mass":
        start, end = text.index("[platform]"), text.index("[[cable]]")
        text = text[:start] + edit + "\n\n" + text[end:]
    elif case == "five cables":
        text = text[: text.rindex("[[cable]]")]
    elif case in ("stiffness", "damping"):  # optional keys: added to the first cable
        first = text.index("tension = ", text.index("[[cable]]"))
        end = text.index("\n", first)
        text = text[: end + 1] + edit + "\n" + text[end + 1 :]
    else:
        key = edit.split(" =")[0]
        lines = text.splitlines()
        index = next(i for i, line in enumerate(lines) if line.startswith(key + " "))
        lines[index] = edit
        text = "\n".join(lines)
    path = tmp_path / f"{case.replace(' ', '_')}.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("case", sorted(BAD_DESCRIPTIONS))
def test_a_bad_description_is_one_line_naming_the_file_and_key(tmp_path, case):
    path = _bad_file(tmp_path, case)
    with pytest.raises(DescriptionError) as err:
        read_description(path)
    message = str(err.value)
    assert str(path) in message and BAD_DESCRIPTIONS[case][1] in message and "\n" not in message


def test_a_bad_description_exits_2_before_the_run(tmp_path, cablesim_cli):
    path = _bad_file(tmp_path, "bounds crossed")
    proc = cablesim_cli("run", "cable-tour", "--set", f"plant.robot={path}", "--out", str(tmp_path / "run"))
    assert proc.returncode == 2
    assert "cable[1].tension" in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "run").exists()
    unreadable = cablesim_cli("run", "cable-tour", "--set", f"plant.robot={tmp_path / 'missing.toml'}")
    assert unreadable.returncode == 2 and "missing.toml" in unreadable.stderr


def test_the_nearest_rest_is_held_and_the_move_ends_there_at_rest():
    from controllers.cable.rest_target import MoveToRest, held, nearest_rest

    dyn = CableRobotDynamics.from_model(compiled("ipanema2")).without([0])  # an upper cable lost
    start = np.array([-1.0, 1.0, 2.0])
    assert not held(dyn.params, np.concatenate([start, np.zeros(3)])[None])[0]
    target = nearest_rest(dyn.params, start)
    assert target is not None and held(dyn.params, np.concatenate([target, np.zeros(3)])[None], 0.05)[0]
    move = MoveToRest(np.concatenate([start, [0.05, 0.0, 0.1]]), target, t0=2.0)
    pose, rate, acc = move.sample(np.array([1.0, 2.0, move.t_end, move.t_end + 1.0]))
    np.testing.assert_allclose(pose[0], pose[1])  # before it starts: where the platform was
    np.testing.assert_allclose(pose[2:], np.broadcast_to(np.concatenate([target, np.zeros(3)]), (2, 6)))
    np.testing.assert_allclose(rate[[1, 2, 3]], 0.0, atol=1e-12)
    np.testing.assert_allclose(acc[[1, 2, 3]], 0.0, atol=1e-12)


@pytest.mark.slow
def test_a_redundant_robot_keeps_tracking_after_a_cable_snaps():
    """cable-ipanema2, cable 3 at 2 s: the seven left carry the tour (it stays where they hold
    the platform); the snapped cable is commanded nothing once detected."""
    import cablesim

    run = cablesim.run("cable-ipanema2", duration=5.0, settings={"plant.cable_failure": "3@2"})
    t, err = run.trace["t"], run.trace["position_error"]
    assert np.sqrt(np.mean(err[t >= 3.0] ** 2)) < 5e-3
    detected = run.trace["failed_cables"][:, 2] > 0
    assert detected.any() and np.all(run.trace["command"][detected, 2] == 0.0)
    assert run.metrics["failure_intact_tension_violation_ticks"] == 0


def test_the_post_failure_workspace_of_a_redundant_robot_is_where_an_lp_holds_it():
    """ipanema2 without cable 3: a point is in it iff an LP finds bounded tensions of the seven
    left at one of the tilt grid's orientations."""
    from cablesim.robots.cable.dynamics import structure_matrix_batch
    from cablesim.robots.cable.failure_workspace import margins
    from cablesim.robots.cable.five_cable_statics import tilt_grid
    from cablesim.rotations import rotation_from_euler

    dyn = CableRobotDynamics.from_model(compiled("ipanema2"))
    rng = np.random.default_rng(2)
    points = np.array([-1.0, 1.0, 2.0]) + rng.uniform(-1.5, 1.5, (60, 3))
    got = np.isfinite(margins(dyn, points, 3, 5.0))
    left = dyn.without([2]).params
    weight = np.concatenate([-left.mass * left.gravity, np.zeros(3)])
    want = np.zeros(len(points), bool)
    for roll, pitch in tilt_grid(np.radians(5.0), np.radians(5.0)):
        jac = structure_matrix_batch(left, points, rotation_from_euler(np.array([roll, pitch, 0.0])))
        want |= [feasible_tensions(j, weight, left.tension_min, left.tension_max) is not None for j in jac]
    assert 5 < want.sum() < 55
    np.testing.assert_array_equal(got, want)


def test_a_plant_inertia_replaces_a_full_tensor():
    """plant.inertia on CoGiRo (products of inertia): the plant's tensor becomes the diagonal given."""
    from cablesim.robots.cable import CableTask

    spec = CableRobot.model_spec(plant=CablePlant(robot="cogiro"))
    plant = CablePlant(robot="cogiro", inertia=(30.0, 31.0, 20.0))
    CableRobot.edit_spec(spec, CableTask(), plant, np.random.default_rng(0))
    model = spec.compile()
    np.testing.assert_allclose(model.body("platform").inertia, [30.0, 31.0, 20.0])
    np.testing.assert_allclose(model.body("platform").iquat, [1.0, 0.0, 0.0, 0.0])


def _ten_cables(tmp_path) -> Path:
    """IPAnema 2 with two more upper cables mid-way along its long sides: 5-subsets of cables
    whose anchors share a wall span only 4 dimensions (no facet), the degenerate case."""
    desc = read_description(description_path("ipanema2"))
    anchors = [*desc.anchors.tolist(), [0.0, 3.0, 5.0], [0.0, -3.0, 5.0]]
    attachments = [*desc.attachments.tolist(), [0.0, 0.125, 0.25], [0.0, -0.125, 0.25]]
    text = 'name = "ten"\n[platform]\nmass = 10.0\ninertia = [1.0, 1.0, 1.0, 0, 0, 0]\ncom = [0, 0, 0]\n'
    text += "start = [0.0, 0.0, 2.5]\n"
    for a, b in zip(anchors, attachments, strict=True):
        text += f"[[cable]]\nanchor = {a}\nattachment = {b}\ntension = [1.0, 300.0]\n"
    path = tmp_path / "ten.toml"
    path.write_text(text)
    return path


def test_exact_mapping_of_a_robot_with_degenerate_cable_subsets(tmp_path):
    dyn = CableRobotDynamics.from_model(compiled(str(_ten_cables(tmp_path))))
    p = dyn.params
    rng = np.random.default_rng(11)
    base = base_cables(p)
    for y in (0.0, 0.3):  # on the symmetry plane and off it
        pose = np.concatenate([p.home + [0.2, y, 0.1], np.zeros(3)])
        drift, gain = output_affine_batch(dyn, pose[None], np.zeros((1, 6)))
        v, inside = _boundary_samples(gain[0], drift[0], p.tension_min, p.tension_max, rng, n=25)
        for rows, f_lo, f_hi in (
            facets(gain, subset_inverses(gain), drift, p.tension_min, p.tension_max),
            tableau_facets(
                gain, np.linalg.inv(gain[:, :, list(base)]), drift, p.tension_min, p.tension_max, base
            ),
        ):
            value = v @ rows[0].T
            scale = np.abs(rows[0]).sum(axis=1)
            ok = np.all((value >= f_lo[0] - 1e-9 * scale) & (value <= f_hi[0] + 1e-9 * scale), axis=1)
            np.testing.assert_array_equal(ok, inside)
