"""Locate the shipped MJCF files, load them as MjSpec and compile them."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import mujoco

from cablesim.errors import ModelError

MODEL_NAMES = ("cable_robot", "brachiation")


def model_path(name: str) -> Path:
    """Path of a shipped model file, by name (``cable_robot`` or ``brachiation``)."""
    if name not in MODEL_NAMES:
        raise ModelError(f"unknown model '{name}'; choose one of: {', '.join(MODEL_NAMES)}")
    return Path(str(resources.files("cablesim.models").joinpath(f"{name}.xml")))


def load_spec(name_or_path: str | Path) -> mujoco.MjSpec:
    """Parse a shipped model (by name) or an MJCF file (by path) into an editable MjSpec."""
    path = Path(name_or_path) if str(name_or_path).endswith(".xml") else model_path(str(name_or_path))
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
