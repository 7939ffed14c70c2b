"""The request layer shared by the ``pingrasp`` subcommands: arguments, directions, tables.

Argument types (:func:`positive_int`, :func:`add_direction_argument`), the directions and
the solver of a request (:func:`request_directions`, :func:`request_solver`: a grasp
file's values then the command line's, each named where it was given in errors), number
and vector formatting and plain-text tables, and the one-line error (:func:`fail`).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Collection, Mapping, Sequence
from typing import Any, TextIO

import numpy as np
from numpy.typing import NDArray

from ..exceptions import InputError
from ..io.grasp_reader import GraspFile
from ..model.grasp import Grasp
from ..model.spatial import safe_unit
from ..stability import Solver, default_directions, direction_6d, make_solver, parse_options

Array = NDArray[np.float64]


def whole_number(minimum: int, what: str, bound: str) -> Callable[[str], int]:
    """An argparse type: a whole number >= ``minimum``.

    Args:
        minimum: the smallest value accepted.
        what: what is expected, for a text that is not a whole number ("a positive
            integer").
        bound: what is expected, for a number below ``minimum`` ("a seed >= 0").
    """

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected {bound}, got {value}")
        return value

    return parse


#: An argparse type: a whole number >= 1.
positive_int = whole_number(1, "a positive integer", "a positive integer")


def add_direction_argument(parser: argparse.ArgumentParser) -> None:
    """Add the repeatable ``--direction C ...`` option (stored as a list of float lists)."""
    parser.add_argument(
        "--direction",
        action="append",
        nargs="+",
        type=float,
        metavar="C",
        help="a disturbance direction, e.g. --direction -1 0 0 for (Fx, Fy, Mz) "
        "(planar) or 6 components (spatial); repeatable; added to the file's",
    )


def fail(message: str) -> int:
    """Print ``pingrasp: error: <message>`` (one line) on stderr; returns the exit status 2."""
    one_line = " ".join(message.split())
    print(f"pingrasp: error: {one_line}", file=sys.stderr)
    return 2


# ------------------------------------------------------------------------ the request
def request_directions(
    grasp: Grasp, from_file: Array | None, given: Sequence[Sequence[float]] | None
) -> list[Array]:
    """The directions of a request: the file's, then ``--direction``'s, else the defaults.

    Args:
        grasp: the grasp (its space gives the number of components).
        from_file: the grasp file's ``[analysis] directions``, shape (k, n_object), or None.
        given: the ``--direction`` values, one list of components each.

    Raises:
        InputError: a ``--direction`` with the wrong number of components, NaN/inf, a zero
            norm or a component the grasp holds fixed (field ``--direction`` or
            ``--direction[i]``).
    """
    out = [np.asarray(d, dtype=float) for d in from_file] if from_file is not None else []
    space = grasp.space
    for i, comps in enumerate(given or []):
        field = f"--direction[{i}]" if given and len(given) > 1 else "--direction"
        if len(comps) not in (space.n_object, 6):
            raise InputError(
                field,
                f"expected {space.n_object} components {space.dof_names}, got {len(comps)}",
            )
        d = np.asarray(comps, dtype=float)
        if safe_unit(d) is None:  # finite, non-zero (a huge one is scaled, not overflowed)
            raise InputError(field, "expected finite components with a non-zero norm")
        direction_6d(grasp, d, field)  # 6 components: none outside the free motions
        out.append(d)
    if not out:
        out = [np.asarray(d, dtype=float) for d in default_directions(grasp)]
    return out


def request_solver(
    gf: GraspFile, grasp: Grasp, method: str, flags: Mapping[str, Any] | None = None
) -> Solver:
    """The solver of a request: the file's ``[analysis.<method>]`` options, then the flags.

    Args:
        gf: the grasp file (its options name ``analysis.<method>.<option>`` in errors).
        grasp: the grasp to solve (the file's, or a variant of it).
        method: the stability method.
        flags: option values from the command line (named ``--<option>`` in errors).
    """
    options = gf.solver_options(method)
    if flags:
        options = parse_options(method, flags, prefix="--", base=options)
    return make_solver(grasp, method, options)


# ------------------------------------------------------------------------ printing
def format_number(value: float, digits: int) -> str:
    """``value`` with ``digits`` decimals, never ``-0.000``."""
    return f"{round(float(value), digits) + 0.0:.{digits}f}"


def format_vector(values: Sequence[float] | Array, digits: int = 3) -> str:
    """``(a, b, c)`` with ``digits`` decimals each (see :func:`format_number`)."""
    return "(" + ", ".join(format_number(v, digits) for v in values) + ")"


def print_table(
    header: Sequence[str],
    rows: Sequence[Sequence[str]],
    out: TextIO,
    right: Collection[int] = (),
    rule: bool = True,
) -> None:
    """A plain-text table: columns as wide as their widest cell, two spaces apart.

    Args:
        header: the column titles.
        rows: the cells, one list per row.
        out: where to print.
        right: indices of the right-aligned columns (the others are left-aligned).
        rule: a line of dashes under the header.
    """
    widths = [max([len(str(h)), *(len(str(r[i])) for r in rows)]) for i, h in enumerate(header)]

    def line(cells: Sequence[str]) -> str:
        return "  ".join(
            str(c).rjust(w) if i in right else str(c).ljust(w)
            for i, (c, w) in enumerate(zip(cells, widths, strict=True))
        ).rstrip()

    print(line(header), file=out)
    if rule:
        print(line(["-" * w for w in widths]), file=out)
    for r in rows:
        print(line(r), file=out)
