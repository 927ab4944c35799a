"""Types for command-line options: a bad value is an argparse error naming the option (exit 2,
one line, no traceback), e.g. `usv-salvage: error: argument --seed: expected a whole number >= 0,
got '-5'`."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable


def whole(min_value: int = 0) -> Callable[[str], int]:
    """A whole number >= min_value."""
    def parse(text: str) -> int:
        expected = f"expected a whole number >= {min_value}, got {text!r}"
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(expected) from None
        if value < min_value:
            raise argparse.ArgumentTypeError(expected)
        return value

    parse.__name__ = f"whole number >= {min_value}"
    return parse


def positive_float(text: str) -> float:
    """A finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


def law_name(text: str) -> str:
    """One of the guidance laws (checked here so that the option, not a file, is blamed)."""
    from usv_salvage.guidance import LAW_NAMES

    if text not in LAW_NAMES:
        raise argparse.ArgumentTypeError(f"expected one of {', '.join(LAW_NAMES)}, got {text!r}")
    return text
