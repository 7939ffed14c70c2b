"""Typed readers of parsed TOML values, shared by the grasp and task file readers.

Each reader checks one value and raises :class:`~pingrasp.exceptions.InputError` (or
:class:`~pingrasp.exceptions.UnknownNameError` for a key) whose field is the value's TOML
path, e.g. ``contacts[1].preload``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..exceptions import InputError, UnknownNameError
from ..safety import MAX_INTEGER, describe_big_integer

Array = NDArray[np.float64]


def describe_value(value: Any) -> str:
    """What a parsed TOML value is, in words for an error message ("a table")."""
    if isinstance(value, bool):
        return f"a boolean ({str(value).lower()})"
    if isinstance(value, str):
        return f"a string ({value!r})"
    if isinstance(value, Mapping):
        return "a table"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**20:
        return describe_big_integer(value)
    if isinstance(value, int | float):
        return f"a number ({value!r})"
    return type(value).__name__


def list_value(value: Any, field: str) -> list[Any]:
    """``value`` as a list, or :class:`InputError` at ``field``."""
    if not isinstance(value, list):
        raise InputError(field, f"expected a list, got {describe_value(value)}")
    return value


def string(value: Any, field: str) -> str:
    """``value`` as a non-empty one-line string, or :class:`InputError` at ``field``."""
    if not isinstance(value, str):
        raise InputError(field, f"expected a string, got {describe_value(value)}")
    if not value:
        raise InputError(field, "expected a non-empty string")
    if any(ord(ch) < 0x20 or ord(ch) == 0x7F for ch in value):
        raise InputError(field, f"expected a string without control characters, got {value!r}")
    return value


def choice(value: Any, field: str, valid: Sequence[str], what: str) -> str:
    """``value`` as one of the ``valid`` strings, or :class:`UnknownNameError` at ``field``."""
    text = string(value, field)
    if text not in valid:
        raise UnknownNameError(field, text, valid, what=what)
    return text


def is_number(value: Any) -> bool:
    """True for an int or a float (not a bool)."""
    return isinstance(value, int | float) and not isinstance(value, bool)


def _float(value: int | float, field: str) -> float:
    """``float(value)``; a TOML integer too large for a double (400 digits) is an InputError."""
    try:
        return float(value)
    except OverflowError:
        raise InputError(
            field,
            f"expected a number of magnitude below 1.8e308, got {describe_big_integer(int(value))}",
        ) from None


def number(
    value: Any,
    field: str,
    *,
    positive: bool = False,
    minimum: float | None = None,
    maximum: float | None = None,
) -> float:
    """A finite float; ``positive``: > 0; ``minimum``: >= minimum; ``maximum``: <= it."""
    if not is_number(value):
        raise InputError(field, f"expected a number, got {describe_value(value)}")
    x = _float(value, field)
    if not math.isfinite(x):
        raise InputError(field, f"expected a finite number, got {x}")
    if positive and x <= 0:
        raise InputError(field, f"expected a number > 0, got {x:g}")
    if minimum is not None and x < minimum:
        raise InputError(field, f"expected a number >= {minimum:g}, got {x:g}")
    if maximum is not None and x > maximum:
        raise InputError(field, f"expected a number <= {maximum:g}, got {x:g}")
    return x


def integer(value: Any, field: str, minimum: int | None = None, maximum: int = MAX_INTEGER) -> int:
    """``value`` as an integer in [``minimum``, ``maximum``], else :class:`InputError`."""
    if not isinstance(value, int) or isinstance(value, bool):
        raise InputError(field, f"expected an integer, got {describe_value(value)}")
    if minimum is not None and value < minimum:
        shown = value if abs(value) < 10**20 else describe_big_integer(value)
        raise InputError(field, f"expected an integer >= {minimum}, got {shown}")
    if value > maximum:
        shown = value if value < 10**20 else describe_big_integer(value)
        raise InputError(field, f"expected an integer <= {maximum}, got {shown}")
    return value


def vector(value: Any, field: str, size: int | Sequence[int], what: str | None = None) -> Array:
    """A finite 1D float array whose length is ``size`` (or one of them)."""
    sizes = (size,) if isinstance(size, int) else tuple(size)
    want = what or " or ".join(str(s) for s in sizes) + " numbers"
    if not isinstance(value, list):
        raise InputError(field, f"expected a list of {want}, got {describe_value(value)}")
    if len(value) not in sizes:
        raise InputError(field, f"expected {want}, got a list of {len(value)}")
    for i, v in enumerate(value):
        if not is_number(v):
            raise InputError(f"{field}[{i}]", f"expected a number, got {describe_value(v)}")
        x = _float(v, f"{field}[{i}]")
        if not math.isfinite(x):
            raise InputError(f"{field}[{i}]", f"expected a finite number, got {x}")
    return np.array(value, dtype=float)


def matrix(
    value: Any, field: str, cols: int, rows: int | None = None, what: str | None = None
) -> Array:
    """``value`` as a (rows, cols) float array, or :class:`InputError` at ``field``."""
    items = list_value(value, field)
    if rows is not None and len(items) != rows:
        raise InputError(field, f"expected {rows} rows of {cols} numbers, got {len(items)} rows")
    out = [vector(v, f"{field}[{i}]", cols, what=what) for i, v in enumerate(items)]
    return np.array(out, dtype=float).reshape(len(out), cols)
