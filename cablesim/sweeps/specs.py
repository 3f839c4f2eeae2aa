"""``--vary KEY=SPEC`` values: a list (``8,10,12``), a linear or log range (``8:12:5``,
``log:1e-4:1e-2:5``), or a random draw (``uniform:8:12``, ``loguniform:1e-4:1e-2``) of
``--samples K`` values. Several ``--vary`` make a full grid; random keys are drawn together
(K joint samples), crossed with the grid of the others."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from cablesim.errors import SettingsError

RANDOM_KINDS = ("uniform", "loguniform")


@dataclass(frozen=True)
class Vary:
    key: str  # SECTION.KEY
    kind: str  # "list", "linear", "log", "uniform", "loguniform"
    values: tuple[str, ...] = ()  # list / ranges: the values as --set text
    low: float = math.nan
    high: float = math.nan

    @property
    def random(self) -> bool:
        return self.kind in RANDOM_KINDS


def _number(text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise SettingsError(f"--vary {what}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise SettingsError(f"--vary {what}: {text!r} is not finite")
    return value


def _count(text: str, what: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise SettingsError(f"--vary {what}: the count {text!r} is not a whole number") from None
    if n < 1:
        raise SettingsError(f"--vary {what}: the count must be at least 1, got {n}")
    return n


def fmt(value: float) -> str:
    """A value as --set text, exact enough to round-trip a float."""
    return repr(float(value)) if not float(value).is_integer() else f"{value:g}"


def parse_vary(text: str) -> Vary:
    if "=" not in text:
        raise SettingsError(f"--vary expects SECTION.KEY=SPEC, got {text!r}")
    key, spec = (part.strip() for part in text.split("=", 1))
    if "." not in key:
        raise SettingsError(
            f"--vary key {key!r} needs a section (plant.KEY, task.KEY, controller.KEY, run.KEY)"
        )
    if not spec:
        raise SettingsError(f"--vary {key}: empty SPEC")
    what = f"{key}={spec}"
    parts = spec.split(":")
    head = parts[0].lower()
    if head in ("log", "uniform", "loguniform") or (len(parts) == 3 and head not in RANDOM_KINDS):
        if head == "log":
            if len(parts) != 4:
                raise SettingsError(f"--vary {what}: a log range is log:LOW:HIGH:COUNT")
            low, high, n = _number(parts[1], what), _number(parts[2], what), _count(parts[3], what)
            if low <= 0 or high <= 0:
                raise SettingsError(f"--vary {what}: a log range needs positive ends")
            values = np.geomspace(low, high, n)
            return Vary(key, "log", tuple(fmt(v) for v in values))
        if head in RANDOM_KINDS:
            if len(parts) != 3:
                raise SettingsError(f"--vary {what}: a random draw is {head}:LOW:HIGH")
            low, high = _number(parts[1], what), _number(parts[2], what)
            if not low < high:
                raise SettingsError(f"--vary {what}: LOW must be below HIGH")
            if head == "loguniform" and low <= 0:
                raise SettingsError(f"--vary {what}: loguniform needs a positive LOW")
            return Vary(key, head, low=low, high=high)
        low, high, n = _number(parts[0], what), _number(parts[1], what), _count(parts[2], what)
        return Vary(key, "linear", tuple(fmt(v) for v in np.linspace(low, high, n)))
    if len(parts) > 1:
        raise SettingsError(
            f"--vary {what}: not a list (a,b,c), a range (LOW:HIGH:COUNT, log:LOW:HIGH:COUNT) "
            "or a draw (uniform:LOW:HIGH, loguniform:LOW:HIGH)"
        )
    listed = tuple(v.strip() for v in spec.split(",") if v.strip())
    if not listed:
        raise SettingsError(f"--vary {what}: no values")
    return Vary(key, "list", listed)


def expand(varies: list[Vary], samples: int | None, seed: int = 0) -> list[dict[str, str]]:
    """Every case of the sweep: key -> value text."""
    keys = [v.key for v in varies]
    duplicates = {k for k in keys if keys.count(k) > 1}
    if duplicates:
        raise SettingsError(f"--vary {sorted(duplicates)[0]} is given twice")
    random = [v for v in varies if v.random]
    fixed = [v for v in varies if not v.random]
    if random and samples is None:
        raise SettingsError(f"--vary {random[0].key}={random[0].kind}:... needs --samples K")
    if samples is not None and not random:
        raise SettingsError(
            "--samples only applies to a random --vary (uniform:LOW:HIGH, loguniform:LOW:HIGH)"
        )
    if samples is not None and samples < 1:
        raise SettingsError(f"--samples must be at least 1, got {samples}")
    draws: list[dict[str, str]] = [{}]
    if random:
        rng = np.random.default_rng(seed)
        draws = []
        for _ in range(samples or 0):  # a random --vary has its --samples (checked above)
            case = {}
            for v in random:
                u = rng.random()
                value = (
                    v.low + u * (v.high - v.low)
                    if v.kind == "uniform"
                    else math.exp(math.log(v.low) + u * (math.log(v.high) - math.log(v.low)))
                )
                case[v.key] = fmt(value)
            draws.append(case)
    grid = [
        dict(zip([v.key for v in fixed], combo, strict=True))
        for combo in itertools.product(*(v.values for v in fixed))
    ]
    return [{**g, **d} for g in grid for d in draws]
