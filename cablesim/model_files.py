"""Load MJCF files as MjSpec and compile them, with MuJoCo's errors as ModelError."""

from __future__ import annotations

from pathlib import Path

import mujoco

from cablesim.errors import ModelError


def load_spec(path: str | Path) -> mujoco.MjSpec:
    """Parse an MJCF file into an editable MjSpec."""
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"model file not found: {path}")
    try:
        return mujoco.MjSpec.from_file(str(path))
    except ValueError as exc:
        raise ModelError(f"malformed MJCF {path.name}: {_one_line(exc)}") from exc


def compile_spec(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """Compile an MjSpec, turning MuJoCo's compiler errors into ModelError."""
    try:
        return spec.compile()
    except ValueError as exc:
        raise ModelError(f"model does not compile: {_one_line(exc)}") from exc


def _one_line(exc: Exception) -> str:
    return " ".join(str(exc).split())
