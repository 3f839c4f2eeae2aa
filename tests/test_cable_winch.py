"""Elastic cables and motor winches (cablesim/robots/cable/winch.py) against closed forms."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from cablesim.errors import SettingsError
from cablesim.robots.cable import winch
from cablesim.robots.cable.description import DescriptionError, parse_description
from cablesim.robots.cable.settings import CablePlant

G = 9.81


def _hanging_mass(mass: float) -> mujoco.MjModel:
    """A point mass on a vertical slide, hanging from one elastic cable to (0, 0, 1)."""
    spec = mujoco.MjSpec()
    spec.option.timestep = winch.TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    spec.worldbody.add_site(name="anchor", pos=[0, 0, 1.0])
    body = spec.worldbody.add_body(name="mass", pos=[0, 0, 0])
    body.mass, body.inertia, body.explicitinertial = mass, [1e-3] * 3, True
    body.add_joint(name="z", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1])
    body.add_site(name="hook", pos=[0, 0, 0])
    tendon = spec.add_tendon(name="cable")
    tendon.wrap_site("anchor")
    tendon.wrap_site("hook")
    winch.add_elastic_force(spec, "cable", "elastic")
    return spec.compile()


def _simulate(model, k: float, c: float, rest: float, z0: float, seconds: float) -> np.ndarray:
    data = mujoco.MjData(model)
    data.qpos[0] = z0
    mujoco.mj_forward(model, data)
    out = []
    for _ in range(round(seconds / model.opt.timestep)):
        stretch = data.ten_length[:1] - rest
        winch.set_elastic_forces(model, [0], np.array([k]), np.array([c]), np.array([rest]), stretch)
        mujoco.mj_step(model, data)
        out.append((data.time, data.qpos[0], data.actuator_force[0]))
    return np.array(out)


def test_single_mass_frequency_and_damping_match_closed_form():
    """A mass on a taut elastic cable oscillates at sqrt(k/m) sqrt(1 - zeta^2) and decays with
    zeta = c / (2 sqrt(k m)); both within 1 %."""
    mass, k, c, rest = 2.0, 2.0e4, 20.0, 1.0
    sag = mass * G / k  # the static stretch
    trace = _simulate(_hanging_mass(mass), k, c, rest, z0=-0.5 * sag, seconds=1.0)
    t, z = trace[:, 0], trace[:, 1] + sag  # about the equilibrium z = -sag
    zeta = c / (2 * math.sqrt(k * mass))
    omega_d = math.sqrt(k / mass) * math.sqrt(1 - zeta**2)
    up = np.nonzero((z[:-1] < 0) & (z[1:] >= 0))[0]
    crossings = t[up] - z[up] * (t[up + 1] - t[up]) / (z[up + 1] - z[up])
    period = float(np.mean(np.diff(crossings)))
    assert 2 * math.pi / period == pytest.approx(omega_d, rel=0.01)
    peaks = [
        np.max(np.abs(z[(t >= a) & (t < b)])) for a, b in zip(crossings[:-1], crossings[1:], strict=True)
    ]
    decrement = float(np.mean(np.log(np.array(peaks[:-1]) / np.array(peaks[1:]))))
    measured_zeta = decrement / math.sqrt(4 * math.pi**2 + decrement**2)
    assert measured_zeta == pytest.approx(zeta, rel=0.01)


def test_slack_cable_pulls_with_nothing_and_the_force_is_continuous_at_rest_length():
    model = _hanging_mass(1.0)
    data = mujoco.MjData(model)
    k, c, rest = 1.0e4, 50.0, 1.0
    for stretch, velocity in ((-1e-3, 0.0), (-1e-3, -2.0), (-1e-9, 5.0), (1e-9, 0.0), (1e-3, 0.0)):
        data.qpos[0], data.qvel[0] = -stretch, -velocity  # length 1 + stretch, its rate velocity
        mujoco.mj_forward(model, data)
        e = np.array([data.ten_length[0] - rest])
        winch.set_elastic_forces(model, [0], np.array([k]), np.array([c]), np.array([rest]), e)
        mujoco.mj_forward(model, data)
        expected = max(k * stretch + c * velocity, 0.0) if stretch > 0 else 0.0
        assert data.actuator_force[0] == pytest.approx(expected, abs=1e-6)
    assert abs(k * 1e-9) < 1e-4  # either side of L0 the force is within k * 1e-9 of 0: continuous


def test_drum_step_response_without_load_matches_closed_form():
    """A drum with no cable load and viscous friction b: J w' = tau - b w, so w(t) = tau / b
    (1 - exp(-b t / J)); on the slide (s = r theta) the same with M = J / r^2."""
    r, inertia, viscous, torque = 0.04, 0.004, 0.01, 0.5
    spec = mujoco.MjSpec()
    spec.option.timestep = winch.TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    body = spec.worldbody.add_body(name="drum")
    body.mass, body.inertia, body.explicitinertial = inertia / r**2, [1e-6] * 3, True
    body.add_joint(
        name="drum", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0], damping=[viscous / r**2, 0, 0]
    )
    spec.add_actuator(
        name="motor", target="drum", trntype=mujoco.mjtTrn.mjTRN_JOINT, gear=[1 / r, 0, 0, 0, 0, 0]
    )
    model = spec.compile()
    data = mujoco.MjData(model)
    data.ctrl[0] = torque
    for seconds in (0.1, 0.4, 1.0):
        while data.time < seconds - 1e-12:
            mujoco.mj_step(model, data)
        omega = data.qvel[0] / r
        assert omega == pytest.approx(
            torque / viscous * (1 - math.exp(-viscous * seconds / inertia)), rel=1e-3
        )


def _seed_raw() -> dict:
    import tomllib

    from cablesim.robots.cable.robots import description_path

    return tomllib.loads(description_path("seed").read_text())


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("radius", 0.0, "winch.radius is 0; it must be > 0"),
        ("inertia", -1.0, "winch.inertia is -1; it must be > 0"),
        ("viscous", -0.1, "winch.viscous is -0.1; it must be >= 0"),
        ("coulomb", -0.1, "winch.coulomb is -0.1; it must be >= 0"),
        ("torque_max", -2.0, "winch.torque_max is -2; it must be > 0"),
    ],
)
def test_bad_winch_values_are_refused_naming_the_key(key, value, message):
    raw = _seed_raw()
    raw["winch"] = {key: value}
    with pytest.raises(DescriptionError, match=message):
        parse_description(raw, "robot.toml")


def test_bad_cable_values_are_refused():
    raw = _seed_raw()
    raw["cable"][0]["ea"] = 0.0
    with pytest.raises(DescriptionError, match=r"cable\[1\].ea is 0 N"):
        parse_description(raw, "robot.toml")
    raw = _seed_raw()
    raw["cable"][0]["damping"] = -1.0
    with pytest.raises(DescriptionError, match=r"cable\[1\].damping is -1 N s"):
        parse_description(raw, "robot.toml")


def test_plant_settings_refuse_a_motor_winch_on_ideal_cables():
    with pytest.raises(ValueError, match="winch=motor needs cable_model=elastic"):
        CablePlant(winch="motor")
    with pytest.raises(ValueError, match="ea_scale needs cable_model=elastic"):
        CablePlant(ea_scale=0.1)


def test_a_torque_limit_too_small_to_hold_the_start_is_refused():
    structure = np.array([[1.0, -1.0, 0, 0, 0, 0]] * 6).T  # any J: the limit binds first
    winches = winch.Winches(*(np.full(6, v) for v in (0.04, 0.004, 0.0, 0.0, 0.01, 60.0)))
    with pytest.raises(SettingsError, match="winch.torque_max=0.01 N m cannot hold the platform"):
        winch.check_torque_limits(winches, structure, 10.0, np.full(6, 0.5), np.full(6, 100.0))


def test_elastic_cables_on_ideal_winches_reproduce_the_ideal_run_within_the_stretch(nominal_cable_seed):
    """An ideal winch applies the requested tension, so the motion is today's to the bit; the
    stretch T L0 / E A is in the paid-out lengths only, and vanishes as E A -> infinity."""
    import cablesim

    ideal = nominal_cable_seed.trace
    stiff = cablesim.run("cable-seed", settings={"plant.cable_model": "elastic", "plant.ea_scale": 1e6}).trace
    np.testing.assert_array_equal(stiff["qpos"], ideal["qpos"])
    tension = np.maximum(ideal["ctrl"], 0.0)
    ea = 563005.0 * 1e6
    assert np.max(stiff["stretch"]) <= np.max(tension) * 5.0 / ea  # < 1 nm on cables under 5 m
    assert np.max(stiff["stretch_pose_error"]) < 1e-8


def test_encoder_lengths_with_the_stretch_corrected_give_the_ideal_sensing_run():
    """sensing=lengths on elastic cables (ideal winches): the encoders pay out L - stretch;
    corrected from the requested tensions the FK sees the geometric lengths again, and the run
    equals the ideal sensing run to the FK's tolerance; uncorrected it is off by the stretch."""
    import cablesim

    common = {"task.sensing": "lengths", "task.fk": "newton"}
    ideal = cablesim.run("cable-seed", duration=1.0, settings=common).trace
    elastic = {**common, "plant.cable_model": "elastic", "task.stretch_correction": "requested"}
    corrected = cablesim.run("cable-seed", duration=1.0, settings=elastic).trace
    assert np.max(np.abs(corrected["pose"] - ideal["pose"])) < 1e-6
    raw = cablesim.run(
        "cable-seed", duration=1.0, settings={**elastic, "task.stretch_correction": "off"}
    ).trace
    off = np.max(np.abs(raw["fk_error"][:, :3]))
    assert off > 10 * np.max(np.abs(corrected["fk_error"][:, :3]))
    # the metric says how large the error of ignoring the stretch is, to first order
    assert np.median(raw["stretch_pose_error"]) == pytest.approx(np.median(raw["fk_error_norm"]), rel=0.2)


@pytest.mark.parametrize("robot", ["seed", "ipanema2", "cogiro", "robocrane"])
def test_a_drum_pays_out_any_cable_the_frame_allows_without_folding_its_branch(robot):
    """The tendon is L + b0 + s for every pay-out s down to minus the longest cable the frame
    allows (the anchors' diameter plus the platform's reach): the drum's branch b0 never
    passes through its anchor, where |b0 + s| would grow again and a paid-out cable stretch."""
    from cablesim.robots.cable import CablePlant, CableRobot, names
    from cablesim.robots.cable.settings import edit_plant

    plant = CablePlant(robot=robot, cable_model="elastic", winch="motor")
    spec = CableRobot.model_spec(plant=plant)
    edit_plant(spec, plant, np.random.default_rng(0))
    model = spec.compile()
    data = mujoco.MjData(model)
    m = sum(1 for i in range(model.ntendon) if model.tendon(i).name.startswith("cable"))
    anchors = np.array([model.site(names.anchor(i + 1)).pos for i in range(m)])
    reach = max(np.linalg.norm(model.site(names.attachment(i + 1)).pos) for i in range(m))
    longest = float(np.max(np.linalg.norm(anchors[:, None] - anchors[None], axis=-1))) + reach
    for pay_out in (0.0, 0.15, 0.5 * longest, longest):
        for i in range(m):
            data.qpos[model.joint(names.drum(i + 1)).qposadr[0]] = -pay_out
        mujoco.mj_forward(model, data)
        for i in range(m):
            geometric = np.linalg.norm(
                data.site(names.anchor(i + 1)).xpos - data.site(names.attachment(i + 1)).xpos
            )
            branch = np.linalg.norm(model.site(f"drum_site_{i + 1}").pos)
            assert data.ten_length[model.tendon(names.cable(i + 1)).id] == pytest.approx(
                geometric + branch - pay_out, abs=1e-9
            )


def test_a_drum_paid_out_past_its_branch_stops_the_run():
    from cablesim.errors import SimulationDiverged
    from cablesim.robots.cable import CablePlant, CableRobot, names
    from cablesim.robots.cable.settings import edit_plant

    plant = CablePlant(cable_model="elastic", winch="motor")
    spec = CableRobot.model_spec(plant=plant)
    edit_plant(spec, plant, np.random.default_rng(0))
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    drive = winch.WinchDrive(model, 6)
    drive.reset(data, np.full(6, 20.0))
    data.qpos[model.joint(names.drum(4)).qposadr[0]] = -1.01 * drive.branch[3]
    with pytest.raises(SimulationDiverged, match="cable 4 paid out"):
        drive.before_step(data)


@pytest.mark.slow
@pytest.mark.parametrize("scenario", ["cable-seed", "cable-ipanema2"])
def test_motor_winches_hold_the_closed_loop(scenario):
    """Elastic cables on motor winches, iol-lmpc asking for tensions: settled within 0.5 mm,
    no cable slack, no request outside the bounds; the load cells follow the requests."""
    import cablesim

    run = cablesim.run(scenario, settings={"plant.cable_model": "elastic", "plant.winch": "motor"})
    m = run.metrics
    assert m["position_rms_settled_m"] <= 5e-4
    assert m["slack_ticks"] == 0
    assert m["tension_violation_ticks"] == 0
    assert m["tension_tracking_rms_settled_N"] < 1.0
