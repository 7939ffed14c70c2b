"""``pingrasp paper``: reproduce the paper's tables and figures (:mod:`pingrasp.paper`).

Usage::

    pingrasp paper --out DIR [--quick] [--jobs N]
"""

from __future__ import annotations

import argparse
import importlib
from pathlib import Path
from typing import Any

from .common import fail, positive_int


def _cmd_paper(args: argparse.Namespace) -> int:
    try:
        paper = importlib.import_module("pingrasp.paper")
    except ModuleNotFoundError as exc:
        if exc.name == "pingrasp.paper":
            return fail("the paper reproduction is not available (pingrasp.paper is missing)")
        return fail(f"the paper reproduction is not available: {exc}")
    return int(paper.main(out=args.out, quick=args.quick, jobs=args.jobs))


def register(sub: Any) -> None:
    """Add the ``paper`` command to the subparsers ``sub``."""
    p = sub.add_parser("paper", help="reproduce the paper's tables and figures")
    p.add_argument("--out", required=True, type=Path, metavar="DIR", help="output folder")
    p.add_argument("--quick", action="store_true", help="coarse grids (a fast check)")
    p.add_argument("--jobs", type=positive_int, metavar="N", help="worker processes")
    p.set_defaults(func=_cmd_paper)
