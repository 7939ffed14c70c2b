"""A small TOML emitter: nested dicts of numbers, strings, booleans and lists to TOML text.

Only what a grasp file needs (tables, arrays of tables, inline arrays); keys are written
bare when TOML allows it, else quoted and escaped. Reading TOML is ``tomllib``'s job.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..exceptions import InputError

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def dumps_toml(data: Mapping[str, Any]) -> str:
    """A TOML document for a dict of str, bool, int, float, list and dict values.

    Top-level lists of tables become arrays of tables (``[[key]]``); nested dicts become
    ``[a.b]`` sections; dicts inside lists are inline tables.

    Raises:
        InputError: a value TOML cannot hold (None, NaN, inf, another type).
    """
    lines: list[str] = []
    _emit_table(lines, "", data)
    return "\n".join(lines).strip("\n") + "\n"


def _emit_table(lines: list[str], prefix: str, table: Mapping[str, Any]) -> None:
    sections: list[tuple[str, Any]] = []
    for key, value in table.items():
        is_array = (
            not prefix
            and isinstance(value, list)
            and bool(value)
            and all(isinstance(v, Mapping) for v in value)
        )
        if isinstance(value, Mapping) or is_array:
            sections.append((key, value))
        else:  # plain values must come before the first [section]
            lines.append(_toml_assignment(key, value, join_key(prefix, key)))
    for key, value in sections:
        name = join_key(prefix, _toml_key(key))
        if isinstance(value, Mapping):
            lines.extend(["", f"[{name}]"])
            _emit_table(lines, name, value)
        else:
            for item in value:
                lines.extend(["", f"[[{name}]]"])
                _emit_table(lines, name, item)


def _toml_assignment(key: str, value: Any, field: str) -> str:
    """``key = value``; a list too long for one line gets one element per line."""
    line = f"{_toml_key(key)} = {_toml_value(value, field)}"
    if len(line) <= 100 or not isinstance(value, list | tuple | np.ndarray):
        return line
    items = [f"    {_toml_value(v, f'{field}[{i}]')}," for i, v in enumerate(value)]
    return "\n".join([f"{_toml_key(key)} = [", *items, "]"])


def _toml_key(key: str) -> str:
    return key if _BARE_KEY.fullmatch(key) else _toml_string(key)


def _toml_string(text: str) -> str:
    out = ['"']
    for ch in text:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    out.append('"')
    return "".join(out)


def _toml_value(value: Any, field: str) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        x = float(value)
        if not math.isfinite(x):
            raise InputError(field, f"cannot write a non-finite number ({x}) to TOML")
        return repr(x)
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, list | tuple | np.ndarray):
        return "[" + ", ".join(_toml_value(v, f"{field}[{i}]") for i, v in enumerate(value)) + "]"
    if isinstance(value, Mapping):
        inner = ", ".join(
            f"{_toml_key(k)} = {_toml_value(v, join_key(field, k))}" for k, v in value.items()
        )
        return "{ " + inner + " }" if inner else "{}"
    raise InputError(field, f"cannot write {type(value).__name__} to TOML")


def join_key(prefix: str, key: str) -> str:
    """The dotted TOML path of ``key`` inside the table ``prefix``."""
    return f"{prefix}.{key}" if prefix else key


def key_text(key: str) -> str:
    """A key as it is written in TOML: bare, or quoted and escaped.

    A key from a file may hold a newline, which must not split a one-line error message.
    """
    return key if _BARE_KEY.fullmatch(key) else _toml_string(key)
