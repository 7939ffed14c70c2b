"""Designs of experiments: the parameter points a sweep evaluates.

A :class:`Design` is a Cartesian grid of given values or a Sobol / Halton / uniform random
sample within bounds (seeded, scrambled quasi-random sequences from
``scipy.stats.qmc``); :func:`grid_points` enumerates a grid.
"""

from __future__ import annotations

import hashlib
import inspect
import itertools
import json
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InputError, UnknownNameError
from ..io.sweep_store import plain

Array = NDArray[np.float64]


#: Kinds of :class:`Design`.
DESIGNS: tuple[str, ...] = ("grid", "sobol", "halton", "random")

#: Largest design built by default [points]: a million points is a day of sweeping on a
#: laptop and about 1 GB of rows; ``--param gain=1:2:100000000`` must not allocate until
#: MemoryError. Raise it per call (``max_points=``) or with ``pingrasp sweep --max-points``.
MAX_DESIGN_POINTS = 1_000_000


def _count(n: int) -> str:
    return str(n) if n < 10**15 else f"about 10^{len(str(n)) - 1}" if n < 10**4000 else "> 10^4000"


def check_design_size(points: int, limit: int | None, field: str = "design") -> None:
    """Refuse a design of more than ``limit`` points (None: no limit), before building it.

    Raises:
        InputError: one line giving the size and the limit.
    """
    if limit is not None and points > limit:
        raise InputError(
            field,
            f"the design has {_count(points)} points; the limit is {limit} "
            "(raise it with max_points / --max-points)",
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
    def grid(
        cls, axes: Mapping[str, ArrayLike], max_points: int | None = MAX_DESIGN_POINTS
    ) -> Design:
        """The Cartesian product of the given axis values (C order).

        Args:
            axes: parameter name → 1D values.
            max_points: largest accepted number of points (None: no limit).

        Raises:
            InputError: an empty grid, an axis that is not a non-empty 1D sequence, or
                more than ``max_points`` points.
        """
        names, arrays, points = grid_points(axes, max_points)
        return cls(names, tuple(points), "grid", arrays)

    @classmethod
    def from_bounds(
        cls,
        bounds: Mapping[str, Sequence[float]],
        kind: str = "grid",
        samples: int | None = None,
        seed: int | None = 0,
        max_points: int | None = MAX_DESIGN_POINTS,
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
            max_points: largest accepted number of points (None: no limit), checked
                before any point is made.

        Raises:
            InputError: bad bounds, sample count or seed; more than ``max_points``.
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
            check_design_size(math.prod(counts), max_points)
            if samples is not None:
                raise InputError("samples", "a grid takes n per parameter, not samples")
            axes = {
                n: np.linspace(lo, hi, c)
                for n, lo, hi, c in zip(names, lows, highs, counts, strict=True)
            }
            _, arrays, points = grid_points(axes, max_points)
            return cls(names, tuple(points), "grid", arrays, box)
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise InputError("samples", f"expected a positive number of points, got {samples!r}")
        check_design_size(samples, max_points, "samples")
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
        text = json.dumps([[plain(p[n]) for n in self.names] for p in self.points])
        return hashlib.sha256(text.encode()).hexdigest()

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly description (no points; with their fingerprint)."""
        return {
            "kind": self.kind,
            "names": list(self.names),
            "points": len(self.points),
            "axes": [[plain(v) for v in a] for a in self.axes],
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
    grid: Mapping[str, ArrayLike], max_points: int | None = MAX_DESIGN_POINTS
) -> tuple[tuple[str, ...], tuple[NDArray[Any], ...], list[dict[str, Any]]]:
    """Names, axes and the parameter dicts of a Cartesian grid (C order: last axis fastest).

    Raises:
        InputError: an empty grid, an axis that is not a non-empty 1D sequence, or more
            than ``max_points`` points (checked before the product is made).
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
    check_design_size(math.prod(a.size for a in axes), max_points)
    points = [
        {n: plain(v) for n, v in zip(names, combo, strict=True)}
        for combo in itertools.product(*axes)
    ]
    return names, tuple(axes), points
