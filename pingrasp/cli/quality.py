"""The ``pingrasp quality`` and ``pingrasp compare-metrics`` commands.

Usage::

    pingrasp quality GRASP [--json OUT] [--edges N] [--metric NAME ...]
                           [--torque-scale L] [--task TASK.toml]
    pingrasp compare-metrics --out DIR [--quick]

``quality`` prints the metrics of :mod:`pingrasp.quality` for a grasp file (all of them by
default; ``--metric`` repeatable to choose), with their units; the disturbance directions
of ``worst_alpha`` are the file's ``[analysis]`` directions, else a ``--task`` file's,
else the default ones. ``compare-metrics`` runs the study of
:mod:`pingrasp.paper.compare_metrics` (what each metric would choose) and writes
``DIR/compare_metrics.md`` and ``DIR/compare_metrics.json``.

:func:`add_parser` adds both commands to the ``pingrasp`` parser; :func:`run` and
:func:`run_compare` are their handlers (``args.func(args) -> int``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any, TextIO

from ..exceptions import InputError
from ..io.atomic import atomic_write_text
from .common import positive_int


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``quality`` and ``compare-metrics`` to a parser's subparsers.

    Returns:
        The ``quality`` parser.
    """
    from ..quality import METRICS

    p: argparse.ArgumentParser = subparsers.add_parser(
        "quality",
        help="classical grasp metrics (force closure, Ferrari–Canny ε, ...) beside alpha_max",
        description=(
            "Quality metrics of a grasp: force closure with its margin, Ferrari–Canny ε "
            "(L1, L∞) and wrench-space volumes over polyhedral cones, σmin and isotropy of "
            "G, manipulability, distance to a hand singularity, potential contact "
            "robustness, and the compliance-aware worst alpha_max and ΔEmin. Metrics: "
            + ", ".join(METRICS)
        ),
    )
    p.add_argument("grasp", metavar="GRASP", help="a TOML grasp file, or a shipped example name")
    p.add_argument("--json", metavar="OUT", help="write the report as JSON to OUT ('-': stdout)")
    p.add_argument(
        "--edges", type=positive_int, metavar="N", help="edges of each spatial friction cone (8)"
    )
    p.add_argument(
        "--metric",
        action="append",
        metavar="NAME",
        help="a metric to compute (repeatable; default: all)",
    )
    p.add_argument(
        "--torque-scale",
        type=float,
        metavar="L",
        help="length moments are divided by [m] (default: the object's bounding radius)",
    )
    p.add_argument("--task", metavar="TASK", help="a task file: its directions and weight")
    p.set_defaults(func=run)

    c: argparse.ArgumentParser = subparsers.add_parser(
        "compare-metrics",
        help="what each grasp metric would choose (Fig. 4 grid and Allegro grasps)",
        description=(
            "Rank correlations between Ferrari–Canny ε, σmin(G), ΔEmin and the worst "
            "alpha_max on the paper's Fig. 4 grid and on a set of Allegro grasps; the "
            "grasps each metric ranks best and whether they hold the task."
        ),
    )
    c.add_argument("--out", required=True, type=Path, metavar="DIR", help="output folder")
    c.add_argument("--quick", action="store_true", help="coarse grids (a check in ~15 s)")
    c.set_defaults(func=run_compare)
    return p


def run(args: argparse.Namespace) -> int:
    """``pingrasp quality``: print (and optionally write) a grasp's quality report."""
    from ..io.grasp_reader import load_grasp_file
    from ..quality import DEFAULT_EDGES, UNITS, evaluate

    gf = load_grasp_file(args.grasp)
    grasp = gf.grasp
    task: Any = None
    if args.task is not None:
        from ..design.task_file import load_task

        task = load_task(args.task)
    elif gf.directions is not None:
        task = gf.directions
    if args.torque_scale is not None and not (
        math.isfinite(args.torque_scale) and args.torque_scale > 0
    ):
        raise InputError("--torque-scale", f"expected a length > 0 m, got {args.torque_scale}")
    edges = DEFAULT_EDGES if args.edges is None else args.edges
    if edges < 3:
        raise InputError("--edges", f"expected at least 3 cone edges, got {edges}")
    report = evaluate(
        grasp,
        args.metric,
        edges=edges,
        torque_scale=args.torque_scale,
        task=task,
        options=gf.options_for("equilibrium"),
    )
    to_stdout = args.json == "-"
    if args.json is not None:
        data = {"file": str(gf.path), **report.to_dict()}
        text = json.dumps(data, indent=2)
        if to_stdout:
            print(text)
        else:
            atomic_write_text(args.json, text + "\n", "--json")
    if not to_stdout:
        _print_report(report, UNITS, sys.stdout)
        if args.json is not None:
            print(f"report written to {args.json}")
    return 0


def _print_report(report: Any, units: dict[str, str], out: TextIO) -> None:
    print(
        f"grasp '{report.grasp}' ({report.space}, motions {', '.join(report.dofs)}); "
        f"cones: {report.edges} edges; torque scale {report.torque_scale:.4g} m",
        file=out,
    )
    width = max(len(n) for n in report.metrics)
    for name in report.metrics:
        value = report[name]
        if value is None:
            cell = f"n/a ({report.notes.get(name, 'not computed')})"
        elif isinstance(value, bool):
            cell = "yes" if value else "no"
        else:
            cell = f"{value:.6g}  [{units[name]}]"
        extra = ""
        if name == "worst_alpha" and report.worst_alpha_mode is not None:
            d = ", ".join(f"{x:.3g}" for x in report.worst_alpha_direction)
            extra = f"  {report.worst_alpha_mode} along ({d})"
        elif name == "min_energy" and report.min_energy_mode is not None:
            d = ", ".join(f"{x:.3g}" for x in report.min_energy_direction)
            extra = f"  {report.min_energy_mode} along ({d})"
        elif name.startswith("epsilon_") and report[f"{name}_direction"] is not None:
            d = ", ".join(f"{x:.3g}" for x in report[f"{name}_direction"])
            extra = f"  weakest disturbance ({d})"
        print(f"  {name:<{width}}  {cell}{extra}", file=out)


def run_compare(args: argparse.Namespace) -> int:
    """``pingrasp compare-metrics``: run the study and write its markdown and JSON."""
    from ..paper.compare_metrics import main

    return int(main(out=args.out, quick=args.quick))
