"""Inverse kinematics of a hand: joint angles that put contact points on targets.

Levenberg-Marquardt steps bounded by the joint limits, restarts, and Gauss-Newton
polishing for near-stretched fingers (:func:`inverse_kinematics`, used by
:meth:`pingrasp.model.hand.Hand.inverse_kinematics`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import IKError, InputError
from .fingers import Finger

if TYPE_CHECKING:  # the hand calls these functions: no import at run time
    from .hand import Hand

Array = NDArray[np.float64]


@dataclass(frozen=True)
class IKResult:
    """Outcome of :meth:`Hand.inverse_kinematics`.

    Attributes:
        q: configuration found, shape (nq,).
        residual: largest distance between a contact point and its target [m].
        iterations: Newton iterations used.
        success: residual below the requested tolerance.
    """

    q: Array
    residual: float
    iterations: int
    success: bool


#: IK: largest step norm [rad] of the null-space pull in one iteration.
_IK_MAX_STEP = 0.3


#: IK: the pull counts as converged below this step norm [rad].
_IK_PULL_TOL = 1e-9


#: IK: a run stops when its squared error fell by < 1e-6 (relative) in this many iterations.
_IK_WINDOW = 10


#: IK: a residual below this [m] is finished by Gauss-Newton polishing.
_IK_POLISH_BELOW = 1e-4


#: IK: runs at most (the first from q_start, then mid-range and seeded random starts).
_IK_RESTARTS = 5


def _mean_sq(a: Array) -> float:
    return float(np.mean(a * a)) if a.size else 0.0


def _max_point_error(err: Array) -> float:
    return float(np.max(np.linalg.norm(err.reshape(-1, 3), axis=1))) if err.size else 0.0


def _clip_used(v: Array, used: NDArray[np.int_], lo: Array, hi: Array) -> Array:
    out = v.copy()
    out[used] = np.clip(v[used], lo[used], hi[used])
    return out


@dataclass(frozen=True)
class _LMStep:
    """Damped least-squares step ``-Jᵀ (J Jᵀ + λ I)⁻¹ e`` on the free columns of J."""

    jac: Array
    err: Array
    lam: float

    def __call__(self, free: NDArray[np.int_]) -> Array:
        jf = self.jac[:, free]
        jjt = jf @ jf.T + self.lam * np.eye(jf.shape[0])
        return np.asarray(-(jf.T @ np.linalg.solve(jjt, self.err)))


@dataclass(frozen=True)
class _NullStep:
    """Projection of ``pull`` on the null space of the free columns of J (rank by SVD)."""

    jac: Array
    pull: Array

    def __call__(self, free: NDArray[np.int_]) -> Array:
        jf = self.jac[:, free]
        x = self.pull[free]
        _, s, vt = np.linalg.svd(jf, full_matrices=False)
        rank = int(np.sum(s > 1e-9 * max(float(s[0]), 1e-300))) if s.size else 0
        vr = vt[:rank]
        return np.asarray(x - vr.T @ (vr @ x))


def _bounded_step(
    solve: Callable[[NDArray[np.int_]], Array],
    v: Array,
    used: NDArray[np.int_],
    lo: Array,
    hi: Array,
) -> Array:
    """A step on the used dofs that freezes dofs a step would push past their limits.

    ``solve(free)`` returns the step of the free dofs; a dof sitting on a limit whose step
    points outward is frozen and the step recomputed (at most once per dof).
    """
    free = used.copy()
    dv = np.zeros_like(v)
    for _ in range(used.size + 1):
        dv = np.zeros_like(v)
        if free.size == 0:
            return dv
        dv[free] = solve(free)
        at_lo = (v[free] <= lo[free] + 1e-12) & (dv[free] < 0)
        at_hi = (v[free] >= hi[free] - 1e-12) & (dv[free] > 0)
        out = at_lo | at_hi
        if not np.any(out):
            return dv
        free = free[~out]
    return dv


def inverse_kinematics(
    hand: Hand,
    targets: Mapping[str, ArrayLike],
    q_start: ArrayLike,
    local_points: Mapping[str, ArrayLike] | None = None,
    tol: float = 1e-9,
    max_iterations: int = 200,
    damping: float = 1e-6,
) -> IKResult:
    """Put chosen finger points on target points, moving the joints as little as possible.

    Each iteration first takes a null-space step toward ``q_start`` (the projection of
    ``q_start - q`` on the null space of the stacked point Jacobian, so the points do
    not move to first order), then a Levenberg-Marquardt step on the stacked point
    errors with an adaptive damping (a step is kept only if it lowers the error). The
    fixed point is a first-order solution of ``min |q - q_start|`` subject to the
    targets, i.e. the smallest joint change near ``q_start``. Joint limits are enforced
    by freezing joints that a step would push past a limit (active set) and clamping.
    Only the joints of the target fingers move; the others keep their ``q_start``
    values. If the run from ``q_start`` stalls above ``tol`` (a limit or a local
    minimum), it is restarted from mid-range and a few seeded random configurations,
    still pulled toward ``q_start``; the best run is returned. The result reports the
    residual; it never raises for an unreachable target (see :func:`solve_ik`).

    Args:
        hand: the hand.
        targets: finger name -> target world position [m], shape (3,).
        q_start: start configuration, shape (nq,).
        local_points: finger name -> point in the tip frame [m] (default: tip centre).
        tol: required residual [m].
        max_iterations: iterations at most, per run.
        damping: smallest Levenberg-Marquardt damping [m²].

    Returns:
        An :class:`IKResult` (``iterations`` counts the iterations of all runs).

    Raises:
        InputError: bad ``q_start``, targets, local points or tolerances.
        UnknownNameError: a target names no finger.
    """
    q0 = hand.check_configuration(q_start, "q_start")
    if not (np.isfinite(tol) and tol > 0):
        raise InputError("tol", f"expected a positive tolerance [m], got {tol}")
    if not (np.isfinite(damping) and damping >= 0):
        raise InputError("damping", f"expected >= 0 [m²], got {damping}")
    if int(max_iterations) < 1:
        raise InputError("max_iterations", f"expected >= 1, got {max_iterations}")
    fingers = [hand.finger(n) for n in targets]
    unknown = set(local_points or {}) - set(targets)
    if unknown:
        raise InputError(
            "local_points", f"points given for fingers without a target: {sorted(unknown)}"
        )
    pts = []
    for f in fingers:
        p = np.asarray((local_points or {}).get(f.name, f.tip_center), dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise InputError(
                f"local_points.{f.name}", f"expected 3 finite coordinates [m], got {p}"
            )
        pts.append(p)
    goal_list = []
    for f in fingers:
        g = np.asarray(targets[f.name], dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise InputError(f"targets.{f.name}", f"expected 3 finite coordinates [m], got {g}")
        goal_list.append(g)
    goal = np.concatenate(goal_list) if goal_list else np.zeros(0)
    used = np.array(sorted({i for f in fingers for i in f.v_indices}), dtype=int)
    lo, hi = hand.lower_limits, hand.upper_limits
    v0 = hand.to_tangent(q0)
    if used.size == 0:
        return IKResult(q=q0.copy(), residual=0.0, iterations=0, success=True)
    v_pull = v0.copy()
    v_pull[used] = np.clip(v0[used], lo[used], hi[used])

    def run(v_init: Array) -> tuple[Array, float, int]:
        return _ik_run(
            hand,
            v_init,
            v_pull,
            fingers,
            pts,
            goal,
            used,
            lo,
            hi,
            tol,
            int(max_iterations),
            damping,
        )

    best_v, best_res, total = run(v_pull.copy())
    if best_res >= tol:
        bounded = np.isfinite(lo) & np.isfinite(hi)
        starts = [
            np.where(bounded, 0.5 * (np.where(bounded, lo, 0) + np.where(bounded, hi, 0)), v_pull)
        ]
        rng = np.random.default_rng(0)
        span_lo = np.where(np.isfinite(lo), lo, v_pull - np.pi)
        span_hi = np.where(np.isfinite(hi), hi, v_pull + np.pi)
        starts += [rng.uniform(span_lo, span_hi) for _ in range(_IK_RESTARTS - 1)]
        for s in starts:
            v_init = v_pull.copy()
            v_init[used] = s[used]
            v, res, its = run(v_init)
            total += its
            if res < best_res:
                best_v, best_res = v, res
            if best_res < tol:
                break
    if tol <= best_res < _IK_POLISH_BELOW:
        # near a stretched finger the damped steps crawl: finish with Gauss-Newton
        best_v, best_res, its = _ik_polish(hand, best_v, fingers, pts, goal, used, lo, hi, tol)
        total += its
    q = hand.from_tangent(best_v)
    return IKResult(q=q, residual=best_res, iterations=total, success=best_res < tol)


def _ik_polish(
    hand: Hand,
    v: Array,
    fingers: list[Finger],
    pts: list[Array],
    goal: Array,
    used: NDArray[np.int_],
    lo: Array,
    hi: Array,
    tol: float,
) -> tuple[Array, float, int]:
    """Undamped minimum-norm Gauss-Newton steps from v, kept while they help."""
    err, jac = _stacked(hand, hand.from_tangent(v), fingers, pts, goal)
    res = _max_point_error(err)
    it = 0
    for it in range(1, 31):  # noqa: B007
        step = np.zeros(hand.nv)
        step[used] = np.linalg.lstsq(jac[:, used], -err, rcond=1e-14)[0]
        v_try = _clip_used(v + step, used, lo, hi)
        e_try, j_try = _stacked(hand, hand.from_tangent(v_try), fingers, pts, goal)
        r_try = _max_point_error(e_try)
        if r_try >= res:
            break
        v, err, jac, res = v_try, e_try, j_try, r_try
        if res < tol:
            break
    return v, res, it


def _ik_run(
    hand: Hand,
    v: Array,
    v_pull: Array,
    fingers: list[Finger],
    pts: list[Array],
    goal: Array,
    used: NDArray[np.int_],
    lo: Array,
    hi: Array,
    tol: float,
    max_iterations: int,
    damping: float,
) -> tuple[Array, float, int]:
    """One IK run from tangent coordinates v; returns (v, residual, iterations)."""
    v = v.copy()
    v[used] = np.clip(v[used], lo[used], hi[used])
    err, jac = _stacked(hand, hand.from_tangent(v), fingers, pts, goal)
    cost = float(err @ err)
    lam = max(damping, 1e-6 * _mean_sq(jac[:, used]))
    it = 0
    stalled = 0
    history: list[float] = []
    for it in range(1, max_iterations + 1):  # noqa: B007
        # 1. null-space step toward q_start (minimum joint change)
        pull = np.zeros(hand.nv)
        pull[used] = v_pull[used] - v[used]
        dn = _bounded_step(_NullStep(jac, pull), v, used, lo, hi)
        norm_n = float(np.linalg.norm(dn))
        if norm_n > _IK_MAX_STEP:
            dn *= _IK_MAX_STEP / norm_n
        if norm_n > 0.0:
            # J dn = 0: the points move only to second order; step 2 restores them
            v = _clip_used(v + dn, used, lo, hi)
            err, jac = _stacked(hand, hand.from_tangent(v), fingers, pts, goal)
            cost = float(err @ err)
        # 2. Levenberg-Marquardt step on the point errors
        moved = False
        for _ in range(12 if _max_point_error(err) > 1e-3 * tol else 0):
            de = _bounded_step(_LMStep(jac, err, lam), v, used, lo, hi)
            if not np.any(de):
                break
            v_try = _clip_used(v + de, used, lo, hi)
            e_try, j_try = _stacked(hand, hand.from_tangent(v_try), fingers, pts, goal)
            c_try = float(e_try @ e_try)
            if c_try < cost:
                moved = cost - c_try > 1e-14 * cost
                v, err, jac, cost = v_try, e_try, j_try, c_try
                lam = max(lam / 3.0, damping)
                break
            lam = min(lam * 4.0, 1e3)
        residual = _max_point_error(err)
        if residual < tol and norm_n < _IK_PULL_TOL:
            break
        stalled = 0 if (moved or residual < tol) else stalled + 1
        history.append(cost)
        slow = (
            len(history) > _IK_WINDOW
            and residual >= tol
            and history[-_IK_WINDOW - 1] - cost < 1e-6 * history[-_IK_WINDOW - 1]
        )
        if stalled >= 3 or slow:
            break
    return v, _max_point_error(err), it


def solve_ik(
    hand: Hand,
    targets: Mapping[str, ArrayLike],
    q_start: ArrayLike,
    local_points: Mapping[str, ArrayLike] | None = None,
    tol: float = 1e-9,
) -> Array:
    """Like :func:`inverse_kinematics`, but raise :class:`IKError` on failure."""
    res = inverse_kinematics(hand, targets, q_start, local_points, tol=tol)
    if not res.success:
        raise IKError(
            f"ik: fingers {sorted(targets)} cannot reach their targets; residual "
            f"{res.residual:.3g} m (targets out of reach or beyond joint limits)",
            res.residual,
            res.q,
        )
    return res.q


def _stacked(
    hand: Hand, q: Array, fingers: list[Finger], pts: list[Array], goal: Array
) -> tuple[Array, Array]:
    if not fingers:
        return np.zeros(0) - goal, np.zeros((0, hand.nv))
    p, jv, _ = hand.points_jacobians(q, fingers, pts)  # the kinematics updated once
    return p.ravel() - goal, jv.reshape(-1, hand.nv)
