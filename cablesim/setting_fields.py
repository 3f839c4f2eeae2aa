"""Typed ``--set section.key=value`` overrides applied to settings dataclasses.

Each setting is declared with :func:`setting`: its default, meaning, unit and allowed range
live beside it, ``cablesim settings`` lists them, and :func:`check_ranges` enforces them (every
number finite, inside its range) whenever a value is set. A field that is itself a settings
dataclass (:func:`nested`) is a group: its keys read ``section.group.key``.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from typing import Any, Literal, get_args, get_origin, get_type_hints

from cablesim.errors import SettingsError


def setting(
    default: Any,
    help: str,
    unit: str = "",
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
) -> Any:
    """A settings-dataclass field with its meaning, unit and range (``[lo, hi]``; ``lo_open`` /
    ``hi_open`` exclude an end). Every number, and every element of a tuple, is checked."""
    meta = {"help": help, "unit": unit, "lo": lo, "hi": hi, "lo_open": lo_open, "hi_open": hi_open}
    return dataclasses.field(default=default, metadata=meta)


def nested(cls: type, help: str) -> Any:
    """A field holding the settings dataclass ``cls`` (its defaults), set key by key as
    ``section.NAME.key``."""
    return dataclasses.field(default_factory=cls, metadata={"help": help, "group": True})


def _is_group(f: dataclasses.Field) -> bool:
    return bool(f.metadata.get("group"))


def range_text(meta: Mapping[str, Any]) -> str:
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is None and hi is None:
        return ""
    left = "(" if meta.get("lo_open") or lo is None else "["
    right = ")" if meta.get("hi_open") or hi is None else "]"
    return f"{left}{'-inf' if lo is None else f'{lo:g}'}, {'inf' if hi is None else f'{hi:g}'}{right}"


def allowed_text(hint: Any, meta: Mapping[str, Any]) -> str:
    """The values a setting of type ``hint`` accepts, for ``cablesim settings``."""
    origin = get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        options = [a for a in get_args(hint) if a is not type(None)]
        return f"{allowed_text(options[0], meta)} or none"
    if origin is Literal:
        return "|".join(get_args(hint))
    if origin is tuple:
        if get_args(hint)[0] is str:
            return "list of texts"
        return f"list, each {range_text(meta) or 'finite'}"
    if hint is bool:
        return "true|false"
    if hint is str:
        return "text"
    text = range_text(meta) if meta.get("lo") is not None or meta.get("hi") is not None else "finite"
    return f"integer {text}" if hint is int else text


def describe(obj: Any, section: str) -> list[dict[str, str]]:
    """One row per field: key, current value, unit, allowed values, meaning."""
    hints = get_type_hints(type(obj))
    rows = []
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if _is_group(f):
            rows += describe(value, f"{section}.{f.name}")
            continue
        if value is None:
            text = "none"
        elif isinstance(value, tuple):
            text = ",".join(v if isinstance(v, str) else f"{v:.6g}" for v in value)
        elif isinstance(value, float):
            text = f"{value:.6g}"
        else:
            text = str(value)
        rows.append(
            {
                "key": f"{section}.{f.name}",
                "value": text,
                "unit": f.metadata.get("unit", ""),
                "allowed": allowed_text(hints[f.name], f.metadata),
                "meaning": f.metadata.get("help", ""),
            }
        )
    return rows


def _numbers(value: Any) -> list[float]:
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return []
    if isinstance(value, tuple):
        return [v for item in value for v in _numbers(item)]
    return [float(value)] if isinstance(value, int | float) else []


def check_ranges(obj: Any, section: str) -> None:
    """Every numeric field of ``obj`` is finite and inside its declared range."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if _is_group(f):
            check_ranges(value, f"{section}.{f.name}")
            continue
        for number in _numbers(value):
            if not math.isfinite(number):
                raise SettingsError(f"{section}.{f.name}={number} is not finite")
            lo, hi = f.metadata.get("lo"), f.metadata.get("hi")
            below = lo is not None and (number <= lo if f.metadata.get("lo_open") else number < lo)
            above = hi is not None and (number >= hi if f.metadata.get("hi_open") else number > hi)
            if below or above:
                unit = f" {f.metadata['unit']}" if f.metadata.get("unit") else ""
                raise SettingsError(
                    f"{section}.{f.name}={number:g} is out of range {range_text(f.metadata)}{unit}"
                )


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
            value = float(text)
            if not math.isfinite(value):
                raise SettingsError(f"{key}={text!r} is not a finite number")
            return value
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
        check_ranges(obj, section)
        return obj
    hints = get_type_hints(type(obj))
    names = field_names(obj)
    groups = {f.name for f in dataclasses.fields(obj) if _is_group(f)}
    parsed: dict[str, Any] = {}
    inner: dict[str, dict[str, str]] = {}
    for key, text in assignments.items():
        group, dot, rest = key.partition(".")
        if dot and group in groups:
            inner.setdefault(group, {})[rest] = text
            continue
        if key in groups:
            raise SettingsError(f"'{section}.{key}' is a group of settings: set {section}.{key}.KEY")
        if key not in names:
            if not names:
                raise SettingsError(f"'{section}.{key}': this {section} has no settings")
            raise SettingsError(
                f"unknown setting '{section}.{key}'; valid keys: "
                + ", ".join(f"{section}.{n}" for n in names)
            )
        parsed[key] = parse_value(text, hints[key], f"{section}.{key}")
    for group, values in inner.items():
        parsed[group] = apply_overrides(getattr(obj, group), values, f"{section}.{group}")
    try:
        out = dataclasses.replace(obj, **parsed)
    except (ValueError, TypeError) as exc:
        raise SettingsError(f"{section}: {exc}") from None
    check_ranges(out, section)
    return out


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


def keyword_or_seconds(value: str, keywords: tuple[str, ...], name: str) -> str | float:
    """A text setting that is one of ``keywords`` or a time in seconds >= 0: the keyword (lower
    case), or the seconds; anything else is refused with one line naming ``name``."""
    text = value.strip().lower()
    if text in keywords:
        return text
    try:
        seconds = float(text)
    except ValueError:
        seconds = math.nan
    require(
        math.isfinite(seconds) and seconds >= 0.0,
        f"{name}={value!r} is not {', '.join(keywords)} or a latency >= 0 s",
    )
    return seconds
