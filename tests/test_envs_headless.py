"""Rendering from a cold start: a fresh interpreter with ``MUJOCO_GL`` removed (or set, or with
MuJoCo imported before cablesim), as a learning researcher's script starts. Each case checks a
frame of the right shape that shows a scene, through ``render()``, Gymnasium's ``RecordVideo``
and ``check_env`` with its render check."""

import os
import subprocess
import sys

import pytest

pytest.importorskip("gymnasium", reason="the gym extra is not installed (pip install '.[gym]')")

RENDER = """
import gymnasium as gym, numpy as np, cablesim.envs
env = gym.make("{env_id}", render_mode="rgb_array", duration=0.2, width=64, height=48)
env.reset(seed=0)
frame = env.render()
assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8 and frame.std() > 1.0, frame.shape
env.close()
print("ok")
"""

RECORD_VIDEO = """
import gymnasium as gym, cablesim.envs, pathlib, sys
from gymnasium.wrappers import RecordVideo
env = gym.make("cablesim/CableRobot-v0", render_mode="rgb_array", duration=0.3, width=64, height=48)
env = RecordVideo(env, sys.argv[1], episode_trigger=lambda e: True, disable_logger=True)
env.reset(seed=0)
done = False
while not done:
    _, _, terminated, truncated, _ = env.step(env.action_space.sample())
    done = terminated or truncated
env.close()
videos = list(pathlib.Path(sys.argv[1]).glob("*.mp4"))
assert len(videos) == 1 and videos[0].stat().st_size > 1000, videos
print("ok")
"""

CHECK_ENV = """
import gymnasium as gym, warnings, cablesim.envs
from gymnasium.utils.env_checker import check_env
env = gym.make("{env_id}", render_mode="rgb_array", duration=0.5, width=64, height=48)
with warnings.catch_warnings():
    warnings.simplefilter("error")
    check_env(env.unwrapped, skip_render_check=False)
print("ok")
"""


def run_fresh(code: str, gl: str | None, *args: str) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    if gl is not None:
        env["MUJOCO_GL"] = gl
    proc = subprocess.run([sys.executable, "-c", code, *args], env=env, capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stdout.strip().endswith("ok"), proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr, proc.stderr[-2000:]


@pytest.mark.parametrize("env_id", ["cablesim/CableRobot-v0", "cablesim/Brachiation-v0"])
def test_render_works_with_mujoco_gl_unset(env_id):
    run_fresh(RENDER.format(env_id=env_id), None)


@pytest.mark.slow
@pytest.mark.parametrize("gl", [None, "egl", "osmesa"])
@pytest.mark.parametrize("mujoco_first", [False, True], ids=["cablesim-first", "mujoco-first"])
def test_render_works_whatever_was_imported_first(gl, mujoco_first):
    """MuJoCo imported first with MUJOCO_GL unset has chosen GLFW, which needs a display: the
    context is then made from mujoco.egl by cablesim.rendering."""
    prefix = "import mujoco\n" if mujoco_first else ""
    run_fresh(prefix + RENDER.format(env_id="cablesim/CableRobot-v0"), gl)


def test_record_video_works_with_mujoco_gl_unset(tmp_path):
    run_fresh(RECORD_VIDEO, None, str(tmp_path))


@pytest.mark.parametrize("env_id", ["cablesim/CableRobot-v0", "cablesim/Brachiation-v0"])
def test_check_env_with_its_render_check_passes_with_mujoco_gl_unset(env_id):
    run_fresh(CHECK_ENV.format(env_id=env_id), None)
