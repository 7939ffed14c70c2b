"""Argument helpers shared by the ``pingrasp`` subcommands."""

from __future__ import annotations

import argparse
import sys


def positive_int(text: str) -> int:
    """An argparse type: a whole number >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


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
