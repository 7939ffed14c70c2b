"""The ``pingrasp view`` command: a grasp file's perturbed equilibria in the meshcat viewer.

Usage::

    pingrasp view GRASP [--method equilibrium|incremental|linear] [--direction C ...]
                        [--html FILE] [--no-server] [--open] [--no-weight]

It reads the grasp file, runs :func:`pingrasp.analyse` on the file's ``[analysis]``
directions plus every ``--direction`` (none: :func:`pingrasp.stability.default_directions`)
and shows the results (:mod:`pingrasp.viz.meshcat`): a meshcat server on 127.0.0.1
whose URL is printed, until Ctrl-C. ``--html FILE`` also writes the scene as one
self-contained HTML page (opens from ``file://``, no Python needed); with ``--no-server``
that is all it does. Without meshcat it says how to install it (``pingrasp[viz]``) and
exits with status 2, like every other input error.

:func:`register` adds the command to the ``pingrasp`` parser (``pingrasp view ...``).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..exceptions import InputError
from .common import add_direction_argument, request_directions, request_solver

Array = NDArray[np.float64]

#: Seconds between checks that the server is still alive while the viewer runs.
POLL_SECONDS = 0.25


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``view`` command to a parser's subparsers (``parser.add_subparsers()``).

    The command's handler is stored as the ``func`` default: ``args.func(args) -> int``.

    Returns:
        The ``view`` parser.
    """
    p: argparse.ArgumentParser = subparsers.add_parser(
        "view",
        help="show the perturbed equilibria in the meshcat viewer",
        description=(
            "Analyse a grasp file and show, for each direction, the grasp at its largest "
            "disturbance alpha_max: hand, object, contact forces, friction cones, the "
            "limiting contact and its mode, animated from alpha = 0; plus the region of "
            "object positions P_move and the max-wrench arrows. Serves the viewer on "
            "127.0.0.1 until Ctrl-C; --html writes a self-contained page."
        ),
    )
    p.add_argument("grasp", metavar="GRASP", help="a TOML grasp file, or a shipped example name")
    p.add_argument(
        "--method",
        choices=["equilibrium", "incremental", "linear"],
        help="stability method (default: the file's [analysis] method, else equilibrium)",
    )
    add_direction_argument(p)
    p.add_argument(
        "--html", type=Path, metavar="FILE", help="write the scene as a static HTML page"
    )
    p.add_argument(
        "--no-server", action="store_true", help="do not start a viewer (use with --html)"
    )
    p.add_argument("--open", action="store_true", help="open the viewer in a web browser")
    p.add_argument(
        "--no-weight", action="store_true", help="drop the base load (weight and load.wrench)"
    )
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``pingrasp view`` with parsed arguments; returns the exit status.

    Raises:
        PinGraspError: bad input, or meshcat missing (``ViewerUnavailableError``, whose
            message gives the install command); the ``pingrasp`` command prints it and
            exits with status 2.
    """
    from ..io.grasp_reader import load_grasp_file
    from ..viz import meshcat

    if args.no_server and args.html is None:
        raise InputError("--no-server", "nothing to show: add --html FILE, or drop --no-server")
    meshcat.require_meshcat()  # before the analysis: fail fast when it is missing
    gf = load_grasp_file(args.grasp)
    grasp = gf.grasp
    if args.no_weight:
        grasp = grasp.replace(base_load=np.zeros(6))
    method = args.method or gf.method
    directions = request_directions(grasp, gf.directions, args.direction)
    solver = request_solver(gf, grasp, method)
    results = [solver.solve(d) for d in directions]
    print(f"grasp '{grasp.name}': {len(results)} direction(s), method {method}")
    for k, r in enumerate(results):
        line1, line2 = meshcat.direction_label(r, k)
        comps = ", ".join(f"{c:+.3g}" for c in r.direction)
        print(f"  {line1} ({comps}): {line2}")
    if args.no_server:
        path = meshcat.save_html(grasp, results, args.html)
        print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB)")
        return 0
    view = meshcat.show(grasp, results, open=args.open)  # prints the URL
    try:
        if args.html is not None:
            path = view.save_html(args.html)
            print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB)")
        print("viewer running; press Ctrl-C to stop", flush=True)
        while view.server is not None and view.server.running:
            time.sleep(POLL_SECONDS)
        print("pingrasp: the meshcat server stopped", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("stopping the viewer")
        return 0
    finally:
        view.close()
