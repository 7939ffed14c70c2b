"""The ``pingrasp sweep`` and ``pingrasp optimise`` commands: grasp selection from a file.

Usage::

    pingrasp sweep GRASP --param NAME=LO:HI:N ... --out DIR
                   [--design grid|sobol|halton|random --samples K --seed S]
                   [--threshold T] [--task TASK.toml | --direction C ...]
                   [--method M] [--jobs N] [--chunksize C] [--dask ADDRESS] [--resume]
                   [--metric NAME [NAME ...]] [--edges N] [--torque-scale L]
                   [--max-points N]
    pingrasp optimise GRASP --param NAME=LO:HI ... [--task TASK.toml | --direction C ...]
                   [--objective worst|margin|energy|METRIC] [--threshold T] [--method M]
                   [--samples K] [--seed S] [--starts N] [--local nelder-mead|powell|gradient|slsqp]
                   [--maxfev N] [--jobs N] [--dask ADDRESS] [--out FILE.json]
                   [--save-grasp FILE.toml]

``GRASP`` is a TOML grasp file or a shipped example (``paper_planar``); the parameter
names are those of :mod:`pingrasp.design.parameters` (``gain``, ``gain.<finger>``,
``gain.<joint>``, ``contact.<finger>.<param>``, ``compliance``, ``squeeze``, ``mu``...).
``--param`` takes ``NAME=LO:HI:N`` (a grid axis of N values), ``NAME=V1,V2,...`` (grid
values) or ``NAME=LO:HI`` (bounds of a sampled design or of the optimiser). The
directions are the task's (``--task``: its distinct disturbance directions, and its weight
as the base load), else the grasp file's ``[analysis]`` directions plus ``--direction``,
else the default directions. ``--jobs 1`` runs in this process; ``--dask ADDRESS`` runs on
a Dask cluster (``pip install distributed``).

``pingrasp sweep`` writes into ``DIR``: ``rows.csv`` (one row per point and direction,
appended as chunks complete), ``sweep.json`` (metadata), ``results.npz`` and
``results.json`` (the whole table), and for two parameters ``admissible.png`` and
``worst_alpha.png`` (and ``quality_maps.png``, ε beside the worst alpha_max, when
``--metric`` names an ε). ``--metric`` adds quality-metric columns of
:mod:`pingrasp.quality` (:mod:`pingrasp.design.sweep_quality`). Ctrl-C keeps the
finished rows (exit 130); ``--resume`` continues from ``DIR/rows.csv`` when the command
describes the same sweep (the same grasp and task files, parameters, design, seed,
directions, method, options and metrics).

:func:`register` adds both commands to the ``pingrasp`` parser.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
from collections.abc import Iterator, Sequence
from concurrent.futures import Executor
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..exceptions import InputError, OutputError
from ..io.atomic import atomic_write_text
from .common import positive_int, whole_number

Array = NDArray[np.float64]

_DESIGNS = ("grid", "sobol", "halton", "random")
_METHODS = ("equilibrium", "incremental", "linear")
_SEED = whole_number(0, "an integer seed", "a seed >= 0")


def register(subparsers: Any) -> list[argparse.ArgumentParser]:
    """Add ``sweep`` and ``optimise`` (alias ``optimize``) to a parser's subparsers.

    Each handler is stored as the ``func`` default, ``args.func(args) -> int``.

    Returns:
        The two parsers.
    """
    sweep: argparse.ArgumentParser = subparsers.add_parser(
        "sweep",
        help="alpha_max over a design of grasp parameters (admissible sets S_d, S*)",
        description=(
            "Sweep grasp parameters of a grasp file over a grid or a Sobol / Halton / "
            "random design; for every point and direction the largest disturbance "
            "alpha_max, its mode and energy, in DIR/rows.csv (appended as it runs), "
            "DIR/results.npz and DIR/results.json; the sets S_d = {alpha_max(d) >= T} "
            "and S* drawn for two parameters."
        ),
    )
    add_common_options(sweep)
    sweep.add_argument(
        "--param",
        action="append",
        required=True,
        metavar="NAME=LO:HI:N",
        help="a parameter: NAME=LO:HI:N (grid), NAME=V1,V2,... (grid values) or "
        "NAME=LO:HI (sampled design); repeatable",
    )
    sweep.add_argument("--design", choices=_DESIGNS, default="grid", help="default: grid")
    sweep.add_argument("--samples", type=positive_int, metavar="K", help="sampled points")
    sweep.add_argument("--seed", type=_SEED, default=0, metavar="S", help="default: 0")
    sweep.add_argument(
        "--chunksize", type=positive_int, metavar="C", help="points per task (default: auto)"
    )
    sweep.add_argument("--out", required=True, type=Path, metavar="DIR", help="output folder")
    sweep.add_argument("--resume", action="store_true", help="continue the sweep in DIR")
    sweep.add_argument(
        "--metric",
        nargs="+",
        metavar="NAME",
        help="quality metrics as extra columns (pingrasp quality's names; classical ones "
        "once per point)",
    )
    sweep.add_argument(
        "--edges", type=positive_int, metavar="N", help="edges of each spatial friction cone (8)"
    )
    sweep.add_argument(
        "--torque-scale",
        type=float,
        metavar="L",
        help="the metrics' torque scale [m] (default: the object's bounding radius)",
    )
    sweep.add_argument(
        "--max-points",
        type=positive_int,
        default=None,
        metavar="N",
        help="largest design accepted (default: 1000000 points)",
    )
    sweep.set_defaults(func=cmd_sweep)

    opt: argparse.ArgumentParser = subparsers.add_parser(
        "optimise",
        aliases=["optimize"],
        help="the grasp parameters that best hold the task's disturbances",
        description=(
            "Maximise the worst-direction alpha_max (or the margin over the threshold, "
            "or the minimum destabilising energy) over grasp parameters within bounds: a "
            "seeded Sobol design, then bounded Nelder-Mead (or Powell) from its best "
            "points; the optimum is checked by a direct solve."
        ),
    )
    add_common_options(opt)
    opt.add_argument(
        "--param",
        action="append",
        required=True,
        metavar="NAME=LO:HI",
        help="a parameter and its bounds; repeatable",
    )
    opt.add_argument(
        "--objective",
        default="worst",
        metavar="NAME",
        help="worst (default), margin, energy, or a quality metric (epsilon_l1, "
        "sigma_min_G, pcr, ...: pingrasp quality's numeric classical metrics)",
    )
    opt.add_argument(
        "--edges", type=positive_int, metavar="N", help="edges of each spatial friction cone (8)"
    )
    opt.add_argument(
        "--torque-scale",
        type=float,
        metavar="L",
        help="the metric objective's torque scale [m] (default: the object's bounding radius)",
    )
    opt.add_argument("--samples", type=positive_int, default=32, help="design points (32)")
    opt.add_argument("--seed", type=_SEED, default=0, help="design seed (0)")
    opt.add_argument("--starts", type=positive_int, default=2, help="local searches (2)")
    opt.add_argument(
        "--local",
        choices=("nelder-mead", "powell", "gradient", "slsqp"),
        default="nelder-mead",
        help="local method (gradient, slsqp: with the sensitivities of alpha_max)",
    )
    opt.add_argument(
        "--maxfev", type=positive_int, default=120, help="evaluations per local search (120)"
    )
    opt.add_argument("--out", type=Path, metavar="FILE", help="write the result as JSON")
    opt.add_argument(
        "--save-grasp", type=Path, metavar="FILE", help="write the optimum as a grasp file"
    )
    opt.set_defaults(func=cmd_optimise)
    return [sweep, opt]


def add_common_options(p: argparse.ArgumentParser) -> None:
    """Options every selection command shares: grasp, task, directions, threshold, method, jobs."""
    p.add_argument("grasp", metavar="GRASP", help="a TOML grasp file, or a shipped example name")
    p.add_argument(
        "--task", type=Path, metavar="TASK", help="a task file (TOML; examples/paper_task.toml)"
    )
    p.add_argument(
        "--direction",
        action="append",
        nargs="+",
        type=float,
        metavar="C",
        help="a disturbance direction (Fx Fy Mz planar, or 6 components); repeatable; added "
        "to the grasp file's (not with --task)",
    )
    p.add_argument(
        "--threshold",
        type=float,
        metavar="T",
        help="required alpha_max [N] (default: the task file's, else 0.7)",
    )
    p.add_argument(
        "--method",
        choices=_METHODS,
        help="stability method (default: the file's, else equilibrium)",
    )
    p.add_argument("--jobs", type=positive_int, metavar="N", help="worker processes (1: serial)")
    p.add_argument("--dask", metavar="ADDRESS", help="run on the Dask scheduler at ADDRESS")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


# ------------------------------------------------------------------------- parsing
def parse_param(text: str) -> tuple[str, tuple[float, ...] | list[float]]:
    """``NAME=LO:HI[:N]`` → (name, (lo, hi[, n])); ``NAME=V1,V2,...`` → (name, [values]).

    Raises:
        InputError: (field ``--param``) a malformed specification.
    """
    name, sep, spec = text.partition("=")
    name = name.strip()
    if not sep or not name or not spec.strip():
        raise InputError("--param", f"expected NAME=LO:HI:N or NAME=LO:HI, got {text!r}")
    try:
        if ":" in spec:
            parts = spec.split(":")
            if len(parts) not in (2, 3):
                raise ValueError
            lo, hi = float(parts[0]), float(parts[1])
            if len(parts) == 3:
                n = int(parts[2])
                if n < 1:
                    raise ValueError
                return name, (lo, hi, n)
            return name, (lo, hi)
        values = [float(v) for v in spec.split(",") if v.strip()]
        if not values:
            raise ValueError
        return name, values
    except ValueError:
        raise InputError(
            "--param",
            f"{name}: expected LO:HI:N (N >= 1 grid values), LO:HI or V1,V2,..., got {spec!r}",
        ) from None


def build_design(
    specs: Sequence[str],
    kind: str,
    samples: int | None,
    seed: int,
    max_points: int | None = None,
) -> Any:
    """The :class:`~pingrasp.design.designs.Design` of the ``--param`` options.

    Args:
        specs: the ``--param`` texts.
        kind: the ``--design`` kind.
        samples: ``--samples``.
        seed: ``--seed``.
        max_points: ``--max-points`` (None: ``designs.MAX_DESIGN_POINTS``).

    Raises:
        InputError: a parameter twice, a form that does not fit the design kind, a design
            of more than ``max_points`` points (checked before any point is made).
    """
    from ..design.designs import MAX_DESIGN_POINTS, check_design_size

    limit = MAX_DESIGN_POINTS if max_points is None else max_points
    try:
        return _build_design(specs, kind, samples, seed, limit, check_design_size)
    except InputError as exc:
        if exc.field not in ("design", "samples"):
            raise
        body = str(exc).split(": ", 1)[1].replace("max_points / --max-points", "--max-points")
        field = "--samples" if exc.field == "samples" else "--param"
        raise InputError(field, body) from None


def _build_design(
    specs: Sequence[str], kind: str, samples: int | None, seed: int, limit: int, check: Any
) -> Any:
    from ..design.designs import Design

    parsed = [parse_param(s) for s in specs]
    names = [n for n, _ in parsed]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError("--param", f"{dup[0]} is given twice")
    if kind == "grid":
        if samples is not None:
            raise InputError("--samples", "is for a sampled design (--design sobol|halton|random)")
        sizes = [
            len(s) if isinstance(s, list) else int(s[2]) if len(s) == 3 else 1 for _, s in parsed
        ]
        check(math.prod(sizes), limit)  # before np.linspace allocates anything
        axes: dict[str, Any] = {}
        for name, spec in parsed:
            if isinstance(spec, list):
                axes[name] = np.asarray(spec, dtype=float)
            elif len(spec) == 3:
                lo, hi, n = spec
                if n == 1 and lo != hi:
                    raise InputError("--param", f"{name}: one value needs LO == HI")
                axes[name] = np.linspace(lo, hi, int(n))
            else:
                raise InputError(
                    "--param", f"{name}: a grid needs LO:HI:N (or V1,V2,...), got LO:HI"
                )
        bounds_given = all(not isinstance(s, list) and len(s) == 3 for _, s in parsed)
        if bounds_given:
            return Design.from_bounds({n: s for n, s in parsed}, max_points=limit)
        return Design.grid(axes, max_points=limit)
    if samples is None:
        raise InputError("--samples", f"a {kind} design needs --samples K")
    bounds: dict[str, tuple[float, float]] = {}
    for name, spec in parsed:
        if isinstance(spec, list) or len(spec) != 2:
            raise InputError("--param", f"{name}: a {kind} design takes NAME=LO:HI")
        bounds[name] = (spec[0], spec[1])
    return Design.from_bounds(bounds, kind, samples, seed, max_points=limit)


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def sweep_inputs(
    args: argparse.Namespace,
) -> tuple[Any, Any, Array | Any, float, str, dict[str, Any]]:
    """(grasp file, task file or None, directions or Task, threshold, method, metadata)."""
    from ..design.task_file import load_task_file
    from ..io.grasp_reader import load_grasp_file, resolve_grasp_path
    from ..stability import default_directions

    gf = load_grasp_file(args.grasp)
    meta: dict[str, Any] = {"grasp_sha256": _sha256(resolve_grasp_path(args.grasp))}
    method = args.method or gf.method
    task_file = None
    if args.task is not None:
        if args.direction:
            raise InputError(
                "--direction", "the directions come from --task; give one or the other"
            )
        task_file = load_task_file(args.task)
        meta["task_sha256"] = _sha256(task_file.path or args.task)
        directions: Any = task_file.task
    else:
        dirs = (
            [np.asarray(d, dtype=float) for d in gf.directions] if gf.directions is not None else []
        )
        dirs += [np.asarray(d, dtype=float) for d in args.direction or []]
        if not dirs:
            dirs = [np.asarray(d, dtype=float) for d in default_directions(gf.grasp)]
        sizes = {d.size for d in dirs}
        if len(sizes) != 1:
            raise InputError("--direction", "every direction needs the same number of components")
        directions = np.array(dirs)
    if args.threshold is not None:
        threshold = float(args.threshold)
    elif task_file is not None and task_file.threshold is not None:
        threshold = task_file.threshold
    else:
        threshold = 0.7
    if not (np.isfinite(threshold) and threshold >= 0):
        raise InputError("--threshold", f"expected a force >= 0 N, got {threshold}")
    return gf, task_file, directions, threshold, method, meta


@contextmanager
def executor_from_args(args: argparse.Namespace) -> Iterator[Executor | None]:
    """The executor of ``--jobs`` / ``--dask`` (None: the library's default pool)."""
    from ..design.executors import SerialExecutor, process_pool

    if args.dask is not None:
        if args.jobs is not None:
            raise InputError("--jobs", "the Dask cluster decides the workers; drop --jobs")
        try:
            from distributed import Client
        except ImportError:
            raise InputError(
                "--dask", 'needs the distributed package: pip install "pingrasp[dask]"'
            ) from None
        try:
            client = Client(args.dask, timeout=10)
        except OSError as exc:
            raise InputError(
                "--dask", f"cannot reach the scheduler at {args.dask}: {exc}"
            ) from None
        try:
            yield client.get_executor()
        finally:
            client.close()
        return
    if args.jobs == 1:
        yield SerialExecutor()
    elif args.jobs is None:
        yield None
    else:
        pool = process_pool(args.jobs)  # workers exit if this process is killed
        try:
            yield pool
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


# ------------------------------------------------------------------------- commands
def cmd_sweep(args: argparse.Namespace) -> int:
    """``pingrasp sweep``: run (or resume) a sweep into ``--out``."""
    from ..design.parameters import Parameterisation
    from ..design.sweep import DEFAULT_FALLBACKS, SweepInterrupted, sweep

    gf, _, directions, threshold, method, meta = sweep_inputs(args)
    quality_kw = _quality_options(args)
    design = build_design(args.param, args.design, args.samples, args.seed, args.max_points)
    build = Parameterisation(gf.grasp, design.names)
    with executor_from_args(args) as executor:
        try:
            res = sweep(
                build,
                design,
                directions,
                method,
                threshold,
                executor,
                args.chunksize,
                options=gf.options_for(method),
                fallback_options=DEFAULT_FALLBACKS[method],
                progress=not args.no_progress,
                description=f"sweep {gf.grasp.name}",
                out=args.out,
                resume=args.resume,
                metadata=meta,
                **quality_kw,
            )
        except SweepInterrupted as exc:
            print(f"pingrasp: {exc}", file=sys.stderr)
            return 130
        except OutputError as exc:  # the library names its argument: say the option
            if exc.field != "out":
                raise
            raise OutputError("--out", exc.path, str(exc).split(": ", 1)[1]) from None
    _print_sweep(res, args.out)
    return 0


def _quality_options(args: argparse.Namespace) -> dict[str, Any]:
    """``metrics``, ``edges``, ``torque_scale`` of ``sweep`` from ``--metric`` & co."""
    from ..exceptions import UnknownNameError
    from ..quality import DEFAULT_EDGES, MAX_EDGES, METRICS

    for name in args.metric or []:
        if name not in METRICS:
            raise UnknownNameError("--metric", name, METRICS, what="metric")
    edges = DEFAULT_EDGES if args.edges is None else args.edges
    if not 3 <= edges <= MAX_EDGES:
        raise InputError("--edges", f"expected 3 to {MAX_EDGES} cone edges, got {edges}")
    scale = args.torque_scale
    if scale is not None and not (np.isfinite(scale) and scale > 0):
        raise InputError("--torque-scale", f"expected a length > 0 m, got {scale}")
    return {"metrics": args.metric, "edges": edges, "torque_scale": scale}


def _print_sweep(res: Any, out: Path) -> None:
    k = res.n_directions
    print(
        f"swept {res.n_points} points x {k} directions ({res.method}) in {res.elapsed:.1f} s; "
        f"threshold {res.threshold:g} N"
    )
    print("rows per mode: " + ", ".join(f"{m} {n}" for m, n in res.mode_counts().items()))
    adm = res.admissible()
    per_dir = adm.reshape(-1, k).sum(axis=0)
    print(
        f"reachable points {int(res.reachable().sum())}, failing at rest "
        f"{int(res.failed_at_rest().sum())}; S_d sizes {per_dir.tolist()}; "
        f"S* {int(res.admissible_all().sum())} points"
    )
    best = res.best(1)
    if best:
        params = ", ".join(f"{n} = {v:.6g}" for n, v in best[0]["params"].items())
        print(f"best worst-direction alpha_max: {best[0]['worst']:.6g} N at {params}")
    for name in res.metrics:
        col = res.metric(name)
        ok = col[np.isfinite(col)]
        if ok.size:
            print(f"{name}: {ok.min():.6g} to {ok.max():.6g} over {ok.size} points")
        else:
            print(f"{name}: not computed at any point")
    files = ["rows.csv", "results.npz", "results.json"]
    if len(res.names) == 2:
        try:
            from ..viz.selection_plots import save_figures
        except ImportError:
            print('figures skipped: matplotlib is missing (pip install "pingrasp[plots]")')
        else:
            files += [p.name for p in save_figures(res, out)]
            from ..viz.quality_plots import sweep_metric_maps

            maps = sweep_metric_maps(res, out / "quality_maps.png")
            files += [maps.name] if maps is not None else []
    print(f"wrote {', '.join(files)} in {out}")


def cmd_optimise(args: argparse.Namespace) -> int:
    """``pingrasp optimise``: the best grasp parameters within bounds."""
    from ..design.optimise import METRIC_OBJECTIVES, OBJECTIVES, optimise
    from ..design.parameters import Parameterisation
    from ..design.sweep import DEFAULT_FALLBACKS
    from ..exceptions import UnknownNameError
    from ..io.grasp_writer import dump_grasp
    from ..quality import UNITS

    if args.objective not in OBJECTIVES + METRIC_OBJECTIVES:
        raise UnknownNameError(
            "--objective", args.objective, OBJECTIVES + METRIC_OBJECTIVES, what="objective"
        )
    args.metric = [args.objective] if args.objective in METRIC_OBJECTIVES else None
    quality_kw = _quality_options(args)
    gf, _, directions, threshold, method, _ = sweep_inputs(args)
    bounds: dict[str, tuple[float, float]] = {}
    for text in args.param:
        name, spec = parse_param(text)
        if isinstance(spec, list) or len(spec) != 2:
            raise InputError("--param", f"{name}: the optimiser takes NAME=LO:HI")
        if name in bounds:
            raise InputError("--param", f"{name} is given twice")
        bounds[name] = (spec[0], spec[1])
    build = Parameterisation(gf.grasp, list(bounds))
    with executor_from_args(args) as executor:
        res = optimise(
            build,
            bounds,
            directions,
            args.objective,
            method,
            threshold,
            options=gf.options_for(method),
            fallback_options=DEFAULT_FALLBACKS[method],
            samples=args.samples,
            seed=args.seed,
            starts=args.starts,
            local=args.local,
            maxfev=args.maxfev,
            edges=quality_kw["edges"],
            torque_scale=quality_kw["torque_scale"],
            executor=executor,
            progress=not args.no_progress,
        )
    unit = {"energy": "J", "worst": "N", "margin": "N"}.get(res.objective)
    unit = unit or UNITS[res.objective]
    print(f"optimum ({res.objective}, {res.method}): {res.value:.6g} {unit}")
    for n, v in res.params.items():
        print(f"  {n} = {v:.6g}")
    if res.base_value is not None:
        print(f"base grasp: {res.base_value:.6g} {unit}")
    print("per direction (a direct solve on the optimum):")
    for r in res.results:
        comps = ", ".join(f"{c:+.3f}" for c in r.direction)
        print(f"  ({comps}): alpha_max {r.alpha_max:.6f} N, {r.mode}")
    print(
        f"worst-direction alpha_max {res.worst_alpha:.6g} N; {res.evaluations} grasps, "
        f"{res.solves} stability solves, {res.elapsed:.1f} s"
    )
    if args.out is not None:
        atomic_write_text(args.out, json.dumps(res.to_dict(), indent=1) + "\n", "--out")
        print(f"wrote {args.out}")
    if args.save_grasp is not None:
        dump_grasp(
            res.grasp,
            args.save_grasp,
            directions=res.directions,
            method=method,
            option="--save-grasp",
        )
        print(f"wrote {args.save_grasp}")
    return 0
