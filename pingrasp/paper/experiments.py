"""Reproduce the paper's case study (Section IV) with pingrasp's solvers.

``pingrasp paper --out DIR [--quick] [--jobs N]`` calls :func:`main`, which writes

- ``DIR/report.md``: Table I and Table II beside the paper's numbers, a time-scaled
  trajectory, the grasp-selection sets (Fig. 4), the tolerated forces and equilibrium
  regions (Fig. 5/6), the sensitivity to the unknowns (fingertip compliance, weight), the
  critical gain, and a discussion of what is and is not reproduced;
- ``DIR/results.json``: every number of the report (the text is generated from it);
- ``DIR/*.png``: the figures; ``DIR/tables/*.csv``: one row per grasp and direction for
  every sweep.

Two methods run side by side: ``"equilibrium"`` (the exact model; our answer) and
``"incremental"`` (the paper's Algorithm 1). The physics and the case study are those of
docs/model.md; the assumptions are listed in the report. The heavy parts (the Fig. 4 grid, the
rings of directions, the sensitivity) run through :func:`pingrasp.design.sweep.sweep` on a
process pool.
"""

from __future__ import annotations

import functools
import itertools
import math
import os
import sys
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ThreadPoolExecutor, wait
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from ..constants import FAILED_AT_REST
from ..design.executors import SerialExecutor, T, executor_workers
from ..design.sweep import SweepResult, sweep
from ..design.task import PROFILES, Task
from ..exceptions import IKError, InputError, SolverError, UnknownNameError
from ..model.grasp import Grasp
from ..model.hand import Hand
from ..stability import max_disturbance
from ..stability.model import EquilibriumModel
from . import casestudy as cs

Array = NDArray[np.float64]

#: The paper's Table II: largest acceleration norm per phase [m/s²], in the order
#: [OA] beginning, [OA] end, [AB] beginning, [AB] end, [BC] beginning, [BC] end.
PAPER_TABLE_II = (0.480, 0.350, 0.280, 0.280, 0.350, 0.480)
#: Required disturbance for the whole task (Section IV.D) [N].
THRESHOLD = 0.7
#: Fig. 4 axes: gain kp [N·m/rad] and contact-1 angle α_Xc1 [rad].
FIG4_KP = (0.02, 2.0)
FIG4_ANGLE = (-0.6, 1.0)
#: The grasps of Fig. 5 and 6 (kp [N·m/rad], α_Xc1 [rad]), and the nominal gain.
FIG5_GRASP = (0.3, 0.0)
FIG6_GRASP = (0.3, -math.pi / 8)
NOMINAL_KP = 5.0
#: Link length of the paper's hand [m].
LINK = 0.1
#: Fingertip compliances of the sensitivity study [mm/N] (tangential = normal).
COMPLIANCES_MM = (0.0, 2.0, 5.0, 8.2, 10.0)
#: Options tried in turn when the equilibrium continuation does not converge.
EQUILIBRIUM_FALLBACKS: tuple[dict[str, float], ...] = (
    {"tol": 1e-6},
    {"step": 0.05},
    {"tol": 1e-6, "step": 0.05},
)
METHODS = ("equilibrium", "incremental")
#: Panels of Fig. 4: (key, method, weight, title).
FIG4_PANELS = (
    ("equilibrium", "equilibrium", True, "equilibrium (exact model), weight"),
    ("equilibrium_no_weight", "equilibrium", False, "equilibrium (exact model), no weight"),
    ("incremental", "incremental", True, "Algorithm 1, weight"),
)
METHOD_NAMES = {"equilibrium": "equilibrium (exact model)", "incremental": "Algorithm 1"}


@dataclass(frozen=True)
class Settings:
    """Resolution of every part of the reproduction.

    Attributes:
        quick: coarse mode (a fast check).
        table_step: Algorithm 1's load step for Table I and the sensitivity [N].
        fig4_grid: (kp, α_Xc1) points of the equilibrium Fig. 4 sweep (weight on).
        fig4_no_weight_grid: the same without the weight (an extra panel).
        fig4_incremental_grid: (kp, α_Xc1) points of the Algorithm 1 Fig. 4 sweep.
        fig4_incremental_step: Algorithm 1's load step in Fig. 4 [N].
        fig4_incremental_alpha_limit: Algorithm 1 stops there in Fig. 4 [N] (only
            ``α_max >= threshold`` matters; larger values are reported as this bound).
        ring: directions of the dense ring of Fig. 5/6 (a multiple of 8, so that the
            task directions are on it).
        ring_incremental_step: Algorithm 1's load step on the ring [N].
        compliances_mm: fingertip compliances of the sensitivity study [mm/N].
        sensitivity_step: Algorithm 1's load step in the sensitivity study [N].
        safety: safety factor of the time scaling.
        task_lengths: lengths of [OA], [AB], [BC] [m] (the paper gives none).
    """

    quick: bool = False
    table_step: float = 0.01
    fig4_grid: tuple[int, int] = (60, 60)
    fig4_no_weight_grid: tuple[int, int] = (50, 50)
    fig4_incremental_grid: tuple[int, int] = (60, 60)
    fig4_incremental_step: float = 0.05
    fig4_incremental_alpha_limit: float = 1.5
    ring: int = 72
    ring_incremental_step: float = 0.05
    compliances_mm: tuple[float, ...] = COMPLIANCES_MM
    sensitivity_step: float = 0.01
    safety: float = 0.8
    task_lengths: tuple[float, float, float] = (0.2, 0.3, 0.2)

    @classmethod
    def full(cls) -> Settings:
        """The full reproduction (under 10 minutes on 2 cores)."""
        return cls()

    @classmethod
    def coarse(cls) -> Settings:
        """The quick check (under a minute on 2 cores)."""
        return cls(
            quick=True,
            fig4_grid=(12, 12),
            fig4_no_weight_grid=(10, 10),
            fig4_incremental_grid=(8, 8),
            fig4_incremental_step=0.1,
            ring=16,
            ring_incremental_step=0.1,
            compliances_mm=(0.0, 8.2),
            sensitivity_step=0.05,
        )


# ---------------------------------------------------------------------- grasp builder
_LOCAL = threading.local()
_BUILD_KEYS = ("kp", "contact_angle", "compliance", "weight", "internal_force", "mu")


def shared_hand() -> Hand:
    """The paper's hand, loaded once per thread (a Hand's data must not be shared)."""
    hand = getattr(_LOCAL, "hand", None)
    if hand is None:
        hand = cs.paper_hand()
        _LOCAL.hand = hand
    return hand


#: Largest number of contact-1 IK solutions kept per thread (Fig. 4 has ~100 angles).
IK_CACHE_SIZE = 1024


def contact_one_q(angle: float) -> Array:
    """:func:`casestudy.contact_one_configuration` on the shared hand, cached per thread.

    The IK depends on α_Xc1 only, so a sweep over (kp, α_Xc1) solves it once per angle
    instead of once per point; the cached configuration is the one the IK returns (the
    grasps are bit-identical to uncached ones). Unreachable angles are cached too.

    Raises:
        IKError: contact 1 cannot be reached at that angle (the same error each time).
    """
    cache: OrderedDict[float, Array | IKError] | None = getattr(_LOCAL, "ik", None)
    if cache is None:
        cache = OrderedDict()
        _LOCAL.ik = cache
    hit = cache.get(angle)
    if hit is None:
        try:
            hit = cs.contact_one_configuration(shared_hand(), angle)
        except IKError as exc:
            hit = exc
        cache[angle] = hit
        while len(cache) > IK_CACHE_SIZE:
            cache.popitem(last=False)
    else:
        cache.move_to_end(angle)
    if isinstance(hit, IKError):
        raise hit.with_traceback(None)  # cached: no growing traceback
    return hit


def build_paper_grasp(params: Mapping[str, Any], **fixed: Any) -> Grasp:
    """The paper's grasp with some parameters changed (the sweeps' build function).

    ``functools.partial(build_paper_grasp, weight=False)`` fixes a parameter for a whole
    sweep and stays picklable.

    Args:
        params: any of ``kp`` [N·m/rad], ``contact_angle`` (α_Xc1) [rad],
            ``compliance`` (fingertip, isotropic) [m/N], ``weight`` (bool),
            ``internal_force`` (per contact) [N], ``mu``; the others keep
            :func:`casestudy.paper_grasp`'s defaults (kp = 5, weight on).
        **fixed: the same names, overridden by ``params``.

    Raises:
        UnknownNameError: an unknown parameter name.
        IKError: contact 1 cannot be reached at that angle.
    """
    merged = {**fixed, **params}
    for key in merged:
        if key not in _BUILD_KEYS:
            raise UnknownNameError("params", key, _BUILD_KEYS, what="parameter")
    kwargs: dict[str, Any] = {}
    for key, value in merged.items():
        kwargs[key] = bool(value) if key == "weight" else float(value)
    kp = kwargs.pop("kp", NOMINAL_KP)
    geometry = _geometry_grasp(tuple(sorted(kwargs.items())))
    if kp == NOMINAL_KP:
        return geometry
    # the gains enter no other field of the grasp: replacing them is building it anew
    return geometry.replace(gains=np.full(geometry.hand.nv, kp))


def _geometry_grasp(key: tuple[tuple[str, Any], ...]) -> Grasp:
    """:func:`casestudy.paper_grasp` at kp = 5 for the other parameters ``key``, cached.

    The build of a (kp, α_Xc1) grid point is this grasp with other gains, so the IK, the
    contact frames and the internal force are computed once per angle.
    """
    cache: OrderedDict[tuple[tuple[str, Any], ...], Grasp] | None = getattr(
        _LOCAL, "geometry", None
    )
    if cache is None:
        cache = OrderedDict()
        _LOCAL.geometry = cache
    grasp = cache.get(key)
    if grasp is None:
        kwargs = dict(key)
        angle = kwargs.get("contact_angle", 0.0)
        q = contact_one_q(angle) if angle != 0.0 else None
        grasp = cs.paper_grasp(kp=NOMINAL_KP, hand=shared_hand(), q=q, **kwargs)
        cache[key] = grasp
        while len(cache) > IK_CACHE_SIZE:
            cache.popitem(last=False)
    else:
        cache.move_to_end(key)
    return grasp


# ---------------------------------------------------------------------- helpers
def _fin(x: Any) -> float | None:
    """A float for JSON (NaN and inf as None)."""
    v = float(x)
    return v if math.isfinite(v) else None


def jsonable(value: Any) -> Any:
    """``value`` with numpy types as plain Python and NaN/inf as None (for results.json)."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return _fin(value)
    return value


def direction_label(d: Sequence[float]) -> str:
    """A task direction as the paper writes it, e.g. ``(1, 1)/√2``."""
    s = math.sqrt(0.5)
    for scale, suffix in ((1.0, ""), (s, "/√2")):
        r = np.asarray(d[:2], dtype=float) / scale
        if np.allclose(r, np.round(r), atol=1e-9):
            a, b = (str(round(float(x))).replace("-", "−") for x in r)
            return f"({a}, {b}){suffix}"
    return f"({d[0]:.3f}, {d[1]:.3f})"


def _direction_index(d: Array, directions: Array) -> int:
    dist = np.linalg.norm(directions[:, :2] - d[:2], axis=1)
    k = int(np.argmin(dist))
    if dist[k] > 1e-9:
        raise InputError("direction", f"{d} is not one of the task directions")
    return k


def _timed(timing: dict[str, float], name: str, fn: Callable[[], Any]) -> Any:
    start = time.perf_counter()
    out = fn()
    timing[name] = time.perf_counter() - start
    return out


def _options(method: str, step: float | None = None, **extra: float) -> dict[str, float]:
    return {"step": float(step), **extra} if method == "incremental" and step else {}


def _fallbacks(method: str) -> tuple[dict[str, float], ...]:
    return EQUILIBRIUM_FALLBACKS if method == "equilibrium" else ()


# ---------------------------------------------------------------------- Table I
def table_one(settings: Settings, executor: Executor) -> tuple[dict[str, Any], list[SweepResult]]:
    """Table I: the six task directions, both methods, with and without the weight."""
    sweeps = [table_one_sweep(settings, executor, method) for method in METHODS]
    return table_one_summary(settings, sweeps), sweeps


def table_one_sweep(
    settings: Settings, executor: Executor, method: str, progress: bool = True
) -> SweepResult:
    """The sweep of one method's Table I column (weight off and on, six directions)."""
    return sweep(
        build_paper_grasp,
        {"weight": [False, True]},
        cs.TASK_DIRECTIONS,
        method,
        THRESHOLD,
        executor,
        chunksize=1,
        options=_options(method, settings.table_step),
        fallback_options=_fallbacks(method),
        progress=progress,
        description=f"Table I, {method}",
    )


def table_one_summary(settings: Settings, sweeps: Sequence[SweepResult]) -> dict[str, Any]:
    """Table I from its sweeps (one per method of :data:`METHODS`, in that order)."""
    dirs = cs.TASK_DIRECTIONS
    rows: list[dict[str, Any]] = []
    for method, res in zip(METHODS, sweeps, strict=True):
        opts = _options(method, settings.table_step)
        for r in res.rows:
            d = dirs[r.direction_index]
            paper = cs.PAPER_TABLE_I[r.direction_index]
            rows.append(
                {
                    "method": method,
                    "options": opts,
                    "attempt": r.attempt,
                    "weight": bool(r.param_dict["weight"]),
                    "direction_index": r.direction_index,
                    "direction": d.tolist(),
                    "label": direction_label(d),
                    "alpha_max": r.alpha_max,
                    "wrench": (r.alpha_max * d).tolist(),
                    "energy_mJ": 1e3 * r.energy,
                    "energy_paper_mJ": 1e3 * r.energy_paper,
                    "mode": r.mode,
                    "limiting_contact": r.limiting_contact,
                    "displacement": list(r.displacement),
                    "paper_energy_mJ": float(paper[0]),
                    "paper_wrench": [float(paper[1]), float(paper[2]), 0.0],
                    "paper_alpha": float(math.hypot(paper[1], paper[2])),
                }
            )
    paper_alpha = np.hypot(cs.PAPER_TABLE_I[:, 1], cs.PAPER_TABLE_I[:, 2])
    paper_e = cs.PAPER_TABLE_I[:, 0] * 1e-3
    stiff = 2 * paper_e / paper_alpha**2  # 2E/|W|² [m/N]; one value for a quadratic energy
    return {
        "directions": dirs.tolist(),
        "labels": [direction_label(d) for d in dirs],
        "paper": cs.PAPER_TABLE_I.tolist(),
        "paper_alpha": paper_alpha.tolist(),
        "paper_compliance_2E_over_W2": stiff.tolist(),
        "rows": rows,
    }


def alphas(table: Mapping[str, Any], method: str, weight: bool) -> Array:
    """α_max per task direction of one Table I column [N] (NaN where missing)."""
    out = np.full(len(cs.TASK_DIRECTIONS), np.nan)
    for r in table["rows"]:
        if r["method"] == method and r["weight"] == weight:
            out[r["direction_index"]] = r["alpha_max"]
    return out


# ---------------------------------------------------------------------- Table II
def table_two(table1: Mapping[str, Any], task: Task) -> dict[str, Any]:
    """Table II: the largest acceleration norm per phase, α_max(−a/‖a‖)/m."""
    dirs = task.disturbance_directions()
    idx = [_direction_index(d, cs.TASK_DIRECTIONS) for d in dirs]
    paper_from_i = task.acceleration_limits(np.asarray(table1["paper_alpha"])[idx])
    ours: dict[str, dict[str, list[float]]] = {}
    for method in METHODS:
        ours[method] = {}
        for weight in (True, False):
            a = alphas(table1, method, weight)[idx]
            ours[method]["weight" if weight else "no_weight"] = task.acceleration_limits(a).tolist()
    return {
        "phases": [f"[{s}] {p}" for s, p in task.phases()],
        "accelerations": task.accelerations().tolist(),
        "disturbances": dirs.tolist(),
        "disturbance_labels": [direction_label(d) for d in dirs],
        "table_I_index": idx,
        "paper": list(PAPER_TABLE_II),
        "paper_from_table_I": paper_from_i.tolist(),
        "paper_conversion_max_error": float(np.max(np.abs(paper_from_i - PAPER_TABLE_II))),
        "swapped_reading_max_error": float(
            np.max(np.abs(paper_from_i.reshape(-1, 2)[:, ::-1].ravel() - PAPER_TABLE_II))
        ),
        "ours": ours,
        "mass": task.mass,
    }


# ---------------------------------------------------------------------- trajectory
def trajectory(table2: Mapping[str, Any], task: Task, settings: Settings) -> dict[str, Any]:
    """Fastest rest-to-rest time scalings within the Table II limits."""
    sources = {
        "paper Table II": np.asarray(table2["paper"]),
        "equilibrium, weight": np.asarray(table2["ours"]["equilibrium"]["weight"]),
        "Algorithm 1, weight": np.asarray(table2["ours"]["incremental"]["weight"]),
    }
    cases = []
    for name, limits in sources.items():
        for profile in PROFILES:
            for safety in (1.0, settings.safety):
                entry: dict[str, Any] = {"limits": name, "profile": profile, "safety": safety}
                try:
                    traj = task.time_scale(limits, profile, safety)
                except InputError as exc:
                    entry.update(duration=None, error=str(exc))
                else:
                    entry.update(
                        duration=traj.duration,
                        segment_durations=[p.duration for p in traj.profiles],
                        peak_speeds=[p.v_peak for p in traj.profiles],
                    )
                cases.append(entry)
    return {
        "waypoints": task.waypoints.tolist(),
        "names": list(task.names),
        "lengths": [s.length for s in task.segments],
        "plotted_limits": "equilibrium, weight",
        "cases": cases,
    }


# ---------------------------------------------------------------------- Fig. 4
def fig4_grid(n_kp: int, n_angle: int) -> dict[str, Array]:
    """The (kp, α_Xc1) grid of Fig. 4."""
    return {
        "kp": np.linspace(*FIG4_KP, n_kp),
        "contact_angle": np.linspace(*FIG4_ANGLE, n_angle),
    }


def fig4(settings: Settings, executor: Executor) -> dict[str, SweepResult]:
    """The Fig. 4 sweeps (threshold 0.7 N), one per panel of :data:`FIG4_PANELS`."""
    return {key: fig4_sweep(settings, executor, key) for key, *_ in FIG4_PANELS}


def fig4_sweep(
    settings: Settings, executor: Executor, key: str, progress: bool = True
) -> SweepResult:
    """The sweep of one Fig. 4 panel (``key`` of :data:`FIG4_PANELS`)."""
    _, method, weight, _ = next(p for p in FIG4_PANELS if p[0] == key)
    if method == "incremental":
        grid = fig4_grid(*settings.fig4_incremental_grid)
        opts: dict[str, float] = {
            "step": settings.fig4_incremental_step,
            "alpha_limit": settings.fig4_incremental_alpha_limit,
        }
    else:
        shape = settings.fig4_grid if weight else settings.fig4_no_weight_grid
        grid, opts = fig4_grid(*shape), {}
    return sweep(
        functools.partial(build_paper_grasp, weight=weight),
        grid,
        cs.TASK_DIRECTIONS,
        method,
        THRESHOLD,
        executor,
        options=opts,
        fallback_options=_fallbacks(method),
        progress=progress,
        description=f"Fig. 4, {key}",
        group_by=("contact_angle",),  # one IK per angle and worker
    )


def _fig4_summary(res: SweepResult) -> dict[str, Any]:
    kp, ang = res.axes
    reach = res.reachable()
    star = res.admissible_all() & reach
    adm = res.admissible()
    rest = res.failed_at_rest() & reach
    errors = np.any(res.errors(), axis=-1)
    alpha = res.alpha()
    summary: dict[str, Any] = {
        "method": res.method,
        "options": res.options,
        "shape": list(res.shape),
        "kp": kp.tolist(),
        "contact_angle": ang.tolist(),
        "points": int(reach.size),
        "reachable": int(reach.sum()),
        "failed_at_rest": int(rest.sum()),
        "unstable_at_rest": int((np.any(res.modes() == "unstable_at_rest", axis=-1) & reach).sum()),
        "weight_not_held": int(
            (np.any(res.modes() == "base_load_not_held", axis=-1) & reach).sum()
        ),
        "solver_errors": int(errors.sum()),
        "fallback_rows": int(sum(r.attempt > 0 for r in res.rows)),
        "s_star_points": int(star.sum()),
        "s_dk_points": adm.sum(axis=(0, 1)).tolist(),
        "max_reachable_angle_on_grid": float(ang[np.any(reach, axis=0)].max())
        if np.any(reach)
        else None,
        "elapsed_s": res.elapsed,
        "alpha": alpha.tolist(),
        "modes": res.modes().tolist(),
    }
    if np.any(star):
        ik, ia = np.nonzero(star)
        summary.update(
            s_star_kp_range=[float(kp[ik].min()), float(kp[ik].max())],
            s_star_angle_range=[float(ang[ia].min()), float(ang[ia].max())],
        )
    else:
        summary.update(s_star_kp_range=None, s_star_angle_range=None)
    return summary


# ---------------------------------------------------------------------- Fig. 5/6
def ring_directions(n: int) -> Array:
    """``n`` in-plane force directions ``(cos θ, sin θ, 0)``, θ = 2π i/n, shape (n, 3)."""
    th = 2 * np.pi * np.arange(n) / n
    return np.column_stack([np.cos(th), np.sin(th), np.zeros(n)])


def rings(settings: Settings, executor: Executor) -> dict[str, SweepResult]:
    """α_max over a dense ring of directions for the Fig. 5/6 grasps and kp = 5."""
    return {method: ring_sweep(settings, executor, method) for method in METHODS}


def ring_sweep(
    settings: Settings, executor: Executor, method: str, progress: bool = True
) -> SweepResult:
    """One method's rings: the Fig. 5/6 grasps and kp = 5, :attr:`Settings.ring` directions."""
    if settings.ring % 8:
        raise InputError("ring", f"expected a multiple of 8 directions, got {settings.ring}")
    grid = {
        "kp": [FIG5_GRASP[0], NOMINAL_KP],
        "contact_angle": [FIG5_GRASP[1], FIG6_GRASP[1]],
    }
    return sweep(
        build_paper_grasp,
        grid,
        ring_directions(settings.ring),
        method,
        THRESHOLD,
        executor,
        chunksize=1,
        options=_options(method, settings.ring_incremental_step),
        fallback_options=_fallbacks(method),
        progress=progress,
        description=f"Fig. 5/6 rings, {method}",
    )


def _polygon_area(xy: Array) -> float:
    x, y = xy[:, 0], xy[:, 1]
    return float(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def _ring_summary(res: SweepResult) -> list[dict[str, Any]]:
    dirs = res.directions
    theta = np.arctan2(dirs[:, 1], dirs[:, 0])
    task_idx = [_direction_index(d, dirs) for d in cs.TASK_DIRECTIONS]
    out = []
    for p, (kp, angle) in enumerate(
        (kp, a) for kp in res.axes[0].tolist() for a in res.axes[1].tolist()
    ):
        rows = res.rows[p * len(dirs) : (p + 1) * len(dirs)]
        alpha = np.array([r.alpha_max for r in rows])
        modes = [r.mode for r in rows]
        pos = np.array([r.position[:2] for r in rows])
        held = np.array([r.analysed and r.mode not in FAILED_AT_REST for r in rows])
        ref = None
        if np.any(held):
            r0 = rows[int(np.flatnonzero(held)[0])]
            ref = (np.array(r0.position[:2]) - np.array(r0.displacement[:2])).tolist()
        task_alpha = alpha[task_idx]
        entry: dict[str, Any] = {
            "kp": kp,
            "contact_angle": angle,
            "theta": theta.tolist(),
            "alpha": alpha.tolist(),
            "modes": modes,
            "positions": pos.tolist(),
            "reference": ref,
            "task_index": task_idx,
            "task_alpha": task_alpha.tolist(),
            "task_modes": [modes[i] for i in task_idx],
            "task_directions_held": int(np.sum(held[task_idx] & (task_alpha >= THRESHOLD))),
            "unstable_at_rest": bool(all(m == "unstable_at_rest" for m in modes)),
            "weight_not_held": bool(all(m == "base_load_not_held" for m in modes)),
            "unreachable": bool(all(m == "unreachable" for m in modes)),
            "p_move_area_mm2": _polygon_area(pos) * 1e6 if np.all(held) else None,
            "min_alpha": float(np.nanmin(alpha)) if np.any(np.isfinite(alpha)) else None,
            "max_alpha": float(np.nanmax(alpha)) if np.any(np.isfinite(alpha)) else None,
        }
        out.append(entry)
    return out


# ---------------------------------------------------------------------- sensitivity
def sensitivity(settings: Settings, executor: Executor) -> dict[str, SweepResult]:
    """Table I's α_max and modes vs fingertip compliance and weight."""
    return {method: sensitivity_sweep(settings, executor, method) for method in METHODS}


def sensitivity_sweep(
    settings: Settings, executor: Executor, method: str, progress: bool = True
) -> SweepResult:
    """One method's sensitivity sweep: (compliance, weight) × the six task directions."""
    grid: dict[str, list[Any]] = {
        "compliance": [c * 1e-3 for c in settings.compliances_mm],
        "weight": [False, True],
    }
    return sweep(
        build_paper_grasp,
        grid,
        cs.TASK_DIRECTIONS,
        method,
        THRESHOLD,
        executor,
        chunksize=1,
        options=_options(method, settings.sensitivity_step),
        fallback_options=_fallbacks(method),
        progress=progress,
        description=f"sensitivity, {method}",
    )


def _sensitivity_summary(res: SweepResult, compliances_mm: Sequence[float]) -> dict[str, Any]:
    alpha = res.alpha()  # (c, 2, k)
    modes = res.modes()
    paper = np.hypot(cs.PAPER_TABLE_I[:, 1], cs.PAPER_TABLE_I[:, 2])
    rel = (alpha - paper) / paper
    rms = np.sqrt(np.nanmean(rel**2, axis=-1))  # (c, 2)
    best = np.unravel_index(int(np.nanargmin(rms)), rms.shape)
    return {
        "method": res.method,
        "options": res.options,
        "compliance_mm": list(compliances_mm),
        "weight": [False, True],
        "alpha": alpha.tolist(),
        "modes": modes.tolist(),
        "rms_relative_error_vs_paper": rms.tolist(),
        "best": {
            "weight": bool(best[1]),
            "compliance_mm": float(compliances_mm[int(best[0])]),
            "rms_relative_error": float(np.nanmin(rms)),
        },
    }


# ---------------------------------------------------------------------- critical gains
def _margin_at_rest(kp: float, angle: float) -> float:
    grasp = build_paper_grasp({"kp": kp, "contact_angle": angle, "weight": False})
    model = EquilibriumModel(grasp)
    ev = model.evaluate(model.initial_state(), np.zeros(6))
    return float(model.stability_margin(ev.T))


def _holds_weight(kp: float, angle: float) -> bool | None:
    """Whether the exact model holds the weight (None: no option converges)."""
    grasp = build_paper_grasp({"kp": kp, "contact_angle": angle, "weight": True})
    for opts in ({}, *EQUILIBRIUM_FALLBACKS):
        try:
            res = max_disturbance(grasp, [1.0, 0.0, 0.0], "equilibrium", **opts)
        except SolverError:
            continue
        return res.mode not in FAILED_AT_REST
    return None


def _weight_threshold(angle: float, lo: float, hi: float, xtol: float) -> dict[str, Any]:
    """The kp below which the weight is not held: scan for a bracket, then bisect.

    Held / not held is a yes-or-no answer, so the root is found by bisection on it (kp
    values where the solver does not converge are skipped and counted).
    """
    skipped = 0
    scan = np.geomspace(lo, hi, 16)
    states = []
    for k in scan:
        st = _holds_weight(float(k), angle)
        skipped += st is None
        states.append(st)
    known = [(float(k), st) for k, st in zip(scan, states, strict=True) if st is not None]
    bracket = None
    for (k0, s0), (k1, s1) in itertools.pairwise(known):
        if not s0 and s1:
            bracket = [k0, k1]
    if bracket is None:
        held = [k for k, st in known if st]
        return {
            "kp_weight_not_held": None if not held or held[0] == known[0][0] else held[0],
            "bracket": None,
            "skipped": skipped,
            "held_everywhere": bool(known) and all(st for _, st in known),
        }
    a, b = bracket
    while b - a > xtol:
        mid = 0.5 * (a + b)
        st = _holds_weight(mid, angle)
        if st is None:  # step aside once, else stop with the bracket found so far
            skipped += 1
            mid = a + 0.4 * (b - a)
            st = _holds_weight(mid, angle)
            if st is None:
                skipped += 1
                break
        a, b = (a, mid) if st else (mid, b)
    return {
        "kp_weight_not_held": 0.5 * (a + b),
        "bracket": [a, b],
        "skipped": skipped,
        "held_everywhere": False,
    }


def critical_gains(quick: bool) -> dict[str, Any]:
    """Critical kp: the grasp unstable at rest below it, and (weight) unable to hold it."""
    out = _critical_tolerances(quick)
    out["cases"] = [critical_gain_case(angle, quick) for angle in CRITICAL_ANGLES]
    return out


#: The α_Xc1 [rad] of the critical-gain study: the grasps of Fig. 5 and Fig. 6.
CRITICAL_ANGLES = (FIG5_GRASP[1], FIG6_GRASP[1])


def _critical_tolerances(quick: bool) -> dict[str, Any]:
    return {"xtol": 1e-4 if quick else 1e-8, "weight_xtol": 1e-2 if quick else 1e-4}


def critical_gain_case(angle: float, quick: bool) -> dict[str, Any]:
    """One case of :func:`critical_gains`: the critical kp at α_Xc1 = ``angle`` [rad]."""
    tol = _critical_tolerances(quick)
    lo, hi = 0.05, NOMINAL_KP
    entry: dict[str, Any] = {"contact_angle": angle}
    m_lo, m_hi = _margin_at_rest(lo, angle), _margin_at_rest(hi, angle)
    entry["margin_bracket"] = [m_lo, m_hi]
    kp_rest = None
    if m_lo < 0 < m_hi:
        kp_rest = float(brentq(_margin_at_rest, lo, hi, args=(angle,), xtol=tol["xtol"]))
    entry["kp_unstable_at_rest"] = kp_rest
    weight = _weight_threshold(angle, kp_rest or lo, hi, tol["weight_xtol"])
    entry.update(weight)
    return entry


def _finger1_distance(angle: float) -> float:
    """Distance from finger 1's base to contact 1 at ``angle`` [m]."""
    base = np.asarray(shared_hand().frame_placement(cs.PAPER_Q, "finger1_joint1").translation)
    c = cs.PAPER_CENTRE + cs.PAPER_RADIUS * np.array([math.cos(angle), math.sin(angle), 0.0])
    return float(np.linalg.norm(c - base))


def reach_limit(xtol: float = 1e-6) -> dict[str, Any]:
    """The largest α_Xc1 [rad] finger 1 reaches (IK from q₁), by bisection."""

    def reach(angle: float) -> float:
        try:
            build_paper_grasp({"contact_angle": angle, "weight": False})
        except IKError:
            return -1.0
        return 1.0

    lo, hi = 0.0, FIG4_ANGLE[1]
    reach_m = 3 * LINK
    out: dict[str, Any] = {
        "fig4_low_end_reachable": reach(FIG4_ANGLE[0]) > 0,
        "xtol": xtol,
        "finger_reach": reach_m,
        # the contact leaves finger 1's workspace (distance to its base = 3 links)
        "workspace_angle": float(
            brentq(lambda a: _finger1_distance(a) - reach_m, lo, hi, xtol=1e-12)
        ),
    }
    out["max_angle"] = hi if reach(hi) > 0 else float(brentq(reach, lo, hi, xtol=xtol))
    return out


# ---------------------------------------------------------------------- main
class Jobs:
    """The parts of the reproduction as jobs: all at once on a pool, or one after another.

    With a pool of two or more workers, every sweep is driven by a thread of this process
    (a sweep only hands chunks to the pool and waits), so all sweeps' chunks and the other
    jobs (:meth:`remote`) share the workers at once instead of one part after another;
    with a :class:`SerialExecutor` (``--jobs 1``) or a one-worker pool each job runs when
    it is submitted, in submission order. The numbers do not depend on the mode: every
    job is deterministic and the sweeps sort their rows.

    Args:
        executor: the pool (or serial executor) the sweeps and jobs run on.

    Attributes:
        parallel: whether jobs run at once.
        spans: part name → [first submission, last completion] (``time.perf_counter``).
    """

    def __init__(self, executor: Executor) -> None:
        self.executor = executor
        self.parallel = not isinstance(executor, SerialExecutor) and executor_workers(executor) > 1
        self.threads: Executor = (
            ThreadPoolExecutor(max_workers=32, thread_name_prefix="pingrasp-paper")
            if self.parallel
            else SerialExecutor()
        )
        self.spans: dict[str, list[float]] = {}
        self._lock = threading.Lock()

    def _track(self, part: str, future: Future[T]) -> Future[T]:
        def done(_: Future[T]) -> None:
            with self._lock:
                self.spans[part][1] = max(self.spans[part][1], time.perf_counter())

        future.add_done_callback(done)
        return future

    def _start(self, part: str) -> None:
        now = time.perf_counter()
        with self._lock:
            self.spans.setdefault(part, [now, now])

    def local(self, part: str, fn: Callable[..., T], *args: Any) -> Future[T]:
        """Run ``fn(*args)`` in a thread of this process (a sweep that uses the pool)."""
        self._start(part)
        return self._track(part, self.threads.submit(fn, *args))

    def remote(self, part: str, fn: Callable[..., T], *args: Any) -> Future[T]:
        """Run ``fn(*args)`` on the pool (``fn`` and its arguments picklable)."""
        self._start(part)
        where = self.executor if self.parallel else self.threads
        return self._track(part, where.submit(fn, *args))

    def seconds(self, part: str) -> float:
        """Wall time of a part: its first submission to its last completion [s].

        When jobs run at once (no progress bars then), also one line on stderr.
        """
        start, end = self.spans[part]
        if self.parallel:
            print(f"pingrasp paper: {part} done in {end - start:.1f} s", file=sys.stderr)
        return end - start

    def shutdown(self) -> None:
        """Stop the driving threads (pending ones cancelled)."""
        self.threads.shutdown(wait=True, cancel_futures=True)


def run(settings: Settings, executor: Executor) -> tuple[dict[str, Any], dict[str, Any]]:
    """Compute everything; returns (results as JSON-able data, the sweep objects)."""
    results, sweeps, _ = run_all(settings, executor)
    return results, sweeps


def run_all(
    settings: Settings,
    executor: Executor,
    tip_radii: Sequence[float] | None = None,
    on_ready: Callable[[str, Any], None] | None = None,
) -> tuple[dict[str, Any], dict[str, Any], Any]:
    """:func:`run`, and the tip-radius study's rows at the same time when ``tip_radii`` is given.

    Args:
        settings: the resolution.
        executor: the pool (or a :class:`SerialExecutor`).
        tip_radii: the tip radii of the study [m] (None: no study).
        on_ready: called in this thread as ``on_ready(part, value)`` as soon as a part is
            computed, in the order they finish: ``"settings"``, ``"table_I"``,
            ``"table_II"``, ``"rings"``, ``"sensitivity"`` (the values results.json holds
            under those keys) and ``"fig4"`` (the Fig. 4 sweeps); ``pingrasp paper`` starts
            the figures there (:class:`pingrasp.paper.figures.FigureJobs`).

    Returns:
        ``(results, sweeps, tip_rows)``; ``tip_rows`` is the list of
        :class:`~pingrasp.paper.tip_radius_study.TipRadiusRow` (None without ``tip_radii``),
        its wall time in ``results["timing"]["tip_radius"]``.
    """
    from .tip_radius_study import study_cases, study_row

    jobs = Jobs(executor)
    try:
        return _run(settings, jobs, tip_radii, study_cases, study_row, on_ready)
    finally:
        jobs.shutdown()


def _run(
    settings: Settings,
    jobs: Jobs,
    tip_radii: Sequence[float] | None,
    study_cases: Callable[[Sequence[float]], list[tuple[Any, ...]]],
    study_row: Callable[..., Any],
    on_ready: Callable[[str, Any], None] | None = None,
) -> tuple[dict[str, Any], dict[str, Any], Any]:
    executor = jobs.executor
    progress = not jobs.parallel  # bars of sweeps running at once would overwrite each other
    timing: dict[str, float] = {}
    task = Task.paper(settings.task_lengths, mass=cs.PAPER_MASS, g=cs.GRAVITY)
    # the longest jobs first: the pool takes tasks in submission order
    t1_jobs = [
        jobs.local("Table I", table_one_sweep, settings, executor, m, progress) for m in METHODS
    ]
    sens_jobs = {
        m: jobs.local("sensitivity", sensitivity_sweep, settings, executor, m, progress)
        for m in METHODS
    }
    f4_jobs = {
        key: jobs.local("Fig. 4 sweeps", fig4_sweep, settings, executor, key, progress)
        for key, *_ in FIG4_PANELS
    }
    rg_jobs = {
        m: jobs.local("Fig. 5/6 rings", ring_sweep, settings, executor, m, progress)
        for m in METHODS
    }
    tip_jobs = (
        [jobs.remote("tip_radius", study_row, *case) for case in study_cases(tip_radii)]
        if tip_radii is not None
        else None
    )
    crit_jobs = [
        jobs.remote("critical kp", critical_gain_case, angle, settings.quick)
        for angle in CRITICAL_ANGLES
    ]
    reach_job = jobs.remote("reach limit", reach_limit, 1e-4 if settings.quick else 1e-7)

    settings_data = {**asdict(settings), "threshold": THRESHOLD}
    notify = on_ready if on_ready is not None else (lambda part, value: None)
    notify("settings", settings_data)
    # the parts in the order they finish, each handed on at once (its figures start then)
    waiting: dict[str, list[Future[Any]]] = {
        "Table I": t1_jobs,
        "Fig. 4 sweeps": list(f4_jobs.values()),
        "Fig. 5/6 rings": list(rg_jobs.values()),
        "sensitivity": list(sens_jobs.values()),
    }
    while waiting:
        wait([f for fs in waiting.values() for f in fs], return_when=FIRST_COMPLETED)
        for part in [p for p, fs in waiting.items() if all(f.done() for f in fs)]:
            del waiting[part]
            if part == "Table I":
                t1_sweeps = [f.result() for f in t1_jobs]
                t1 = table_one_summary(settings, t1_sweeps)
                t2 = table_two(t1, task)
                notify("table_I", t1)
                notify("table_II", t2)
            elif part == "Fig. 4 sweeps":
                f4 = {key: f.result() for key, f in f4_jobs.items()}
                notify("fig4", f4)
            elif part == "Fig. 5/6 rings":
                rg = {m: f.result() for m, f in rg_jobs.items()}
                rings_data = {m: _ring_summary(r) for m, r in rg.items()}
                notify("rings", rings_data)
            else:
                sens = {m: f.result() for m, f in sens_jobs.items()}
                sens_data = {
                    m: _sensitivity_summary(r, settings.compliances_mm) for m, r in sens.items()
                }
                notify("sensitivity", sens_data)
    timing["Table I"] = jobs.seconds("Table I")
    traj = _timed(timing, "trajectory", lambda: trajectory(t2, task, settings))
    timing["Fig. 4 sweeps"] = jobs.seconds("Fig. 4 sweeps")
    timing["Fig. 5/6 rings"] = jobs.seconds("Fig. 5/6 rings")
    timing["sensitivity"] = jobs.seconds("sensitivity")
    crit = {**_critical_tolerances(settings.quick), "cases": [f.result() for f in crit_jobs]}
    timing["critical kp"] = jobs.seconds("critical kp")
    reach = reach_job.result()
    timing["reach limit"] = jobs.seconds("reach limit")
    tip_rows = None
    if tip_jobs is not None:
        tip_rows = [f.result() for f in tip_jobs]
        timing["tip_radius"] = jobs.seconds("tip_radius")
    grasp = build_paper_grasp({})
    constants = {
        "link": LINK,
        "radius": cs.PAPER_RADIUS,
        "mu": float(grasp.contacts[0].mu),
        "squeeze": 5.0,
        "kp": NOMINAL_KP,
        "mass": cs.PAPER_MASS,
        "g": cs.GRAVITY,
        "cs": 0.0,
        "weight": cs.PAPER_MASS * cs.GRAVITY,
        "friction_capacity": 2 * float(grasp.contacts[0].mu) * 5.0,
        "fig4_kp": list(FIG4_KP),
        "fig4_angle": list(FIG4_ANGLE),
        "fig5_grasp": list(FIG5_GRASP),
        "fig6_grasp": list(FIG6_GRASP),
        # the paper's text: Fig. 5's grasp holds all six task directions, Fig. 6's four
        "paper_fig5_held": 6,
        "paper_fig6_held": 4,
        # docs/model.md's closest reading of Table I (not adopted)
        "model_md_fitted_cs_mm": 8.2,
        "model_md_fitted_rms": 0.08,
    }
    results: dict[str, Any] = {
        "settings": settings_data,
        "constants": constants,
        "machine": {"cpus": os.cpu_count(), "workers": getattr(executor, "_max_workers", 1)},
        "table_I": t1,
        "table_II": t2,
        "trajectory": traj,
        "fig4": {k: _fig4_summary(r) for k, r in f4.items()},
        "rings": rings_data,
        "sensitivity": sens_data,
        "critical_kp": crit,
        "reach": reach,
        "timing": timing,
    }
    sweeps = {"table_I": t1_sweeps, "fig4": f4, "rings": rg, "sensitivity": sens}
    return results, sweeps, tip_rows
