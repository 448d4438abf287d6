"""One validation point for every setting: each dataclass field declares what it may hold.

A field made with `setting(default, kind, low=…, high=…, unit=…)` carries a `Range` in its
metadata; `check(value, rng, name)` enforces it and `check_fields(cls, values, name_of)` checks a
mapping of field values against a dataclass's declared ranges. The YAML reader (`config`), the
command line (`cli`) and the Python API (`runs.tasks.AnalyzeSettings`) all call these, so a value is
accepted or refused — with the same message, naming the key or option, the value and the unit —
wherever it comes from. Rules that span several fields (a time step shorter than the duration, a
tolerance small against the object) stay hand-written where both are known.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from ..errors import SoftfixError


class SettingError(SoftfixError):
    """A setting outside what it may hold (the message names the setting and the value)."""


@dataclass(frozen=True)
class Range:
    """What a setting may hold: `kind` 'number' (finite float), 'integer' or 'flag' (a bool),
    between `low` and `high` (inclusive; `low_open`: strictly above `low`), in `unit`."""

    kind: str = "number"
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    unit: str = ""

    def describe(self) -> str:
        """The range in words, e.g. '> 0 and <= 86400 s'."""
        unit = f" {self.unit}" if self.unit else ""
        parts = []
        if self.low is not None:
            parts.append(f"{'>' if self.low_open else '>='} {_number(self.low)}")
        if self.high is not None:
            parts.append(f"<= {_number(self.high)}")
        return " and ".join(parts) + unit if parts else self.kind


def _number(x: float) -> str:
    """A bound as written by a person: integers in full (1000000, not 1e+06), others with %g."""
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e15 else f"{x:g}"


def _shown(value: Any) -> str:
    """A value as a message shows it: large floats as %g (1e+09), long texts cut at 60 characters."""
    if isinstance(value, float) and math.isfinite(value) and abs(value) >= 1e6:
        return f"{value:g}"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def setting(default: Any, kind: str = "number", low: float | None = None, high: float | None = None,
            low_open: bool = False, unit: str = "") -> Any:  # fmt: skip
    """A dataclass field with a default and a declared `Range`."""
    return field(default=default, metadata={"range": Range(kind, low, high, low_open, unit)})


def check(value: Any, rng: Range, name: str) -> Any:
    """The value as its kind (float, int or bool) if it is in range; SettingError otherwise."""
    shown = _shown(value)
    if rng.kind == "flag":
        if not isinstance(value, bool):
            raise SettingError(f"{name} = {shown}: expected true or false")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        wanted = "an integer" if rng.kind == "integer" else "a number"
        raise SettingError(f"{name} = {shown}: expected {wanted}")
    if rng.kind == "integer":
        if isinstance(value, float) and not (math.isfinite(value) and value == int(value)):
            raise SettingError(f"{name} = {shown}: expected an integer")
        value = int(value)
    elif not math.isfinite(value):
        raise SettingError(f"{name} = {shown}: expected a finite number ({rng.describe()})")
    low_bad = rng.low is not None and (value <= rng.low if rng.low_open else value < rng.low)
    if low_bad or (rng.high is not None and value > rng.high):
        raise SettingError(f"{name} = {shown}: must be {rng.describe()}")
    return float(value) if rng.kind == "number" else value


def ranges(cls: type) -> dict[str, Range]:
    """The declared ranges of a dataclass's fields, by field name."""
    return {f.name: f.metadata["range"] for f in fields(cls) if "range" in f.metadata}


def check_fields(cls: type, values: Mapping[str, Any], name_of: Callable[[str], str]) -> dict[str, Any]:
    """Every value of `values` whose field `cls` declares a range, checked (others unchanged);
    `name_of(field)` names the setting in messages (a YAML key, a command-line option)."""
    declared = ranges(cls)
    return {k: check(v, declared[k], name_of(k)) if k in declared else v for k, v in values.items()}
