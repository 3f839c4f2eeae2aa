"""Every installed scenario for one control period, from the cablesim installed under
``sys.argv[1]`` (its package and its model files): run by tests/test_packaging.py on the wheel
and by .ci/run on an editable install."""

import sys
from pathlib import Path

import cablesim
from cablesim.robots import load_robot


def main(root: Path) -> None:
    assert Path(cablesim.__file__).is_relative_to(root), cablesim.__file__
    for name, scenario in cablesim.scenarios().items():
        path = load_robot(scenario.robot).model_source(scenario.task, scenario.plant)
        assert Path(path).is_relative_to(root), path
        run = cablesim.run(name, duration=scenario.period).check()
        print(name, run.metrics["ticks"])


if __name__ == "__main__":  # swing-rti's planner worker is spawned: keep the guard
    main(Path(sys.argv[1]).resolve())
