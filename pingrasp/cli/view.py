"""The ``pingrasp view`` command: a grasp file's perturbed equilibria in the meshcat viewer.

Usage::

    pingrasp view GRASP [--method equilibrium|incremental|linear] [--direction C ...]
                        [--html FILE [--serve]] [--open] [--no-weight]
                        [--max-faces N] [--mesh-dir DIR ...]

It reads the grasp file, runs :func:`pingrasp.analyse` on the file's ``[analysis]``
directions plus every ``--direction`` (none: :func:`pingrasp.stability.default_directions`)
and shows the results (:mod:`pingrasp.viz.meshcat`): without ``--html``, a meshcat
server on 127.0.0.1 whose URL is printed, until Ctrl-C. ``--html FILE`` writes the scene
as one self-contained HTML page (opens from ``file://``, no Python needed) and exits;
``--html FILE --serve`` writes it and serves too. ``--max-faces N`` simplifies heavier
hand meshes for display; ``--mesh-dir DIR`` allows the hand's meshes from DIR too (a
mesh outside the URDF's folder, its package folders and these is skipped with a
warning). Without meshcat it says how to install it (``pingrasp[viz]``) and exits with
status 2, like every other input error.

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
        "--html",
        type=Path,
        metavar="FILE",
        help="write the scene as a self-contained HTML page and exit (add --serve to serve too)",
    )
    p.add_argument(
        "--serve",
        action="store_true",
        help="with --html: also serve the viewer until Ctrl-C (default without --html)",
    )
    p.add_argument(
        "--no-server",
        action="store_true",
        help="do not start a viewer (what --html does without --serve; kept for scripts)",
    )
    p.add_argument(
        "--max-faces",
        type=int,
        metavar="N",
        help="simplify hand meshes with more than N triangles, for display (default: none)",
    )
    p.add_argument(
        "--mesh-dir",
        action="append",
        type=Path,
        metavar="DIR",
        help="also allow the hand's meshes from DIR (repeatable; default: only the URDF's "
        "folder and its package folders)",
    )
    p.add_argument("--open", action="store_true", help="open the viewer in a web browser")
    p.add_argument("--epsilon", action="store_true", help="draw the L1 Ferrari–Canny ε direction")
    p.add_argument(
        "--sim",
        metavar="FILE",
        help="draw the engine's object trajectories of `pingrasp simulate --json FILE` "
        "beside the quasi-static path",
    )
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
    from ..model.meshes import allow_mesh_dirs
    from ..viz import meshcat

    if args.no_server and args.html is None:
        raise InputError("--no-server", "nothing to show: add --html FILE, or drop --no-server")
    if args.serve and args.no_server:
        raise InputError("--serve", "contradicts --no-server: choose one")
    if args.serve and args.html is None:
        raise InputError("--serve", "serving is the default without --html; drop --serve")
    if args.max_faces is not None and args.max_faces < 4:
        raise InputError("--max-faces", f"expected an integer >= 4, got {args.max_faces}")
    mesh_dirs = tuple(str(d) for d in args.mesh_dir or [])
    for d in mesh_dirs:
        if not Path(d).is_dir():
            raise InputError("--mesh-dir", f"'{d}' is not a folder")
    meshcat.require_meshcat()  # before the analysis: fail fast when it is missing
    with allow_mesh_dirs(mesh_dirs):
        gf = load_grasp_file(args.grasp)
    grasp = gf.grasp
    if args.no_weight:
        grasp = grasp.replace(base_load=np.zeros(6))
    method = args.method or gf.method
    directions = request_directions(grasp, gf.directions, args.direction)
    solver = request_solver(gf, grasp, method)
    results = solver.solve_many(directions)
    print(f"grasp '{grasp.name}': {len(results)} direction(s), method {method}")
    for k, r in enumerate(results):
        line1, line2 = meshcat.direction_label(r, k)
        comps = ", ".join(f"{c:+.3g}" for c in r.direction)
        print(f"  {line1} ({comps}): {line2}")
    options: dict[str, Any] = {"max_faces": args.max_faces, "mesh_dirs": mesh_dirs}
    if args.html is not None and not args.serve:
        view = meshcat.scene(grasp, results, **options)
        _epsilon(args, view, grasp)
        _sim_traces(args, view)
        path = view.save_html(args.html)
        print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB)")
        return 0
    view = meshcat.show(grasp, results, open=args.open, **options)  # prints the URL
    _epsilon(args, view, grasp)
    _sim_traces(args, view)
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


def _epsilon(args: argparse.Namespace, view: Any, grasp: Any) -> None:
    """``--epsilon``: the weakest wrench direction of the L1 ε (viz.quality_view)."""
    if args.epsilon:
        from ..viz.quality_view import add_epsilon_direction

        print(f"Ferrari–Canny ε (L1): {add_epsilon_direction(view.vis, grasp).epsilon:.6g}")


def _sim_traces(args: argparse.Namespace, view: Any) -> None:
    """``--sim FILE``: each simulated direction's trace (:mod:`pingrasp.viz.sim_trace`)."""
    if args.sim is None:
        return
    import json

    from ..safety import read_capped
    from ..sim.result import SimulationResult
    from ..viz.sim_trace import add_sim_trace

    try:
        data = json.loads(read_capped(Path(args.sim), 64 << 20, "--sim"))
        runs = [e["simulation"] for e in data["results"] if "simulation" in e]
        sims = [SimulationResult.from_dict(r) for r in runs]
    except (ValueError, KeyError, TypeError) as exc:
        raise InputError(
            "--sim", f"'{args.sim}' is not a `pingrasp simulate --json` file ({exc})"
        ) from None
    if not sims:
        raise InputError("--sim", f"'{args.sim}' holds no simulation run")
    for k, sim in enumerate(sims):
        add_sim_trace(view, sim, name=f"sim_trace/{k}")
    print(f"engine trajectories drawn: {len(sims)} (from {args.sim})")

