"""Naming the installed scenarios and controllers (``cablesim list``) reads the light catalogue
entry points (``cablesim.scenarios``, :class:`cablesim.registry.LazyController`): no robot's
MuJoCo binding, no controller module and no solver stack is imported for it, and every
catalogue entry names what its class says."""

import json
import subprocess
import sys

import pytest

from cablesim.errors import ControllerError
from cablesim.registry import LazyController, available_controllers, controller_robot, load_controller_class
from cablesim.robots import available_robots, load_robot, robot_scenarios

LISTING = """
import json, sys
from cablesim import api
names = (sorted(api.scenarios()), api.controllers())
print(json.dumps({"names": names, "modules": sorted(sys.modules)}))
"""


def test_listing_imports_no_robot_binding_no_controller_and_no_solver():
    done = subprocess.run([sys.executable, "-c", LISTING], capture_output=True, text=True, check=True)
    found = json.loads(done.stdout)
    modules = set(found["modules"])
    scenarios, controllers = found["names"]
    assert "cable-seed" in scenarios and "brachiation-line" in scenarios
    assert controllers["iol-lmpc"] == "cable" and controllers["swing-line"] == "brachiation"
    heavy = {"casadi", "scipy", "daqp", "osqp", "cablesim.runs", "cablesim.loop"}
    adapters = {"cablesim.robots.cable.adapter", "cablesim.robots.brachiation.adapter"}
    assert not modules & (heavy | adapters)
    assert not [m for m in modules if m.startswith("controllers.") and m != "controllers.catalogue"]


@pytest.mark.parametrize("name", sorted(available_controllers()))
def test_every_catalogue_entry_names_its_class_and_robot(name):
    cls = load_controller_class(name)
    assert controller_robot(name) == cls.robot and isinstance(cls, type)


def test_a_catalogue_entry_with_the_wrong_robot_is_refused():
    with pytest.raises(ControllerError, match="drives robot 'cable', not 'brachiation'"):
        LazyController("brachiation", "controllers.cable.plugins:Hold").load()


@pytest.mark.parametrize("robot", sorted(available_robots()))
def test_the_scenario_catalogue_is_the_robot_class_own(robot):
    assert robot_scenarios(robot) == tuple(load_robot(robot).scenarios)


def test_the_robot_packages_still_export_their_classes():
    import cablesim.robots.cable as package
    from cablesim.robots.cable import CableRobot
    from cablesim.robots.cable.adapter import CableRobot as Adapter

    assert CableRobot is Adapter
    with pytest.raises(AttributeError, match="no attribute 'Nothing'"):
        package.Nothing  # noqa: B018
