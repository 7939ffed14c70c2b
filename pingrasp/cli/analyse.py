"""``pingrasp stiffness``, ``pingrasp analyse`` and the bare ``pingrasp``: stiffness, limits.

Usage::

    pingrasp                         # the paper's hand: its object stiffness Ko
    pingrasp stiffness GRASP [--json]
    pingrasp analyse GRASP [--method equilibrium|incremental|linear|all]
                           [--direction Fx Fy Mz ...] [--json OUT] [--step N] [--no-weight]
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

import numpy as np
from numpy.typing import NDArray

from ..exceptions import InputError
from ..io.grasp_reader import GraspFile, load_grasp_file
from ..model.grasp import Grasp
from .common import (
    add_direction_argument,
    format_number,
    format_vector,
    print_table,
    request_directions,
    request_solver,
)

Array = NDArray[np.float64]


#: The grasp the bare ``pingrasp`` command shows (a shipped example).
DEFAULT_GRASP = "paper_planar"


#: Methods ``--method all`` runs, in the order of the columns.
ALL_METHODS = ("equilibrium", "incremental", "linear")


_ROTATIONS = ("rx", "ry", "rz")


_HINT = (
    "more: `pingrasp analyse GRASP.toml` (largest disturbances), "
    "`pingrasp stiffness GRASP.toml`, `pingrasp paper --out DIR`; see `pingrasp --help`"
)


def cmd_default(args: argparse.Namespace) -> int:
    """The bare ``pingrasp``: the object stiffness of the paper's hand, and what to try next."""
    gf = load_grasp_file(DEFAULT_GRASP)
    out = sys.stdout
    print(f"pingrasp: the paper's planar two-finger hand ({DEFAULT_GRASP}.toml)", file=out)
    _print_stiffness(gf.grasp, out)
    print(_HINT, file=out)
    return 0


def _cmd_stiffness(args: argparse.Namespace) -> int:
    gf = load_grasp_file(args.grasp)
    if args.json:
        ko = gf.grasp.object_stiffness()
        data = {
            "grasp": gf.grasp.name,
            "file": str(gf.path),
            "space": "planar" if gf.grasp.space.is_planar else "spatial",
            "dofs": list(_dof_labels(gf.grasp, ko.shape[0])),
            "units": _stiffness_units(),
            "Ko": ko.tolist(),
        }
        print(json.dumps(data, indent=2))
        return 0
    print(f"grasp '{gf.grasp.name}' ({gf.path})")
    _print_stiffness(gf.grasp, sys.stdout)
    return 0


def _cmd_analyse(args: argparse.Namespace) -> int:
    gf = load_grasp_file(args.grasp)
    grasp = gf.grasp
    if args.no_weight:
        grasp = grasp.replace(base_load=np.zeros(6))
    method = args.method or gf.method
    methods = ALL_METHODS if method == "all" else (method,)
    if args.step is not None and "incremental" not in methods:
        raise InputError(
            "--step", "is the load step of the incremental method; add --method incremental"
        )
    directions = request_directions(grasp, gf.directions, args.direction)
    step = {"step": args.step} if args.step is not None else {}
    solvers = {  # every option checked before any solve
        name: request_solver(gf, grasp, name, step if name == "incremental" else {})
        for name in methods
    }
    results = {name: [solver.solve(d) for d in directions] for name, solver in solvers.items()}
    to_stdout = args.json == "-"
    if args.json is not None:
        payload = {
            "grasp": grasp.name,
            "file": str(gf.path),
            "space": "planar" if grasp.space.is_planar else "spatial",
            "dofs": list(grasp.space.dof_names),
            "methods": list(methods),
            "results": [r.to_dict() for name in methods for r in results[name]],
        }
        text = json.dumps(payload, indent=2)
        if to_stdout:
            print(text)
        else:
            Path(args.json).write_text(text + "\n", encoding="utf-8")
    if not to_stdout:
        _print_header(grasp, gf, methods)
        if len(methods) == 1:
            _print_results(grasp, results[methods[0]], sys.stdout)
        else:
            _print_side_by_side(grasp, methods, results, sys.stdout)
        if args.json is not None:
            print(f"results written to {args.json}")
    return 0


def _dof_labels(grasp: Grasp, size: int) -> tuple[str, ...]:
    names = grasp.space.dof_names
    return names if len(names) == size else ("x", "y", "z", "rx", "ry", "rz")[:size]


def _stiffness_units() -> dict[str, str]:
    return {
        "force/translation": "N/m",
        "force/rotation": "N/rad",
        "moment/translation": "N*m/m",
        "moment/rotation": "N*m/rad",
    }


def _print_stiffness(grasp: Grasp, out: TextIO) -> None:
    ko = grasp.object_stiffness()
    labels = _dof_labels(grasp, ko.shape[0])
    print(
        f"Object stiffness Ko = G Kc G^T ({grasp.space.n_object}x{grasp.space.n_object}), "
        f"world axes, about the object origin, ordering ({', '.join(labels)}):",
        file=out,
    )
    cells = [[format_number(v, 4) for v in row] for row in ko]
    width = max(12, *(len(c) + 2 for row in cells for c in row))
    print("      " + "".join(f"{name:>{width}}" for name in labels), file=out)
    for name, row in zip(labels, cells, strict=True):
        print(f"  {name:<4}" + "".join(f"{c:>{width}}" for c in row), file=out)
    print(
        "units: N/m (force/translation), N/rad (force/rotation), N*m/m (moment/translation), "
        "N*m/rad (moment/rotation)",
        file=out,
    )


def _displacement(grasp: Grasp, dx: Array) -> str:
    """Translations in mm, rotations in mrad."""
    return format_vector(np.asarray(dx, dtype=float) * 1e3, 3)


def _units_line(grasp: Grasp) -> tuple[str, str]:
    names = grasp.space.dof_names
    forces = ", ".join(("M" + n[1] if n in _ROTATIONS else "F" + n) for n in names)
    disp = ", ".join(("mrad" if n in _ROTATIONS else "mm") for n in names)
    return forces, disp


def _print_header(grasp: Grasp, gf: GraspFile, methods: Sequence[str]) -> None:
    forces, _ = _units_line(grasp)
    base = np.asarray(grasp.base_load)[list(grasp.space.object_dofs)]
    load = (
        f"base load ({forces}) = {format_vector(base, 3)} [N, N*m]"
        if np.any(base)
        else "no base load"
    )
    print(f"grasp '{grasp.name}' ({gf.path}); {load}; method: {', '.join(methods)}")


def _print_results(grasp: Grasp, results: Sequence[Any], out: TextIO) -> None:
    forces, disp = _units_line(grasp)
    header = [
        f"direction ({forces})",
        "alpha_max [N]",
        "wrench [N, N*m]",
        "energy [mJ]",
        f"displacement [{disp}]",
        "limiting contact",
        "mode",
    ]
    rows = [
        [
            format_vector(r.direction),
            f"{r.alpha_max:.6f}",
            format_vector(r.wrench),
            f"{r.energy * 1e3:.4f}",
            _displacement(grasp, r.displacement),
            r.limiting_contact or r.limiting_joint or "-",
            r.mode,
        ]
        for r in results
    ]
    print_table(header, rows, out, right={1, 3})
    print(
        "displacement: of the object origin, from the state settled under the base load", file=out
    )


def _print_side_by_side(
    grasp: Grasp, methods: Sequence[str], results: dict[str, list[Any]], out: TextIO
) -> None:
    forces, _ = _units_line(grasp)
    header = [f"direction ({forces})"]
    for name in methods:
        header += [f"{name} alpha [N]", "energy [mJ]", "mode"]
    rows = []
    for k, first in enumerate(results[methods[0]]):
        row = [format_vector(first.direction)]
        for name in methods:
            r = results[name][k]
            row += [f"{r.alpha_max:.6f}", f"{r.energy * 1e3:.4f}", r.mode]
        rows.append(row)
    right = {1 + 3 * i + j for i in range(len(methods)) for j in (0, 1)}
    print_table(header, rows, out, right=right)


def register(sub: Any) -> None:
    """Add the ``stiffness`` and ``analyse`` commands to the subparsers ``sub``."""
    grasp_help = "a TOML grasp file, or a shipped example name (paper_planar)"
    p = sub.add_parser("stiffness", help="print the object stiffness Ko of a grasp")
    p.add_argument("grasp", metavar="GRASP", help=grasp_help)
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=_cmd_stiffness)

    p = sub.add_parser(
        "analyse",
        aliases=["analyze"],
        help="largest disturbance along each direction",
        description=(
            "Largest disturbance wrench alpha_max [N] the grasp holds along each direction "
            "(the file's [analysis] directions plus --direction; without any, the default "
            "directions: 8 in-plane forces, or +-x, +-y, +-z forces for a spatial grasp)."
        ),
    )
    p.add_argument("grasp", metavar="GRASP", help=grasp_help)
    p.add_argument(
        "--method",
        choices=[*ALL_METHODS, "all"],
        help="stability method (default: the file's [analysis] method, else equilibrium); "
        "all: the three side by side",
    )
    add_direction_argument(p)
    p.add_argument("--json", metavar="OUT", help="write every result as JSON to OUT ('-': stdout)")
    p.add_argument("--step", type=float, help="load step [N] of the incremental method")
    p.add_argument(
        "--no-weight", action="store_true", help="drop the base load (weight and load.wrench)"
    )
    p.set_defaults(func=_cmd_analyse)
