"""The ``pingrasp`` command: stiffness and stability of a grasp file, the paper's figures.

Usage::

    pingrasp                         # the paper's hand: its object stiffness Ko
    pingrasp stiffness GRASP [--json]
    pingrasp analyse GRASP [--method equilibrium|incremental|linear|all]
                           [--direction Fx Fy Mz ...] [--json OUT] [--step N] [--no-weight]
    pingrasp paper --out DIR [--quick] [--jobs N]
    pingrasp robust GRASP --uncertain NAME=DIST ... [--samples N]   # P(alpha_max >= T)

``GRASP`` is a TOML grasp file (:mod:`pingrasp.io.grasp_reader`) or the name of a shipped
example (``paper_planar``). Errors in the input print one line,
``pingrasp: error: <message>``, and exit with status 2; an interrupt exits with 130.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Callable, Sequence
from typing import NoReturn, TextIO

from .. import __version__
from ..exceptions import PinGraspError
from .analyse import cmd_default
from .common import fail


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line.

    Args:
        argv: the arguments without the program name (default: ``sys.argv[1:]``).

    Returns:
        The exit status: 0 on success, 2 for bad input (any :class:`PinGraspError` or a
        usage error), 130 when interrupted.
    """
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, usage errors (argparse exits 2)
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    func: Callable[[argparse.Namespace], int] = args.func
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning  # restored on exit
        # a dependency's deprecation notice is not for the user of the command (pyzmq's
        # ioloop notice made `pingrasp view` errors two lines under pytest's filters)
        warnings.filterwarnings("ignore", category=DeprecationWarning)
        warnings.filterwarnings("ignore", category=PendingDeprecationWarning)
        return _run(func, args)


def _run(func: Callable[[argparse.Namespace], int], args: argparse.Namespace) -> int:
    try:
        return func(args)
    except PinGraspError as exc:
        return fail(str(exc))
    except BrokenPipeError:  # stdout closed early (`pingrasp analyse ... | head`)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1
    except OSError as exc:  # e.g. --json OUT in a missing folder
        where = f"{exc.filename}: " if exc.filename else ""
        return fail(f"{where}{exc.strerror or exc}")
    except KeyboardInterrupt:
        print("pingrasp: interrupted", file=sys.stderr)
        return 130


def _show_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: TextIO | None = None,
    line: str | None = None,
) -> None:
    """Warnings (e.g. a mesh that cannot be found) as one line each on stderr."""
    text = " ".join(str(message).split())
    print(f"pingrasp: warning: {text}", file=file or sys.stderr)


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line: ``pingrasp: error: ...``."""

    def error(self, message: str) -> NoReturn:
        one_line = " ".join(message.split())
        command = self.prog.partition(" ")[2]  # "analyse" in "pingrasp analyse"
        where = f"{command}: " if command else ""
        self.exit(2, f"pingrasp: error: {where}{one_line} (see '{self.prog} --help')\n")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="pingrasp",
        description=(
            "Energy-based stability analysis of compliant grasps (Vollhardt et al., ECC "
            "2019). Without a command: the object stiffness of the paper's hand."
        ),
    )
    parser.add_argument("--version", action="version", version=f"pingrasp {__version__}")
    parser.set_defaults(func=cmd_default)
    sub = parser.add_subparsers(title="commands", metavar="COMMAND")

    from .analyse import register as register_analyse
    from .hands import register as register_hands
    from .paper import register as register_paper
    from .quality import register as register_quality
    from .robust import register as register_robust
    from .select import register as register_select
    from .simulate import register as register_simulate
    from .view import register as register_view

    register_analyse(sub)
    register_paper(sub)
    register_select(sub)

    register_hands(sub)
    register_view(sub)
    register_quality(sub)
    register_simulate(sub)
    register_robust(sub)
    return parser


# ------------------------------------------------------------------------- commands


# ------------------------------------------------------------------------- directions


# ------------------------------------------------------------------------- printing
