"""``pingrasp robust``: the probability that a grasp holds under uncertain parameters.

Usage::

    pingrasp robust GRASP --uncertain NAME=DIST [NAME=DIST ...] [--samples N] [--seed S]
                    [--threshold T] [--task TASK.toml | --direction C ...]
                    [--confidence 0.95] [--grid NAME=LO:HI:N NAME=LO:HI:N]
                    [--jobs N | --dask ADDRESS] [--out DIR] [--resume] [--json OUT]
                    [--no-first-order] [--no-progress]

``DIST`` is ``normal(mean,sd)``, ``uniform(low,high)`` or ``lognormal(median,sigma)``;
``NAME`` a parameter of :class:`~pingrasp.design.grasp_parameters.GraspParameters`
(``mu``, ``compliance``, ``gain``, ``contact.<finger>.<param>``, ``mass``, ``pose.x``...).
Per direction it prints P(α_max ≥ threshold) with its Wilson interval, the mean α_max with
its CLT interval, the quantiles, and the first-order estimate from the sensitivities.
``--out DIR`` keeps the sweep's files there (resumable with ``--resume``), ``robust.json``
and the figures (``alpha_distributions.png``; with ``--grid``, ``probability_map.png``,
the probability over two design parameters).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import InputError, OutputError
from ..io.atomic import atomic_write_text
from .common import format_vector, positive_int, print_table, whole_number
from .select import add_common_options, executor_from_args, parse_param, sweep_inputs

_SEED = whole_number(0, "an integer seed", "a seed >= 0")


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``robust`` to a parser's subparsers (handler in the ``func`` default)."""
    p: argparse.ArgumentParser = subparsers.add_parser(
        "robust",
        help="probability that alpha_max reaches the threshold under uncertain parameters",
        description=(
            "Sample uncertain grasp parameters (seeded scrambled Sobol points), solve "
            "alpha_max for every sample and direction, and report P(alpha_max >= "
            "threshold) with a Wilson interval, the distribution of alpha_max and the "
            "first-order estimate from the sensitivities."
        ),
    )
    add_common_options(p)
    p.add_argument(
        "--uncertain",
        nargs="+",
        required=True,
        metavar="NAME=DIST",
        help="e.g. mu=normal(1,0.05) compliance=lognormal(1e-4,0.3) gain=uniform(4,6)",
    )
    p.add_argument("--samples", type=positive_int, default=128, metavar="N", help="(128)")
    p.add_argument("--seed", type=_SEED, default=0, metavar="S", help="Sobol seed (0)")
    p.add_argument("--confidence", type=float, default=0.95, help="interval level (0.95)")
    p.add_argument(
        "--grid",
        nargs=2,
        metavar="NAME=LO:HI:N",
        help="also the probability over a grid of two design parameters",
    )
    p.add_argument("--out", type=Path, metavar="DIR", help="folder for the sweep and figures")
    p.add_argument("--resume", action="store_true", help="continue the sweep in DIR")
    p.add_argument("--json", metavar="OUT", help="write the summary as JSON ('-': stdout)")
    p.add_argument("--no-first-order", action="store_true", help="skip the first-order estimate")
    p.set_defaults(func=cmd_robust)
    return p


def cmd_robust(args: argparse.Namespace) -> int:
    """``pingrasp robust``."""
    from ..design.robust import Distribution, robust_sweep, robustness

    dists = [Distribution.parse(t) for t in args.uncertain]
    names = [d.name for d in dists]
    if len(set(names)) != len(names):
        raise InputError("--uncertain", "a parameter is given twice")
    if not 0 < args.confidence < 1:
        raise InputError("--confidence", f"expected a level in (0, 1), got {args.confidence:g}")
    if args.resume and args.out is None:
        raise InputError("--resume", "needs --out DIR (the folder of the sweep to resume)")
    gf, _, directions, threshold, method, _ = sweep_inputs(args)
    if method != "equilibrium":
        raise InputError("--method", "robustness uses the equilibrium method")
    grid: dict[str, Any] | None = None
    if args.grid is not None:
        grid = {}
        for text in args.grid:
            try:
                name, spec = parse_param(text)
            except InputError as exc:
                raise InputError("--grid", str(exc).split(": ", 1)[1]) from None
            if isinstance(spec, tuple) and len(spec) == 2:
                raise InputError("--grid", f"{name}: expected NAME=LO:HI:N or NAME=V1,V2,...")
            grid[name] = list(spec) if isinstance(spec, list) else _axis(spec)
    options = gf.options_for("equilibrium")
    sweep_dir = None if args.out is None else args.out / "samples"
    try:
        with executor_from_args(args) as executor:
            res = robustness(
                gf.grasp,
                dists,
                directions,
                threshold,
                args.samples,
                args.seed,
                confidence=args.confidence,
                executor=executor,
                out=sweep_dir,
                resume=args.resume,
                options=options,
                first_order=not args.no_first_order,
                progress=not args.no_progress,
            )
            rmap = None
            if grid is not None:
                rmap = robust_sweep(
                    gf.grasp,
                    grid,
                    dists,
                    directions,
                    threshold,
                    args.samples,
                    args.seed,
                    executor=executor,
                    out=None if args.out is None else args.out / "grid",
                    resume=args.resume,
                    options=options,
                    progress=not args.no_progress,
                )
    except OutputError as exc:  # the library names its argument: say the option
        if exc.field != "out":
            raise
        raise OutputError("--out", exc.path, str(exc).split(": ", 1)[1]) from None
    payload = res.to_dict()
    if rmap is not None:
        payload["grid"] = {
            "names": list(rmap.names),
            "axes": [a.tolist() for a in rmap.axes],
            "probability_all_directions": rmap.probability_all.tolist(),
        }
    if args.json == "-":
        print(json.dumps(payload, indent=1))
        return 0
    _print(res, sys.stdout)
    files: list[str] = []
    if args.out is not None:
        atomic_write_text(args.out / "robust.json", json.dumps(payload, indent=1) + "\n", "--out")
        files.append("robust.json")
        try:
            from ..viz.robust_plots import save_robust_figures
        except ImportError:
            print('figures skipped: matplotlib is missing (pip install "pingrasp[plots]")')
        else:
            files += [p.name for p in save_robust_figures(res, rmap, args.out)]
        print(f"wrote {', '.join(files)} in {args.out} (samples in {sweep_dir})")
    if args.json is not None:
        atomic_write_text(args.json, json.dumps(payload, indent=1) + "\n", "--json")
        print(f"wrote {args.json}")
    return 0


def _axis(spec: tuple[float, ...]) -> list[float]:
    lo, hi, n = spec
    return [float(x) for x in np.linspace(lo, hi, int(n))]


def _print(res: Any, out: Any) -> None:
    n = res.samples.shape[0]
    dists = ", ".join(str(d) for d in res.distributions)
    print(
        f"{n} samples (scrambled Sobol, seed {res.seed}) of {dists}; threshold "
        f"{res.threshold:g} N; {100 * res.confidence:g} % intervals (probability: Wilson; "
        "mean: CLT)",
        file=out,
    )
    rows = []
    for d in res.directions:
        fo = d.first_order
        lo, hi = d.interval
        mlo, mhi = d.mean_interval
        rows.append(
            [
                format_vector(d.direction),
                f"{d.probability:.3f} [{lo:.3f}, {hi:.3f}]",
                f"{d.mean:.4g} [{mlo:.4g}, {mhi:.4g}]",
                f"{d.std:.3g}",
                " / ".join(f"{q:.4g}" for q in d.quantiles),
                str(d.failed),
                "-" if fo is None else f"{fo.probability:.3f}",
                "-" if fo is None else f"{fo.mean:.4g} ± {fo.std:.3g}",
                "" if d.nominal is None or fo is not None else str(d.nominal.reason),
            ]
        )
    header = [
        "direction",
        "P(alpha >= T)",
        "mean alpha [N]",
        "sd [N]",
        "5/50/95 % [N]",
        "failed",
        "P first order",
        "first order [N]",
        "note",
    ]
    print_table(header, rows, out)
    print(f"all directions held: P = {res.probability_all:.3f}", file=out)
