"""Grasp selection: sweep grasp parameters and find where a task's disturbances are held.

:func:`sweep` evaluates the largest disturbance ``alpha_max`` for every point of a
:class:`Design` (a Cartesian grid, or a Sobol / Halton / random sample within bounds) and
every disturbance direction, on any :class:`concurrent.futures.Executor`. The grasp of a
point is built by a *build* function, parameters (a dict) → :class:`~pingrasp.Grasp`;
:class:`pingrasp.parameters.Parameterisation` is the general one (gains, contact points,
compliance, squeeze, μ of any grasp). The directions come as an array or from a
:class:`~pingrasp.task.Task` (its distinct disturbance directions, and its weight as the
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
:func:`functools.partial` of one, a :class:`~pingrasp.parameters.Parameterisation`; never
a lambda or a closure). With the equilibrium method one
:class:`~pingrasp.stability.EquilibriumSolver` per grasp checks the rest state and settles
the base load once for all directions. Rows come back sorted by point and direction, so
the result does not depend on the executor or the chunking.

Output and interruption. With ``out=DIR``, rows are appended to ``DIR/rows.csv`` as chunks
complete (``DIR/sweep.json`` holds the sweep's metadata); at the end the file is rewritten
sorted and ``DIR/results.npz`` and ``DIR/results.json`` are written
(:meth:`SweepResult.save`). Ctrl-C cancels the pending chunks, keeps the finished rows and
raises :class:`SweepInterrupted`; ``resume=True`` continues from ``DIR/rows.csv``, skipping
the points already there, after checking that ``DIR/sweep.json`` describes the same sweep.
"""

from __future__ import annotations

import csv
import hashlib
import inspect
import itertools
import json
import math
import os
import pickle
import threading
import time
import warnings
from collections import OrderedDict
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import (
    FIRST_COMPLETED,
    Executor,
    Future,
    ProcessPoolExecutor,
    wait,
)
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import (
    DegenerateGraspError,
    IKError,
    InputError,
    SolverError,
    UnknownNameError,
)
from .grasp import Grasp
from .stability import METHODS, StabilityResult, direction_6d, max_disturbance
from .stability.equilibrium import EquilibriumSolver
from .stability.incremental import solve_incremental
from .task import Task

Array = NDArray[np.float64]
T = TypeVar("T")

#: Row modes that mean the point was not analysed.
ERROR_MODES: tuple[str, ...] = ("unreachable", "invalid_grasp", "solver_error")
#: Solver modes where the grasp fails before any disturbance (``alpha_max`` is 0).
FAILED_AT_REST: tuple[str, ...] = ("unstable_at_rest", "base_load_not_held")
#: Kinds of :class:`Design`.
DESIGNS: tuple[str, ...] = ("grid", "sobol", "halton", "random")
#: Options tried in turn when a solver does not converge, per method (as the paper's
#: reproduction uses them; the CLI passes them as ``fallback_options``).
DEFAULT_FALLBACKS: dict[str, tuple[dict[str, float], ...]] = {
    "equilibrium": ({"tol": 1e-6}, {"step": 0.05}, {"tol": 1e-6, "step": 0.05}),
    "incremental": (),
    "linear": (),
}
#: Version of the files :func:`sweep` writes (``sweep.json``).
FILE_FORMAT = 1
#: Default chunk size bounds: about this many chunks per worker, at most this many points.
CHUNKS_PER_WORKER = 4
MAX_CHUNK = 64
#: File names inside a sweep's output folder.
ROWS_FILE = "rows.csv"
META_FILE = "sweep.json"
NPZ_FILE = "results.npz"
JSON_FILE = "results.json"

__all__ = [
    "DEFAULT_FALLBACKS",
    "DESIGNS",
    "ERROR_MODES",
    "FAILED_AT_REST",
    "Design",
    "SerialExecutor",
    "SweepInterrupted",
    "SweepResult",
    "SweepRow",
    "build_grasp",
    "build_payload",
    "evaluate_points",
    "executor_workers",
    "grid_points",
    "read_rows",
    "sweep",
    "write_rows",
]


class SerialExecutor(Executor):
    """An executor that runs every task at once in the calling thread (no parallelism).

    Useful for debugging and for comparing with a pool: ``submit`` returns an already
    completed :class:`~concurrent.futures.Future` (holding the result or the exception).
    A :class:`KeyboardInterrupt` (Ctrl-C) is not captured: it propagates from ``submit``.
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
        except Exception as exc:  # handed to the future, as a pool does
            future.set_exception(exc)
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Refuse new tasks (nothing is ever pending)."""
        self._shutdown = True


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


# ====================================================================== designs
@dataclass(frozen=True)
class Design:
    """The points of a sweep: parameter names and one value per name at each point.

    Build with :meth:`grid` (given axis values), :meth:`from_bounds` (a grid of ``n``
    values per bound, or ``samples`` Sobol / Halton / uniform random points, seeded) or
    :meth:`from_points` (explicit points). The same arguments always give the same points.

    Attributes:
        names: parameter names, in order.
        points: one dict ``name → value`` per point, in order (C order over the axes for
            a grid: the last axis fastest).
        kind: ``"grid"``, ``"sobol"``, ``"halton"``, ``"random"`` or ``"points"``.
        axes: grid values per parameter, one 1D array each (grids only, else empty).
        bounds: ``(low, high)`` per parameter (empty for a grid given by its values or
            for explicit points).
        seed: seed of a sampled design (None otherwise).
    """

    names: tuple[str, ...]
    points: tuple[dict[str, Any], ...]
    kind: str = "grid"
    axes: tuple[NDArray[Any], ...] = ()
    bounds: tuple[tuple[float, float], ...] = ()
    seed: int | None = None

    @classmethod
    def grid(cls, axes: Mapping[str, ArrayLike]) -> Design:
        """The Cartesian product of the given axis values (C order).

        Raises:
            InputError: an empty grid, or an axis that is not a non-empty 1D sequence.
        """
        names, arrays, points = grid_points(axes)
        return cls(names, tuple(points), "grid", arrays)

    @classmethod
    def from_bounds(
        cls,
        bounds: Mapping[str, Sequence[float]],
        kind: str = "grid",
        samples: int | None = None,
        seed: int | None = 0,
    ) -> Design:
        """A grid or a sample within bounds.

        Args:
            bounds: name → ``(low, high, n)`` for a grid (``n`` values, ends included),
                or ``(low, high)`` for a sampled design.
            kind: ``"grid"``, ``"sobol"`` (scrambled, seeded; ``samples`` a power of two
                balances best), ``"halton"`` (scrambled, seeded) or ``"random"``
                (uniform, seeded).
            samples: number of points of a sampled design.
            seed: seed of a sampled design.

        Raises:
            InputError: bad bounds, sample count or seed.
            UnknownNameError: an unknown kind.
        """
        if kind not in DESIGNS:
            raise UnknownNameError("design", kind, DESIGNS, what="design")
        if not bounds:
            raise InputError("bounds", "expected at least one parameter")
        names = tuple(str(k) for k in bounds)
        lows, highs, counts = [], [], []
        for name in names:
            spec = tuple(bounds[name])
            want = 3 if kind == "grid" else 2
            if len(spec) != want:
                form = "(low, high, n)" if kind == "grid" else "(low, high)"
                raise InputError(f"bounds.{name}", f"expected {form} for a {kind} design")
            lo, hi = float(spec[0]), float(spec[1])
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise InputError(f"bounds.{name}", f"expected finite low <= high, got {spec}")
            if kind != "grid" and lo == hi:
                raise InputError(f"bounds.{name}", "a sampled parameter needs low < high")
            lows.append(lo)
            highs.append(hi)
            if kind == "grid":
                n = spec[2]
                if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
                    raise InputError(f"bounds.{name}", f"expected n >= 1 values, got {n!r}")
                if n == 1 and lo != hi:
                    raise InputError(f"bounds.{name}", "one value needs low == high")
                counts.append(int(n))
        box = tuple(zip(lows, highs, strict=True))
        if kind == "grid":
            if samples is not None:
                raise InputError("samples", "a grid takes n per parameter, not samples")
            axes = {
                n: np.linspace(lo, hi, c)
                for n, lo, hi, c in zip(names, lows, highs, counts, strict=True)
            }
            _, arrays, points = grid_points(axes)
            return cls(names, tuple(points), "grid", arrays, box)
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise InputError("samples", f"expected a positive number of points, got {samples!r}")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
            raise InputError("seed", f"expected a non-negative integer, got {seed!r}")
        unit = _unit_sample(kind, len(names), samples, seed)
        values = np.asarray(lows) + unit * (np.asarray(highs) - np.asarray(lows))
        pts = tuple({n: float(v) for n, v in zip(names, row, strict=True)} for row in values)
        return cls(names, pts, kind, (), box, seed)

    @classmethod
    def from_points(cls, names: Sequence[str], values: ArrayLike) -> Design:
        """Explicit points, shape (N, p) in ``names`` order.

        Raises:
            InputError: wrong shape or non-finite values.
        """
        arr = np.atleast_2d(np.asarray(values, dtype=float))
        names_t = tuple(str(n) for n in names)
        if arr.ndim != 2 or arr.shape[1] != len(names_t) or arr.shape[0] == 0:
            raise InputError("points", f"expected shape (N, {len(names_t)}), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InputError("points", "values must be finite")
        pts = tuple({n: float(v) for n, v in zip(names_t, row, strict=True)} for row in arr)
        return cls(names_t, pts, "points")

    @property
    def shape(self) -> tuple[int, ...]:
        """Grid shape (one length per axis), or ``(N,)`` for a sample."""
        return tuple(len(a) for a in self.axes) if self.axes else (len(self.points),)

    def values(self) -> Array:
        """The points as numbers, shape (N, p) (booleans as 0/1)."""
        return np.array([[float(p[n]) for n in self.names] for p in self.points], dtype=float)

    def fingerprint(self) -> str:
        """SHA-256 of the points (exact values), to recognise the same design."""
        text = json.dumps([[_plain(p[n]) for n in self.names] for p in self.points])
        return hashlib.sha256(text.encode()).hexdigest()

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly description (no points; with their fingerprint)."""
        return {
            "kind": self.kind,
            "names": list(self.names),
            "points": len(self.points),
            "axes": [[_plain(v) for v in a] for a in self.axes],
            "bounds": [list(b) for b in self.bounds],
            "seed": self.seed,
            "fingerprint": self.fingerprint(),
        }


def _unit_sample(kind: str, d: int, n: int, seed: int | None) -> Array:
    """``n`` points in the unit cube [0, 1)^d, shape (n, d)."""
    if kind == "random":
        return np.asarray(np.random.default_rng(seed).random((n, d)))
    from scipy.stats import qmc

    cls = qmc.Sobol if kind == "sobol" else qmc.Halton
    key = "rng" if "rng" in inspect.signature(cls.__init__).parameters else "seed"
    engine = cls(d, scramble=True, **{key: seed})
    with warnings.catch_warnings():  # Sobol warns when n is not a power of two
        warnings.simplefilter("ignore", UserWarning)
        return np.asarray(engine.random(n))


def grid_points(
    grid: Mapping[str, ArrayLike],
) -> tuple[tuple[str, ...], tuple[NDArray[Any], ...], list[dict[str, Any]]]:
    """Names, axes and the parameter dicts of a Cartesian grid (C order: last axis fastest).

    Raises:
        InputError: an empty grid, or an axis that is not a non-empty 1D sequence.
    """
    if not grid:
        raise InputError("grid", "expected at least one parameter axis")
    names = tuple(str(k) for k in grid)
    axes: list[NDArray[Any]] = []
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


# ====================================================================== rows
def _num(x: float) -> float | None:
    return None if not math.isfinite(x) else float(x)


def _unnum(x: Any) -> float:
    return float("nan") if x is None or x == "" else float(x)


@dataclass(frozen=True)
class SweepRow:
    """One point and one direction.

    Attributes:
        point: index of the point in the design (C order over the grid axes).
        params: the point's parameters, ``(name, value)`` in design order.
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
        return {
            "point": self.point,
            **{k: _plain(v) for k, v in self.params},
            "direction_index": self.direction_index,
            "direction": [float(x) for x in self.direction],
            "alpha_max": _num(self.alpha_max),
            "mode": self.mode,
            "limiting_contact": self.limiting_contact,
            "energy": _num(self.energy),
            "position": [_num(x) for x in self.position],
            "displacement": [_num(x) for x in self.displacement],
            "energy_paper": _num(self.energy_paper),
            "attempt": self.attempt,
            "message": self.message,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], names: Sequence[str]) -> SweepRow:
        """The row of :meth:`to_dict` (the parameters are the keys in ``names``)."""
        pos = [_unnum(x) for x in data["position"]]
        return cls(
            point=int(data["point"]),
            params=tuple((n, data[n]) for n in names),
            direction_index=int(data["direction_index"]),
            direction=tuple(float(x) for x in data["direction"]),
            alpha_max=_unnum(data["alpha_max"]),
            mode=str(data["mode"]),
            limiting_contact=data["limiting_contact"] or None,
            energy=_unnum(data["energy"]),
            position=(pos[0], pos[1], pos[2]),
            displacement=tuple(_unnum(x) for x in data["displacement"]),
            energy_paper=_unnum(data["energy_paper"]),
            attempt=int(data["attempt"]),
            message=str(data["message"] or ""),
        )


_ROW_FIELDS = (
    "direction_index",
    "direction",
    "alpha_max",
    "mode",
    "limiting_contact",
    "energy",
    "position",
    "displacement",
    "energy_paper",
    "attempt",
    "message",
)
_JSON_FIELDS = ("direction", "position", "displacement")


def _csv_header(names: Sequence[str]) -> list[str]:
    return ["point", *names, *_ROW_FIELDS]


def _csv_cells(row: SweepRow) -> list[str]:
    d = row.to_dict()
    cells = [str(row.point)] + [json.dumps(_plain(v)) for _, v in row.params]
    for key in _ROW_FIELDS:
        v = d[key]
        if key in _JSON_FIELDS:
            cells.append(json.dumps(v))
        elif v is None:
            cells.append("")
        else:
            cells.append(repr(v) if isinstance(v, float) else str(v))
    return cells


def write_rows(
    path: str | os.PathLike[str], names: Sequence[str], rows: Iterable[SweepRow]
) -> Path:
    """Write rows as CSV (one per point and direction; floats exact, NaN empty).

    Lists (direction, position, displacement) and parameter values are JSON.

    Returns:
        The path written.
    """
    file = Path(path)
    file.parent.mkdir(parents=True, exist_ok=True)
    tmp = file.with_name(file.name + ".tmp")
    with tmp.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(_csv_header(names))
        for r in rows:
            writer.writerow(_csv_cells(r))
    tmp.replace(file)
    return file


def read_rows(path: str | os.PathLike[str], names: Sequence[str] | None = None) -> list[SweepRow]:
    """Read the rows of :func:`write_rows` (or of an interrupted sweep) back, exactly.

    Args:
        path: the CSV file.
        names: the expected parameter columns (default: those of the header).

    Raises:
        InputError: the header does not match, or a row cannot be read (a row cut by an
            interrupt at the very end of the file is dropped).
    """
    file = Path(path)
    with file.open(newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        try:
            header = next(reader)
        except StopIteration:
            return []
        given = header[1 : len(header) - len(_ROW_FIELDS)]
        if names is None:
            names = given
        if header != _csv_header(names):
            raise InputError(
                "rows", f"{file}: expected the columns {_csv_header(names)}, got {header}"
            )
        lines = list(reader)
    rows: list[SweepRow] = []
    for i, cells in enumerate(lines):
        try:
            if len(cells) != len(header):
                raise ValueError(f"{len(cells)} cells")
            data: dict[str, Any] = dict(zip(header, cells, strict=True))
            for n in names:
                data[n] = json.loads(data[n])
            for key in _JSON_FIELDS:
                data[key] = json.loads(data[key])
            rows.append(SweepRow.from_dict(data, names))
        except (ValueError, KeyError, IndexError) as exc:
            if i == len(lines) - 1:  # the last line may be cut by the interrupt
                break
            raise InputError("rows", f"{file} line {i + 2}: cannot read the row ({exc})") from None
    return rows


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
            "axes": [[_plain(v) for v in a] for a in self.axes],
            "design": self.design.to_dict() if self.design is not None else None,
            "directions": self.directions.tolist(),
            "method": self.method,
            "threshold": self.threshold,
            "options": {k: _plain(v) for k, v in self.options.items()},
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
        return out

    def save(self, folder: str | os.PathLike[str]) -> dict[str, Path]:
        """Write ``rows.csv``, ``results.npz`` and ``results.json`` into ``folder``.

        Returns:
            ``{"csv": ..., "npz": ..., "json": ...}`` paths.
        """
        out = Path(folder)
        out.mkdir(parents=True, exist_ok=True)
        paths = {"csv": write_rows(out / ROWS_FILE, self.names, self.rows)}
        if self.complete:
            paths["npz"] = out / NPZ_FILE
            np.savez_compressed(paths["npz"], **self.arrays())  # type: ignore[arg-type]
        paths["json"] = out / JSON_FILE
        paths["json"].write_text(
            json.dumps(self.to_dict(), indent=1, allow_nan=False) + "\n", encoding="utf-8"
        )
        return paths


def _plain(v: Any) -> Any:
    """A numpy scalar or container as plain Python (for JSON and stable params)."""
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return [_plain(x) for x in v.tolist()]
    if isinstance(v, list | tuple):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    return v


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

    Raises:
        UnknownNameError: the build function does not know a parameter name (a typo is
            an error of the whole sweep, not a label).
    """
    rows: list[SweepRow] = []
    attempts = [dict(options)] + [{**options, **f} for f in fallback_options]
    for index, params in points:
        key = tuple(params.items())
        grasp, mode, message = build_grasp(build, params)
        if grasp is not None:
            rows += _analyse_point(grasp, index, key, directions, method, attempts)
            continue
        rows += [_nan_row(index, key, j, d, mode, message) for j, d in enumerate(directions)]
    return rows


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
) -> list[SweepRow]:
    """One task: a chunk of points, with the build function cached in this worker."""
    build = _cached_build(token, payload)
    return evaluate_points(build, points, directions, method, options, fallback_options)


def _solver(grasp: Grasp, method: str, opts: Mapping[str, Any]) -> Callable[[Array], Any]:
    """A function direction → result; the base load is settled once per grasp.

    Raises:
        SolverError: the equilibrium method cannot settle the base load.
    """
    if method == "equilibrium":
        solver = EquilibriumSolver(grasp, **opts)
        solver.prepare()
        return lambda d: solver.solve(direction_6d(grasp, d))
    if method == "incremental":
        settled: dict[float, Any] = {}  # Algorithm 1 settles the base load once too
        return lambda d: solve_incremental(grasp, direction_6d(grasp, d), settled=settled, **opts)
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


# ====================================================================== the driver
def _chunks(items: Sequence[T], size: int) -> Iterator[Sequence[T]]:
    for start in range(0, len(items), size):
        yield items[start : start + size]


def executor_workers(executor: Executor) -> int:
    """How many tasks the executor runs at once (1 when it does not say).

    Knows :class:`~concurrent.futures.ProcessPoolExecutor` /
    :class:`~concurrent.futures.ThreadPoolExecutor` and Dask's ``ClientExecutor``.
    """
    n = getattr(executor, "_max_workers", None)
    if isinstance(n, int) and n > 0:
        return n
    client = getattr(executor, "_client", None)
    if client is not None:
        try:
            total = sum(int(v) for v in client.nthreads().values())
        except Exception:  # a client that cannot answer: fall back to one
            total = 0
        if total > 0:
            return total
    return 1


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
) -> SweepResult:
    """``alpha_max`` over a design of grasp parameters and a set of directions.

    Args:
        build: parameters (a dict, one value per design name) → :class:`~pingrasp.Grasp`,
            e.g. a :class:`~pingrasp.parameters.Parameterisation`; may raise
            :class:`~pingrasp.IKError` (the point is then ``"unreachable"``). Must be
            picklable for a process pool (see the module docstring).
        grid: a :class:`Design`, or parameter name → 1D values (a Cartesian grid).
        directions: disturbance directions, shape (k, w) (see
            :func:`pingrasp.stability.direction_6d`), or a :class:`~pingrasp.task.Task`:
            its distinct disturbance directions, and its weight replaces the grasps'
            base load.
        method: ``"equilibrium"``, ``"incremental"`` or ``"linear"``.
        threshold: admissibility threshold on ``alpha_max`` [N] (the paper: 0.7 N).
        executor: where to run; default a :class:`~concurrent.futures.ProcessPoolExecutor`
            over ``os.cpu_count()`` processes, shut down at the end. A given executor is
            left running (a Dask cluster: ``distributed.Client(...).get_executor()``).
        chunksize: points per task (default: about four tasks per worker, at most 64
            points). Does not change the result.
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
    design = grid if isinstance(grid, Design) else Design.grid(grid)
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
        "options": _plain(opts),
        "fallback_options": _plain(list(fallbacks)),
        "task": task_info,
        "user": _plain(dict(metadata or {})),
    }
    folder = Path(out) if out is not None else None
    done: list[SweepRow] = []
    if folder is not None:
        done = _prepare_folder(folder, meta, design, dirs.shape[0], resume)
    finished = {r.point for r in done}
    points = [(i, p) for i, p in enumerate(design.points) if i not in finished]

    start = time.perf_counter()
    own = executor is None
    pool: Executor = (
        ProcessPoolExecutor(max_workers=os.cpu_count()) if executor is None else executor
    )
    workers = executor_workers(pool)
    size = chunksize or max(
        1, min(MAX_CHUNK, math.ceil(len(points) / (CHUNKS_PER_WORKER * workers)))
    )
    token, payload = build_payload(build, pool)
    writer = _RowWriter(folder / ROWS_FILE, design.names) if folder is not None else None
    bar = _progress(len(design.points), description or f"{method} sweep", progress, len(finished))
    rows: list[SweepRow] = list(done)
    window = max(4, 3 * workers)
    chunks = iter(_chunks(points, size))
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
                        _run_chunk, token, payload, list(chunk), dirs, method, opts, fallbacks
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
    )
    if folder is not None:
        _finish_folder(folder, meta, result)
    if interrupted:
        total = len(design.points) * dirs.shape[0]
        raise SweepInterrupted(result, total, folder / ROWS_FILE if folder else None)
    return result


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


class _RowWriter:
    """Appends rows to a CSV file as they come, flushing after each chunk."""

    def __init__(self, path: Path, names: Sequence[str]) -> None:
        new = not path.exists() or path.stat().st_size == 0
        self._fh = path.open("a", newline="", encoding="utf-8")
        self._csv = csv.writer(self._fh)
        if new:
            self._csv.writerow(_csv_header(names))
            self._fh.flush()

    def write(self, rows: Iterable[SweepRow]) -> None:
        for r in rows:
            self._csv.writerow(_csv_cells(r))
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()


def _comparable(meta: Mapping[str, Any]) -> dict[str, Any]:
    """The metadata that decides the rows (the status, counts and time do not)."""
    skip = ("status", "rows", "elapsed_s", "threshold")
    return {k: v for k, v in meta.items() if k not in skip}


def _prepare_folder(
    folder: Path, meta: dict[str, Any], design: Design, k: int, resume: bool
) -> list[SweepRow]:
    """Check or create the output folder; the rows already done (resume)."""
    folder.mkdir(parents=True, exist_ok=True)
    meta_file, rows_file = folder / META_FILE, folder / ROWS_FILE
    if not resume:
        if rows_file.exists() or meta_file.exists():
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
    rows = read_rows(rows_file, design.names) if rows_file.exists() else []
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
    write_rows(rows_file, design.names, kept)  # drops rows of incomplete points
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


def _write_meta(path: Path, meta: Mapping[str, Any]) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(meta, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    tmp.replace(path)


def _progress(total: int, desc: str, enabled: bool, initial: int = 0) -> Any:
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # progress bars are optional
        return None
    return tqdm(total=total, initial=initial, desc=desc, unit="grasp", smoothing=0.1)
