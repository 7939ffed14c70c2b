"""Grasp selection: sweep grasp parameters and find where a task's disturbances are held.

:func:`sweep` evaluates :func:`pingrasp.max_disturbance` for every point of a Cartesian
grid of parameters (built into a :class:`~pingrasp.Grasp` by a user function) and every
disturbance direction, on any :class:`concurrent.futures.Executor`. A point is
*admissible* for a direction when its ``alpha_max`` reaches the threshold (the paper's
set ``S_dk``, Section IV.D); :meth:`SweepResult.admissible_all` is their intersection
``S*``.

Nothing fails silently: a grasp the hand cannot reach (:class:`~pingrasp.IKError` while
building) is a row with mode ``"unreachable"``; another error while building (a
degenerate grasp, bad contacts) is ``"invalid_grasp"``; a solver that does not converge
even with the fallback options is ``"solver_error"``; the solver's own modes
(``"unstable_at_rest"``, ``"base_load_not_held"``, ``"slip"``...) are kept as they are.
The message of an error is kept in the row.

The work is split into chunks of grid points, each chunk one task for the executor, run
by the module-level worker :func:`evaluate_points`; the build function must therefore be
picklable for a process pool (a module-level function, or a :func:`functools.partial` of
one, never a lambda or a closure). Rows come back sorted by grid point and direction, so
the result does not depend on the executor or the chunking.
"""

from __future__ import annotations

import itertools
import math
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import (
    ContactError,
    DegenerateGraspError,
    IKError,
    InputError,
    InternalForceError,
    SolverError,
)
from .grasp import Grasp
from .stability import METHODS, StabilityResult, direction_6d, max_disturbance
from .stability.equilibrium import EquilibriumSolver

Array = NDArray[np.float64]
T = TypeVar("T")

#: Row modes that mean the point was not analysed.
ERROR_MODES: tuple[str, ...] = ("unreachable", "invalid_grasp", "solver_error")
#: Solver modes where the grasp fails before any disturbance (``alpha_max`` is 0).
FAILED_AT_REST: tuple[str, ...] = ("unstable_at_rest", "base_load_not_held")

__all__ = [
    "ERROR_MODES",
    "FAILED_AT_REST",
    "SerialExecutor",
    "SweepResult",
    "SweepRow",
    "evaluate_points",
    "grid_points",
    "sweep",
]


class SerialExecutor(Executor):
    """An executor that runs every task at once in the calling thread (no parallelism).

    Useful for debugging and for comparing with a pool: ``submit`` returns an already
    completed :class:`~concurrent.futures.Future` (holding the result or the exception).
    """

    def __init__(self) -> None:
        self._shutdown = False

    def submit(self, fn: Callable[..., T], /, *args: Any, **kwargs: Any) -> Future[T]:
        """Run ``fn(*args, **kwargs)`` now; its outcome in a completed future."""
        if self._shutdown:
            raise RuntimeError("cannot schedule new futures after shutdown")
        future: Future[T] = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # handed to the future, as a pool does
            future.set_exception(exc)
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Refuse new tasks (nothing is ever pending)."""
        self._shutdown = True


@dataclass(frozen=True)
class SweepRow:
    """One grid point and one direction.

    Attributes:
        point: index of the grid point (C order over the grid axes).
        params: the point's parameters, ``(name, value)`` in grid order.
        direction_index: index of the direction in the sweep's directions.
        direction: the direction as given (normalised by the solver), shape (w,).
        alpha_max: largest disturbance held [N]; 0 when the grasp fails before any
            disturbance (:data:`FAILED_AT_REST`), NaN when not analysed
            (:data:`ERROR_MODES`); a lower bound when the mode is ``"search_limit"``.
        mode: the solver's mode, or one of :data:`ERROR_MODES`.
        limiting_contact: finger of the limiting contact, if any.
        energy: energy stored at the limit [J] (NaN when not analysed).
        position: object origin at the limit, world axes [m] (NaN when not analysed).
        displacement: object displacement at the limit from the settled reference state,
            reduced components [m, rad] (empty when not analysed).
        energy_paper: Algorithm 1's line-16 energy [J] (NaN for the other methods).
        attempt: 0 when the primary options succeeded, ``i`` when the i-th fallback did.
        message: the error message for error modes, else ``""``.
    """

    point: int
    params: tuple[tuple[str, Any], ...]
    direction_index: int
    direction: tuple[float, ...]
    alpha_max: float
    mode: str
    limiting_contact: str | None
    energy: float
    position: tuple[float, float, float]
    displacement: tuple[float, ...] = ()
    energy_paper: float = float("nan")
    attempt: int = 0
    message: str = ""

    @property
    def param_dict(self) -> dict[str, Any]:
        """The parameters as a dict."""
        return dict(self.params)

    @property
    def analysed(self) -> bool:
        """True when the solver gave an answer for this row."""
        return self.mode not in ERROR_MODES

    def admissible(self, threshold: float) -> bool:
        """``alpha_max >= threshold`` with a grasp that holds at rest [N]."""
        return (
            self.analysed and self.mode not in FAILED_AT_REST and bool(self.alpha_max >= threshold)
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict (NaN as None)."""

        def num(x: float) -> float | None:
            return None if not math.isfinite(x) else float(x)

        return {
            "point": self.point,
            **{k: _plain(v) for k, v in self.params},
            "direction_index": self.direction_index,
            "direction": [float(x) for x in self.direction],
            "alpha_max": num(self.alpha_max),
            "mode": self.mode,
            "limiting_contact": self.limiting_contact,
            "energy": num(self.energy),
            "position": [num(x) for x in self.position],
            "displacement": [num(x) for x in self.displacement],
            "energy_paper": num(self.energy_paper),
            "attempt": self.attempt,
            "message": self.message,
        }


@dataclass(frozen=True)
class SweepResult:
    """All rows of a sweep, with the grid to reshape them.

    Attributes:
        names: grid parameter names, in order.
        axes: grid values per parameter, one 1D array each.
        directions: the directions, shape (k, w).
        method: the stability method.
        threshold: admissibility threshold on ``alpha_max`` [N].
        options: solver options used (and ``fallback_options``).
        rows: one per grid point and direction, sorted by (point, direction).
        elapsed: wall-clock time of the sweep [s] (not compared).
    """

    names: tuple[str, ...]
    axes: tuple[Array, ...]
    directions: Array
    method: str
    threshold: float
    options: dict[str, Any]
    rows: tuple[SweepRow, ...]
    elapsed: float = field(default=0.0, compare=False)

    @property
    def shape(self) -> tuple[int, ...]:
        """Grid shape (one length per parameter)."""
        return tuple(len(a) for a in self.axes)

    @property
    def n_directions(self) -> int:
        """Number of directions k."""
        return int(self.directions.shape[0])

    def _field(self, get: Callable[[SweepRow], Any], dtype: Any) -> NDArray[Any]:
        out = np.array([get(r) for r in self.rows], dtype=dtype)
        return out.reshape(*self.shape, self.n_directions)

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
        """Grid points the hand can reach, shape (*shape,)."""
        return np.asarray(np.all(self.modes() != "unreachable", axis=-1))

    def failed_at_rest(self) -> NDArray[np.bool_]:
        """Grid points whose grasp fails with no disturbance (any direction), (*shape,)."""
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

    def table(self) -> list[dict[str, Any]]:
        """One dict per row: parameters, direction, alpha_max, mode, energy, ..."""
        return [r.to_dict() for r in self.rows]

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly summary: grid, directions, options and the rows."""
        return {
            "names": list(self.names),
            "axes": [[_plain(v) for v in a] for a in self.axes],
            "directions": self.directions.tolist(),
            "method": self.method,
            "threshold": self.threshold,
            "options": {k: _plain(v) for k, v in self.options.items()},
            "elapsed_s": self.elapsed,
            "rows": self.table(),
        }


def _plain(v: Any) -> Any:
    """A numpy scalar or container as plain Python (for JSON and stable params)."""
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, list | tuple):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    return v


def grid_points(
    grid: Mapping[str, ArrayLike],
) -> tuple[tuple[str, ...], tuple[Array, ...], list[dict[str, Any]]]:
    """Names, axes and the parameter dicts of a Cartesian grid (C order: last axis fastest).

    Raises:
        InputError: an empty grid, or an axis that is not a non-empty 1D sequence.
    """
    if not grid:
        raise InputError("grid", "expected at least one parameter axis")
    names = tuple(str(k) for k in grid)
    axes: list[Array] = []
    for name in names:
        arr = np.asarray(grid[name])
        if arr.ndim != 1 or arr.size == 0:
            raise InputError(
                f"grid.{name}", f"expected a non-empty 1D sequence, got shape {arr.shape}"
            )
        axes.append(arr)
    points = [
        {n: _plain(v) for n, v in zip(names, combo, strict=True)}
        for combo in itertools.product(*axes)
    ]
    return names, tuple(axes), points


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

    Returns:
        Rows, point by point, direction by direction.
    """
    rows: list[SweepRow] = []
    attempts = [dict(options)] + [{**options, **f} for f in fallback_options]
    for index, params in points:
        key = tuple(params.items())
        try:
            grasp = build(dict(params))
        except IKError as exc:
            mode, message = "unreachable", str(exc)
        except (ContactError, InternalForceError, DegenerateGraspError) as exc:
            mode, message = "invalid_grasp", str(exc)
        else:
            rows += _analyse_point(grasp, index, key, directions, method, attempts)
            continue
        rows += [_nan_row(index, key, j, d, mode, message) for j, d in enumerate(directions)]
    return rows


def _solver(grasp: Grasp, method: str, opts: Mapping[str, Any]) -> Callable[[Array], Any]:
    """A function direction → result; the equilibrium method settles the base load once.

    Raises:
        SolverError: the equilibrium method cannot settle the base load.
    """
    if method == "equilibrium":
        solver = EquilibriumSolver(grasp, **opts)
        solver.prepare()
        return lambda d: solver.solve(direction_6d(grasp, d))
    return lambda d: max_disturbance(grasp, d, method, **opts)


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
            solve = _solver(grasp, method, opts)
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
                res = solve(d)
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


def _chunks(items: Sequence[T], size: int) -> Iterable[Sequence[T]]:
    for start in range(0, len(items), size):
        yield items[start : start + size]


def _workers(executor: Executor) -> int:
    n = getattr(executor, "_max_workers", None)
    return int(n) if isinstance(n, int) and n > 0 else 1


def sweep(
    build: Callable[[dict[str, Any]], Grasp],
    grid: Mapping[str, ArrayLike],
    directions: ArrayLike,
    method: str = "equilibrium",
    threshold: float = 0.0,
    executor: Executor | None = None,
    chunksize: int | None = None,
    *,
    options: Mapping[str, Any] | None = None,
    fallback_options: Sequence[Mapping[str, Any]] = (),
    progress: bool = True,
    description: str | None = None,
) -> SweepResult:
    """``alpha_max`` over a grid of grasp parameters and a set of directions.

    Args:
        build: parameters (a dict, one value per grid name) → :class:`~pingrasp.Grasp`;
            may raise :class:`~pingrasp.IKError` (the point is then ``"unreachable"``).
            Must be picklable for a process pool (module-level function or
            :func:`functools.partial` of one).
        grid: parameter name → 1D values; the sweep covers their Cartesian product.
        directions: disturbance directions, shape (k, w) (see
            :func:`pingrasp.stability.direction_6d`).
        method: ``"equilibrium"``, ``"incremental"`` or ``"linear"``.
        threshold: admissibility threshold on ``alpha_max`` [N] (the paper: 0.7 N).
        executor: where to run; default a :class:`~concurrent.futures.ProcessPoolExecutor`
            over ``os.cpu_count()`` processes, shut down at the end. A given executor is
            left running.
        chunksize: grid points per task (default: about four tasks per worker, at most
            64 points). Does not change the result.
        options: solver options (e.g. ``{"step": 0.02}`` for ``"incremental"``).
        fallback_options: options tried in turn, merged over ``options``, when the
            solver raises :class:`~pingrasp.SolverError` at a point.
        progress: show a progress bar (tqdm, on stderr) if tqdm is installed.
        description: label of the progress bar.

    Returns:
        The rows, sorted by grid point then direction.

    Raises:
        InputError: bad grid, directions, method, threshold or chunk size.
    """
    if method not in METHODS:
        from .exceptions import UnknownNameError

        raise UnknownNameError("method", method, list(METHODS), what="method")
    if not (isinstance(threshold, int | float) and math.isfinite(threshold) and threshold >= 0):
        raise InputError("threshold", f"expected a non-negative force [N], got {threshold!r}")
    dirs = np.atleast_2d(np.asarray(directions, dtype=float))
    if dirs.ndim != 2 or dirs.shape[0] == 0 or not np.all(np.isfinite(dirs)):
        raise InputError(
            "directions", f"expected finite directions of shape (k, w), got {dirs.shape}"
        )
    if chunksize is not None and not (isinstance(chunksize, int) and chunksize >= 1):
        raise InputError("chunksize", f"expected a positive integer, got {chunksize!r}")
    names, axes, params = grid_points(grid)
    opts = dict(options or {})
    fallbacks = tuple(dict(f) for f in fallback_options)
    points = list(enumerate(params))
    own = executor is None
    pool: Executor = ProcessPoolExecutor(max_workers=os.cpu_count()) if own else executor  # type: ignore[assignment]
    size = chunksize or max(1, min(64, math.ceil(len(points) / (4 * _workers(pool)))))
    bar = _progress(len(points), description or f"{method} sweep", progress)
    start = time.perf_counter()
    rows: list[SweepRow] = []
    try:
        futures = {
            pool.submit(evaluate_points, build, chunk, dirs, method, opts, fallbacks): len(chunk)
            for chunk in _chunks(points, size)
        }
        for fut in as_completed(futures):
            rows.extend(fut.result())
            if bar is not None:
                bar.update(futures[fut])
    finally:
        if bar is not None:
            bar.close()
        if own:
            pool.shutdown(wait=True, cancel_futures=True)
    rows.sort(key=lambda r: (r.point, r.direction_index))
    return SweepResult(
        names,
        axes,
        dirs,
        method,
        float(threshold),
        {**opts, "fallback_options": list(fallbacks)},
        tuple(rows),
        time.perf_counter() - start,
    )


def _progress(total: int, desc: str, enabled: bool) -> Any:
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # progress bars are optional
        return None
    return tqdm(total=total, desc=desc, unit="grasp", smoothing=0.1)
