"""Grasp selection: sweep grasp parameters and find where a task's disturbances are held.

:func:`sweep` evaluates the largest disturbance ``alpha_max`` for every point of a
:class:`Design` (a Cartesian grid, or a Sobol / Halton / random sample within bounds) and
every disturbance direction, on any :class:`concurrent.futures.Executor`. The grasp of a
point is built by a *build* function, parameters (a dict) → :class:`~pingrasp.Grasp`;
:class:`pingrasp.design.parameters.Parameterisation` is the general one (gains, contact points,
compliance, squeeze, μ of any grasp). The directions come as an array or from a
:class:`~pingrasp.design.task.Task` (its distinct disturbance directions, and its weight as the
base load). A point is *admissible* for a direction when its ``alpha_max`` reaches the
threshold (the paper's set ``S_dk``, Section IV.D); :meth:`SweepResult.admissible_all` is
their intersection ``S*``.

Nothing fails silently: a grasp the hand cannot reach (:class:`~pingrasp.IKError` while
building) is a row with mode ``"unreachable"``; another error while building (a
degenerate grasp, bad contacts, an out-of-range value) is ``"invalid_grasp"``; a solver
that does not converge even with the fallback options is ``"solver_error"``; the solver's
own modes (``"unstable_at_rest"``, ``"base_load_not_held"``, ``"slip"``...) are kept as
they are. The message of an error is kept in the row.

Execution. The points are split into chunks, each chunk one task for the executor, run by
the module-level worker :func:`evaluate_points`. The build function is pickled once; each
worker process (thread) unpickles it once per sweep and keeps it, with its caches (the
hand, the IK of contact placements), for every chunk it runs. The build function must be
picklable for a process pool or a Dask cluster (a module-level function, a
:func:`functools.partial` of one, a :class:`~pingrasp.design.parameters.Parameterisation`; never
a lambda or a closure). One solver per grasp (:func:`~pingrasp.stability.make_solver`)
checks the rest state and settles the base load once for all directions. Rows come back
sorted by point and direction, so the result does not depend on the executor or the
chunking.

Output and interruption. With ``out=DIR``, rows are appended to ``DIR/rows.csv`` as chunks
complete (``DIR/sweep.json`` holds the sweep's metadata); at the end the file is rewritten
sorted and ``DIR/results.npz`` and ``DIR/results.json`` are written
(:meth:`SweepResult.save`). Ctrl-C cancels the pending chunks, keeps the finished rows and
raises :class:`SweepInterrupted`; ``resume=True`` continues from ``DIR/rows.csv``, skipping
the points already there, after checking that ``DIR/sweep.json`` describes the same sweep.
"""

from __future__ import annotations

import functools
import hashlib
import io
import itertools
import json
import math
import os
import pickle
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import (
    FIRST_COMPLETED,
    Executor,
    Future,
    wait,
)
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..constants import FAILED_AT_REST
from ..exceptions import DegenerateGraspError, IKError, InputError, SolverError, UnknownNameError
from ..io.atomic import atomic_write_bytes, atomic_write_text, make_folder
from ..io.sweep_store import (
    FILE_FORMAT,
    JSON_FILE,
    META_FILE,
    NPZ_FILE,
    ROWS_FILE,
    SweepRow,
    _comparable,
    _RowWriter,
    _write_meta,
    plain,
    read_rows,
    write_rows,
)
from ..model.grasp import Grasp
from ..quality import DEFAULT_EDGES
from ..stability import (
    METHODS,
    IncrementalOptions,
    Solver,
    StabilityResult,
    direction_6d,
    make_solver,
    solve_grasps,
)
from .designs import Design
from .executors import (
    CHUNKS_PER_WORKER,
    MAX_CHUNK,
    SerialExecutor,
    T,
    executor_workers,
    process_pool,
)
from .sweep_quality import QualityColumns, quality_columns, with_metrics
from .task import Task

Array = NDArray[np.float64]

#: Options tried in turn when a solver does not converge, per method (as the paper's
#: reproduction uses them; the CLI passes them as ``fallback_options``).
DEFAULT_FALLBACKS: dict[str, tuple[dict[str, float], ...]] = {
    "equilibrium": ({"tol": 1e-6}, {"step": 0.05}, {"tol": 1e-6, "step": 0.05}),
    "incremental": (),
    "linear": (),
}

__all__ = [
    "DEFAULT_FALLBACKS",
    "SweepInterrupted",
    "SweepResult",
    "build_grasp",
    "build_payload",
    "evaluate_points",
    "sweep",
]


class SweepInterrupted(KeyboardInterrupt):
    """A sweep stopped by Ctrl-C; the finished rows are kept.

    Attributes:
        result: the rows finished so far (``complete`` is False).
        rows_kept: how many rows that is.
        rows_total: how many the whole sweep has.
        path: the rows file they are in (None without ``out``).
    """

    def __init__(self, result: SweepResult, rows_total: int, path: Path | None) -> None:
        self.result = result
        self.rows_kept = len(result.rows)
        self.rows_total = rows_total
        self.path = path
        where = f" in {path}" if path is not None else ""
        super().__init__(
            f"sweep interrupted: kept {self.rows_kept} of {rows_total} rows{where}"
            + ("; continue with resume=True (--resume)" if path is not None else "")
        )


# ====================================================================== result
@dataclass(frozen=True)
class SweepResult:
    """All rows of a sweep, with the design to reshape them.

    Attributes:
        names: parameter names, in order.
        axes: grid values per parameter, one 1D array each (empty for a sampled design).
        directions: the directions, shape (k, w).
        method: the stability method.
        threshold: admissibility threshold on ``alpha_max`` [N].
        options: solver options used (and ``fallback_options``).
        rows: one per point and direction, sorted by (point, direction).
        elapsed: wall-clock time of the sweep [s] (not compared).
        design: the design (None for results built by hand).
        complete: False for the rows kept from an interrupted sweep.
        metrics: the quality metric columns of the rows (``sweep(..., metrics=...)``).
    """

    names: tuple[str, ...]
    axes: tuple[NDArray[Any], ...]
    directions: Array
    method: str
    threshold: float
    options: dict[str, Any]
    rows: tuple[SweepRow, ...]
    elapsed: float = field(default=0.0, compare=False)
    design: Design | None = field(default=None, compare=False)
    complete: bool = True
    metrics: tuple[str, ...] = ()

    @property
    def shape(self) -> tuple[int, ...]:
        """Grid shape (one length per parameter), or ``(N,)`` for a sampled design."""
        if self.axes:
            return tuple(len(a) for a in self.axes)
        return (len(self.rows) // max(self.n_directions, 1),)

    @property
    def n_directions(self) -> int:
        """Number of directions k."""
        return int(self.directions.shape[0])

    @property
    def n_points(self) -> int:
        """Number of points."""
        return int(np.prod(self.shape))

    def _field(self, get: Callable[[SweepRow], Any], dtype: Any) -> NDArray[Any]:
        if not self.complete:
            raise InputError("result", "an interrupted sweep's rows do not fill the design")
        out = np.array([get(r) for r in self.rows], dtype=dtype)
        return out.reshape(*self.shape, self.n_directions)

    def values(self) -> Array:
        """Parameter values of each point, shape (*shape, p)."""
        first = self.rows[:: max(self.n_directions, 1)]
        vals = np.array([[float(v) for _, v in r.params] for r in first], dtype=float)
        return vals.reshape(*self.shape, len(self.names))

    def alpha(self) -> Array:
        """``alpha_max`` [N], shape (*shape, k) (NaN where not analysed)."""
        return self._field(lambda r: r.alpha_max, float)

    def energy(self) -> Array:
        """Energy at the limit [J], shape (*shape, k)."""
        return self._field(lambda r: r.energy, float)

    def modes(self) -> NDArray[np.object_]:
        """Row modes, shape (*shape, k), dtype object."""
        return self._field(lambda r: r.mode, object)

    def reachable(self) -> NDArray[np.bool_]:
        """Points the hand can reach, shape (*shape,)."""
        return np.asarray(np.all(self.modes() != "unreachable", axis=-1))

    def failed_at_rest(self) -> NDArray[np.bool_]:
        """Points whose grasp fails with no disturbance (any direction), (*shape,)."""
        return np.asarray(np.any(np.isin(self.modes(), FAILED_AT_REST), axis=-1))

    def errors(self) -> NDArray[np.bool_]:
        """Rows not analysed for another reason than reach, shape (*shape, k)."""
        return np.asarray(np.isin(self.modes(), ("invalid_grasp", "solver_error")))

    def admissible(self, threshold: float | None = None) -> NDArray[np.bool_]:
        """The sets ``S_dk``: ``alpha_max >= threshold`` per point and direction, (*shape, k).

        Args:
            threshold: [N]; default: the sweep's.
        """
        thr = self.threshold if threshold is None else float(threshold)
        return self._field(lambda r: r.admissible(thr), bool)

    def admissible_all(self, threshold: float | None = None) -> NDArray[np.bool_]:
        """The set ``S*``: admissible for every direction, shape (*shape,)."""
        return np.asarray(np.all(self.admissible(threshold), axis=-1))

    def worst(self) -> Array:
        """The smallest ``alpha_max`` over the directions per point [N], (*shape,).

        NaN where some direction was not analysed.
        """
        return np.asarray(np.min(self.alpha(), axis=-1))

    def metric(self, name: str) -> Array:
        """A quality metric column per point, shape (*shape,) (NaN where not computed).

        Raises:
            UnknownNameError: ``name`` is not one of the sweep's :attr:`metrics`.
        """
        if name not in self.metrics:
            raise UnknownNameError("metric", name, list(self.metrics), what="metric of this sweep")
        col = self._field(lambda r: _metric_float(dict(r.metrics).get(name)), float)
        return np.asarray(col[..., 0])

    def best(self, n: int = 1) -> list[dict[str, Any]]:
        """The ``n`` points with the largest :meth:`worst` (analysed points only).

        Returns:
            Dicts ``{"point", "params", "worst"}``, best first (ties: lower point first).
        """
        worst = self.worst().ravel()
        order = sorted(
            (i for i in range(worst.size) if math.isfinite(worst[i])),
            key=lambda i: (-worst[i], i),
        )
        k = max(self.n_directions, 1)
        return [
            {"point": i, "params": self.rows[i * k].param_dict, "worst": float(worst[i])}
            for i in order[:n]
        ]

    def mode_counts(self) -> dict[str, int]:
        """How many rows have each mode."""
        out: dict[str, int] = {}
        for r in self.rows:
            out[r.mode] = out.get(r.mode, 0) + 1
        return dict(sorted(out.items()))

    def table(self) -> list[dict[str, Any]]:
        """One dict per row: parameters, direction, alpha_max, mode, energy, ..."""
        return [r.to_dict() for r in self.rows]

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly summary: design, directions, options and the rows."""
        return {
            "names": list(self.names),
            "axes": [[plain(v) for v in a] for a in self.axes],
            "design": self.design.to_dict() if self.design is not None else None,
            "directions": self.directions.tolist(),
            "method": self.method,
            "threshold": self.threshold,
            "options": {k: plain(v) for k, v in self.options.items()},
            "elapsed_s": self.elapsed,
            "complete": self.complete,
            "modes": self.mode_counts(),
            "rows": self.table(),
        }

    def arrays(self) -> dict[str, NDArray[Any]]:
        """The result as arrays (what :meth:`save` puts in the ``.npz`` bundle).

        Keys: ``names`` (p,), ``values`` (*shape, p), ``directions`` (k, w), ``alpha``,
        ``energy``, ``energy_paper`` (*shape, k) [N, J]; ``mode``, ``limiting_contact``,
        ``message`` (*shape, k) strings; ``attempt`` (*shape, k); ``position``
        (*shape, k, 3) [m]; ``admissible`` (*shape, k) and ``admissible_all`` (*shape,)
        at the sweep's threshold; ``threshold``, ``method``; ``axis_<i>`` for a grid.
        """
        out: dict[str, NDArray[Any]] = {
            "names": np.array(self.names, dtype=str),
            "values": self.values(),
            "directions": np.asarray(self.directions, dtype=float),
            "alpha": self.alpha(),
            "energy": self.energy(),
            "energy_paper": self._field(lambda r: r.energy_paper, float),
            "mode": self._field(lambda r: r.mode, str),
            "limiting_contact": self._field(lambda r: r.limiting_contact or "", str),
            "message": self._field(lambda r: r.message, str),
            "attempt": self._field(lambda r: r.attempt, int),
            "position": np.array([r.position for r in self.rows], dtype=float).reshape(
                *self.shape, self.n_directions, 3
            ),
            "admissible": self.admissible(),
            "admissible_all": self.admissible_all(),
            "threshold": np.array(self.threshold),
            "method": np.array(self.method),
        }
        for i, a in enumerate(self.axes):
            out[f"axis_{i}"] = np.asarray(a)
        for name in self.metrics:
            out[f"metric_{name}"] = self.metric(name)
        return out

    def save(self, folder: str | os.PathLike[str]) -> dict[str, Path]:
        """Write ``rows.csv``, ``results.npz`` and ``results.json`` into ``folder``.

        Returns:
            ``{"csv": ..., "npz": ..., "json": ...}`` paths.
        """
        out = Path(folder)
        make_folder(out, "out")
        paths = {"csv": write_rows(out / ROWS_FILE, self.names, self.rows, self.metrics)}
        if self.complete:
            paths["npz"] = out / NPZ_FILE
            buffer = io.BytesIO()  # written whole, then moved in place (io.atomic)
            np.savez_compressed(buffer, **self.arrays())  # type: ignore[arg-type]
            atomic_write_bytes(paths["npz"], buffer.getvalue(), "out")
        paths["json"] = out / JSON_FILE
        atomic_write_text(
            paths["json"], json.dumps(self.to_dict(), indent=1, allow_nan=False) + "\n", "out"
        )
        return paths


def _metric_float(v: float | bool | None) -> float:
    return float("nan") if v is None else float(v)


# ====================================================================== the worker
def _nan_row(
    point: int, params: tuple[tuple[str, Any], ...], j: int, d: Array, mode: str, msg: str
) -> SweepRow:
    nan = float("nan")
    return SweepRow(
        point=point,
        params=params,
        direction_index=j,
        direction=tuple(float(x) for x in d),
        alpha_max=nan,
        mode=mode,
        limiting_contact=None,
        energy=nan,
        position=(nan, nan, nan),
        message=msg,
    )


def evaluate_points(
    build: Callable[[dict[str, Any]], Grasp],
    points: Sequence[tuple[int, dict[str, Any]]],
    directions: Array,
    method: str,
    options: Mapping[str, Any],
    fallback_options: Sequence[Mapping[str, Any]] = (),
    columns: QualityColumns | None = None,
) -> list[SweepRow]:
    """The worker: build each point's grasp and analyse it along every direction.

    Args:
        build: parameters → grasp (picklable for a process pool).
        points: ``(point index, parameters)`` pairs.
        directions: the directions, shape (k, w).
        method: stability method.
        options: solver options.
        fallback_options: options merged over ``options`` and tried in turn when the
            solver raises :class:`~pingrasp.SolverError`.
        columns: the quality metric columns to add (once per point), or None.

    Returns:
        Rows, point by point, direction by direction.

    Raises:
        UnknownNameError: the build function does not know a parameter name (a typo is
            an error of the whole sweep, not a label).
    """
    rows: list[SweepRow] = []
    # (a row keeps no path: the path-following methods need not record it, same rows)
    unrecorded = {"record_path": False} if method in _RECORDING else {}
    attempts = [{**options, **unrecorded}] + [
        {**options, **f, **unrecorded} for f in fallback_options
    ]
    built = [(i, tuple(params.items()), *build_grasp(build, params)) for i, params in points]
    together = _incremental_together(built, directions, method, options)
    for index, key, grasp, mode, message in built:
        if index in together:
            point = together[index]
        elif grasp is not None:
            point = _analyse_point(grasp, index, key, directions, method, attempts)
        else:
            point = [_nan_row(index, key, j, d, mode, message) for j, d in enumerate(directions)]
        if columns is not None:  # quality metric columns, once per point
            point = with_metrics(point, grasp, columns, method, options)
        rows += point
    return rows


#: Methods whose results can keep their path (option ``record_path``).
_RECORDING = ("equilibrium", "incremental")


def _incremental_together(
    built: Sequence[tuple[int, tuple[tuple[str, Any], ...], Grasp | None, str, str]],
    directions: Array,
    method: str,
    options: Mapping[str, Any],
) -> dict[int, list[SweepRow]]:
    """Algorithm 1's rows of the built grasps, computed together (the same numbers).

    :func:`~pingrasp.stability.solve_grasps` runs the load steps of every grasp sharing
    its geometry (a chunk of points of one contact placement) and direction at once
    (issue 12, session 5). Returns point index → rows for the grasps it handled (the
    others go through :func:`_analyse_point`): none unless the method is
    ``"incremental"`` and the grasps are of one space.
    """
    grasps = [(index, key, g) for index, key, g, _, _ in built if g is not None]
    if method != "incremental" or not grasps:
        return {}
    if len({g.space for _, _, g in grasps}) > 1:
        return {}
    out: dict[int, list[SweepRow]] = {}
    valid = []
    for index, key, grasp in grasps:
        try:
            grasp.check_contact_stiffness("incremental")
        except DegenerateGraspError as exc:  # the row _analyse_point gives
            out[index] = [
                _nan_row(index, key, j, d, "invalid_grasp", str(exc))
                for j, d in enumerate(directions)
            ]
            continue
        valid.append((index, key, grasp))
    if not valid:
        return out
    first = valid[0][2]
    dirs = np.array([direction_6d(first, d, f"directions[{j}]") for j, d in enumerate(directions)])
    # (a row keeps no path: not recording it changes no row)
    opts = IncrementalOptions.parse({**options, "record_path": False})
    try:
        results = solve_grasps([g for _, _, g in valid], dirs, opts, stiffness_checked=True)
    except DegenerateGraspError:  # (a singular step of one run): each point on its own
        return out
    for (index, key, _), res in zip(valid, results, strict=True):
        pairs = enumerate(zip(directions, res, strict=True))
        out[index] = [_row(index, key, j, d, r, 0) for j, (d, r) in pairs]
    return out


def build_grasp(
    build: Callable[[dict[str, Any]], Grasp], params: Mapping[str, Any]
) -> tuple[Grasp | None, str, str]:
    """Build one point's grasp, labelling a failure as a sweep row does.

    Returns:
        ``(grasp, "", "")``, or ``(None, mode, message)`` with mode ``"unreachable"``
        (:class:`~pingrasp.IKError`) or ``"invalid_grasp"`` (another
        :class:`~pingrasp.InputError` or :class:`~pingrasp.DegenerateGraspError`).

    Raises:
        UnknownNameError: the build function does not know a parameter name.
    """
    try:
        return build(dict(params)), "", ""
    except IKError as exc:
        return None, "unreachable", str(exc)
    except UnknownNameError:
        raise
    except (InputError, DegenerateGraspError) as exc:
        return None, "invalid_grasp", str(exc)


_LOCAL = threading.local()
#: Build functions kept per worker thread (one per recent sweep).
_BUILDS_KEPT = 4


def _cached_build(token: str, payload: Any) -> Callable[[dict[str, Any]], Grasp]:
    """The sweep's build function, unpickled once per worker thread and kept.

    ``payload`` is the pickled build function, or the function itself (a build function
    that cannot be pickled, run by a :class:`SerialExecutor`).
    """
    if not isinstance(payload, bytes):
        return payload
    cache: OrderedDict[str, Any] | None = getattr(_LOCAL, "builds", None)
    if cache is None:
        cache = OrderedDict()
        _LOCAL.builds = cache
    build = cache.get(token)
    if build is None:
        build = pickle.loads(payload)  # our own payload, made by sweep()
        cache[token] = build
        while len(cache) > _BUILDS_KEPT:
            cache.popitem(last=False)
    else:
        cache.move_to_end(token)
    return build


def _run_chunk(
    token: str,
    payload: Any,
    points: Sequence[tuple[int, dict[str, Any]]],
    directions: Array,
    method: str,
    options: Mapping[str, Any],
    fallback_options: Sequence[Mapping[str, Any]],
    columns: QualityColumns | None = None,
) -> list[SweepRow]:
    """One task: a chunk of points, with the build function cached in this worker."""
    build = _cached_build(token, payload)
    return evaluate_points(build, points, directions, method, options, fallback_options, columns)


def _solver(grasp: Grasp, method: str, opts: Mapping[str, Any]) -> Solver:
    """The grasp's solver; the base load is settled once per grasp.

    Raises:
        SolverError: the equilibrium method cannot settle the base load.
    """
    solver = make_solver(grasp, method, **opts)
    solver.prepare()  # a base load it cannot settle fails here, for every direction at once
    return solver


def _analyse_point(
    grasp: Grasp,
    index: int,
    key: tuple[tuple[str, Any], ...],
    directions: Array,
    method: str,
    attempts: list[dict[str, Any]],
) -> list[SweepRow]:
    """Rows of one grasp; directions the solver fails on are retried with the fallbacks."""
    rows: dict[int, SweepRow] = {}
    messages: dict[int, str] = {}
    pending = list(range(len(directions)))
    for attempt, opts in enumerate(attempts):
        if not pending:
            break
        try:
            solver = _solver(grasp, method, opts)
        except SolverError as exc:
            messages.update({j: str(exc) for j in pending})
            continue
        except DegenerateGraspError as exc:  # no retry helps
            return [
                _nan_row(index, key, j, d, "invalid_grasp", str(exc))
                for j, d in enumerate(directions)
            ]
        still: list[int] = []
        for j in pending:
            d = directions[j]
            try:
                res = solver.solve(d)
            except SolverError as exc:
                messages[j] = str(exc)
                still.append(j)
                continue
            except DegenerateGraspError as exc:
                rows[j] = _nan_row(index, key, j, d, "invalid_grasp", str(exc))
                continue
            rows[j] = _row(index, key, j, d, res, attempt)
        pending = still
    for j in pending:
        rows[j] = _nan_row(index, key, j, directions[j], "solver_error", messages.get(j, ""))
    return [rows[j] for j in range(len(directions))]


def _row(
    index: int,
    key: tuple[tuple[str, Any], ...],
    j: int,
    d: Array,
    res: StabilityResult,
    attempt: int,
) -> SweepRow:
    alpha = 0.0 if res.mode in FAILED_AT_REST else res.alpha_max
    pos = res.position
    return SweepRow(
        point=index,
        params=key,
        direction_index=j,
        direction=tuple(float(x) for x in d),
        alpha_max=float(alpha),
        mode=res.mode,
        limiting_contact=res.limiting_contact,
        energy=float(res.energy),
        position=(float(pos[0]), float(pos[1]), float(pos[2])),
        displacement=tuple(float(x) for x in res.displacement),
        energy_paper=float("nan") if res.energy_paper is None else float(res.energy_paper),
        attempt=attempt,
    )


# ====================================================================== the driver
def _chunks(
    items: Sequence[T], size: int, key: Callable[[T], Any] | None = None
) -> Iterator[Sequence[T]]:
    """Consecutive pieces of ``items``, about ``size`` each.

    With ``key`` (the items ordered by it), a piece holds whole groups of equal keys,
    so that a group runs in one worker and its caches serve all of it: groups are packed
    while the piece stays within ``size``; a group of more than ``2 size`` items is split
    into pieces of about ``size`` (its own).
    """
    if key is None:
        for start in range(0, len(items), size):
            yield items[start : start + size]
        return
    piece: list[T] = []
    for _, grouped in itertools.groupby(items, key):
        group = list(grouped)
        if piece and len(piece) + len(group) > size:
            yield piece
            piece = []
        if len(group) > 2 * size:
            parts = math.ceil(len(group) / size)
            for k in range(parts):
                yield group[k * len(group) // parts : (k + 1) * len(group) // parts]
            continue
        piece += group
    if piece:
        yield piece


def _directions_and_build(
    build: Callable[[dict[str, Any]], Grasp], directions: ArrayLike | Task
) -> tuple[Array, Callable[[dict[str, Any]], Grasp], dict[str, Any] | None]:
    """The directions array, the build function (with a task's base load) and task info."""
    if isinstance(directions, Task):
        from .parameters import Parameterisation, WithBaseLoad, task_base_load

        task = directions
        load = task_base_load(task)
        dirs = np.asarray(task.unique_directions(), dtype=float)
        if isinstance(build, Parameterisation):
            base = build.base.replace(base_load=load, mass=task.mass)
            build = Parameterisation(base, build.names)
        else:
            build = WithBaseLoad(build, tuple(float(x) for x in load), task.mass)
        info = {
            "waypoints": task.waypoints.tolist(),
            "names": list(task.names),
            "mass": task.mass,
            "gravity": task.gravity.tolist(),
        }
        return dirs, build, info
    dirs = np.atleast_2d(np.asarray(directions, dtype=float))
    return dirs, build, None


def sweep(
    build: Callable[[dict[str, Any]], Grasp],
    grid: Mapping[str, ArrayLike] | Design,
    directions: ArrayLike | Task,
    method: str = "equilibrium",
    threshold: float = 0.0,
    executor: Executor | None = None,
    chunksize: int | None = None,
    *,
    options: Mapping[str, Any] | None = None,
    fallback_options: Sequence[Mapping[str, Any]] = (),
    progress: bool = True,
    description: str | None = None,
    out: str | os.PathLike[str] | None = None,
    resume: bool = False,
    metadata: Mapping[str, Any] | None = None,
    metrics: Sequence[str] | None = None,
    edges: int = DEFAULT_EDGES,
    torque_scale: float | None = None,
    group_by: Sequence[str] | None = None,
) -> SweepResult:
    """``alpha_max`` over a design of grasp parameters and a set of directions.

    Args:
        build: parameters (a dict, one value per design name) → :class:`~pingrasp.Grasp`,
            e.g. a :class:`~pingrasp.design.parameters.Parameterisation`; may raise
            :class:`~pingrasp.IKError` (the point is then ``"unreachable"``). Must be
            picklable for a process pool (see the module docstring).
        grid: a :class:`Design`, or parameter name → 1D values (a Cartesian grid).
        directions: disturbance directions, shape (k, w) (see
            :func:`pingrasp.stability.direction_6d`), or a :class:`~pingrasp.design.task.Task`:
            its distinct disturbance directions, and its weight replaces the grasps'
            base load.
        method: ``"equilibrium"``, ``"incremental"`` or ``"linear"``.
        threshold: admissibility threshold on ``alpha_max`` [N] (the paper: 0.7 N).
        executor: where to run; default a :class:`~concurrent.futures.ProcessPoolExecutor`
            over ``os.cpu_count()`` processes, shut down at the end. A given executor is
            left running (a Dask cluster: ``distributed.Client(...).get_executor()``).
        chunksize: points per task (default: about four tasks per worker, at most 64
            points; grouped points, see ``group_by``, up to twice that, to keep a group
            whole). Does not change the result.
        options: solver options (e.g. ``{"step": 0.02}`` for ``"incremental"``).
        fallback_options: options tried in turn, merged over ``options``, when the
            solver raises :class:`~pingrasp.SolverError` at a point.
        progress: show a progress bar (tqdm, on stderr) if tqdm is installed.
        description: label of the progress bar.
        out: folder for ``rows.csv`` (written as chunks complete), ``sweep.json`` (the
            metadata) and, at the end, ``results.npz`` and ``results.json``.
        resume: continue the sweep in ``out``: its points already in ``rows.csv`` are
            kept and skipped. ``sweep.json`` must describe the same sweep.
        metadata: extra JSON-able data recorded in ``sweep.json`` and checked on resume
            (e.g. the grasp file's hash).
        metrics: quality metrics of :mod:`pingrasp.quality` added as columns of every row
            (:mod:`pingrasp.design.sweep_quality`: the classical ones once per point,
            ``worst_alpha`` from the rows, ``min_energy`` only when named); recorded in
            ``sweep.json`` and checked on resume. Default: none.
        edges: edges of each spatial polyhedral friction cone of the metrics (ε, volumes).
        torque_scale: the metrics' torque scale [m] (default: the object's bounding radius).
        group_by: design parameters whose points should share chunks: the points are
            handed out ordered by these values first, in chunks of whole groups, so points
            with the same values run in the same worker and its caches (the IK of a contact
            placement) serve them all (a group of more than twice ``chunksize`` points is
            split into chunks of its own). Default: the ``contact.*`` parameters of a
            :class:`~pingrasp.design.parameters.Parameterisation`, none otherwise. Does
            not change the result (rows are sorted by point at the end).

    Returns:
        The rows, sorted by point then direction.

    Raises:
        InputError: bad design, directions, method, threshold, chunk size; ``out`` already
            holding a sweep without ``resume``, or a different sweep with it.
        SweepInterrupted: Ctrl-C; the finished rows are in it (and in ``out``).
    """
    if method not in METHODS:
        raise UnknownNameError("method", method, list(METHODS), what="method")
    if not (isinstance(threshold, int | float) and math.isfinite(threshold) and threshold >= 0):
        raise InputError("threshold", f"expected a non-negative force [N], got {threshold!r}")
    dirs, build, task_info = _directions_and_build(build, directions)
    if dirs.ndim != 2 or dirs.shape[0] == 0 or not np.all(np.isfinite(dirs)):
        raise InputError(
            "directions", f"expected finite directions of shape (k, w), got {dirs.shape}"
        )
    if chunksize is not None and not (
        isinstance(chunksize, int) and not isinstance(chunksize, bool) and chunksize >= 1
    ):
        raise InputError("chunksize", f"expected a positive integer, got {chunksize!r}")
    if resume and out is None:
        raise InputError("resume", "needs the output folder of the sweep to resume (out)")
    columns = quality_columns(metrics, edges, torque_scale)
    metric_names = columns.names if columns is not None else ()
    design = grid if isinstance(grid, Design) else Design.grid(grid)
    grouping = _grouping(build, design.names, group_by)
    own_names = getattr(build, "names", None)
    if isinstance(own_names, tuple) and set(own_names) != set(design.names):
        raise InputError(
            "grid",
            f"the design's parameters {list(design.names)} are not those of the "
            f"parameterisation {list(own_names)}",
        )
    opts = dict(options or {})
    fallbacks = tuple(dict(f) for f in fallback_options)
    meta = {
        "format": FILE_FORMAT,
        "design": design.to_dict(),
        "directions": dirs.tolist(),
        "method": method,
        "options": plain(opts),
        "fallback_options": plain(list(fallbacks)),
        "task": task_info,
        "user": plain(dict(metadata or {})),
    }
    if columns is not None:  # absent without metrics: older sweeps resume as before
        meta["quality"] = columns.to_meta()
    folder = Path(out) if out is not None else None
    done: list[SweepRow] = []
    if folder is not None:
        done = _prepare_folder(folder, meta, design, dirs.shape[0], resume, metric_names)
    finished = {r.point for r in done}
    points = [(i, p) for i, p in enumerate(design.points) if i not in finished]
    group_key = functools.partial(_group_values, grouping) if grouping else None
    if group_key is not None:  # stable: within a group the design's order
        points.sort(key=group_key)

    start = time.perf_counter()
    own = executor is None
    pool: Executor = process_pool(os.cpu_count()) if executor is None else executor
    workers = executor_workers(pool)
    size = chunksize or max(
        1, min(MAX_CHUNK, math.ceil(len(points) / (CHUNKS_PER_WORKER * workers)))
    )
    token, payload = build_payload(build, pool)
    writer = (
        _RowWriter(folder / ROWS_FILE, design.names, metric_names) if folder is not None else None
    )
    bar = _progress(len(design.points), description or f"{method} sweep", progress, len(finished))
    rows: list[SweepRow] = list(done)
    window = max(4, 3 * workers)
    chunks = iter(_chunks(points, size, group_key))
    running: dict[Future[list[SweepRow]], int] = {}
    interrupted = False
    try:
        try:
            while True:
                while len(running) < window:
                    chunk = next(chunks, None)
                    if chunk is None:
                        break
                    fut = pool.submit(
                        _run_chunk,
                        token,
                        payload,
                        list(chunk),
                        dirs,
                        method,
                        opts,
                        fallbacks,
                        columns,
                    )
                    running[fut] = len(chunk)
                if not running:
                    break
                finished_now, _ = wait(list(running), return_when=FIRST_COMPLETED)
                for fut in finished_now:
                    n = running.pop(fut)
                    new = fut.result()  # a KeyboardInterrupt in a worker lands here too
                    rows.extend(new)
                    if writer is not None:
                        writer.write(new)
                    if bar is not None:
                        bar.update(n)
        except KeyboardInterrupt:
            interrupted = True
            for fut in running:
                fut.cancel()
            for fut, _n in list(running.items()):
                if fut.done() and not fut.cancelled() and fut.exception() is None:
                    new = fut.result()
                    rows.extend(new)
                    if writer is not None:
                        writer.write(new)
    finally:
        if bar is not None:
            bar.close()
        if writer is not None:
            writer.close()
        if own:
            pool.shutdown(wait=True, cancel_futures=True)
    rows.sort(key=lambda r: (r.point, r.direction_index))
    result = SweepResult(
        design.names,
        design.axes,
        dirs,
        method,
        float(threshold),
        {**opts, "fallback_options": list(fallbacks)},
        tuple(rows),
        time.perf_counter() - start,
        design,
        complete=not interrupted,
        metrics=metric_names,
    )
    if folder is not None:
        _finish_folder(folder, meta, result)
    if interrupted:
        total = len(design.points) * dirs.shape[0]
        raise SweepInterrupted(result, total, folder / ROWS_FILE if folder else None)
    return result


def _group_values(names: Sequence[str], point: tuple[int, dict[str, Any]]) -> tuple[float, ...]:
    """The values of the grouping parameters ``names`` at an ``(index, params)`` point."""
    return tuple(float(point[1][n]) for n in names)


def _grouping(
    build: Any, names: Sequence[str], group_by: Sequence[str] | None
) -> tuple[str, ...]:
    """The design parameters the points are grouped by (see :func:`sweep`'s ``group_by``)."""
    if group_by is None:
        from .parameters import Parameterisation

        if not isinstance(build, Parameterisation):
            return ()
        group_by = [p.name for p in build.parameters if p.kind == "contact"]
    unknown = [n for n in group_by if n not in names]
    if unknown:
        raise InputError("group_by", f"{unknown} are not parameters of the design {list(names)}")
    return tuple(group_by)


def build_payload(build: Any, executor: Executor) -> tuple[str, Any]:
    """``(token, payload)`` of a build function for the workers (see :func:`sweep`).

    The payload is the pickled function (its token: the SHA-256 of the bytes), or, for a
    function that cannot be pickled (a lambda, a closure) run by a
    :class:`SerialExecutor`, the function itself.

    Raises:
        InputError: the function cannot be pickled and the executor is not serial.
    """
    try:
        payload = pickle.dumps(build)
    except (pickle.PicklingError, AttributeError, TypeError) as exc:
        if isinstance(executor, SerialExecutor):
            return f"inline-{id(build)}", build
        raise InputError(
            "build",
            "must be picklable to run in worker processes: a Parameterisation, a "
            f"module-level function or a functools.partial of one, not a lambda or a "
            f"closure ({exc})",
        ) from None
    return hashlib.sha256(payload).hexdigest(), payload


def _progress(total: int, desc: str, enabled: bool, initial: int = 0) -> Any:
    # tqdm on a terminal, plain periodic lines in a log (pingrasp.design.progress)
    from .progress import progress

    return progress(total, desc, enabled, initial)


def _prepare_folder(
    folder: Path,
    meta: dict[str, Any],
    design: Design,
    k: int,
    resume: bool,
    metrics: Sequence[str] = (),
) -> list[SweepRow]:
    """Check or create the output folder; the rows already done (resume)."""
    make_folder(folder, "out")
    meta_file, rows_file = folder / META_FILE, folder / ROWS_FILE
    if not resume:
        if os.path.lexists(rows_file) or os.path.lexists(meta_file):
            raise InputError(
                "out",
                f"{folder} already holds a sweep; resume it (--resume) or choose another folder",
            )
        _write_meta(meta_file, {**meta, "status": "running"})
        return []
    if not meta_file.exists():
        raise InputError("resume", f"{folder} holds no sweep to resume ({META_FILE} is missing)")
    try:
        old = json.loads(meta_file.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise InputError("resume", f"{meta_file} cannot be read: {exc}") from None
    want = json.loads(json.dumps(_comparable(meta)))
    have = _comparable(old)
    diff = sorted(key for key in set(want) | set(have) if want.get(key) != have.get(key))
    if diff:
        raise InputError(
            "resume",
            f"{folder} holds a different sweep (differs in: {', '.join(diff)}); resume with "
            "the same grasp, parameters, design, seed, directions, method and options",
        )
    rows = read_rows(rows_file, design.names, metrics) if rows_file.exists() else []
    by_point: dict[int, list[SweepRow]] = {}
    for r in rows:
        by_point.setdefault(r.point, []).append(r)
    kept: list[SweepRow] = []
    for point, group in by_point.items():
        if not (0 <= point < len(design.points)):
            raise InputError("resume", f"{rows_file}: point {point} is not in the design")
        expected = tuple((n, design.points[point][n]) for n in design.names)
        if tuple((n, v) for n, v in group[0].params) != expected:
            raise InputError("resume", f"{rows_file}: point {point} has other parameter values")
        if sorted(r.direction_index for r in group) == list(range(k)):
            kept += group
    write_rows(rows_file, design.names, kept, metrics)  # drops rows of incomplete points
    _write_meta(meta_file, {**meta, "status": "running"})
    return kept


def _finish_folder(folder: Path, meta: dict[str, Any], result: SweepResult) -> None:
    status = "complete" if result.complete else "interrupted"
    if result.complete:
        result.save(folder)
    _write_meta(
        folder / META_FILE,
        {**meta, "status": status, "rows": len(result.rows), "threshold": result.threshold},
    )
