"""Errors that say which field, which value, and what was expected.

Hierarchy (every class is a `UsvSalvageError`; all of them pickle and deep-copy, so an error can
cross a process boundary or sit inside an object that is copied, e.g. a controller's
`last_rejection`):

    UsvSalvageError
      ParameterError       a parameter failed validation at construction (field, value, expected)
      ScenarioError        a file (scenario, gains, ranges) or a field in it is invalid
      OptionError          a command-line option is invalid (the CLI exits with code 2)
      PathError            a path cannot be built from the given geometry
      MeasurementError     the real-boat controller rejected an input of `update` (the one type a
        StateError         boat's loop catches); StateError: a `VesselState` value that is not a
                           finite real number (also a ParameterError, so scenario code and
                           `VesselState.from_array` on the boat both see the type they expect)
      DivergenceError      a simulation left the finite numbers (also a FloatingPointError)

The offending value is kept as `value` when it is plain data (numbers, strings, None, tuples and
lists of those); anything else is kept as its repr, so an error never holds a reference to a
caller's object and always pickles.
"""

from __future__ import annotations

import numbers
from typing import Any

# Read at most this much of a text input file: a scenario, gains or ranges file is a few kB; a
# larger file is the wrong file (and /dev/zero must not hang the CLI).
MAX_TEXT_FILE_BYTES = 4 * 1024 * 1024


def _plain(value: Any) -> Any:
    """`value` if it is plain data (pickles, no reference to a caller's object), else its repr."""
    if value is None or isinstance(value, bool | str | bytes | numbers.Number):
        return value
    if isinstance(value, tuple | list) and len(value) <= 16 and all(
            v is None or isinstance(v, bool | str | numbers.Number) for v in value):
        return type(value)(value)
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001 - a broken __repr__ must not hide the real error
        text = f"<{type(value).__name__} object>"
    return text if len(text) <= 200 else text[:200] + "..."


def _rebuild(cls: type, args: tuple, state: dict[str, Any]) -> UsvSalvageError:
    obj = cls.__new__(cls)
    Exception.__init__(obj, *args)
    obj.__dict__.update(state)
    return obj


class UsvSalvageError(Exception):
    """Base class of every error this package raises on purpose."""

    def __reduce__(self):
        # Subclasses take their own constructor arguments; rebuild from the message and the
        # attributes instead of calling __init__ with the message (which the default does).
        return (_rebuild, (type(self), self.args, dict(self.__dict__)))


class ParameterError(UsvSalvageError, ValueError):
    """A parameter failed validation at construction time."""

    def __init__(self, field: str, value: Any, expected: str, where: str = "") -> None:
        self.field = field
        self.value = _plain(value)
        self.expected = expected
        self.where = where
        prefix = f"{where}: " if where else ""
        Exception.__init__(self, f"{prefix}field '{field}' = {self.value!r}: expected {expected}")


class ScenarioError(UsvSalvageError, ValueError):
    """A scenario file could not be read or a field in it is invalid."""

    def __init__(self, source: str, field: str, problem: str) -> None:
        self.source = source
        self.field = field
        self.problem = problem
        Exception.__init__(self, f"{source}: field '{field}': {problem}")


class OptionError(UsvSalvageError, ValueError):
    """A command-line option has a value that cannot be used."""

    def __init__(self, option: str, value: Any, expected: str) -> None:
        self.option = option
        self.value = _plain(value)
        self.expected = expected
        Exception.__init__(self, f"option {option} {self.value!r}: expected {expected}")


class PathError(UsvSalvageError, ValueError):
    """A path could not be built from the given geometry."""


class MeasurementError(UsvSalvageError, ValueError):
    """An input of the real-boat controller was rejected (NaN, out of its plausible range, not a
    number, a bad time step): the one exception `SalvageController.update` raises for bad data.
    The call that raised changed nothing the next call depends on; command STOP and go on."""

    def __init__(self, field: str, value: Any, expected: str) -> None:
        self.field = field
        self.value = _plain(value)
        self.expected = expected
        Exception.__init__(self, f"measurement '{field}' = {self.value!r} rejected: expected {expected}")


class StateError(MeasurementError, ParameterError):
    """A `VesselState` field is not a finite real number: a rejected measurement on the boat
    (`except MeasurementError`), a bad parameter in a scenario (`except ParameterError`)."""

    def __init__(self, field: str, value: Any, expected: str, where: str = "state") -> None:
        self.field = field
        self.value = _plain(value)
        self.expected = expected
        self.where = where
        Exception.__init__(self, f"{where}: field '{field}' = {self.value!r}: expected {expected}")


class DivergenceError(UsvSalvageError, FloatingPointError):
    """A simulation left the finite numbers (the model integrated with these inputs diverged)."""


def read_text_file(path: Any, source: str | None = None) -> str:
    """The text of a small UTF-8 file; a missing, unreadable, binary, non-UTF-8 or oversized file
    is a ScenarioError naming the file (`source`, default the path) and the problem."""
    from pathlib import Path

    path = Path(path)
    source = str(path) if source is None else source
    try:
        if not path.exists():
            raise ScenarioError(source, "<file>", "file not found")
        if not path.is_file():
            raise ScenarioError(source, "<file>", "not a regular file (a directory, a device or a "
                                "pipe)")
        with path.open("rb") as fh:
            data = fh.read(MAX_TEXT_FILE_BYTES + 1)
    except OSError as exc:
        raise ScenarioError(source, "<file>", f"cannot read: {exc.strerror or exc}") from None
    if len(data) > MAX_TEXT_FILE_BYTES:
        raise ScenarioError(source, "<file>", f"larger than {MAX_TEXT_FILE_BYTES // (1024 * 1024)} MB: "
                            "not a scenario, gains or ranges file")
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise ScenarioError(source, "<file>", "UTF-16 text: save the file as UTF-8")
    if b"\x00" in data:
        raise ScenarioError(source, "<file>", "a binary file (it contains NUL bytes): expected "
                            "UTF-8 text")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ScenarioError(source, "<file>", f"not UTF-8 text (byte 0x{data[exc.start]:02x} at "
                            f"offset {exc.start}; save the file as UTF-8)") from None


def read_toml_file(path: Any, source: str | None = None) -> dict[str, Any]:
    """Parse a TOML file; a missing, unreadable, binary, non-UTF-8 or malformed file is a
    ScenarioError naming the file (`source`, default the path) and the problem."""
    import tomllib

    text = read_text_file(path, source)
    source = str(path) if source is None else source
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(source, "<file>", f"not valid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(source, "<file>", "not valid TOML: nested too deeply") from None
