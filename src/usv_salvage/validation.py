"""Validation helpers for typed parameter sets (the lowest layer: imports nothing of the package
but its errors).

A parameter dataclass mixes in `Validated`; each field carries a `check(where, name, value)` in
its metadata, run in `__post_init__`, so a bad value fails at construction with the field's name
and the offending value, never later as a NaN.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import field, fields
from numbers import Real
from typing import Any, ClassVar

from usv_salvage.errors import ParameterError


def _check_finite(where: str, name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ParameterError(name, value, "a real number", where)
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(name, value, "a finite number", where)
    return value


def check_positive(where: str, name: str, value: Any) -> float:
    value = _check_finite(where, name, value)
    if value <= 0.0:
        raise ParameterError(name, value, "a number > 0", where)
    return value


def check_nonnegative(where: str, name: str, value: Any) -> float:
    value = _check_finite(where, name, value)
    if value < 0.0:
        raise ParameterError(name, value, "a number >= 0", where)
    return value


def check_finite(where: str, name: str, value: Any) -> float:
    return _check_finite(where, name, value)


def check_range(where: str, name: str, value: Any, lo: float, hi: float) -> float:
    value = _check_finite(where, name, value)
    if not lo <= value <= hi:
        raise ParameterError(name, value, f"a number in [{lo}, {hi}]", where)
    return value


def ranged(lo: float, hi: float, **kw: Any) -> Any:
    """A dataclass field checked to lie in [lo, hi]."""
    return field(metadata={"check": lambda w, n, v: check_range(w, n, v, lo, hi)}, **kw)


def positive(**kw: Any) -> Any:
    return field(metadata={"check": check_positive}, **kw)


def nonnegative(**kw: Any) -> Any:
    return field(metadata={"check": check_nonnegative}, **kw)


def finite(**kw: Any) -> Any:
    return field(metadata={"check": check_finite}, **kw)


def check_flag(where: str, name: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ParameterError(name, value, "true or false", where)
    return value


def flag(default: bool) -> Any:
    """A dataclass field that must be a bool (a TOML true/false; 1 or "yes" is refused)."""
    return field(default=default, metadata={"check": check_flag})


class Validated:
    """Mixin: dataclass fields carry a `check` in their metadata, run in __post_init__."""

    _where: ClassVar[str] = ""

    def __post_init__(self) -> None:
        for f in fields(self):  # type: ignore[arg-type]
            check = f.metadata.get("check")
            if check is not None:
                object.__setattr__(self, f.name, check(self._where, f.name, getattr(self, f.name)))

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))  # type: ignore[arg-type]

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], where: str = ""):
        """Build from a plain mapping; unknown and missing keys are errors, not silent defaults."""
        names = {f.name for f in fields(cls)}  # type: ignore[arg-type]
        unknown = sorted(set(data) - names)
        if unknown:
            raise ParameterError(unknown[0], data[unknown[0]], f"one of {sorted(names)}", where or cls._where)
        required = {
            f.name
            for f in fields(cls)  # type: ignore[arg-type]
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        }
        missing = sorted(required - set(data))
        if missing:
            raise ParameterError(missing[0], None, "a value (the field is required)", where or cls._where)
        return cls(**dict(data))

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)  # type: ignore[call-overload]

    def replace(self, **changes: Any):
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]
