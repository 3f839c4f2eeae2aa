"""Headless OpenGL for MuJoCo's offscreen renderer: EGL first, OSMesa as the fallback.

MuJoCo picks its GL backend from ``MUJOCO_GL`` when it is first imported, so the choice is
made before that import, by opening a tiny context in a child process per backend.
"""

from __future__ import annotations

import atexit
import os
import subprocess
import sys
import weakref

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


def prefer_headless_gl() -> None:
    """Before MuJoCo is imported, where nobody chose a backend: ``MUJOCO_GL=egl`` on Linux, so
    that MuJoCo's own renderer opens a headless context (without this it picks GLFW, which
    needs a display). Nothing is probed here: :func:`open_renderer` falls back if EGL fails."""
    if "mujoco" in sys.modules or os.environ.get("MUJOCO_GL") or not sys.platform.startswith("linux"):
        return
    os.environ["MUJOCO_GL"] = "egl"


class ContextRenderer:
    """MuJoCo's offscreen rendering on a GL context made here from ``mujoco.egl`` or
    ``mujoco.osmesa``: for a process whose MuJoCo was imported with a backend that cannot open
    a headless context. The same calls as ``mujoco.Renderer`` (``scene``, ``update_scene``,
    ``render``, ``close``)."""

    def __init__(self, model, height: int, width: int, context_class):
        import mujoco

        self._mujoco, self.model, self.height, self.width = mujoco, model, height, width
        self._context = context_class(width, height)
        self._context.make_current()
        self.scene = mujoco.MjvScene(model, maxgeom=10000)
        self._option, self._perturb = mujoco.MjvOption(), mujoco.MjvPerturb()
        self._camera = mujoco.MjvCamera()
        self._mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._mjr)
        self._rect = mujoco.MjrRect(0, 0, width, height)

    def update_scene(self, data, camera: int | str = -1) -> None:
        mujoco, camera_id = self._mujoco, camera
        if isinstance(camera, str):
            camera_id = self.model.camera(camera).id
        if camera_id == -1:
            self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE.value
            mujoco.mjv_defaultFreeCamera(self.model, self._camera)
        else:
            self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED.value
            self._camera.fixedcamid = int(camera_id)
        mujoco.mjv_updateScene(
            self.model, data, self._option, self._perturb, self._camera,
            mujoco.mjtCatBit.mjCAT_ALL.value, self.scene,
        )  # fmt: skip

    def render(self):
        import numpy as np

        self._context.make_current()
        self._mujoco.mjr_render(self._rect, self.scene, self._mjr)
        pixels = np.empty((self.height, self.width, 3), dtype=np.uint8)
        self._mujoco.mjr_readPixels(pixels, None, self._rect, self._mjr)
        return np.flipud(pixels)

    def close(self) -> None:
        if self._mjr is not None:
            self._mjr.free()
            self._context.free()
            self._mjr = None


def _closed_at_exit(renderer):
    """Close the renderer before the interpreter tears its modules down (an OSMesa context freed
    during that teardown raises), unless its owner has closed it already."""
    ref = weakref.ref(renderer)
    atexit.register(lambda: (r := ref()) is not None and r.close())
    return renderer


def _imported_backend() -> str:
    """The GL backend MuJoCo chose when it was imported: egl, osmesa, glfw or none."""
    from mujoco.rendering.classic import gl_context

    context = getattr(gl_context, "GLContext", None)
    return (getattr(context, "__module__", "") or "none").removeprefix("mujoco.").split(".")[0]


def _has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) or sys.platform != "linux"


def _context_class(backend: str):
    if backend == "egl":
        from mujoco.egl import GLContext
    else:
        from mujoco.osmesa import GLContext
    return GLContext


def open_renderer(model, height: int, width: int):
    """An offscreen renderer of ``model``, whatever backend MuJoCo was imported with: MuJoCo's
    own ``Renderer`` where its backend opens a context, else one on a context made here (EGL,
    then OSMesa). A :class:`RenderError` says what to set where neither opens."""
    import mujoco

    model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, height)
    reasons = []
    chosen = _imported_backend()
    if chosen in BACKENDS or _has_display():
        try:
            return _closed_at_exit(mujoco.Renderer(model, height, width))
        except Exception as exc:  # the GL libraries raise their own types
            reasons.append(f"MuJoCo's renderer ({chosen}): {type(exc).__name__}: {exc}")
    else:  # a failed context poisons MuJoCo's GL loader for the process: do not try it
        reasons.append(f"MuJoCo was imported with the {chosen} backend, which needs a display")
    for backend in BACKENDS:
        try:
            return _closed_at_exit(ContextRenderer(model, height, width, _context_class(backend)))
        except Exception as exc:
            reasons.append(f"{backend}: {type(exc).__name__}: {exc}")
    raise RenderError(
        "no offscreen GL context: " + "; ".join(reasons) + ". Set MUJOCO_GL=egl (or osmesa) before "
        "MuJoCo is imported, and install Mesa's libegl1 (or libosmesa6)"
    )
