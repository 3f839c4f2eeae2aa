"""Load MJCF files as MjSpec and compile them, with MuJoCo's errors as ModelError."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import mujoco

from cablesim.errors import ModelError


def shipped_model(name: str) -> Path:
    """A model file of the top-level ``models/`` folder: installed as the package
    ``cablesim.models`` (a wheel, an editable install), or beside the package in a source
    checkout imported ahead of an installed copy (``python -m pytest`` from the checkout)."""
    try:
        folder = Path(str(resources.files("cablesim.models")))
    except ModuleNotFoundError:
        folder = Path(__file__).resolve().parents[1] / "models"
    return folder / name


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
