"""Grasp optimisation: the parameters that best hold a task's disturbances.

:func:`optimise` maximises an objective over continuous grasp parameters within bounds
(the names of :mod:`pingrasp.design.parameters`, e.g. ``gain``, ``contact.finger1_tip.angle``,
``squeeze``):

- ``"worst"`` (default): the task's worst-direction ``min_d α_max(d)`` [N];
- ``"margin"``: ``min_d (α_max(d) − threshold_d)`` [N], with one threshold or one per
  direction (the same optimum as ``"worst"`` for one threshold; per-direction thresholds,
  e.g. ``m · a_required`` per phase, weigh the directions);
- ``"energy"``: Tsuji's minimum destabilising energy ΔEmin over all force directions
  [J] (:func:`pingrasp.stability.min_destabilising_energy`);
- a classical quality metric of :mod:`pingrasp.quality` (:data:`METRIC_OBJECTIVES`, e.g.
  ``"epsilon_l1"``, ``"sigma_min_G"``, ``"pcr"``), computed on each built grasp (with the
  task's weight as its base load) by :func:`pingrasp.quality.evaluate`; no stability
  solve except the final check of the optimum.

A grasp that fails at rest scores 0 (``α_max = 0``, ΔEmin = 0); one that cannot be built
(unreachable, invalid) or analysed scores :data:`PENALTY` below any real value
(:data:`METRIC_PENALTY` for a metric objective, some of which can be negative).

The search is derivative-free (the objective is a minimum over directions, with kinks
where the limiting direction or mode changes): first a seeded space-filling design
(Sobol by default, plus the base grasp when it lies within the bounds), then local
searches (Nelder-Mead, or Powell, both with bounds, in coordinates scaled to the unit
box) from the ``starts`` best distinct design points, each search one task on the
executor. The optimum is re-solved at the end with the solver called directly on the
built grasp (:func:`pingrasp.analyse`); its per-direction results are in the result.
Every count (grasps built, stability solves) is reported.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize

from .. import quality
from ..constants import FAILED_AT_REST
from ..exceptions import DegenerateGraspError, InputError, SolverError, UnknownNameError
from ..io.sweep_store import SweepRow
from ..model.grasp import Grasp
from ..stability import METHODS, StabilityResult, analyse, min_destabilising_energy
from .designs import Design
from .executors import executor_workers, process_pool
from .sweep import (
    _cached_build,
    _directions_and_build,
    _progress,
    build_grasp,
    build_payload,
    evaluate_points,
)
from .sweep_quality import quality_columns
from .task import Task

Array = NDArray[np.float64]

OBJECTIVES: tuple[str, ...] = ("worst", "margin", "energy")
#: The quality metrics the optimiser can maximise (the numeric classical ones).
METRIC_OBJECTIVES: tuple[str, ...] = tuple(n for n in quality.CLASSICAL if n != "force_closure")
#: Objective value of a point whose metric cannot be computed (below any metric's value).
METRIC_PENALTY = -1e9
LOCAL_METHODS: tuple[str, ...] = ("nelder-mead", "powell", "slsqp", "gradient")
#: Gradient search ("gradient"): initial and largest trust-region half-width (unit box).
TRUST_START = 0.1
TRUST_MAX = 0.5
#: Forward-difference step (unit-box coordinates) of a direction whose α_max is not
#: differentiable at an iterate of the gradient search (issue 18).
GRADIENT_FALLBACK_STEP = 1e-4
#: Objective value of a point that cannot be built or analysed (below any real value).
PENALTY = -1.0
#: Initial simplex size of Nelder-Mead, as a fraction of each parameter's range.
SIMPLEX_STEP = 0.1

__all__ = [
    "LOCAL_METHODS",
    "METRIC_OBJECTIVES",
    "METRIC_PENALTY",
    "OBJECTIVES",
    "PENALTY",
    "LocalSearch",
    "Objective",
    "OptimisationResult",
    "Trial",
    "optimise",
]


@dataclass(frozen=True)
class Objective:
    """What to maximise (see the module docstring).

    Attributes:
        kind: ``"worst"``, ``"margin"``, ``"energy"`` or a :data:`METRIC_OBJECTIVES` name.
        thresholds: per-direction thresholds for ``"margin"`` [N], shape (k,).
        energy_options: keyword arguments of
            :func:`~pingrasp.stability.min_destabilising_energy` (``"energy"``).
        quality_options: keyword arguments of :func:`pingrasp.quality.evaluate`
            (``edges``, ``torque_scale``) for a metric objective.
    """

    kind: str
    thresholds: tuple[float, ...] = ()
    energy_options: tuple[tuple[str, Any], ...] = ()
    quality_options: tuple[tuple[str, Any], ...] = ()

    @property
    def penalty(self) -> float:
        """The value of a point that cannot be built or analysed."""
        if self.kind in METRIC_OBJECTIVES:
            return METRIC_PENALTY
        if self.kind == "margin" and self.thresholds:
            return PENALTY - max(self.thresholds)
        return PENALTY


@dataclass(frozen=True)
class Trial:
    """One evaluated point of the optimiser (a trial).

    Attributes:
        values: parameter values, shape (p,).
        value: objective value ([N] or [J]; :data:`PENALTY` when not analysed).
        worst: ``min_d α_max(d)`` [N] (NaN when some direction was not analysed;
            NaN for ``"energy"``, which does not solve the task directions).
        modes: the mode per direction (or the ΔEmin mode, for ``"energy"``).
        solves: stability solves made for it.
        message: why it was not analysed, if so.
    """

    values: tuple[float, ...]
    value: float
    worst: float
    modes: tuple[str, ...]
    solves: int
    message: str = ""


def _score(
    rows: Sequence[SweepRow], objective: Objective
) -> tuple[float, float, tuple[str, ...], int, str]:
    """(value, worst, modes, solves, message) from the rows of one point."""
    modes = tuple(r.mode for r in rows)
    solves = sum(1 for r in rows if r.mode not in ("unreachable", "invalid_grasp"))
    bad = [r for r in rows if not r.analysed]
    if bad:
        return objective.penalty, float("nan"), modes, solves, bad[0].message
    alpha = np.array([r.alpha_max for r in rows])
    worst = float(np.min(alpha))
    if objective.kind == "margin":
        thr = np.asarray(objective.thresholds, dtype=float)
        return float(np.min(alpha - thr)), worst, modes, solves, ""
    return worst, worst, modes, solves, ""


def _evaluate(
    build: Callable[[dict[str, Any]], Grasp],
    names: Sequence[str],
    values: Sequence[float],
    directions: Array,
    method: str,
    options: Mapping[str, Any],
    fallbacks: Sequence[Mapping[str, Any]],
    objective: Objective,
) -> Trial:
    params = {n: float(v) for n, v in zip(names, values, strict=True)}
    vals = tuple(float(v) for v in values)
    if objective.kind in METRIC_OBJECTIVES:
        return _metric_trial(build, params, vals, objective)
    if objective.kind != "energy":
        rows = evaluate_points(build, [(0, params)], directions, method, options, fallbacks)
        value, worst, modes, solves, message = _score(rows, objective)
        return Trial(vals, value, worst, modes, solves, message)
    grasp, mode, message = build_grasp(build, params)  # energy: ΔEmin over force directions
    if grasp is None:
        return Trial(vals, objective.penalty, float("nan"), (mode,), 0, message)
    try:
        res = min_destabilising_energy(
            grasp, method, **dict(objective.energy_options), **dict(options)
        )
    except (SolverError, DegenerateGraspError) as exc:
        return Trial(vals, objective.penalty, float("nan"), ("solver_error",), 0, str(exc))
    value = 0.0 if res.mode in FAILED_AT_REST else float(res.energy)
    if not math.isfinite(value):
        return Trial(vals, objective.penalty, float("nan"), (res.mode,), res.solves)
    return Trial(vals, value, float("nan"), (res.mode,), res.solves)


def _metric_trial(
    build: Callable[[dict[str, Any]], Grasp],
    params: dict[str, float],
    vals: tuple[float, ...],
    objective: Objective,
) -> Trial:
    """A trial of a quality-metric objective (no stability solve)."""
    grasp, mode, message = build_grasp(build, params)
    if grasp is None:
        return Trial(vals, objective.penalty, float("nan"), (mode,), 0, message)
    try:
        report = quality.evaluate(grasp, [objective.kind], **dict(objective.quality_options))
    except (DegenerateGraspError, InputError) as exc:
        return Trial(vals, objective.penalty, float("nan"), ("invalid_grasp",), 0, str(exc))
    value = report[objective.kind]
    if value is None or not math.isfinite(float(value)):
        why = report.notes.get(objective.kind, f"{objective.kind} is not finite")
        return Trial(vals, objective.penalty, float("nan"), ("not_computed",), 0, why)
    return Trial(vals, float(value), float("nan"), ("ok",), 0)


def _design_chunk(
    token: str,
    payload: Any,
    names: Sequence[str],
    points: Sequence[Sequence[float]],
    directions: Array,
    method: str,
    options: Mapping[str, Any],
    fallbacks: Sequence[Mapping[str, Any]],
    objective: Objective,
) -> list[Trial]:
    """A task: evaluate design points (the build function cached per worker)."""
    build = _cached_build(token, payload)
    return [
        _evaluate(build, names, p, directions, method, options, fallbacks, objective)
        for p in points
    ]


@dataclass(frozen=True)
class LocalSearch:
    """One local search.

    Attributes:
        start: starting values, shape (p,).
        start_value: objective there.
        best: best values found, shape (p,).
        value: objective there.
        evaluations: grasps evaluated (distinct points).
        solves: stability solves made.
        message: the optimiser's status message.
    """

    start: tuple[float, ...]
    start_value: float
    best: tuple[float, ...]
    value: float
    evaluations: int
    solves: int
    message: str
    best_evaluation: Trial | None = field(default=None, compare=False)


def _local_search(
    token: str,
    payload: Any,
    names: Sequence[str],
    lows: Sequence[float],
    highs: Sequence[float],
    start: Trial,
    directions: Array,
    method: str,
    options: Mapping[str, Any],
    fallbacks: Sequence[Mapping[str, Any]],
    objective: Objective,
    local: str,
    maxfev: int,
    xatol: float,
    fatol: float,
) -> LocalSearch:
    """A task: one bounded search from ``start`` (unit-box coordinates).

    Derivative-free (Nelder-Mead, Powell), or ``"slsqp"``: the gradient search of
    :func:`_gradient_search`.
    """
    build = _cached_build(token, payload)
    if local == "slsqp":
        return _gradient_search(
            build,
            names,
            lows,
            highs,
            start,
            directions,
            options,
            fallbacks,
            objective,
            maxfev,
            fatol,
        )
    if local == "gradient":
        return _trust_region_search(
            build,
            names,
            lows,
            highs,
            start,
            directions,
            options,
            fallbacks,
            objective,
            maxfev,
            xatol,
            fatol,
        )
    lo, hi = np.asarray(lows, dtype=float), np.asarray(highs, dtype=float)
    span = np.where(hi > lo, hi - lo, 1.0)
    seen: dict[tuple[float, ...], Trial] = {start.values: start}
    solves = 0

    def to_values(u: Array) -> tuple[float, ...]:
        x = np.clip(lo + np.clip(u, 0.0, 1.0) * span, lo, hi)
        return tuple(float(v) for v in x)

    def f(u: Array) -> float:
        nonlocal solves
        x = to_values(np.asarray(u, dtype=float))
        ev = seen.get(x)
        if ev is None:
            ev = _evaluate(build, names, x, directions, method, options, fallbacks, objective)
            seen[x] = ev
            solves += ev.solves
        return -ev.value

    u0 = (np.asarray(start.values) - lo) / span
    p = u0.size
    if local == "nelder-mead":
        simplex = [u0]
        for i in range(p):
            step = np.zeros(p)
            step[i] = SIMPLEX_STEP if u0[i] + SIMPLEX_STEP <= 1.0 else -SIMPLEX_STEP
            simplex.append(u0 + step)
        res = minimize(
            f,
            u0,
            method="Nelder-Mead",
            bounds=[(0.0, 1.0)] * p,
            options={
                "maxfev": maxfev,
                "xatol": xatol,
                "fatol": fatol,
                "initial_simplex": np.array(simplex),
            },
        )
    else:
        res = minimize(
            f,
            u0,
            method="Powell",
            bounds=[(0.0, 1.0)] * p,
            options={"maxfev": maxfev, "xtol": xatol, "ftol": fatol},
        )
    best = max(seen.values(), key=lambda e: (e.value, [-abs(v) for v in e.values]))
    return LocalSearch(
        start.values,
        start.value,
        best.values,
        best.value,
        len(seen) - 1,
        solves,
        str(res.message),
        best,
    )


def _gradient_trial(
    build: Any,
    names: Sequence[str],
    x: tuple[float, ...],
    directions: Array,
    options: Mapping[str, Any],
    fallbacks: Sequence[Mapping[str, Any]],
    objective: Objective,
    span: Array,
) -> tuple[Trial, Array, Array]:
    """(trial, α − threshold per direction (k,), their gradients in the unit box (k, p)).

    One equilibrium solve per direction and its sensitivity (implicit differentiation,
    :func:`pingrasp.design.sensitivity.sensitivity`); a direction that is not
    differentiable there gets forward differences of its α_max (p more solves, counted).
    A grasp that fails at rest has α = 0 and no gradient (flat).
    """
    from .grasp_parameters import GraspParameters
    from .sensitivity import sensitivity

    k, p = directions.shape[0], len(names)
    thr = np.asarray(objective.thresholds if objective.kind == "margin" else [0.0] * k)
    grasp, mode, message = build_grasp(build, dict(zip(names, x, strict=True)))
    if grasp is None:
        pen = np.full(k, objective.penalty)
        return (
            Trial(x, objective.penalty, float("nan"), (mode,) * k, 0, message),
            pen,
            np.zeros((k, p)),
        )
    gp = GraspParameters(build.base, list(names))
    solves = 0
    alpha = np.zeros(k)
    grads = np.zeros((k, p))
    modes: list[str] = []
    for attempt in [dict(options)] + [{**options, **f} for f in fallbacks]:
        try:
            results = analyse(grasp, list(directions), method="equilibrium", **attempt)
            break
        except SolverError as exc:
            error = str(exc)
    else:
        pen = np.full(k, objective.penalty)
        return (
            Trial(x, objective.penalty, float("nan"), ("solver_error",) * k, 0, error),
            pen,
            grads,
        )
    solves += k
    for j, r in enumerate(results):
        modes.append(r.mode)
        if r.mode in FAILED_AT_REST:
            continue
        alpha[j] = r.alpha_max
        sens = sensitivity(grasp, directions[j], gp, result=r, at=x)
        if sens.gradient is not None:
            grads[j] = sens.gradient * span
            continue
        for i in range(p):  # not differentiable here: forward differences of α_max
            u = np.array(x, dtype=float)
            u[i] += GRADIENT_FALLBACK_STEP * span[i]
            g2, _, _ = build_grasp(build, dict(zip(names, map(float, u), strict=True)))
            solves += 1
            if g2 is None:
                continue
            try:
                a2 = analyse(g2, [directions[j]], method="equilibrium", **options)[0]
            except SolverError:
                continue
            a2v = 0.0 if a2.mode in FAILED_AT_REST else a2.alpha_max
            grads[j, i] = (a2v - alpha[j]) / GRADIENT_FALLBACK_STEP
    margin = alpha - thr
    value = float(np.min(margin))
    return Trial(x, value, float(np.min(alpha)), tuple(modes), solves), margin, grads


class _Budget(Exception):
    """The gradient search used its evaluations."""


def _gradient_search(
    build: Any,
    names: Sequence[str],
    lows: Sequence[float],
    highs: Sequence[float],
    start: Trial,
    directions: Array,
    options: Mapping[str, Any],
    fallbacks: Sequence[Mapping[str, Any]],
    objective: Objective,
    maxfev: int,
    fatol: float,
) -> LocalSearch:
    """SLSQP on the epigraph form ``max t s.t. α_d(p) − threshold_d ≥ t`` (issue 18).

    Unit-box coordinates ``u`` with bounds [0, 1]; the constraint Jacobian comes from the
    sensitivities of every direction (:func:`_gradient_trial`), so one iterate costs one
    solve per direction plus its implicit derivative. At most ``maxfev`` iterates.
    """
    if objective.kind not in ("worst", "margin"):
        raise InputError("local", "slsqp needs the objective 'worst' or 'margin'")
    if not hasattr(build, "base") or not hasattr(build, "names"):
        raise InputError("local", "slsqp needs a Parameterisation as the build function")
    lo, hi = np.asarray(lows, dtype=float), np.asarray(highs, dtype=float)
    span = np.where(hi > lo, hi - lo, 1.0)
    p = lo.size
    cache: dict[tuple[float, ...], tuple[Trial, Array, Array]] = {}
    solves = 0

    def at(u: Array) -> tuple[Trial, Array, Array]:
        nonlocal solves
        x = tuple(float(v) for v in np.clip(lo + np.clip(u[:p], 0.0, 1.0) * span, lo, hi))
        hit = cache.get(x)
        if hit is None:
            if len(cache) >= maxfev:
                raise _Budget
            hit = _gradient_trial(build, names, x, directions, options, fallbacks, objective, span)
            cache[x] = hit
            solves += hit[0].solves
        return hit

    u0 = (np.asarray(start.values) - lo) / span
    _, m0, _ = at(u0)
    x0 = np.concatenate([u0, [float(np.min(m0))]])
    message = ""
    try:
        res = minimize(
            lambda z: -z[-1],
            x0,
            jac=lambda z: np.concatenate([np.zeros(p), [-1.0]]),
            method="SLSQP",
            bounds=[(0.0, 1.0)] * p + [(None, None)],
            constraints=[
                {
                    "type": "ineq",
                    "fun": lambda z: at(z)[1] - z[-1],
                    "jac": lambda z: np.hstack([at(z)[2], -np.ones((directions.shape[0], 1))]),
                }
            ],
            options={"maxiter": maxfev, "ftol": fatol},
        )
        message = str(res.message)
    except _Budget:
        message = f"stopped after maxfev = {maxfev} iterates"
    trials = [t for t, _, _ in cache.values()]
    best = max([start, *trials], key=lambda e: (e.value, [-abs(v) for v in e.values]))
    return LocalSearch(
        start.values,
        start.value,
        best.values,
        best.value,
        len([t for t in trials if t.values != start.values]),
        solves,
        message,
        best,
    )


def _trust_region_search(
    build: Any,
    names: Sequence[str],
    lows: Sequence[float],
    highs: Sequence[float],
    start: Trial,
    directions: Array,
    options: Mapping[str, Any],
    fallbacks: Sequence[Mapping[str, Any]],
    objective: Objective,
    maxfev: int,
    xatol: float,
    fatol: float,
) -> LocalSearch:
    """Trust-region sequential linear programming on the epigraph form (issue 18).

    At an iterate ``u`` (unit box) with margins ``m_d`` and their gradients ``g_d`` (the
    sensitivities, :func:`_gradient_trial`), the step solves the linear program
    ``max s  s.t.  m_d + g_d·δ ≥ s (every d), 0 ≤ u + δ ≤ 1, |δ_i| ≤ Δ`` (HiGHS). The step
    is taken when the true ``min_d m_d`` rises by at least a tenth of the predicted rise
    (the trust region ``Δ`` doubles when it rises by three quarters), else ``Δ`` shrinks
    fourfold: a kink (another direction becoming the worst) and a jump of α_max (a fold
    appearing on the path, α_max falls discontinuously) are approached from the side that
    holds. Stops when ``Δ < xatol``, the predicted rise is below ``fatol`` or after
    ``maxfev`` iterates.
    """
    from scipy.optimize import linprog

    if objective.kind not in ("worst", "margin"):
        raise InputError("local", "gradient needs the objective 'worst' or 'margin'")
    if not hasattr(build, "base") or not hasattr(build, "names"):
        raise InputError("local", "gradient needs a Parameterisation as the build function")
    lo, hi = np.asarray(lows, dtype=float), np.asarray(highs, dtype=float)
    span = np.where(hi > lo, hi - lo, 1.0)
    p, k = lo.size, directions.shape[0]

    def values(u: Array) -> tuple[float, ...]:
        return tuple(float(v) for v in np.clip(lo + np.clip(u, 0.0, 1.0) * span, lo, hi))

    u = (np.asarray(start.values) - lo) / span
    trial, m, g = _gradient_trial(
        build, names, values(u), directions, options, fallbacks, objective, span
    )
    solves, evaluations = trial.solves, 0
    best = trial
    radius = TRUST_START
    message = f"stopped after maxfev = {maxfev} iterates"
    while evaluations < maxfev:
        value = float(np.min(m))
        # variables (δ, s): minimise −s; rows: s − g_d·δ ≤ m_d
        c = np.zeros(p + 1)
        c[-1] = -1.0
        a_ub = np.hstack([-g, np.ones((k, 1))])
        bounds = [(max(-radius, -ui), min(radius, 1.0 - ui)) for ui in u] + [(None, None)]
        lp = linprog(c, A_ub=a_ub, b_ub=m, bounds=bounds, method="highs")
        if lp.status != 0:
            message = f"the step's linear program failed: {lp.message}"
            break
        step, predicted = lp.x[:p], float(lp.x[-1]) - value
        if predicted < fatol:
            message = f"predicted rise below fatol = {fatol:g}"
            break
        u_new = np.clip(u + step, 0.0, 1.0)
        t_new, m_new, g_new = _gradient_trial(
            build, names, values(u_new), directions, options, fallbacks, objective, span
        )
        evaluations += 1
        solves += t_new.solves
        rise = float(np.min(m_new)) - value
        if rise >= 0.1 * predicted:
            u, m, g = u_new, m_new, g_new
            if t_new.value > best.value:
                best = t_new
            if rise >= 0.75 * predicted:
                radius = min(2.0 * radius, TRUST_MAX)
        else:
            radius *= 0.25
        if radius < xatol:
            message = f"trust region below xatol = {xatol:g}"
            break
    return LocalSearch(
        start.values, start.value, best.values, best.value, evaluations, solves, message, best
    )


@dataclass(frozen=True)
class OptimisationResult:
    """The optimum found by :func:`optimise`.

    Attributes:
        names: parameter names, in order.
        values: the optimum's values, shape (p,).
        objective: the objective's kind.
        value: its value at the optimum ([N]; [J] for ``"energy"``).
        worst_alpha: ``min_d α_max(d)`` at the optimum from the final direct solve [N].
        grasp: the optimum grasp.
        directions: the task directions, shape (k, w).
        results: the solver's result per direction on :attr:`grasp` (a direct call).
        base_value: the objective of the base grasp if it was within the bounds, else
            None.
        design_best: the best design point (values and value).
        searches: the local searches, best first.
        evaluations: grasps evaluated in total (design + local searches).
        solves: stability solves in total (design + local searches + final check).
        method: the stability method.
        elapsed: wall-clock time [s].
    """

    names: tuple[str, ...]
    values: Array
    objective: str
    value: float
    worst_alpha: float
    grasp: Grasp
    directions: Array
    results: tuple[StabilityResult, ...]
    base_value: float | None
    design_best: Trial
    searches: tuple[LocalSearch, ...]
    evaluations: int
    solves: int
    method: str
    elapsed: float = 0.0

    @property
    def params(self) -> dict[str, float]:
        """The optimum as ``name → value``."""
        return {n: float(v) for n, v in zip(self.names, self.values, strict=True)}

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly summary (per-direction results without their paths)."""

        def fin(x: float | None) -> float | None:
            return None if x is None or not math.isfinite(x) else float(x)

        return {
            "names": list(self.names),
            "params": self.params,
            "objective": self.objective,
            "value": fin(self.value),
            "worst_alpha": fin(self.worst_alpha),
            "base_value": fin(self.base_value),
            "method": self.method,
            "directions": self.directions.tolist(),
            "results": [
                {
                    "direction": r.direction.tolist(),
                    "alpha_max": fin(r.alpha_max),
                    "mode": r.mode,
                    "limiting_contact": r.limiting_contact,
                    "energy": fin(r.energy),
                }
                for r in self.results
            ],
            "design_best": {
                "params": dict(zip(self.names, self.design_best.values, strict=True)),
                "value": fin(self.design_best.value),
            },
            "searches": [
                {
                    "start": list(s.start),
                    "start_value": fin(s.start_value),
                    "best": list(s.best),
                    "value": fin(s.value),
                    "evaluations": s.evaluations,
                    "solves": s.solves,
                    "message": s.message,
                }
                for s in self.searches
            ],
            "evaluations": self.evaluations,
            "solves": self.solves,
            "elapsed_s": self.elapsed,
        }


def _bounds(
    bounds: Mapping[str, Sequence[float]], build: Any
) -> tuple[tuple[str, ...], Array, Array]:
    if not bounds:
        raise InputError("bounds", "expected at least one parameter with (low, high)")
    names = tuple(str(n) for n in bounds)
    lows, highs = [], []
    for n in names:
        spec = tuple(bounds[n])
        if len(spec) != 2:
            raise InputError(f"bounds.{n}", f"expected (low, high), got {spec}")
        lo, hi = float(spec[0]), float(spec[1])
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise InputError(f"bounds.{n}", f"expected finite low < high, got {spec}")
        lows.append(lo)
        highs.append(hi)
    own = getattr(build, "names", None)
    if own is not None and set(own) != set(names):
        raise InputError(
            "bounds", f"expected bounds for exactly the parameters {list(own)}, got {list(names)}"
        )
    return names, np.array(lows), np.array(highs)


def _distinct_best(
    evals: Sequence[Trial], n: int, lo: Array, hi: Array, min_gap: float, penalty: float
) -> list[Trial]:
    """Up to ``n`` best analysed evaluations, at least ``min_gap`` apart (unit box)."""
    span = np.where(hi > lo, hi - lo, 1.0)
    order = sorted(
        (e for e in evals if e.value > penalty and math.isfinite(e.value)),
        key=lambda e: -e.value,
    )
    chosen: list[Trial] = []
    for e in order:
        u = (np.asarray(e.values) - lo) / span
        if all(np.linalg.norm(u - (np.asarray(c.values) - lo) / span) >= min_gap for c in chosen):
            chosen.append(e)
        if len(chosen) == n:
            break
    return chosen


def optimise(
    build: Callable[[dict[str, Any]], Grasp],
    bounds: Mapping[str, Sequence[float]],
    directions: ArrayLike | Task,
    objective: str = "worst",
    method: str = "equilibrium",
    threshold: float | ArrayLike = 0.7,
    *,
    options: Mapping[str, Any] | None = None,
    fallback_options: Sequence[Mapping[str, Any]] = (),
    design: str = "sobol",
    samples: int = 32,
    seed: int = 0,
    starts: int = 2,
    local: str = "nelder-mead",
    maxfev: int = 120,
    xatol: float = 1e-3,
    fatol: float = 1e-4,
    energy_options: Mapping[str, Any] | None = None,
    edges: int = quality.DEFAULT_EDGES,
    torque_scale: float | None = None,
    include_base: bool = True,
    executor: Executor | None = None,
    progress: bool = True,
) -> OptimisationResult:
    """Maximise a task objective over grasp parameters within bounds.

    Args:
        build: parameters (dict) → grasp, usually a
            :class:`~pingrasp.design.parameters.Parameterisation` (its names must be those of
            ``bounds``); picklable.
        bounds: name → ``(low, high)``, continuous parameters.
        directions: the task directions, shape (k, w), or a :class:`~pingrasp.design.task.Task`
            (its distinct disturbance directions; its weight replaces the base load).
        objective: ``"worst"``, ``"margin"``, ``"energy"`` or a quality metric of
            :data:`METRIC_OBJECTIVES` (module docstring).
        method: stability method.
        threshold: the required ``α_max`` [N] for ``"margin"``: one, or one per
            direction (k,).
        options: solver options.
        fallback_options: options tried in turn when the solver fails at a point.
        design: the initial design, ``"sobol"``, ``"halton"`` or ``"random"``.
        samples: its number of points.
        seed: its seed.
        starts: local searches, from the best distinct design points.
        local: ``"nelder-mead"`` or ``"powell"`` (both bounded, derivative-free), or
            ``"slsqp"``: bounded SLSQP on the epigraph form with the sensitivities of
            α_max, or ``"gradient"``: trust-region sequential linear programming on the
            same form (:func:`_trust_region_search`; issue 18; equilibrium method,
            objectives ``"worst"``/``"margin"``).
        maxfev: objective evaluations per local search at most.
        xatol: tolerance on the parameters, as a fraction of each range.
        fatol: tolerance on the objective ([N] or [J]).
        energy_options: options of
            :func:`~pingrasp.stability.min_destabilising_energy` (``"energy"``; default
            ``samples=16, refine=False``: the sampled minimum over 16 force directions).
        edges: edges of each spatial polyhedral friction cone (metric objectives).
        torque_scale: torque scale of the metric objectives [m] (default: the object's
            bounding radius).
        include_base: add the base grasp (``build.base_values()``) to the design when it
            lies within the bounds.
        executor: where to run (default: a process pool over ``os.cpu_count()``).
        progress: show progress bars (tqdm).

    Returns:
        The optimum, checked by a direct solve.

    Raises:
        InputError: bad bounds, threshold, counts or tolerances; no design point could
            be analysed.
        UnknownNameError: an unknown objective, method, design or local method.
    """
    start_time = time.perf_counter()
    if objective not in OBJECTIVES + METRIC_OBJECTIVES:
        raise UnknownNameError(
            "objective", objective, OBJECTIVES + METRIC_OBJECTIVES, what="objective"
        )
    q_opts: dict[str, Any] = {}
    if objective in METRIC_OBJECTIVES:  # checked here, not once per trial
        columns = quality_columns([objective], edges, torque_scale)
        if columns is not None:
            q_opts = {"edges": columns.edges, "torque_scale": columns.torque_scale}
    if method not in METHODS:
        raise UnknownNameError("method", method, list(METHODS), what="method")
    if local not in LOCAL_METHODS:
        raise UnknownNameError("local", local, LOCAL_METHODS, what="local method")
    if local in ("slsqp", "gradient") and (
        method != "equilibrium" or objective not in ("worst", "margin")
    ):
        raise InputError(
            "local",
            f"{local} needs the equilibrium method and the objective 'worst' or 'margin'",
        )
    for key, val in (("samples", samples), ("starts", starts), ("maxfev", maxfev)):
        if isinstance(val, bool) or not isinstance(val, int) or val < 1:
            raise InputError(key, f"expected a positive integer, got {val!r}")
    for key, tol in (("xatol", xatol), ("fatol", fatol)):
        if not (isinstance(tol, int | float) and math.isfinite(tol) and tol > 0):
            raise InputError(key, f"expected a positive tolerance, got {tol!r}")
    names, lo, hi = _bounds(bounds, build)
    dirs, build, _ = _directions_and_build(build, directions)
    thr = np.asarray(threshold, dtype=float)
    if thr.ndim == 0:
        thr = np.full(dirs.shape[0], float(thr))
    if thr.shape != (dirs.shape[0],) or not np.all(np.isfinite(thr)):
        raise InputError(
            "threshold", f"expected one finite threshold [N] or {dirs.shape[0]}, got {thr.shape}"
        )
    e_opts = dict(energy_options or {"samples": 16, "refine": False})
    obj = Objective(
        objective,
        tuple(float(t) for t in thr),
        tuple(sorted(e_opts.items())),
        tuple(sorted(q_opts.items())),
    )
    opts = dict(options or {})
    fallbacks = tuple(dict(f) for f in fallback_options)

    sample = Design.from_bounds(
        {n: (float(a), float(b)) for n, a, b in zip(names, lo, hi, strict=True)},
        design,
        samples,
        seed,
    )
    points = [tuple(float(p[n]) for n in names) for p in sample.points]
    base_point: tuple[float, ...] | None = None
    base_values = getattr(build, "base_values", None)
    if include_base and callable(base_values):
        bv = np.asarray(base_values(), dtype=float)
        order = list(getattr(build, "names", names))
        bv = np.array([bv[order.index(n)] for n in names])
        if np.all(np.isfinite(bv)) and np.all(bv >= lo) and np.all(bv <= hi):
            base_point = tuple(float(v) for v in bv)
            points.insert(0, base_point)

    own = executor is None
    pool: Executor = process_pool(os.cpu_count()) if executor is None else executor
    try:
        token, payload = build_payload(build, pool)
    except InputError:
        if own:
            pool.shutdown(wait=False)
        raise
    try:
        evals = _run_design(
            pool, token, payload, names, points, dirs, method, opts, fallbacks, obj, progress
        )
        base_value = evals[0].value if base_point is not None else None
        chosen = _distinct_best(evals, starts, lo, hi, 2 * SIMPLEX_STEP, obj.penalty)
        if not chosen:
            first = next((e.message for e in evals if e.message), "")
            raise InputError(
                "bounds",
                f"no design point could be analysed (of {len(evals)}); widen or move the "
                f"bounds" + (f"; first error: {first}" if first else ""),
            )
        searches = _run_searches(
            pool,
            token,
            payload,
            names,
            lo,
            hi,
            chosen,
            dirs,
            method,
            opts,
            fallbacks,
            obj,
            local,
            maxfev,
            xatol,
            fatol,
            progress,
        )
    finally:
        if own:
            pool.shutdown(wait=True, cancel_futures=True)
    design_best = max(evals, key=lambda e: e.value)
    candidates = [design_best] + [s.best_evaluation for s in searches if s.best_evaluation]
    best = max(candidates, key=lambda e: e.value)
    params = {n: float(v) for n, v in zip(names, best.values, strict=True)}
    grasp = build(params)
    results = _final_results(grasp, dirs, method, opts, fallbacks)
    alphas = [0.0 if r.mode in FAILED_AT_REST else r.alpha_max for r in results]
    solves = sum(e.solves for e in evals) + sum(s.solves for s in searches) + len(results)
    value = best.value
    if objective in ("worst", "margin"):
        value = float(min(np.asarray(alphas) - (thr if objective == "margin" else 0.0)))
    return OptimisationResult(
        names,
        np.array(best.values),
        objective,
        value,
        float(min(alphas)),
        grasp,
        dirs,
        tuple(results),
        base_value,
        design_best,
        tuple(sorted(searches, key=lambda s: -s.value)),
        len(evals) + sum(s.evaluations for s in searches),
        solves,
        method,
        time.perf_counter() - start_time,
    )


def _run_design(
    pool: Executor,
    token: str,
    payload: Any,
    names: tuple[str, ...],
    points: list[tuple[float, ...]],
    dirs: Array,
    method: str,
    opts: dict[str, Any],
    fallbacks: tuple[dict[str, Any], ...],
    obj: Objective,
    progress: bool,
) -> list[Trial]:
    workers = executor_workers(pool)
    size = max(1, min(16, math.ceil(len(points) / (4 * workers))))
    bar = _progress(len(points), "optimise: design", progress)
    out: dict[int, list[Trial]] = {}
    try:
        futures: dict[Future[list[Trial]], tuple[int, int]] = {}
        for start in range(0, len(points), size):
            chunk = points[start : start + size]
            fut = pool.submit(
                _design_chunk, token, payload, names, chunk, dirs, method, opts, fallbacks, obj
            )
            futures[fut] = (start, len(chunk))
        pending = set(futures)
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                start, n = futures[fut]
                out[start] = fut.result()
                if bar is not None:
                    bar.update(n)
    except KeyboardInterrupt:
        for fut in futures:
            fut.cancel()
        raise
    finally:
        if bar is not None:
            bar.close()
    return [e for start in sorted(out) for e in out[start]]


def _run_searches(
    pool: Executor,
    token: str,
    payload: Any,
    names: tuple[str, ...],
    lo: Array,
    hi: Array,
    chosen: list[Trial],
    dirs: Array,
    method: str,
    opts: dict[str, Any],
    fallbacks: tuple[dict[str, Any], ...],
    obj: Objective,
    local: str,
    maxfev: int,
    xatol: float,
    fatol: float,
    progress: bool,
) -> list[LocalSearch]:
    bar = _progress(len(chosen), f"optimise: {local}", progress)
    futures: list[Future[LocalSearch]] = []
    out: list[LocalSearch] = []
    try:
        for ev in chosen:
            futures.append(
                pool.submit(
                    _local_search,
                    token,
                    payload,
                    names,
                    tuple(lo),
                    tuple(hi),
                    ev,
                    dirs,
                    method,
                    opts,
                    fallbacks,
                    obj,
                    local,
                    maxfev,
                    xatol,
                    fatol,
                )
            )
        pending = set(futures)
        best = -math.inf
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                res = fut.result()
                out.append(res)
                best = max(best, res.value)
                if bar is not None:
                    bar.set_postfix(best=f"{best:.4g}")
                    bar.update(1)
    except KeyboardInterrupt:
        for fut in futures:
            fut.cancel()
        raise
    finally:
        if bar is not None:
            bar.close()
    return sorted(out, key=lambda s: s.start)


def _final_results(
    grasp: Grasp,
    dirs: Array,
    method: str,
    opts: Mapping[str, Any],
    fallbacks: Sequence[Mapping[str, Any]],
) -> list[StabilityResult]:
    """The solver called directly on the optimum (fallback options if it fails)."""
    error: SolverError | None = None
    for attempt in [dict(opts)] + [{**opts, **f} for f in fallbacks]:
        try:
            return analyse(grasp, list(dirs), method=method, **attempt)
        except SolverError as exc:
            error = exc
    if error is None:  # pragma: no cover - the loop runs at least once
        raise SolverError("optimise: no solve attempted")
    raise error
