"""Reading scenario files field by field, so that every error names the file and the field."""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping
from typing import Any

from usv_salvage.errors import ScenarioError


class Section:
    """A read-only view of one TOML table that tracks which keys were used.

    `finish()` rejects unknown keys, so a typo in a user's file is an error rather than a
    silently ignored setting.
    """

    def __init__(self, data: Mapping[str, Any], source: str, path: str = "") -> None:
        if not isinstance(data, Mapping):
            raise ScenarioError(source, path or "<root>", f"expected a table, got {data!r}")
        self.data = dict(data)
        self.source = source
        self.path = path
        self._used: set[str] = set()

    def _name(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def error(self, key: str, problem: str) -> ScenarioError:
        return ScenarioError(self.source, self._name(key), problem)

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any = ...) -> Any:
        self._used.add(key)
        if key not in self.data:
            if default is ...:
                raise self.error(key, "missing (this field is required)")
            return default
        return self.data[key]

    def number(self, key: str, default: Any = ..., *, min_value: float | None = None,
               max_value: float | None = None, positive: bool = False,
               max_abs: float | None = None, why: str = "") -> float:
        """A finite number; `min_value` / `max_value` / `positive` / `max_abs` (|value| <=) bound
        it, `why` says where a bound comes from (e.g. "2 x the vessel's top speed")."""
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(key, f"expected a number, got {value!r}")
        try:
            value = float(value)
        except OverflowError:
            raise self.error(key, f"expected a finite number, got {value!r}") from None
        if not math.isfinite(value):
            raise self.error(key, f"expected a finite number, got {value!r}")
        because = f" ({why})" if why else ""
        if positive and value <= 0.0:
            raise self.error(key, f"expected a number > 0, got {value!r}")
        if min_value is not None and value < min_value:
            raise self.error(key, f"expected a number >= {min_value:g}{because}, got {value!r}")
        if max_value is not None and value > max_value:
            raise self.error(key, f"expected a number <= {max_value:g}{because}, got {value!r}")
        if max_abs is not None and abs(value) > max_abs:
            raise self.error(key, f"expected |{key}| <= {max_abs:g}{because}, got {value!r}")
        return value

    def integer(self, key: str, default: Any = ..., *, min_value: int | None = None,
                max_value: int | None = None) -> int:
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"expected a whole number, got {value!r}")
        if min_value is not None and value < min_value:
            raise self.error(key, f"expected a whole number >= {min_value}, got {value!r}")
        if max_value is not None and value > max_value:
            raise self.error(key, f"expected a whole number <= {max_value}, got {value!r}")
        return int(value)

    def string(self, key: str, default: Any = ..., *, choices: tuple[str, ...] | None = None
               ) -> str:
        value = self.raw(key, default)
        if not isinstance(value, str):
            raise self.error(key, f"expected a string, got {value!r}")
        if choices is not None and value not in choices:
            raise self.error(key, f"expected one of {list(choices)}, got {value!r}")
        return value

    def boolean(self, key: str, default: Any = ...) -> bool:
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise self.error(key, f"expected true or false, got {value!r}")
        return value

    def vector(self, key: str, length: int, default: Any = ...) -> tuple[float, ...]:
        value = self.raw(key, default)
        if (not isinstance(value, list | tuple) or len(value) != length
                or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)):
            raise self.error(key, f"expected a list of {length} numbers, got {value!r}")
        if not all(math.isfinite(float(v)) for v in value):
            raise self.error(key, f"expected finite numbers, got {value!r}")
        return tuple(float(v) for v in value)

    def section(self, key: str, default: Any = ...) -> Section:
        value = self.raw(key, default)
        if value is None:
            value = {}
        return Section(value, self.source, self._name(key))

    def finish(self, known: tuple[str, ...] | list[str] | None = None) -> None:
        """Reject keys that were not read. `known`: every key this table accepts (listed in the
        error; default: the keys read so far, which is all of them for a reader that asks for
        each known key)."""
        unknown = sorted(set(self.data) - self._used)
        if unknown:
            listed = sorted(known) if known is not None else sorted(self._used)
            close = difflib.get_close_matches(str(unknown[0]), listed, n=1)
            hint = f"did you mean {close[0]!r}? " if close else ""
            raise self.error(unknown[0], f"unknown field (check the spelling; {hint}"
                             f"known here: {listed})")
