"""Every script of examples/ runs, from a fresh working directory, and says what it promises."""

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run_example(name: str, *args: str) -> str:
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args], capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


def test_every_example_is_tested():
    tested = {
        "run_and_figures.py",
        "custom_controller.py",
        "small_sweep.py",
        "read_saved_run.py",
        "gym_expert.py",
        "gym_vector.py",
        "custom_gait.py",
    }
    assert {p.name for p in EXAMPLES.glob("*.py")} == tested


def test_run_and_figures(tmp_path):
    out = run_example("run_and_figures.py", str(tmp_path / "run"))
    assert "tension violations   0 ticks" in out and "ticks                200" in out
    assert (tmp_path / "run" / "model.xml").exists() and list((tmp_path / "run" / "figures").glob("*.png"))


def test_custom_gait_composed_from_the_parts():
    """swing-rti's replanner and tracker with a gait source of another spacing: it brachiates at
    that spacing (every grasp 0.6 m on from the last, within the catch rule's 5 cm)."""
    out = run_example("custom_gait.py")
    grasps = int(out.split("spaced-rti:")[1].split()[0])
    spacing = float(out.split("spacing")[1].split()[0])
    assert grasps >= 8 and abs(spacing - 0.6) <= 0.05


def test_custom_controller():
    out = run_example("custom_controller.py")
    rms_mm = float(out.split("settled position RMS")[1].split()[0])
    assert 0 < rms_mm < 5.0  # a PD with gravity compensation tracks the paper's reference


@pytest.mark.slow
def test_small_sweep(tmp_path):
    out = run_example("small_sweep.py", str(tmp_path / "sweep"))
    assert out.count("grasps, health") == 3 and (tmp_path / "sweep" / "results.csv").exists()


def test_read_saved_run(tmp_path):
    out = run_example("read_saved_run.py", str(tmp_path / "saved"))
    assert "scenario brachiation-sim2, controller nmpc" in out and "events: [('grasp'" in out
    assert "model.xml:" in out


def test_gym_expert():
    pytest.importorskip("gymnasium", reason="the gym extra is not installed (pip install '.[gym]')")
    out = run_example("gym_expert.py")
    random_return = float(out.split("random policy return")[1].split()[0])
    expert_return = float(out.split("iol-lmpc expert return")[1].split()[0])
    assert expert_return > 10 * random_return  # returns are negative: the expert's 10x nearer 0


def test_gym_vector():
    pytest.importorskip("gymnasium", reason="the gym extra is not installed (pip install '.[gym]')")
    out = run_example("gym_vector.py")
    masses = [float(m) for m in out.split("masses drawn (kg): [")[1].split("]")[0].split(",")]
    left = int(out.split("episodes ended:")[1].split()[0])
    lasted = int(out.split("left the anchors' box,")[1].split()[0])
    assert len(set(masses)) == 8 and all(8.0 <= m <= 12.0 for m in masses)
    assert left + lasted >= 8  # every environment ended its first episode within the second
