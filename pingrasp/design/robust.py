"""Robustness of a grasp under uncertain parameters: P(α_max ≥ threshold) (issue 18).

:func:`robustness` draws ``N`` values of the uncertain parameters (μ, compliance, gains,
contact surface parameters, the object pose and mass: the names of
:class:`~pingrasp.design.grasp_parameters.GraspParameters`) from their distributions by
seeded scrambled Sobol quasi-Monte-Carlo (``scipy.stats.qmc.Sobol``, mapped through each
distribution's inverse CDF), solves α_max for every sample and direction with
:func:`pingrasp.design.sweep.sweep` (so it runs on any executor, a Dask cluster included,
and an ``out`` folder makes it resumable), and reports per direction:

- the probability ``P = k/N`` that α_max ≥ the threshold, with a **Wilson score
  interval** at the given confidence;
- the distribution of α_max: mean with a **CLT interval** (``±z s/√N``), standard
  deviation, quantiles (5 %, 50 %, 95 %), min and max;
- the **first-order estimate** from the sensitivities at the nominal grasp
  (:func:`pingrasp.design.sensitivity.sensitivity`): ``α ≈ α₀ + g·(p − p₀)``, its mean
  ``α₀ + g·(E p − p₀)`` and standard deviation ``√(Σ g_i² Var p_i)`` (independent
  inputs), and the probability of the linearised α over the same samples, beside the
  sampled ones.

Both intervals treat the points as independent draws; scrambled Sobol points are more
even than that, so the intervals are conservative. A sample whose grasp cannot be built
(an unreachable pose, a negative μ drawn from a normal) or that the solver cannot solve
counts as not holding (α_max = 0) and is counted in ``failed``.

Distributions (``NAME=DIST`` on the command line): ``normal(mean, sd)``,
``uniform(low, high)``, ``lognormal(median, sigma)`` (``log p`` normal with standard
deviation ``sigma``). A spread of 0 (``sd = 0``, ``low = high``, ``sigma = 0``) makes every
sample the same value: the probability is then exactly 0 or 1 and α_max is the
deterministic one.

:func:`robust_sweep` does the same at every point of a grid of two design parameters (one
sweep over grid × samples) for the map of the probability (:mod:`pingrasp.viz.robust_plots`).
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats
from scipy.stats import qmc

from ..exceptions import InputError
from ..model.grasp import Grasp
from ..stability.solver import direction_6d
from .designs import MAX_DESIGN_POINTS, Design, check_design_size
from .grasp_parameters import GraspParameters
from .parameters import task_base_load
from .sensitivity import Sensitivity, sensitivity
from .sweep import DEFAULT_FALLBACKS, SweepResult, sweep
from .task import Task

Array = NDArray[np.float64]

#: The distribution families.
KINDS = ("normal", "uniform", "lognormal")
#: Sobol points are kept away from 0 and 1 by this much (the inverse CDFs are infinite
#: there; scrambled points never hit them, this is a guard).
_U_EPS = 1e-12
#: Largest number of samples per point.
MAX_SAMPLES = 1 << 20


@dataclass(frozen=True)
class Distribution:
    """The distribution of one uncertain parameter.

    Attributes:
        name: the parameter name (see :class:`GraspParameters`).
        kind: ``"normal"`` (a = mean, b = sd), ``"uniform"`` (a = low, b = high) or
            ``"lognormal"`` (a = median > 0, b = sigma of ``log p``).
        a: first parameter.
        b: second parameter.
    """

    name: str
    kind: str
    a: float
    b: float

    def __post_init__(self) -> None:
        field_ = f"uncertain.{self.name}"
        if self.kind not in KINDS:
            raise InputError(field_, f"expected one of {', '.join(KINDS)}, got {self.kind!r}")
        if not (math.isfinite(self.a) and math.isfinite(self.b)):
            raise InputError(field_, "expected finite numbers")
        if self.kind == "normal" and self.b < 0:
            raise InputError(field_, f"normal(mean, sd): expected sd >= 0, got {self.b:g}")
        if self.kind == "uniform" and self.b < self.a:
            raise InputError(
                field_, f"uniform(low, high): expected low <= high, got {self.a:g} > {self.b:g}"
            )
        if self.kind == "lognormal" and not (self.a > 0 and self.b >= 0):
            raise InputError(
                field_,
                "lognormal(median, sigma): expected median > 0 and sigma >= 0, "
                f"got {self.a:g}, {self.b:g}",
            )

    @classmethod
    def parse(cls, text: str, field: str = "--uncertain") -> Distribution:
        """``NAME=normal(m, s)``, ``NAME=uniform(lo, hi)`` or ``NAME=lognormal(med, s)``."""
        m = re.fullmatch(r"\s*([^=\s]+)\s*=\s*([a-z]+)\s*\(([^()]*)\)\s*", text)
        if m is None:
            raise InputError(
                field,
                "expected NAME=normal(mean,sd), uniform(low,high) or "
                f"lognormal(median,sigma), got {text!r}",
            )
        name, kind, args = m.group(1), m.group(2), m.group(3)
        if kind not in KINDS:
            raise InputError(field, f"{name}: expected one of {', '.join(KINDS)}, got {kind!r}")
        try:
            nums = [float(x) for x in args.split(",")]
        except ValueError:
            raise InputError(
                field, f"{name}: expected two numbers in {kind}(...), got {args!r}"
            ) from None
        if len(nums) != 2:
            raise InputError(field, f"{name}: expected two numbers in {kind}(...), got {len(nums)}")
        return cls(name, kind, nums[0], nums[1])

    @property
    def spread(self) -> float:
        """Standard deviation [unit of the parameter]."""
        if self.kind == "normal":
            return self.b
        if self.kind == "uniform":
            return (self.b - self.a) / math.sqrt(12.0)
        return float(math.sqrt(math.expm1(self.b**2)) * self.a * math.exp(0.5 * self.b**2))

    @property
    def mean(self) -> float:
        """Mean [unit of the parameter]."""
        if self.kind == "normal":
            return self.a
        if self.kind == "uniform":
            return 0.5 * (self.a + self.b)
        return float(self.a * math.exp(0.5 * self.b**2))

    def ppf(self, u: Array) -> Array:
        """Inverse CDF at ``u`` in (0, 1), any shape."""
        u = np.clip(np.asarray(u, dtype=float), _U_EPS, 1.0 - _U_EPS)
        if self.kind == "normal":
            return np.asarray(self.a + self.b * stats.norm.ppf(u))
        if self.kind == "uniform":
            return np.asarray(self.a + (self.b - self.a) * u)
        return np.asarray(self.a * np.exp(self.b * stats.norm.ppf(u)))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {"name": self.name, "kind": self.kind, "a": self.a, "b": self.b}

    def __str__(self) -> str:
        return f"{self.name}={self.kind}({self.a:g},{self.b:g})"


def sample_points(distributions: Sequence[Distribution], samples: int, seed: int) -> Array:
    """Seeded scrambled Sobol points mapped through the distributions, shape (N, p)."""
    if not (isinstance(samples, int) and 1 <= samples <= MAX_SAMPLES):
        raise InputError("samples", f"expected 1 to {MAX_SAMPLES} samples, got {samples!r}")
    engine = qmc.Sobol(len(distributions), scramble=True, seed=seed)
    m = max(0, math.ceil(math.log2(samples)))
    u = np.asarray(engine.random_base2(m))[:samples]  # a power of two, the first N kept
    return np.column_stack([d.ppf(u[:, i]) for i, d in enumerate(distributions)])


def wilson_interval(k: int, n: int, confidence: float) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``k/n``."""
    z = float(stats.norm.ppf(0.5 + 0.5 * confidence))
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


@dataclass(frozen=True)
class FirstOrder:
    """The first-order (linearised) estimate from the sensitivities at the nominal grasp.

    Attributes:
        alpha_nominal: α_max of the nominal grasp [N].
        gradient: dα_max/dp at the nominal grasp, shape (p,).
        mean: ``α₀ + g·(E p − p₀)`` [N].
        std: ``√(Σ g_i² Var p_i)`` [N].
        probability: fraction of the samples whose linearised α reaches the threshold.
    """

    alpha_nominal: float
    gradient: Array
    mean: float
    std: float
    probability: float


@dataclass(frozen=True)
class DirectionRobustness:
    """Robustness along one direction.

    Attributes:
        direction: the direction as given, shape (w,).
        alpha: α_max of every sample [N] (0 where the sample failed), shape (N,).
        modes: the solver's mode of every sample, shape (N,).
        probability: P(α_max ≥ threshold) = k/N.
        interval: its Wilson interval (low, high).
        mean: mean α_max [N]; mean_interval: its CLT interval [N].
        std: standard deviation of α_max [N].
        quantiles: 5 %, 50 %, 95 % quantiles [N].
        failed: samples not built or not solved (counted as α_max = 0).
        nominal: the nominal grasp's sensitivity (α_max, mode, gradient or reason).
        first_order: the first-order estimate, or None when not differentiable.
    """

    direction: Array
    alpha: Array
    modes: tuple[str, ...]
    probability: float
    interval: tuple[float, float]
    mean: float
    mean_interval: tuple[float, float]
    std: float
    quantiles: tuple[float, float, float]
    failed: int
    nominal: Sensitivity | None
    first_order: FirstOrder | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (without the samples)."""
        fo = self.first_order
        return {
            "direction": [float(x) for x in self.direction],
            "probability": self.probability,
            "interval": list(self.interval),
            "mean": self.mean,
            "mean_interval": list(self.mean_interval),
            "std": self.std,
            "quantiles": {
                "5%": self.quantiles[0],
                "50%": self.quantiles[1],
                "95%": self.quantiles[2],
            },
            "min": float(np.min(self.alpha)),
            "max": float(np.max(self.alpha)),
            "failed": self.failed,
            "modes": {m: self.modes.count(m) for m in sorted(set(self.modes))},
            "nominal": None if self.nominal is None else self.nominal.to_dict(),
            "first_order": None
            if fo is None
            else {
                "alpha_nominal": fo.alpha_nominal,
                "mean": fo.mean,
                "std": fo.std,
                "probability": fo.probability,
            },
        }


@dataclass(frozen=True)
class RobustnessResult:
    """Robustness of a grasp along each direction.

    Attributes:
        distributions: the uncertain parameters.
        samples: the sampled values, shape (N, p).
        threshold: the required α_max [N].
        confidence: the confidence level of the intervals.
        seed: the Sobol seed.
        directions: per direction, the result.
        sweep: the underlying sweep (rows per sample and direction).
    """

    distributions: tuple[Distribution, ...]
    samples: Array
    threshold: float
    confidence: float
    seed: int
    directions: tuple[DirectionRobustness, ...]
    sweep: SweepResult = field(repr=False)

    @property
    def probability_all(self) -> float:
        """Fraction of the samples that hold the threshold in every direction."""
        ok = np.all([d.alpha >= self.threshold for d in self.directions], axis=0)
        return float(np.mean(ok))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        n = int(self.samples.shape[0])
        k = round(self.probability_all * n)
        return {
            "uncertain": [d.to_dict() for d in self.distributions],
            "samples": n,
            "seed": self.seed,
            "threshold": self.threshold,
            "confidence": self.confidence,
            "intervals": {"probability": "Wilson score", "mean": "CLT (normal, s/sqrt(N))"},
            "probability_all_directions": self.probability_all,
            "probability_all_directions_interval": list(wilson_interval(k, n, self.confidence)),
            "directions": [d.to_dict() for d in self.directions],
        }


def _check_confidence(confidence: float) -> float:
    if not (isinstance(confidence, int | float) and 0 < confidence < 1):
        raise InputError("confidence", f"expected a level in (0, 1), got {confidence!r}")
    return float(confidence)


def _with_task(grasp: Grasp, directions: ArrayLike | Task) -> tuple[Grasp, Array]:
    """The grasp with a task's weight as its base load, and the directions array."""
    if isinstance(directions, Task):
        grasp = grasp.replace(base_load=task_base_load(directions), mass=directions.mass)
        return grasp, np.asarray(directions.unique_directions(), dtype=float)
    return grasp, np.atleast_2d(np.asarray(directions, dtype=float))


def _summary(
    alpha: Array,
    modes: Sequence[str],
    threshold: float,
    confidence: float,
) -> dict[str, Any]:
    n = alpha.size
    k = int(np.count_nonzero(alpha >= threshold))
    z = float(stats.norm.ppf(0.5 + 0.5 * confidence))
    mean = float(np.mean(alpha))
    std = float(np.std(alpha, ddof=1)) if n > 1 else 0.0
    half = z * std / math.sqrt(n)
    q = np.quantile(alpha, [0.05, 0.5, 0.95])
    failed = sum(m in ("unreachable", "invalid_grasp", "solver_error") for m in modes)
    return {
        "probability": k / n,
        "interval": wilson_interval(k, n, confidence),
        "mean": mean,
        "mean_interval": (mean - half, mean + half),
        "std": std,
        "quantiles": (float(q[0]), float(q[1]), float(q[2])),
        "failed": int(failed),
    }


def robustness(
    grasp: Grasp,
    uncertain: Sequence[Distribution | str],
    directions: ArrayLike | Task,
    threshold: float,
    samples: int = 256,
    seed: int = 0,
    *,
    confidence: float = 0.95,
    executor: Executor | None = None,
    out: str | os.PathLike[str] | None = None,
    resume: bool = False,
    options: Mapping[str, Any] | None = None,
    first_order: bool = True,
    progress: bool = False,
) -> RobustnessResult:
    """P(α_max ≥ threshold) and the distribution of α_max under uncertain parameters.

    Args:
        grasp: the nominal grasp.
        uncertain: the distributions (or their ``NAME=DIST`` texts).
        directions: disturbance directions, shape (k, w), or a task (its distinct
            directions; its weight replaces the base load).
        threshold: the required α_max [N].
        samples: number of quasi-Monte-Carlo samples N.
        seed: the Sobol scrambling seed.
        confidence: level of the intervals.
        executor: where to run the solves (default: a process pool; see
            :func:`~pingrasp.design.sweep.sweep`).
        out: folder for the sweep's files (``rows.csv``, ...), resumable.
        resume: continue the sweep in ``out``.
        options: equilibrium solver options.
        first_order: also compute the first-order estimate (one sensitivity per
            direction at the nominal grasp).
        progress: show a progress bar.

    Raises:
        InputError: bad distributions, names, threshold, samples or confidence.
    """
    dists = tuple(d if isinstance(d, Distribution) else Distribution.parse(d) for d in uncertain)
    if not dists:
        raise InputError("uncertain", "expected at least one uncertain parameter")
    if not (isinstance(threshold, int | float) and math.isfinite(threshold) and threshold >= 0):
        raise InputError("threshold", f"expected a force >= 0 N, got {threshold!r}")
    confidence = _check_confidence(confidence)
    grasp, dirs = _with_task(grasp, directions)
    names = [d.name for d in dists]
    params = GraspParameters(grasp, names)
    for d in dirs:
        direction_6d(grasp, d)
    values = sample_points(dists, samples, seed)
    check_design_size(values.shape[0], MAX_DESIGN_POINTS, "samples")
    design = Design.from_points(names, values)
    res = _sample_sweep(
        params, design, dirs, threshold, executor, options, progress, out, resume,
        description=f"robust {grasp.name}",
        metadata={"robust": [d.to_dict() for d in dists], "seed": seed},
    )  # fmt: skip
    alpha = res.alpha().reshape(values.shape[0], dirs.shape[0])
    modes = res.modes().reshape(values.shape[0], dirs.shape[0])
    alpha = np.where(np.isfinite(alpha), alpha, 0.0)
    p0 = params.base_values()
    mean_p = np.array([d.mean for d in dists])
    var_p = np.array([d.spread for d in dists]) ** 2
    per: list[DirectionRobustness] = []
    for j, d in enumerate(dirs):
        col = alpha[:, j]
        summary = _summary(col, list(modes[:, j]), float(threshold), confidence)
        nominal: Sensitivity | None = None
        fo: FirstOrder | None = None
        if first_order:
            nominal = sensitivity(grasp, d, params, **dict(options or {}))
            if nominal.gradient is not None:
                g = nominal.gradient
                a0 = nominal.alpha_max
                lin = a0 + (values - p0) @ g
                fo = FirstOrder(
                    alpha_nominal=a0,
                    gradient=g,
                    mean=float(a0 + g @ (mean_p - p0)),
                    std=float(math.sqrt(float(np.sum(g**2 * var_p)))),
                    probability=float(np.mean(lin >= threshold)),
                )
        per.append(
            DirectionRobustness(
                direction=np.asarray(d, dtype=float),
                alpha=col,
                modes=tuple(str(m) for m in modes[:, j]),
                nominal=nominal,
                first_order=fo,
                **summary,
            )
        )
    return RobustnessResult(dists, values, float(threshold), confidence, int(seed), tuple(per), res)


@dataclass(frozen=True)
class RobustMap:
    """The probability over a grid of two design parameters.

    Attributes:
        names: the two design parameters.
        axes: their grid values, one 1D array each.
        probability: P(α_max ≥ threshold) per grid point and direction, shape (n1, n2, k).
        probability_all: P(every direction holds), shape (n1, n2).
        threshold: the required α_max [N].
        directions: shape (k, w).
        sweep: the underlying sweep (grid × samples points).
    """

    names: tuple[str, str]
    axes: tuple[Array, Array]
    probability: Array
    probability_all: Array
    threshold: float
    directions: Array
    sweep: SweepResult = field(repr=False)


def robust_sweep(
    grasp: Grasp,
    grid: Mapping[str, ArrayLike],
    uncertain: Sequence[Distribution | str],
    directions: ArrayLike | Task,
    threshold: float,
    samples: int = 64,
    seed: int = 0,
    *,
    executor: Executor | None = None,
    out: str | os.PathLike[str] | None = None,
    resume: bool = False,
    options: Mapping[str, Any] | None = None,
    progress: bool = False,
) -> RobustMap:
    """:func:`robustness`'s probability at every point of a two-parameter grid.

    The same N samples of the uncertain parameters at every grid point (common random
    numbers: the map is smooth), one sweep over grid × samples.

    Args:
        grasp: the nominal grasp.
        grid: two design parameter names → 1D values (names distinct from the uncertain).
        uncertain: the distributions (or their ``NAME=DIST`` texts).
        directions: directions (k, w), or a task.
        threshold: the required α_max [N].
        samples: samples N per grid point.
        seed: the Sobol seed.
        executor: where to run (see :func:`robustness`).
        out: folder of the sweep's files (resumable).
        resume: continue the sweep in ``out``.
        options: equilibrium solver options.
        progress: show a progress bar.
    """
    dists = tuple(d if isinstance(d, Distribution) else Distribution.parse(d) for d in uncertain)
    if len(grid) != 2:
        raise InputError("grid", f"expected two design parameters, got {len(grid)}")
    names = tuple(str(n) for n in grid)
    clash = set(names) & {d.name for d in dists}
    if clash:
        raise InputError("grid", f"{sorted(clash)} are both designed and uncertain")
    if not (isinstance(threshold, int | float) and math.isfinite(threshold) and threshold >= 0):
        raise InputError("threshold", f"expected a force >= 0 N, got {threshold!r}")
    grasp, dirs = _with_task(grasp, directions)
    axes = tuple(np.asarray(grid[n], dtype=float).ravel() for n in names)
    if any(a.size == 0 or not np.all(np.isfinite(a)) for a in axes):
        raise InputError("grid", "expected non-empty finite values for each design parameter")
    values = sample_points(dists, samples, seed)
    n1, n2 = axes[0].size, axes[1].size
    check_design_size(n1 * n2 * values.shape[0], MAX_DESIGN_POINTS, "samples")
    a1, a2 = np.meshgrid(axes[0], axes[1], indexing="ij")
    design_part = np.column_stack([a1.ravel(), a2.ravel()])
    pts = np.column_stack(
        [np.repeat(design_part, values.shape[0], axis=0), np.tile(values, (n1 * n2, 1))]
    )
    all_names = [*names, *(d.name for d in dists)]
    params = GraspParameters(grasp, all_names)
    res = _sample_sweep(
        params, Design.from_points(all_names, pts), dirs, threshold, executor, options,
        progress, out, resume,
        description=f"robust map {grasp.name}",
        metadata={"robust": [d.to_dict() for d in dists], "seed": seed, "grid": list(names)},
    )  # fmt: skip
    alpha = res.alpha().reshape(n1, n2, values.shape[0], dirs.shape[0])
    held = np.where(np.isfinite(alpha), alpha, 0.0) >= threshold
    return RobustMap(
        (names[0], names[1]),
        (axes[0], axes[1]),
        np.asarray(held.mean(axis=2)),
        np.asarray(np.all(held, axis=3).mean(axis=2)),
        float(threshold),
        dirs,
        res,
    )


def _sample_sweep(
    params: GraspParameters,
    design: Design,
    dirs: NDArray[np.float64],
    threshold: float,
    executor: Executor | None,
    options: Mapping[str, Any] | None,
    progress: bool,
    out: str | os.PathLike[str] | None,
    resume: bool,
    description: str,
    metadata: dict[str, Any],
) -> SweepResult:
    """The equilibrium sweep of sampled grasps (the robustness runs; any executor, resumable)."""
    return sweep(
        params,
        design,
        dirs,
        "equilibrium",
        float(threshold),
        executor,
        options=dict(options or {}),
        fallback_options=DEFAULT_FALLBACKS["equilibrium"],
        progress=progress,
        description=description,
        out=out,
        resume=resume,
        metadata=metadata,
    )
