"""Solver options: one frozen dataclass per solver, validated from its own field metadata.

Each field of an options class is declared with :func:`option`, which records its type
(``float``, ``int`` or ``bool``), its range, its default and its documentation. One
validator, :meth:`SolverOptions.parse`, reads that metadata, so a value is checked the
same way wherever it comes from (keyword arguments, a grasp file's
``[analysis.<method>]`` table, a command-line flag). Errors name the value where it was
given: ``parse`` takes the prefix of the field path (``options.`` for keyword arguments,
``analysis.incremental.`` in a grasp file, ``--`` on the command line) and the options
remember it (:meth:`SolverOptions.where`), so a check that needs the grasp as well (the
incremental solver's step count) names the same place.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, ClassVar, TypeVar

import numpy as np

from ..exceptions import InputError, UnknownNameError
from ..safety import MAX_INTEGER, describe_big_integer

OptionsT = TypeVar("OptionsT", bound="SolverOptions")

_KINDS = (float, int, bool)


def option(
    default: float | bool,
    doc: str,
    *,
    kind: type = float,
    minimum: float | None = None,
    above: float | None = None,
    below: float | None = None,
) -> Any:
    """A solver option: a dataclass field with its type, range and documentation.

    Args:
        default: the default value.
        doc: what the option means, with its unit (shown by ``docs`` and error messages).
        kind: ``float`` (any finite number), ``int`` (a whole number) or ``bool``.
        minimum: smallest allowed value (inclusive).
        above: the value must be greater than this.
        below: the value must be less than this.
    """
    if kind not in _KINDS:
        raise TypeError(f"option kind must be one of {_KINDS}, got {kind!r}")
    meta = {"kind": kind, "doc": doc, "minimum": minimum, "above": above, "below": below}
    return dataclasses.field(default=default, metadata=meta)


def describe(field: dataclasses.Field[Any]) -> str:
    """What values a field accepts, in words (``a number > 0``, ``an integer >= 1``)."""
    meta = field.metadata
    kind = meta["kind"]
    if kind is bool:
        return "True or False"
    what = "an integer" if kind is int else "a number"
    bounds = []
    if meta["minimum"] is not None:
        bounds.append(f">= {meta['minimum']:g}")
    if meta["above"] is not None:
        bounds.append(f"> {meta['above']:g}")
    if meta["below"] is not None:
        bounds.append(f"below {meta['below']:g}")
    return what + (" " + " and ".join(bounds) if bounds else "")


def _check(field: dataclasses.Field[Any], value: Any, path: str) -> float | int | bool:
    """``value`` converted to the field's type, or :class:`InputError` at ``path``."""
    meta = field.metadata
    kind = meta["kind"]
    if kind is bool:
        if not isinstance(value, bool | np.bool_):
            raise InputError(path, f"expected True or False, got {value!r}")
        return bool(value)
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int | np.integer):
            raise InputError(path, f"expected {describe(field)}, got {_shown(value)}")
        out: float | int = int(value)
        if out > MAX_INTEGER:  # a 400-digit TOML integer is not a count
            raise InputError(path, f"expected an integer <= {MAX_INTEGER}, got {_shown(value)}")
    else:
        if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
            raise InputError(path, f"expected a number, got {value!r}")
        try:
            finite = math.isfinite(float(value))
        except OverflowError:  # an integer beyond the double range (400 digits)
            raise InputError(
                path, f"expected a number of magnitude below 1.8e308, got {_shown(value)}"
            ) from None
        if not finite:
            what = describe(field).removeprefix("a ")
            raise InputError(path, f"expected a finite {what}, got {value}")
        out = value  # type: ignore[assignment]  # kept as given (an int stays an int: bit-identical arithmetic)
    lo, above, below = meta["minimum"], meta["above"], meta["below"]
    if (lo is not None and out < lo) or (above is not None and out <= above):
        raise InputError(path, f"expected {describe(field)}, got {_shown(value)}")
    if below is not None and out >= below:
        raise InputError(path, f"expected {describe(field)}, got {_shown(value)}")
    return out


def _shown(value: Any) -> str:
    """``repr(value)``, or its size for a huge integer (Python refuses to print 4300 digits)."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**20:
        return describe_big_integer(value)
    return repr(value)


@dataclasses.dataclass(frozen=True)
class SolverOptions:
    """Base of the options classes; fields are declared with :func:`option`.

    Build one with :meth:`parse` (validated) rather than the constructor.
    """

    #: Method name the options belong to (``"equilibrium"``...).
    method: ClassVar[str] = ""

    @classmethod
    def option_fields(cls) -> tuple[dataclasses.Field[Any], ...]:
        """The option fields, in declaration order."""
        return tuple(f for f in dataclasses.fields(cls) if "kind" in f.metadata)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The option names, in declaration order."""
        return tuple(f.name for f in cls.option_fields())

    @classmethod
    def parse(
        cls: type[OptionsT],
        values: Mapping[str, Any],
        prefix: str = "options.",
        base: OptionsT | None = None,
    ) -> OptionsT:
        """Validated options: ``values`` over ``base`` (default: the defaults).

        Args:
            values: option name -> value.
            prefix: field path of the values, put before the option name in errors and
                remembered by :meth:`where` (``"options."``, ``"analysis.linear."``,
                ``"--"``).
            base: options to start from (their values and where they came from).

        Raises:
            UnknownNameError: a name that is not an option (the message lists them).
            InputError: a value of the wrong type or out of range (the field is
                ``prefix + name``).
        """
        fields = {f.name: f for f in cls.option_fields()}
        start = base if base is not None else cls()
        sources = dict(start._sources)
        kwargs: dict[str, Any] = {}
        for key, value in values.items():
            if key not in fields:
                raise UnknownNameError(prefix + str(key), str(key), list(fields), what="option")
            kwargs[key] = _check(fields[key], value, prefix + key)
            sources[key] = prefix + key
        out = dataclasses.replace(start, **kwargs)
        object.__setattr__(out, "_sources", sources)
        out.check()
        return out

    def where(self, name: str) -> str:
        """The field path option ``name`` came from (``options.<name>`` by default)."""
        return self._sources.get(name, f"options.{name}")

    def check(self) -> None:
        """Checks between options (a subclass raises :class:`InputError` at :meth:`where`)."""

    def to_dict(self) -> dict[str, Any]:
        """Option name -> value (JSON-friendly)."""
        return {f.name: getattr(self, f.name) for f in self.option_fields()}

    # where each value was given; not an option, not compared
    _sources: dict[str, str] = dataclasses.field(
        default_factory=dict, repr=False, compare=False, kw_only=True
    )
