"""``pingrasp stiffness``, ``pingrasp analyse`` and the bare ``pingrasp``: stiffness, limits.

Usage::

    pingrasp                         # the paper's hand: its object stiffness Ko
    pingrasp stiffness GRASP [--json]
    pingrasp analyse GRASP [--method equilibrium|incremental|linear|all]
                           [--direction Fx Fy Mz ...] [--json OUT] [--step N] [--no-weight]
                           [--collisions on|off|visual]
                           [--sensitivity NAME ...]

``--collisions`` (issue 15) overrides the file's ``[analysis.equilibrium] collisions``: ``on``
checks the hand's collision geometry against the object and itself (mode ``collision``),
``visual`` its visual primitives (hands without collision geometry), ``off`` neither.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, TextIO

import numpy as np
from numpy.typing import NDArray

from ..design.grasp_parameters import MASS, GraspParameters
from ..design.parameters import parse_parameter
from ..design.sensitivity import Sensitivity, sensitivity
from ..exceptions import InputError, PinGraspError, SolverError
from ..io.atomic import atomic_write_text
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


def _limiting(r: Any) -> str:
    """The limiting contact, joint or (mode collision, issue 15) pair of bodies, or "-"."""
    hit = r.diagnostics.get("collision") if r.mode == "collision" else None
    if isinstance(hit, dict) and "bodies" in hit:
        return "/".join(str(b) for b in hit["bodies"])
    return str(r.limiting_contact or r.limiting_joint or "-")


def _collision_flags(value: str | None, methods: tuple[str, ...]) -> dict[str, Any]:
    """Equilibrium options of ``--collisions on|off|visual`` (issue 15)."""
    if value is None:
        return {}
    if "equilibrium" not in methods:
        raise InputError(
            "--collisions", "is an option of the equilibrium method; add --method equilibrium"
        )
    return {"collisions": value != "off", "collision_visual": value == "visual"}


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
    collide = _collision_flags(args.collisions, methods)
    flags = {"incremental": step, "equilibrium": collide}
    params = _sensitivity_parameters(grasp, methods, args.sensitivity)
    solvers = {  # every option checked before any solve
        name: request_solver(gf, grasp, name, flags.get(name, {})) for name in methods
    }
    results: dict[str, list[Any]] = {}
    failed: dict[str, str] = {}
    for name, solver in solvers.items():
        try:
            results[name] = solver.solve_many(directions)  # (Algorithm 1: together)
        except PinGraspError as exc:  # with --method all, the others still print
            if len(methods) == 1:
                raise
            failed[name] = " ".join(str(exc).split())
    if not results:
        raise SolverError("; ".join(f"{name}: {why}" for name, why in failed.items()))
    ran = tuple(m for m in methods if m in results)
    marks = _disagreements(grasp, results)
    sens = (
        [
            sensitivity(grasp, d, params, result=r)
            for d, r in zip(directions, results[ran[0]], strict=True)
        ]
        if params is not None
        else []
    )
    to_stdout = args.json == "-"
    if args.json is not None:
        payload = {
            "grasp": grasp.name,
            "file": str(gf.path),
            "space": "planar" if grasp.space.is_planar else "spatial",
            "dofs": list(grasp.space.dof_names),
            "methods": list(ran),
            "results": [r.to_dict() for name in ran for r in results[name]],
            "failed": failed,
            "disagreements": {k: sorted(v) for k, v in marks.rows.items()},
        }
        if sens:
            payload["sensitivities"] = [x.to_dict() for x in sens]
        text = json.dumps(payload, indent=2)
        if to_stdout:
            print(text)
        else:
            atomic_write_text(args.json, text + "\n", "--json")
    if not to_stdout:
        _print_header(grasp, gf, methods)
        if len(ran) == 1 and not failed:
            _print_results(grasp, results[ran[0]], sys.stdout, marks.rows.get(ran[0], set()))
        else:
            _print_side_by_side(grasp, ran, results, sys.stdout, marks.rows)
        for name, why in failed.items():
            print(f"{name}: failed: {why}")
        for note in marks.notes:
            print(note)
        if sens:
            _print_sensitivities(grasp, sens, sys.stdout)
        if grasp.has_soft_contacts:  # issue 19: the pads' moments at each limit
            _print_pad_moments(grasp, ran, results)
        if args.json is not None:
            print(f"results written to {args.json}")
    return 0


def _print_pad_moments(grasp: Grasp, ran: tuple[str, ...], results: dict[str, list[Any]]) -> None:
    """One line per method and direction: each contact's moment about its normal [N·mm]."""
    fingers = ", ".join(c.finger for c in grasp.contacts)
    print(f"pad moments about the normals at the limit [N*mm] ({fingers}):")
    for name in ran:
        for k, r in enumerate(results[name]):
            moments = r.diagnostics.get("contact_moments")
            if moments is None:
                continue
            text = ", ".join(f"{1e3 * m:.3f}" for m in moments)
            print(f"  {name} d{k}: ({text})")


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


@dataclass(frozen=True)
class _Marks:
    """Rows (method -> direction indices) whose numbers the exact model contradicts."""

    rows: dict[str, set[int]]
    notes: list[str]


#: Why the linear and incremental methods may report a load the exact model does not hold.
_WHY = (
    "the linear and incremental methods do not model the softening by the preload (the "
    "geometric stiffness of the squeeze), so their numbers are not limits of this grasp"
)


def _disagreements(grasp: Grasp, results: dict[str, list[Any]]) -> _Marks:
    """Mark approximate results the exact (equilibrium) model contradicts.

    At rest: when the exact model finds the grasp unstable at rest (checked here when it
    was not run), every number of the other methods is marked. At the limit: when the
    exact model fails by ``instability`` along a direction at a load another method
    exceeds by more than 1%, that row is marked.
    """
    others = [m for m in results if m != "equilibrium"]
    if not others:
        return _Marks({}, [])
    eq = results.get("equilibrium")
    if eq is not None:
        at_rest = all(r.mode == "unstable_at_rest" for r in eq)
    else:
        from ..stability.checks import check_at_rest

        try:
            at_rest = not check_at_rest(grasp, collisions=False).stable_at_rest
        except PinGraspError:
            at_rest = False
    rows: dict[str, set[int]] = {}
    notes: list[str] = []
    if at_rest:
        for m in others:
            rows[m] = {k for k, r in enumerate(results[m]) if r.alpha_max > 0}
        if any(rows.values()):
            notes.append(
                f"* the exact (equilibrium) model finds this grasp unstable at rest: {_WHY}"
            )
        return _Marks(rows, notes)
    if eq is None:
        return _Marks({}, [])
    for m in others:
        rows[m] = {
            k
            for k, (r, e) in enumerate(zip(results[m], eq, strict=True))
            if e.mode == "instability" and r.alpha_max > 1.01 * e.alpha_max
        }
    if any(rows.values()):
        notes.append(
            "* the exact (equilibrium) model loses stability (instability) at a lower load "
            f"along this direction: {_WHY}"
        )
    return _Marks(rows, notes)


def _print_results(
    grasp: Grasp, results: Sequence[Any], out: TextIO, marked: set[int] | None = None
) -> None:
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
            f"{r.alpha_max:.6f}" + ("*" if k in (marked or set()) else ""),
            format_vector(r.wrench),
            f"{r.energy * 1e3:.4f}",
            _displacement(grasp, r.displacement),
            _limiting(r),
            r.mode,
        ]
        for k, r in enumerate(results)
    ]
    print_table(header, rows, out, right={1, 3})
    print(
        "displacement: of the object origin, from the state settled under the base load", file=out
    )


def _print_side_by_side(
    grasp: Grasp,
    methods: Sequence[str],
    results: dict[str, list[Any]],
    out: TextIO,
    marks: dict[str, set[int]] | None = None,
) -> None:
    forces, _ = _units_line(grasp)
    header = [f"direction ({forces})"]
    for name in methods:
        header += [f"{name} alpha [N]", "energy [mJ]", "limiting", "mode"]
    rows = []
    for k, first in enumerate(results[methods[0]]):
        row = [format_vector(first.direction)]
        for name in methods:
            r = results[name][k]
            star = "*" if k in (marks or {}).get(name, set()) else ""
            row += [
                f"{r.alpha_max:.6f}{star}",
                f"{r.energy * 1e3:.4f}",
                _limiting(r),
                r.mode,
            ]
        rows.append(row)
    right = {1 + 4 * i + j for i in range(len(methods)) for j in (0, 1)}
    print_table(header, rows, out, right=right)


def _sensitivity_parameters(
    grasp: Grasp, methods: Sequence[str], names: Sequence[str] | None
) -> GraspParameters | None:
    """The parameters of ``--sensitivity`` (checked before any solve), or None."""
    if not names:
        return None
    if tuple(methods) != ("equilibrium",):
        raise InputError(
            "--sensitivity", "needs the equilibrium method (the limit is differentiated there)"
        )
    try:
        return GraspParameters(grasp, names)
    except InputError as exc:  # the library names its argument: say the option
        raise InputError("--sensitivity", str(exc).split(": ", 1)[-1]) from None


def _print_sensitivities(grasp: Grasp, sens: Sequence[Sensitivity], out: TextIO) -> None:
    """One row per direction: dα_max/dp of each parameter, or why there is none."""
    names = list(sens[0].names)
    print("", file=out)
    print("sensitivities dalpha_max/dp [N per unit of p] (implicit differentiation):", file=out)
    rows = []
    for s in sens:
        d = format_vector(s.result.direction)
        if s.gradient is None:
            rows.append([d, s.mode, *(["-"] * len(names)), str(s.reason)])
        else:
            rows.append([d, s.mode, *(f"{float(g):.6g}" for g in s.gradient), ""])
    header = ["direction", "mode", *(f"{n} [{_unit(grasp, n)}]" for n in names), "note"]
    print_table(header, rows, out, right=range(2, 2 + len(names)))


def _unit(grasp: Grasp, name: str) -> str:
    """The unit of a sensitivity parameter (``kg`` for the mass)."""
    return "kg" if name == MASS else parse_parameter(grasp, name).unit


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
    p.add_argument(
        "--collisions",
        choices=("on", "off", "visual"),
        help="collisions as a limit of the equilibrium method (visual: the hand's visual "
        "geometry); default: the file's [analysis.equilibrium] collisions, else off",
    )
    p.add_argument(
        "--sensitivity",
        nargs="+",
        metavar="NAME",
        help="also print dalpha_max/dp for these parameters (gain, gain.<finger>, mu, "
        "squeeze, compliance, contact.<finger>.<param>, mass, ...; equilibrium only)",
    )
    p.set_defaults(func=_cmd_analyse)
