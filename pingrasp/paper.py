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
MODEL.md; the assumptions are listed in the report. The heavy parts (the Fig. 4 grid, the
rings of directions, the sensitivity) run through :func:`pingrasp.selection.sweep` on a
process pool.
"""

from __future__ import annotations

import csv
import functools
import itertools
import json
import math
import os
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from . import casestudy as cs
from .exceptions import IKError, InputError, SolverError, UnknownNameError
from .grasp import Grasp
from .hand import Hand
from .selection import FAILED_AT_REST, SerialExecutor, SweepResult, sweep
from .stability import max_disturbance
from .stability.model import EquilibriumModel
from .task import PROFILES, Task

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
_BUILD_KEYS = ("kp", "contact_angle", "compliance", "weight", "squeeze", "mu")


def _hand() -> Hand:
    """The paper's hand, loaded once per thread (a Hand's data must not be shared)."""
    hand = getattr(_LOCAL, "hand", None)
    if hand is None:
        hand = cs.paper_hand()
        _LOCAL.hand = hand
    return hand


def build_paper_grasp(params: Mapping[str, Any], **fixed: Any) -> Grasp:
    """The paper's grasp with some parameters changed (the sweeps' build function).

    ``functools.partial(build_paper_grasp, weight=False)`` fixes a parameter for a whole
    sweep and stays picklable.

    Args:
        params: any of ``kp`` [N·m/rad], ``contact_angle`` (α_Xc1) [rad],
            ``compliance`` (fingertip, isotropic) [m/N], ``weight`` (bool),
            ``squeeze`` [N], ``mu``; the others keep :func:`casestudy.paper_grasp`'s
            defaults (kp = 5, weight on).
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
    return cs.paper_grasp(hand=_hand(), **kwargs)


# ---------------------------------------------------------------------- helpers
def _fin(x: Any) -> float | None:
    """A float for JSON (NaN and inf as None)."""
    v = float(x)
    return v if math.isfinite(v) else None


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return _fin(value)
    return value


def _label(d: Sequence[float]) -> str:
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


def _write_csv(path: Path, result: SweepResult) -> None:
    rows = result.table()
    if not rows:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        for row in rows:
            writer.writerow(
                {k: json.dumps(v) if isinstance(v, list) else v for k, v in row.items()}
            )


# ---------------------------------------------------------------------- Table I
def table_one(settings: Settings, executor: Executor) -> tuple[dict[str, Any], list[SweepResult]]:
    """Table I: the six task directions, both methods, with and without the weight."""
    dirs = cs.TASK_DIRECTIONS
    rows: list[dict[str, Any]] = []
    sweeps = []
    for method in METHODS:
        opts = _options(method, settings.table_step)
        res = sweep(
            build_paper_grasp,
            {"weight": [False, True]},
            dirs,
            method,
            THRESHOLD,
            executor,
            chunksize=1,
            options=opts,
            fallback_options=_fallbacks(method),
            description=f"Table I, {method}",
        )
        sweeps.append(res)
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
                    "label": _label(d),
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
        "labels": [_label(d) for d in dirs],
        "paper": cs.PAPER_TABLE_I.tolist(),
        "paper_alpha": paper_alpha.tolist(),
        "paper_compliance_2E_over_W2": stiff.tolist(),
        "rows": rows,
    }, sweeps


def _alphas(table: Mapping[str, Any], method: str, weight: bool) -> Array:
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
            a = _alphas(table1, method, weight)[idx]
            ours[method]["weight" if weight else "no_weight"] = task.acceleration_limits(a).tolist()
    return {
        "phases": [f"[{s}] {p}" for s, p in task.phases()],
        "accelerations": task.accelerations().tolist(),
        "disturbances": dirs.tolist(),
        "disturbance_labels": [_label(d) for d in dirs],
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
    out = {}
    for key, method, weight, _ in FIG4_PANELS:
        if method == "incremental":
            grid = fig4_grid(*settings.fig4_incremental_grid)
            opts = {
                "step": settings.fig4_incremental_step,
                "alpha_limit": settings.fig4_incremental_alpha_limit,
            }
        else:
            shape = settings.fig4_grid if weight else settings.fig4_no_weight_grid
            grid, opts = fig4_grid(*shape), {}
        out[key] = sweep(
            functools.partial(build_paper_grasp, weight=weight),
            grid,
            cs.TASK_DIRECTIONS,
            method,
            THRESHOLD,
            executor,
            options=opts,
            fallback_options=_fallbacks(method),
            description=f"Fig. 4, {key}",
        )
    return out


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
    if settings.ring % 8:
        raise InputError("ring", f"expected a multiple of 8 directions, got {settings.ring}")
    grid = {
        "kp": [FIG5_GRASP[0], NOMINAL_KP],
        "contact_angle": [FIG5_GRASP[1], FIG6_GRASP[1]],
    }
    out = {}
    for method in METHODS:
        out[method] = sweep(
            build_paper_grasp,
            grid,
            ring_directions(settings.ring),
            method,
            THRESHOLD,
            executor,
            chunksize=1,
            options=_options(method, settings.ring_incremental_step),
            fallback_options=_fallbacks(method),
            description=f"Fig. 5/6 rings, {method}",
        )
    return out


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
    grid: dict[str, list[Any]] = {
        "compliance": [c * 1e-3 for c in settings.compliances_mm],
        "weight": [False, True],
    }
    return {
        method: sweep(
            build_paper_grasp,
            grid,
            cs.TASK_DIRECTIONS,
            method,
            THRESHOLD,
            executor,
            chunksize=1,
            options=_options(method, settings.sensitivity_step),
            fallback_options=_fallbacks(method),
            description=f"sensitivity, {method}",
        )
        for method in METHODS
    }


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
    xtol = 1e-4 if quick else 1e-8
    out: dict[str, Any] = {"xtol": xtol, "weight_xtol": 1e-2 if quick else 1e-4, "cases": []}
    for angle in (FIG5_GRASP[1], FIG6_GRASP[1]):
        lo, hi = 0.05, NOMINAL_KP
        entry: dict[str, Any] = {"contact_angle": angle}
        m_lo, m_hi = _margin_at_rest(lo, angle), _margin_at_rest(hi, angle)
        entry["margin_bracket"] = [m_lo, m_hi]
        kp_rest = None
        if m_lo < 0 < m_hi:
            kp_rest = float(brentq(_margin_at_rest, lo, hi, args=(angle,), xtol=xtol))
        entry["kp_unstable_at_rest"] = kp_rest
        weight = _weight_threshold(angle, kp_rest or lo, hi, out["weight_xtol"])
        entry.update(weight)
        out["cases"].append(entry)
    return out


def _finger1_distance(angle: float) -> float:
    """Distance from finger 1's base to contact 1 at ``angle`` [m]."""
    base = np.asarray(_hand().frame_placement(cs.PAPER_Q, "finger1_joint1").translation)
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


# ---------------------------------------------------------------------- figures
def make_figures(results: Mapping[str, Any], sweeps: Mapping[str, Any], out: Path) -> list[str]:
    """Draw every figure into ``out``; returns the file names."""
    from .viz import plots

    files: list[str] = []
    labels = results["table_I"]["labels"]

    # Fig. 4: admissible sets and the smallest α_max
    n = len(FIG4_PANELS)
    fig = plots.new_figure(6.6 * n, 5.6)
    axes = fig.subplots(1, n)
    fig2 = plots.new_figure(6.6 * n, 4.8)
    axes2 = fig2.subplots(1, n)
    for ax, ax2, (key, method, _, title) in zip(axes, axes2, FIG4_PANELS, strict=True):
        res: SweepResult = sweeps["fig4"][key]
        kp, ang = res.axes
        extra = ""
        if method == "incremental":
            extra = f", δα = {res.options['step']:g} N"
        modes = res.modes()
        plots.plot_admissible_sets(
            ax,
            kp,
            ang,
            res.admissible(),
            res.reachable(),
            np.any(modes == "unstable_at_rest", axis=-1),
            np.any(modes == "base_load_not_held", axis=-1),
            labels,
            THRESHOLD,
            title=f"{title}{extra}\nS_dk and S* (α_max ≥ {THRESHOLD:g} N)",
            errors=np.any(res.errors(), axis=-1),
        )
        plots.plot_alpha_map(
            ax2,
            kp,
            ang,
            np.min(res.alpha(), axis=-1),
            THRESHOLD,
            title=f"{title}{extra}\nmin over directions of α_max; white: {THRESHOLD:g} N",
            colour_label="min over directions of α_max [N]"
            + (
                f" (search stopped at {res.options['alpha_limit']:g} N)"
                if "alpha_limit" in res.options
                else ""
            ),
        )
    fig.subplots_adjust(wspace=0.25)
    fig2.subplots_adjust(wspace=0.45)
    files.append(plots.save(fig, out / "fig4_admissible_sets.png").name)
    files.append(plots.save(fig2, out / "fig4_alpha_min.png").name)

    # Fig. 5/6: tolerated forces and P_move per grasp
    hand = _hand()
    for entry_eq, entry_inc in zip(
        results["rings"]["equilibrium"], results["rings"]["incremental"], strict=True
    ):
        kp, angle = entry_eq["kp"], entry_eq["contact_angle"]
        name = _ring_file(kp, angle)
        fig = plots.new_figure(12, 11.5)
        grid = fig.add_gridspec(2, 2, hspace=0.35)
        try:
            grasp = build_paper_grasp({"kp": kp, "contact_angle": angle})
        except IKError:
            grasp = None
        for col, entry in enumerate((entry_eq, entry_inc)):
            method = METHODS[col]
            ax = fig.add_subplot(grid[0, col], projection="polar")
            note = _ring_note(entry, method)
            plots.plot_tolerated_forces(
                ax,
                entry["theta"],
                entry["alpha"],
                np.asarray(entry["theta"])[entry["task_index"]],
                entry["task_alpha"],
                THRESHOLD,
                note=note,
                title=f"(a) {METHOD_NAMES[method]}: maximum tolerated force [N]",
            )
            ax_b = fig.add_subplot(grid[1, col])
            if grasp is not None:
                held = not (entry["unstable_at_rest"] or entry["weight_not_held"])
                plots.plot_equilibrium_region(
                    ax_b,
                    hand,
                    grasp.q,
                    grasp.pose.position,
                    cs.PAPER_RADIUS,
                    grasp.contact_points(),
                    ["C1", "C2"],
                    entry["positions"] if held else None,
                    entry["reference"],
                    note=note,
                    title=f"(b) {METHOD_NAMES[method]}: equilibrium region P_move",
                )
        fig.suptitle(
            f"kp = {kp:g} N·m/rad, α_Xc1 = {angle:.4g} rad, "
            f"weight {cs.PAPER_MASS:g} kg (base load)",
            fontsize=11,
        )
        files.append(plots.save(fig, out / name).name)

    # trajectory
    task = Task.paper(results["settings"]["task_lengths"])
    limits = np.asarray(results["table_II"]["ours"]["equilibrium"]["weight"])
    safety = results["settings"]["safety"]
    fig = plots.new_figure(13, 6.5)
    axes = fig.subplots(2, 2, sharex="col")
    for col, (profile, colour) in enumerate(zip(PROFILES, ("tab:blue", "tab:orange"), strict=True)):
        traj = task.time_scale(limits, profile, safety)
        plots.plot_trajectory(
            (axes[0, col], axes[1, col]),
            traj.sample(1500),
            traj.waypoint_times,
            task.names,
            label=f"{profile}, T = {traj.duration:.3g} s",
            colour=colour,
        )
        axes[0, col].legend(fontsize=8, loc="upper right")
        axes[1, col].legend(fontsize=7, loc="upper right")
        axes[0, col].set_title(f"{profile} profile, safety {safety:g}", fontsize=10, pad=14)
    fig.suptitle("time-scaled task within the exact model's limits (with the weight)", fontsize=11)
    files.append(plots.save(fig, out / "trajectory.png").name)

    # sensitivity
    fig = plots.new_figure(12, 9)
    axes = fig.subplots(2, 2)
    for i, method in enumerate(METHODS):
        sens = results["sensitivity"][method]
        alpha = np.asarray(sens["alpha"], dtype=float)
        for j, weight in enumerate((False, True)):
            plots.plot_sensitivity(
                axes[i, j],
                sens["compliance_mm"],
                alpha[:, j, :],
                labels,
                title=f"{METHOD_NAMES[method]}, {'with' if weight else 'without'} the weight "
                "(mirror directions coincide)",
                paper=results["table_I"]["paper_alpha"],
                show=(0, 1, 2),
            )
    files.append(plots.save(fig, out / "sensitivity.png").name)
    return files


def _ring_file(kp: float, angle: float) -> str:
    if (kp, angle) == FIG5_GRASP:
        return "fig5_kp0.3_angle0.png"
    if (kp, angle) == FIG6_GRASP:
        return "fig6_kp0.3_angle-pi8.png"
    return f"fig_kp{kp:g}_angle{'0' if angle == 0 else '-pi8'}.png"


def _ring_note(entry: Mapping[str, Any], method: str) -> str:
    if entry["unreachable"]:
        return "contact point unreachable"
    if entry["unstable_at_rest"]:
        return f"unstable at rest ({METHOD_NAMES[method]}):\nα_max = 0 in every direction"
    if entry["weight_not_held"]:
        return f"cannot hold the weight ({METHOD_NAMES[method]})"
    return ""


# ---------------------------------------------------------------------- report
def _f(x: Any, nd: int = 3) -> str:
    if x is None:
        return "—"
    v = float(x)
    if not math.isfinite(v):
        return "—"
    return f"{v:.{nd}f}"


def _g(x: Any, nd: int = 3) -> str:
    return "—" if x is None else f"{float(x):.{nd}g}"


def render_report(results: Mapping[str, Any]) -> str:
    """The report (Markdown), generated from ``results`` only."""
    s = results["settings"]
    c = results["constants"]
    t1 = results["table_I"]
    t2 = results["table_II"]
    lines: list[str] = []
    add = lines.append
    add("# Reproduction of Vollhardt et al. (ECC 2019), Section IV")
    add("")
    add(
        f"Generated by `pingrasp paper` ({'quick' if s['quick'] else 'full'} mode) in "
        f"{_f(results['timing']['total'], 1)} s on {results['machine']['cpus']} CPUs. "
        "Every number below is in `results.json`; the sweeps' rows are in `tables/`."
    )
    add("")
    add("## Assumptions")
    add("")
    add(
        f"- Hand, object and grasp of MODEL.md: links {_g(c['link'])} m, disc radius "
        f"{_g(c['radius'])} m, μ = {_g(c['mu'])}, internal force {_g(c['squeeze'])} N per "
        f"contact, kp = {_g(c['kp'])} N·m/rad on every joint, object mass "
        f"{_g(c['mass'])} kg, g = {_g(c['g'])} m/s² along −y when the weight is on."
    )
    add(
        f"- Fingertip compliance Cs = {_g(c['cs'])} (rigid) unless stated; the paper gives "
        "none. In the sensitivity study the tangential compliance equals the normal one "
        "(isotropic fingertip pad)."
    )
    add(
        "- The weight is the base load: the grasp settles under it first; α_max is the "
        "disturbance on top of it, measured from the settled state."
    )
    add(
        f'- Algorithm 1 (`method="incremental"`): load step δα = {_g(s["table_step"])} N for '
        f"Table I and {_g(s['sensitivity_step'])} N for the sensitivity, "
        f"{_g(s['fig4_incremental_step'])} N (search stopped at "
        f"{_g(s['fig4_incremental_alpha_limit'])} N) for Fig. 4, "
        f"{_g(s['ring_incremental_step'])} N on the rings of Fig. 5/6. "
        "It applies the weight with the same steps."
    )
    add(
        "- Energies: *ours* is the work of the disturbance along the equilibrium path from the "
        "settled state; *line 16* is Algorithm 1's accumulation Σ Xoᵀ G Kc Gᵀ δXo with the "
        "pose Xo (the paper's formula), reported for Algorithm 1 only."
    )
    add("")
    # Table I
    add("## Table I: largest disturbance per task direction")
    add("")
    for weight in (True, False):
        add(f"### {'With' if weight else 'Without'} the {_g(c['mass'])} kg weight")
        add("")
        add(
            "| d | paper ΔE [mJ] | paper W [N] | equilibrium α_max [N] | W [N] | ΔE [mJ] | mode "
            "(contact) | Algorithm 1 α_max [N] | W [N] | ΔE [mJ] | line 16 [mJ] | mode (contact) |"
        )
        add("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for k, label in enumerate(t1["labels"]):
            eq = _row_of(t1, "equilibrium", weight, k)
            inc = _row_of(t1, "incremental", weight, k)
            p = t1["paper"][k]
            add(
                f"| {label} | {_f(p[0])} | ({_f(p[1])}, {_f(p[2])}) | {_f(eq['alpha_max'], 4)} | "
                f"({_f(eq['wrench'][0])}, {_f(eq['wrench'][1])}) | {_f(eq['energy_mJ'], 2)} | "
                f"{eq['mode']} ({eq['limiting_contact'] or '—'}) | {_f(inc['alpha_max'], 2)} | "
                f"({_f(inc['wrench'][0])}, {_f(inc['wrench'][1])}) | {_f(inc['energy_mJ'], 2)} | "
                f"{_f(inc['energy_paper_mJ'], 2)} | {inc['mode']} "
                f"({inc['limiting_contact'] or '—'}) |"
            )
        add("")
    # Table II
    add("## Table II: largest acceleration per trajectory phase")
    add("")
    add(
        "Each phase's disturbance is −m a (d'Alembert); the weight stays the base load. The "
        "accelerations are read as printed (O→A along (−1, −1)/√2, A→B along (−1, 0), B→C "
        "along (−1, 1)/√2; acceleration along the motion at a segment's beginning, against it "
        "at its end). The limit is α_max(−a/‖a‖)/m."
    )
    add("")
    add(
        "| phase | acceleration | disturbance | paper [m/s²] | paper's Table I / m | "
        "equilibrium, weight | Algorithm 1, weight | equilibrium, no weight | "
        "Algorithm 1, no weight |"
    )
    add("|---|---|---|---|---|---|---|---|---|")
    ours = t2["ours"]
    for i, phase in enumerate(t2["phases"]):
        add(
            f"| {phase} | {_label(t2['accelerations'][i])} | {t2['disturbance_labels'][i]} | "
            f"{_f(t2['paper'][i])} | {_f(t2['paper_from_table_I'][i])} | "
            f"{_f(ours['equilibrium']['weight'][i])} | {_f(ours['incremental']['weight'][i])} | "
            f"{_f(ours['equilibrium']['no_weight'][i])} | "
            f"{_f(ours['incremental']['no_weight'][i])} |"
        )
    add("")
    add(
        f"The paper's Table II follows from its Table I by this reading to within "
        f"{_f(t2['paper_conversion_max_error'])} m/s² (rounding); with beginning and end "
        f"swapped (disturbance = +m a) the largest difference would be "
        f"{_f(t2['swapped_reading_max_error'])} m/s²."
    )
    add("")
    # trajectory
    tr = results["trajectory"]
    add("## A time-scaled trajectory")
    add("")
    add(
        "Per segment, the fastest rest-to-rest motion along the line whose acceleration stays "
        "within the phase's limit (beginning limit while speeding up, end limit while braking). "
        "Bang-bang is time-optimal under acceleration bounds alone; the half-sine profile keeps "
        "the acceleration continuous (the quasi-static analysis ignores jerk, so this is the "
        "prudent choice on a real arm). Segment lengths (the paper gives none): "
        + ", ".join(
            f"[{a}{b}] {_g(length)} m"
            for a, b, length in zip(tr["names"][:-1], tr["names"][1:], tr["lengths"], strict=True)
        )
        + "."
    )
    add("")
    add("| limits | profile | safety | total time [s] | per segment [s] |")
    add("|---|---|---|---|---|")
    for case in tr["cases"]:
        seg = (
            ", ".join(_f(x) for x in case["segment_durations"])
            if case.get("segment_durations")
            else case.get("error", "—")
        )
        add(
            f"| {case['limits']} | {case['profile']} | {_g(case['safety'])} | "
            f"{_f(case['duration'])} | {seg} |"
        )
    add("")
    add("![trajectory](trajectory.png)")
    add("")
    # Fig 4
    add("## Fig. 4: grasp selection over (kp, α_Xc1)")
    add("")
    f4 = results["fig4"]
    reach = results["reach"]
    add(
        f"Contact 1 moved to α_Xc1 on the disc (finger 1 re-solved by IK from q₁), the internal "
        f"force re-aimed along the chord, the same kp on every joint; a point is in S_dk when "
        f"α_max(d_k) ≥ {_g(s['threshold'])} N on top of the base load, and S* is the "
        f"intersection. The weight is on, as in the paper's system; the middle panel drops it "
        f"to show where the exact model's S* lies without it. Contact 1 leaves finger 1's "
        f"workspace above α_Xc1 = {_f(reach['workspace_angle'], 4)} rad and the IK from q₁ "
        f"converges up to {_f(reach['max_angle'], 4)} rad (bisection); the paper's axis runs "
        f"to {_g(results['constants']['fig4_angle'][1])} rad. Algorithm 1's search stops at "
        f"{_g(s['fig4_incremental_alpha_limit'])} N (only α_max ≥ {_g(s['threshold'])} N "
        "matters here)."
    )
    add("")
    add(
        "| panel | grid | reachable | unstable at rest / weight not held | solver errors | "
        "rows on a fallback option | S* points | S* kp range [N·m/rad] | S* α_Xc1 range [rad] | "
        "time [s] |"
    )
    add("|---|---|---|---|---|---|---|---|---|---|")
    for key, _, _, title in FIG4_PANELS:
        m = f4[key]
        kpr = m["s_star_kp_range"]
        angr = m["s_star_angle_range"]
        add(
            f"| {title} | {m['shape'][0]} × {m['shape'][1]} | {m['reachable']} | "
            f"{m['unstable_at_rest']} / {m['weight_not_held']} | {m['solver_errors']} | "
            f"{m['fallback_rows']} | "
            f"{m['s_star_points']} | "
            f"{'—' if kpr is None else f'{_f(kpr[0])}–{_f(kpr[1])}'} | "
            f"{'—' if angr is None else f'{_f(angr[0])}–{_f(angr[1])}'} | "
            f"{_f(m['elapsed_s'], 1)} |"
        )
    add("")
    add("![Fig. 4](fig4_admissible_sets.png)")
    add("")
    add("![Fig. 4, smallest α_max](fig4_alpha_min.png)")
    add("")
    # Fig 5/6
    add("## Fig. 5 and 6: tolerated forces and the equilibrium region")
    add("")
    add(
        "| kp [N·m/rad] | α_Xc1 [rad] | method | task directions with α_max ≥ threshold | "
        "α_max on the task directions [N] | P_move area [mm²] |"
    )
    add("|---|---|---|---|---|---|")
    for method in METHODS:
        for e in results["rings"][method]:
            status = _ring_note(e, method).replace("\n", " ")
            add(
                f"| {_g(e['kp'])} | {_f(e['contact_angle'], 4)} | {METHOD_NAMES[method]} | "
                f"{e['task_directions_held']} of {len(e['task_alpha'])}"
                f"{' (' + status + ')' if status else ''} | "
                + ", ".join(_f(a, 2) for a in e["task_alpha"])
                + f" | {_f(e['p_move_area_mm2'], 3)} |"
            )
    add("")
    for e in results["rings"]["equilibrium"]:
        name = _ring_file(e["kp"], e["contact_angle"])
        add(f"![kp {_g(e['kp'])}, α_Xc1 {_f(e['contact_angle'], 4)}]({name})")
        add("")
    # sensitivity
    add("## Sensitivity to the unknowns")
    add("")
    for method in METHODS:
        sens = results["sensitivity"][method]
        add(f"### {METHOD_NAMES[method]}")
        add("")
        add(
            "| Cs_n = Cs_t [mm/N] | weight | "
            + " | ".join(t1["labels"])
            + " | RMS relative error vs the paper's |W| |"
        )
        add("|---|---|" + "---|" * len(t1["labels"]) + "---|")
        alpha = sens["alpha"]
        for i, cmm in enumerate(sens["compliance_mm"]):
            for j, weight in enumerate(sens["weight"]):
                cells = [
                    f"{_f(alpha[i][j][k], 3)} {_short(sens['modes'][i][j][k])}"
                    for k in range(len(t1["labels"]))
                ]
                add(
                    f"| {_g(cmm)} | {'on' if weight else 'off'} | "
                    + " | ".join(cells)
                    + f" | {_f(sens['rms_relative_error_vs_paper'][i][j], 2)} |"
                )
        add("")
    add("![sensitivity](sensitivity.png)")
    add("")
    crit = results["critical_kp"]
    add("### Critical gain")
    add("")
    add(
        "| α_Xc1 [rad] | unstable at rest below kp [N·m/rad] | weight not held below kp [N·m/rad] |"
    )
    add("|---|---|---|")
    for case in crit["cases"]:
        add(
            f"| {_f(case['contact_angle'], 4)} | {_f(case['kp_unstable_at_rest'], 4)} | "
            f"{_f(case['kp_weight_not_held'], 4)} |"
        )
    add("")
    add(
        "First column: `scipy.optimize.brentq` on the smallest eigenvalue of the exact "
        "model's reduced Hessian at rest (no load; the weight does not change it). Second "
        "column: bisection on held / not held (the equilibrium solver settling the weight), "
        f"to {_g(results['critical_kp']['weight_xtol'])} N·m/rad."
    )
    add("")
    add("## Discussion")
    add("")
    for paragraph in results["discussion"]:
        add(paragraph)
        add("")
    add("## Timing")
    add("")
    add("| part | wall time [s] |")
    add("|---|---|")
    for name, value in results["timing"].items():
        add(f"| {name} | {_f(value, 1)} |")
    add("")
    return "\n".join(lines)


def _short(mode: str) -> str:
    return {
        "slip": "(slip)",
        "separation": "(sep.)",
        "instability": "(fold)",
        "unstable_at_rest": "(unstable)",
        "base_load_not_held": "(drops)",
        "joint_limit": "(joint)",
        "search_limit": "(bound)",
    }.get(mode, f"({mode})")


def _row_of(table: Mapping[str, Any], method: str, weight: bool, k: int) -> dict[str, Any]:
    for r in table["rows"]:
        if r["method"] == method and r["weight"] == weight and r["direction_index"] == k:
            return dict(r)
    raise InputError("table_I", f"no row for {method}, weight={weight}, direction {k}")


def discussion(results: Mapping[str, Any]) -> list[str]:
    """The discussion paragraphs, every number taken from ``results``."""
    t1 = results["table_I"]
    c = results["constants"]
    paper_alpha = np.asarray(t1["paper_alpha"])
    labels = t1["labels"]
    out = []
    eq_w = _alphas(t1, "equilibrium", True)
    inc_w = _alphas(t1, "incremental", True)
    eq_n = _alphas(t1, "equilibrium", False)
    inc_n = _alphas(t1, "incremental", False)
    mirror = [5, 4, 3, 2, 1, 0]  # x → −x mirror of each task direction
    sym = max(float(np.max(np.abs(a - a[mirror]))) for a in (eq_w, inc_w, eq_n, inc_n))
    out.append(
        f"**Reproduced: the symmetry.** The system is symmetric about the world y-axis, as "
        f"the paper notes: mirrored directions give the same α_max to within {_g(sym, 3)} N "
        "in every column of Table I, for both methods."
    )
    out.append(
        f"**Not reproduced: the magnitudes of Table I.** The paper's |W| lies between "
        f"{_f(paper_alpha.min())} and {_f(paper_alpha.max())} N. With the weight, the exact "
        f"model gives {_f(np.min(eq_w), 3)} to {_f(np.max(eq_w), 3)} N and Algorithm 1 "
        f"{_f(np.min(inc_w), 2)} to {_f(np.max(inc_w), 2)} N; without it, "
        f"{_f(np.min(eq_n), 3)} to {_f(np.max(eq_n), 3)} N and {_f(np.min(inc_n), 2)} to "
        f"{_f(np.max(inc_n), 2)} N. Even our smallest value is "
        f"{_f(np.min(inc_w) / paper_alpha.max(), 1)} times the paper's largest. Limits as small "
        f"as the paper's need the weight, which nearly exhausts the friction: the two contacts "
        f"hold at most 2μφ₀ = {_g(c['friction_capacity'])} N against {_g(c['weight'])} N of "
        "weight. Without the weight, statics alone bounds the horizontal limit by "
        f"{_g(c['friction_capacity'])} N whatever the gains (we find {_f(eq_n[2], 3)} N on the "
        f"exact model, {_f(inc_n[2], 2)} N with Algorithm 1)."
    )
    reps = [0, 1, 2]  # one direction of each mirror pair
    rank_paper = [labels[i] for i in sorted(reps, key=lambda i: -paper_alpha[i])]
    rank_eq = [labels[i] for i in sorted(reps, key=lambda i: -eq_w[i])]
    rank_inc = [labels[i] for i in sorted(reps, key=lambda i: -inc_w[i])]
    mode0 = _row_of(t1, "equilibrium", True, 0)["mode"]
    out.append(
        "**The ranking of the directions agrees only at the top.** Largest first (each with "
        "its mirror image), the paper ranks "
        + " > ".join(rank_paper)
        + "; with the weight the exact model ranks "
        + " > ".join(rank_eq)
        + " and Algorithm 1 "
        + " > ".join(rank_inc)
        + f". Pushing the object down-left ({labels[0]}) is our weakest direction "
        f"({_f(eq_w[0], 3)} N, {mode0}), while the paper finds the horizontal ones weakest "
        f"({_f(paper_alpha[2])} N)."
    )
    stiff = np.asarray(t1["paper_compliance_2E_over_W2"])
    inc_rows = [r for r in t1["rows"] if r["method"] == "incremental"]
    line16 = np.array([r["energy_paper_mJ"] for r in inc_rows], dtype=float)
    out.append(
        f"**Not reproduced: the energy column.** A quadratic energy ½ Wᵀ C W gives the same "
        f"2E/|W|² for opposite directions; the paper's rows give {_g(stiff[0], 3)} m/N for "
        f"{labels[0]} and {_g(stiff[1], 3)} m/N for {labels[1]}, so no stiffness reproduces "
        f"them. Algorithm 1's line-16 figure (pose instead of displacement) is not an energy of "
        f"the grasp: over Table I it ranges from {_f(np.nanmin(line16), 2)} to "
        f"{_f(np.nanmax(line16), 2)} mJ, negative values included, and it changes with the "
        "choice of the world origin."
    )
    sens_eq = results["sensitivity"]["equilibrium"]
    sens_inc = results["sensitivity"]["incremental"]
    out.append(
        f"**The unknown fingertip compliance does not close the gap.** Over Cs_n = Cs_t in "
        f"{{{', '.join(_g(x) for x in sens_eq['compliance_mm'])}}} mm/N with and without the "
        f"weight, the smallest RMS relative error against the paper's |W| is "
        f"{_f(100 * sens_eq['best']['rms_relative_error'], 0)} % for the exact model (Cs = "
        f"{_g(sens_eq['best']['compliance_mm'])} mm/N, weight "
        f"{'on' if sens_eq['best']['weight'] else 'off'}) and "
        f"{_f(100 * sens_inc['best']['rms_relative_error'], 0)} % for Algorithm 1 (Cs = "
        f"{_g(sens_inc['best']['compliance_mm'])} mm/N, weight "
        f"{'on' if sens_inc['best']['weight'] else 'off'}). MODEL.md records that a reading "
        "with the disturbance referred to a world origin at the finger bases and Cs_n fitted "
        f"to {_g(c['model_md_fitted_cs_mm'])} mm/N matches the wrench column within "
        f"{_g(100 * c['model_md_fitted_rms'])} % RMS (but not the energies); that reading "
        "does not follow the model's physics and we do not adopt it."
    )
    t2 = results["table_II"]
    out.append(
        f"**Reproduced: the conversion of Table II.** Read with the accelerations as printed "
        f"and the disturbance −m a, the paper's Table II is its Table I divided by m = "
        f"{_g(t2['mass'])} kg to within {_f(t2['paper_conversion_max_error'])} m/s² (the "
        f"opposite reading misses by {_f(t2['swapped_reading_max_error'])} m/s²). Our Table II "
        f"inherits our Table I: with the weight, the exact model allows "
        f"{_f(min(t2['ours']['equilibrium']['weight']), 3)} to "
        f"{_f(max(t2['ours']['equilibrium']['weight']), 3)} m/s² against the paper's "
        f"{_f(min(t2['paper']))} to {_f(max(t2['paper']))} m/s²."
    )
    crit = results["critical_kp"]["cases"]
    rings = {m: results["rings"][m] for m in METHODS}
    fig5 = {m: _ring_entry(rings[m], *FIG5_GRASP) for m in METHODS}
    fig6 = {m: _ring_entry(rings[m], *FIG6_GRASP) for m in METHODS}
    n_task = len(fig5["equilibrium"]["task_alpha"])
    kp5 = c["fig5_grasp"][0]
    weight_text = (
        f"with the weight it cannot be held below kp = {_f(crit[0]['kp_weight_not_held'], 3)} "
        "N·m/rad"
        if crit[0]["kp_weight_not_held"] is not None
        else "the weight threshold could not be located"
    )
    out.append(
        f"**Not reproduced: Section IV.D's grasp (kp = {_g(kp5)}).** The internal force "
        f"softens the grasp geometrically (the preload term of the exact model's Hessian), "
        f"which the paper's stiffness G Kc Gᵀ leaves out. Below kp = "
        f"{_f(crit[0]['kp_unstable_at_rest'], 4)} N·m/rad the paper's grasp is unstable with "
        f"no load at all ({_f(crit[1]['kp_unstable_at_rest'], 4)} N·m/rad for α_Xc1 = "
        f"{_f(crit[1]['contact_angle'], 4)} rad), and {weight_text}. So the exact model gives "
        f"α_max = 0 at kp = {_g(kp5)}: it holds {fig5['equilibrium']['task_directions_held']} "
        f"of {n_task} task directions for Fig. 5's grasp and "
        f"{fig6['equilibrium']['task_directions_held']} of {n_task} for Fig. 6's. Algorithm 1, "
        f"blind to this softening, holds {fig5['incremental']['task_directions_held']} of "
        f"{n_task} for Fig. 5's grasp (the paper: {c['paper_fig5_held']}) and "
        f"{fig6['incremental']['task_directions_held']} of {n_task} for Fig. 6's (the paper: "
        f"{c['paper_fig6_held']})."
    )
    areas = (fig5["incremental"]["p_move_area_mm2"], fig6["incremental"]["p_move_area_mm2"])
    if areas[0] and areas[1]:
        out.append(
            f"**P_move.** The paper finds the second grasp's equilibrium region far smaller than "
            f"the first's. With Algorithm 1 the areas are {_f(areas[0], 1)} mm² (Fig. 5's grasp) "
            f"and {_f(areas[1], 1)} mm² (Fig. 6's), a ratio of {_f(areas[1] / areas[0], 2)}."
        )
    f4 = results["fig4"]
    reach = results["reach"]
    eq, eqn, inc = f4["equilibrium"], f4["equilibrium_no_weight"], f4["incremental"]
    eqn_kp = eqn["s_star_kp_range"]
    out.append(
        f"**Fig. 4 only in part.** Contact 1 leaves finger 1's workspace (its distance to the "
        f"finger base exceeds {_g(reach['finger_reach'])} m) above α_Xc1 = "
        f"{_f(reach['workspace_angle'], 3)} rad, and our IK from q₁ converges up to "
        f"{_f(reach['max_angle'], 3)} rad, yet the paper's axis runs to "
        f"{_g(c['fig4_angle'][1])} rad: that part of its S* is not a grasp of this hand, "
        f"whatever the solver. With the weight, the exact model's S* is "
        f"{'empty' if eq['s_star_points'] == 0 else 'small'} ({eq['s_star_points']} of "
        f"{eq['points']} grid points; {eq['weight_not_held']} of the {eq['reachable']} "
        f"reachable points drop the object and {eq['unstable_at_rest']} are unstable at rest)"
        + (
            f": kp ≤ {_g(c['fig4_kp'][1])} N·m/rad is too soft to carry {_g(c['mass'])} kg "
            f"with a {_g(c['squeeze'])} N squeeze once the preload softening is modelled"
            if eq["s_star_points"] == 0
            else ""
        )
        + f". Without the weight its S* has "
        f"{eqn['s_star_points']} of {eqn['points']} points"
        + (
            f", from kp = {_f(eqn_kp[0], 3)} N·m/rad, above the critical gain"
            if eqn_kp is not None
            else ""
        )
        + f". Algorithm 1 with the weight finds {inc['s_star_points']} of {inc['points']}, "
        f"including soft grasps the exact model rejects; the paper's S* includes kp = "
        f"{_g(kp5)}."
    )
    return out


def _ring_entry(entries: Sequence[Mapping[str, Any]], kp: float, angle: float) -> dict[str, Any]:
    for e in entries:
        if math.isclose(e["kp"], kp) and math.isclose(e["contact_angle"], angle, abs_tol=1e-12):
            return dict(e)
    raise InputError("rings", f"no ring for kp = {kp}, angle = {angle}")


# ---------------------------------------------------------------------- main
def run(settings: Settings, executor: Executor) -> tuple[dict[str, Any], dict[str, Any]]:
    """Compute everything; returns (results as JSON-able data, the sweep objects)."""
    timing: dict[str, float] = {}
    task = Task.paper(settings.task_lengths, mass=cs.PAPER_MASS, g=cs.GRAVITY)
    t1, t1_sweeps = _timed(timing, "Table I", lambda: table_one(settings, executor))
    t2 = table_two(t1, task)
    traj = _timed(timing, "trajectory", lambda: trajectory(t2, task, settings))
    f4 = _timed(timing, "Fig. 4 sweeps", lambda: fig4(settings, executor))
    rg = _timed(timing, "Fig. 5/6 rings", lambda: rings(settings, executor))
    sens = _timed(timing, "sensitivity", lambda: sensitivity(settings, executor))
    crit = _timed(timing, "critical kp", lambda: critical_gains(settings.quick))
    reach = _timed(timing, "reach limit", lambda: reach_limit(1e-4 if settings.quick else 1e-7))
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
        # MODEL.md's closest reading of Table I (not adopted)
        "model_md_fitted_cs_mm": 8.2,
        "model_md_fitted_rms": 0.08,
    }
    results: dict[str, Any] = {
        "settings": {**asdict(settings), "threshold": THRESHOLD},
        "constants": constants,
        "machine": {"cpus": os.cpu_count(), "workers": getattr(executor, "_max_workers", 1)},
        "table_I": t1,
        "table_II": t2,
        "trajectory": traj,
        "fig4": {k: _fig4_summary(r) for k, r in f4.items()},
        "rings": {m: _ring_summary(r) for m, r in rg.items()},
        "sensitivity": {
            m: _sensitivity_summary(r, settings.compliances_mm) for m, r in sens.items()
        },
        "critical_kp": crit,
        "reach": reach,
        "timing": timing,
    }
    sweeps = {"table_I": t1_sweeps, "fig4": f4, "rings": rg, "sensitivity": sens}
    return results, sweeps


def main(out: Path, quick: bool = False, jobs: int | None = None) -> int:
    """Regenerate Section IV into ``out`` (report.md, results.json, PNG figures).

    Args:
        out: output folder (created).
        quick: coarse grids (under a minute on 2 cores) instead of the full run.
        jobs: worker processes (default: ``os.cpu_count()``; 1 runs serially).

    Returns:
        0 on success.
    """
    start = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if jobs is not None and not (isinstance(jobs, int) and jobs >= 1):
        raise InputError("jobs", f"expected a positive number of processes, got {jobs!r}")
    settings = Settings.coarse() if quick else Settings.full()
    executor: Executor = (
        SerialExecutor() if jobs == 1 else ProcessPoolExecutor(max_workers=jobs or os.cpu_count())
    )
    try:
        results, sweeps = run(settings, executor)
    finally:
        executor.shutdown(wait=True, cancel_futures=True)
    tables = out / "tables"
    for group in ("fig4", "rings", "sensitivity"):
        for method, res in sweeps[group].items():
            _write_csv(tables / f"{group}_{method}.csv", res)
    for res in sweeps["table_I"]:
        _write_csv(tables / f"table_I_{res.method}.csv", res)
    t0 = time.perf_counter()
    results["figures"] = make_figures(results, sweeps, out)
    results["timing"]["figures"] = time.perf_counter() - t0
    results["timing"]["total"] = time.perf_counter() - start
    data = _jsonable(results)  # what results.json holds: the report is made from it only
    data["discussion"] = discussion(data)
    (out / "results.json").write_text(json.dumps(data, indent=1, allow_nan=False))
    (out / "report.md").write_text(render_report(data))
    print(f"pingrasp paper: wrote {out / 'report.md'} in {results['timing']['total']:.1f} s")
    return 0
