"""Errors that say which field, which value, and what was expected."""

from __future__ import annotations

from typing import Any


class UsvSalvageError(Exception):
    """Base class of every error this package raises on purpose."""


class ParameterError(UsvSalvageError, ValueError):
    """A parameter failed validation at construction time."""

    def __init__(self, field: str, value: Any, expected: str, where: str = "") -> None:
        self.field = field
        self.value = value
        self.expected = expected
        self.where = where
        prefix = f"{where}: " if where else ""
        super().__init__(f"{prefix}field '{field}' = {value!r}: expected {expected}")


class ScenarioError(UsvSalvageError, ValueError):
    """A scenario file could not be read or a field in it is invalid."""

    def __init__(self, source: str, field: str, problem: str) -> None:
        self.source = source
        self.field = field
        self.problem = problem
        super().__init__(f"{source}: field '{field}': {problem}")


class PathError(UsvSalvageError, ValueError):
    """A path could not be built from the given geometry."""


class MeasurementError(UsvSalvageError, ValueError):
    """A sensor measurement was rejected (NaN, out of range)."""

    def __init__(self, field: str, value: Any, expected: str) -> None:
        self.field = field
        self.value = value
        self.expected = expected
        super().__init__(f"measurement '{field}' = {value!r} rejected: expected {expected}")


def read_toml_file(path: Any, source: str | None = None) -> dict[str, Any]:
    """Parse a TOML file; a missing, unreadable or malformed file is a ScenarioError naming the
    file (`source`, default the path) and the problem."""
    import tomllib
    from pathlib import Path

    path = Path(path)
    source = str(path) if source is None else source
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ScenarioError(source, "<file>", "file not found") from None
    except OSError as exc:
        raise ScenarioError(source, "<file>", f"cannot read: {exc}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(source, "<file>", f"not valid TOML: {exc}") from None


class DataError(UsvSalvageError, ValueError):
    """A data file (e.g. a trial log) holds a bad value: which file, column and row, and what was
    expected. `row` counts data rows from 1 (the header is line 1 of the file, row 1 is line 2)."""

    def __init__(self, source: str, column: str, row: int | None, problem: str) -> None:
        self.source = source
        self.column = column
        self.row = row
        self.problem = problem
        where = f", row {row} (line {row + 1})" if row is not None else ""
        col = f", column '{column}'" if column else ""
        super().__init__(f"{source}{col}{where}: {problem}")


class IdentificationError(UsvSalvageError):
    """A log cannot identify the model: `unidentified` maps each parameter that cannot be
    determined to the manoeuvre of the trial plan that would determine it."""

    def __init__(self, message: str, unidentified: dict[str, str] | None = None) -> None:
        self.unidentified = dict(unidentified or {})
        super().__init__(message)
