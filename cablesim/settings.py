"""Typed ``--set section.key=value`` overrides applied to settings dataclasses."""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Any, Literal, get_args, get_origin, get_type_hints

from cablesim.errors import SettingsError


def field_names(obj: Any) -> list[str]:
    return [f.name for f in dataclasses.fields(obj)]


def parse_value(text: str, hint: Any, key: str) -> Any:
    """Parse ``text`` into the type named by ``hint`` (float, int, bool, str, Literal, tuple)."""
    origin = get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        options = [a for a in get_args(hint) if a is not type(None)]
        if text.lower() in ("none", "null", ""):
            return None
        return parse_value(text, options[0], key)
    if origin is Literal:
        choices = get_args(hint)
        if text not in choices:
            raise SettingsError(f"{key}={text!r} is not valid; choose one of: {', '.join(choices)}")
        return text
    if origin is tuple:
        parts = [p for p in text.replace(";", ",").split(",") if p.strip()]
        inner = get_args(hint)[0]
        return tuple(parse_value(p.strip(), inner, key) for p in parts)
    try:
        if hint is bool:
            low = text.lower()
            if low in ("1", "true", "yes", "on"):
                return True
            if low in ("0", "false", "no", "off"):
                return False
            raise ValueError(text)
        if hint is int:
            return int(text)
        if hint is float:
            return float(text)
        if hint is str:
            return text
    except ValueError:
        raise SettingsError(f"{key}={text!r} is not a valid {hint.__name__}") from None
    raise SettingsError(f"{key}: unsupported setting type {hint}")


def apply_overrides(obj: Any, assignments: dict[str, str], section: str) -> Any:
    """Return a copy of dataclass ``obj`` with ``assignments`` (field -> text) applied.

    The dataclass's own ``__post_init__`` validates the ranges of the new values.
    """
    if not assignments:
        return obj
    hints = get_type_hints(type(obj))
    names = field_names(obj)
    parsed = {}
    for key, text in assignments.items():
        if key not in names:
            if not names:
                raise SettingsError(f"'{section}.{key}': this {section} has no settings")
            raise SettingsError(
                f"unknown setting '{section}.{key}'; valid keys: "
                + ", ".join(f"{section}.{n}" for n in names)
            )
        parsed[key] = parse_value(text, hints[key], f"{section}.{key}")
    try:
        return dataclasses.replace(obj, **parsed)
    except (ValueError, TypeError) as exc:
        raise SettingsError(f"{section}: {exc}") from None


def split_assignments(items: list[str]) -> dict[str, dict[str, str]]:
    """``["controller.N=10", "plant.mass=12"]`` -> ``{"controller": {"N": "10"}, ...}``."""
    out: dict[str, dict[str, str]] = {}
    for item in items:
        if "=" not in item:
            raise SettingsError(f"--set expects SECTION.KEY=VALUE, got {item!r}")
        key, value = item.split("=", 1)
        if "." not in key:
            raise SettingsError(f"--set key {key!r} needs a section: controller.KEY, plant.KEY or task.KEY")
        section, name = key.split(".", 1)
        out.setdefault(section.strip(), {})[name.strip()] = value.strip()
    return out


def require(condition: bool, message: str) -> None:
    """Raise ValueError (turned into SettingsError by apply_overrides) unless ``condition``."""
    if not condition:
        raise ValueError(message)
