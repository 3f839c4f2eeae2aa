"""Headless OpenGL for MuJoCo's offscreen renderer: EGL first, OSMesa as the fallback.

MuJoCo picks its GL backend from ``MUJOCO_GL`` when it is first imported, so the choice is
made before that import, by opening a tiny context in a child process per backend.
"""

from __future__ import annotations

import os
import subprocess
import sys

from cablesim.errors import RenderError

BACKENDS = ("egl", "osmesa")
_PROBE = (
    "import mujoco\n"
    "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=\"0.1\"/></worldbody></mujoco>')\n"
    "r = mujoco.Renderer(m, 32, 32)\n"
    "d = mujoco.MjData(m)\n"
    "r.update_scene(d)\n"
    "assert r.render().shape == (32, 32, 3)\n"
)


def backend_works(backend: str, timeout_s: float = 60.0) -> tuple[bool, str]:
    env = dict(os.environ, MUJOCO_GL=backend)
    if backend == "osmesa":
        env.setdefault("PYOPENGL_PLATFORM", "osmesa")
    try:
        proc = subprocess.run(
            [sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=timeout_s
        )
    except subprocess.TimeoutExpired:
        return False, "timed out opening a context"
    lines = (proc.stderr or "").strip().splitlines()
    return proc.returncode == 0, (lines[-1] if lines else "")


_choice: dict = {}  # the outcome of the first choice in this process


def choose_gl_backend(announce=print) -> str:
    """Set MUJOCO_GL to a backend that opens a context (EGL, else OSMesa), or raise RenderError
    naming both. The outcome is kept: MuJoCo cannot switch backends once imported."""
    if "backend" in _choice:
        return _choice["backend"]
    if "error" in _choice:
        raise _choice["error"]
    requested = os.environ.get("MUJOCO_GL", "egl")
    order = [requested] + [b for b in BACKENDS if b != requested]
    if "mujoco" in sys.modules:  # too late to switch: only the current one can work
        order = [requested]
    reasons: list[str] = []
    for backend in order:
        ok, why = backend_works(backend)
        if ok:
            if backend != requested:
                announce(
                    f"cablesim: MUJOCO_GL={requested} could not open a GL context "
                    f"({reasons[-1]}); rendering with {backend}"
                )
            os.environ["MUJOCO_GL"] = backend
            if backend == "osmesa":
                os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
            _choice["backend"] = backend
            return backend
        reasons.append(f"{backend}: {why or 'failed'}")
    _choice["error"] = RenderError(
        "no headless OpenGL context: " + "; ".join(reasons) + " (install Mesa's libegl1 or libosmesa6)"
    )
    raise _choice["error"]
