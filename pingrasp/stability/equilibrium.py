"""The default solver: exact equilibria by continuation, with the limit located precisely.

Path following on the exact model (:mod:`pingrasp.stability.model`):

1. the grasp at rest must be stable (else ``unstable_at_rest``);
2. the base load ``W₀`` (weight) is applied by natural-parameter continuation and the grasp
   settles under it (else ``base_load_not_held``); that settled state is the reference;
3. the disturbance ``α d`` grows by pseudo-arclength continuation (a predictor along the
   tangent, a Newton corrector on the residual plus the arclength equation, adaptive
   steps), which stays well posed through a fold;
4. after every accepted step the event functions are checked: each contact's cone margin,
   the smallest eigenvalue of the reduced Hessian (stability), the distance of each joint
   to its limits, then (issue 15) each servo's torque margin ``1 − |τ|/τ̄``
   (:mod:`pingrasp.model.torque`) and, with ``collisions``, the signed distance of each
   checked pair of bodies (:mod:`pingrasp.model.collision`). The first event that
   changes sign is located: a cone, joint or torque limit by Newton on the equilibrium
   and the event together (the event's exact gradient in place of the arclength
   equation, :func:`_direct_root`), with a safeguarded Newton iteration on the
   arclength as the fallback (and for collisions); the stability margin by Brent's
   method on the arclength. So ``alpha_max`` is found to a relative tolerance (default
   1e-8), not just "the last step that passed".

No silent branch jumps (issue 12). Every step is checked for continuity before it is
accepted: the corrected point must lie near its predictor, the unit tangent may turn by at
most ~25° (``_MIN_COS``), the number of negative eigenvalues of the reduced Hessian may
change by at most one, and a margin may not fall by more than half in one step unless the
fall is smooth (as its slopes along the path predict, and positive on the way). A step in
which an event changes sign is shortened until the sign change is bracketed tightly (no
overshoot past the secant root), and the located root is verified to be a zero of a
continuous event function (a jump inside the bracket means two branches: shorter step).
A stability crossing while α still grows at the far end is a bifurcation (pitchfork of a
symmetric grasp under a symmetric load) or an imperfect one: the path approaches it in
shrinking accepted steps down to a relative resolution of 3e-7 in α, so an imperfect
bifurcation shows its fold on the branch the path is on; an exact one is reported as
``instability`` at the bifurcation, ``diagnostics["instability_kind"] = "bifurcation"``
(``"fold"`` otherwise) with the object motion of the critical mode. Newton iterates at
round-off residual are accepted (at a branch point the step is round-off amplified along
the critical mode). The step bound grows with α (``max_step · max(1, α / (2 · force
scale))``), so a grasp that never fails reaches ``alpha_limit`` (``search_limit``) in tens
of steps. A failure names α, the step number and size and what did not converge, after
the step was shortened down to nothing. A continuation that fails (also one that would
back up to the same anchor by the same step forever) is retried once with its path points
corrected to 1e-2 of ``newton_tol`` instead of ``path_tol``: near a fold whose reduced
Hessian is nearly singular all along, a point off the path by ``path_tol`` has not the
path's stability margin (issue 12, session 4: six Fig. 4 grasps without the weight). A
path that succeeds the first time is unchanged; the retry is named in
``diagnostics["retried"]`` (``"settle_retried"`` for the settling).

Speed: path points are "lazy" (the converged state keeps the last Newton iterate's
tangent matrix; cone and joint events are exact, being functions of the state alone);
both ends of a step that crosses an event are evaluated exactly (unless only state-only
events crossed and both stability margins are far above zero), and an anchor found to be
past an event makes the path back up one point. Every point carries the slopes of its
events along the path (a forward difference of the state-only events, no model
evaluation; the stability margin's secant): the next step is aimed just past the first
predicted root, so a limit is bracketed in one step instead of being approached by
halving margins, and the event location starts from the cubic Hermite root of the step.
The first step of a path is as long as allowed, with a short Newton budget (issue 12).
A continuation corrector whose Newton steps grow gives up at once (the point it would
reach lies far from its predictor and is rejected anyway), and the data every path of a
model shares (limits, scales) is built once per model (issue 12, session 4). A
continuation corrector whose Newton steps stop shrinking (from the 4th iteration on) gives
up too, and a grasp that fails before any direction (``unstable_at_rest``,
``base_load_not_held``) builds its result once for all directions (issue 12, session 5).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import lapack
from scipy.optimize import brentq

from ..constants import ALPHA_LIMIT
from ..exceptions import SolverError
from ..model.collision import CollisionChecker, check_no_collision
from ..model.grasp import Grasp
from ..model.soft_contact import is_soft, join_components
from ..model.torque import limited_joints, torque_limits, torque_margins
from .model import EquilibriumModel, Evaluation, State
from .options import SolverOptions, option
from .result import StabilityResult
from .rolling import make_model, rolling_notes

Array = NDArray[np.float64]


#: A corrected point farther than this many arclength steps from its predictor (scaled
#: units, largest component) is rejected and the step shortened.
_MAX_JUMP = 0.5
#: Cone margins (scaled by the force scale) and the stability margin (relative to its
#: value at the start) may fall by half their value plus this much in one continuation
#: step; a larger fall shortens the step, so a margin that dips below zero and recovers
#: within one step (or a fold jumped over) is not missed.
_CONE_DROP_FLOOR = 1e-3
#: Continuity of an accepted step: the unit tangents (scaled) at its two ends make an angle
#: whose cosine is at least this (about 25°); a larger turn means the step was too long to
#: follow the curve, or the corrector landed on another branch, and the step is shortened.
_MIN_COS = 0.9
#: A Newton iterate whose residual is below this fraction of its tangent row scale (one
#: scaled unit of every unknown) is an equilibrium to round-off (see _residual_converged).
_RESIDUAL_TOL = 1e-12
#: Steps (scaled arclength) below this are not shortened further for continuity checks:
#: the bracket is then accepted as it is (and still verified after location).
_DS_REFINE_MIN = 1e-7
#: A located event value must be this small relative to its change across the bracket,
#: otherwise the bracket spanned two branches (the event function jumped inside it).
_ROOT_JUMP = 1e-4
#: A stability crossing with α still rising at the far end of the step (a bifurcation) is
#: approached until the step spans at most this relative change of α; an imperfect
#: bifurcation whose fold is wider than this is then resolved on the path's own branch.
_BIFURCATION_RESOLUTION = 3e-7
#: A step aimed at the first predicted event root (linear prediction from the event slopes
#: along the path) ends this far past it, so that the crossing is bracketed in one step
#: with its root in the second half of the step (see _step_check).
_AIM_PAST = 1.3
#: A margin that falls by more than half in one step (see _CONE_DROP_FLOOR) is still
#: accepted when the fall is smooth: the change agrees with the one its slopes predict
#: (trapezoid rule for the state-only events, the previous secant for the stability
#: margin) to this fraction of the change, and the interpolant stays positive.
_SMOOTH_DROP = 0.25
#: A lazy path point's stability margin (see _Path.correct) is trusted, without evaluating
#: the point again, when it is above this fraction of the margin at the start of the path.
_LAZY_SAFE = 0.1
#: Newton iterations allowed to the long first step of a path (see _follow): a corrector
#: that needs more starts the usual short steps instead.
_BOLD_NEWTON = 5
#: An iterate of the Brent location whose event value is below this fraction of the
#: location tolerance times the bracket's secant slope is the root (see _brent_root).
_ROOT_FTOL = 0.1
#: The smallest scale of the contact-force unknowns, as a fraction of the force scale (see
#: _Path.set_scales; it was 1e-9: a first-order response of 0.01 N/N at the start of a
#: path then made a force change of 0.2 N count like 2 N of load). Measured: inactive
#: (every response larger) on the paper hand at kp = 1.2 … 8 except kp = 4 with its
#: weight, on Allegro and the issue's grasps; 0.5 would be active on all of them.
_FORCE_FLOOR = 0.2
#: A Newton step (scaled) larger than this many times both the step before it and the
#: arclength step means the corrector diverges: it gives up at once (see _Path.correct).
_DIVERGING = 2.0
#: A continuation corrector (see _Path.correct, give_up) whose Newton step, from iteration
#: _STAGNANT_AFTER on, is still larger than _STAGNANT times the step before stagnates: it
#: gives up at once (issue 12, session 5). Measured on the Fig. 4 equilibrium panels: 98 %
#: of the continuation correctors that converge do so in at most 3 iterations, those that
#: fail wander (steps of 0.01-1 arclength steps, not shrinking) up to max_newton = 25
#: iterations; 4 / 0.7 saves 10 % of the evaluations of the no-weight panel and changes
#: 5 of its 33 921 continuation steps (their points would have been accepted).
_STAGNANT_AFTER = 4
_STAGNANT = 0.7
#: Forward-difference step (scaled arclength) of the state-only event slopes.
_SLOPE_STEP = 1e-6
#: The step bound grows with α: ``max_step · max(1, _STEP_GROWTH · α / force scale)``, so
#: a grasp that never fails reaches alpha_limit in tens of steps, not thousands.
_STEP_GROWTH = 0.5
#: A continuation that fails is retried once with its path points corrected to this
#: fraction of newton_tol (see _follow_retrying). Measured on the six Fig. 4 grasps of
#: issue 12 (no weight, kp = 1.27 … 1.52): 1e-2 locates all six folds (to 1e-12 of an
#: independent Moore-Spence solution); 1 (path_tol = newton_tol) still fails on one.
_RETRY_PATH_TOL = 1e-2


@dataclass(frozen=True)
class EquilibriumOptions(SolverOptions):
    """Options of the equilibrium solver (validated by :meth:`SolverOptions.parse`).

    Attributes:
        tol: relative tolerance on ``alpha_max`` (event location).
        newton_tol: Newton stops when the scaled step is below it (quadratic convergence:
            the remaining error is then about its square).
        path_tol: the same for the points on the way to the limit, which only steer the
            continuation (the located limit is always corrected to ``newton_tol``).
        max_newton: Newton iterations per corrector.
        step: initial arclength step (scaled units, ~ fraction of the force scale).
        max_step: largest arclength step.
        max_steps: continuation steps at most.
        alpha_limit: largest α searched [N]; beyond it the mode is ``search_limit``.
        record_path: keep the solution path in the result.
        collisions: check collisions (issue 15): hand–object and finger–finger
            penetration of geometry that is not a declared contact is an event (mode
            ``collision``; :mod:`pingrasp.model.collision`); a grasp that penetrates at rest
            is refused. Off by default (docs/model.md, "Collisions": the shipped Allegro
            example already penetrates its URDF's collision boxes at rest).
        collision_visual: check the hand's visual primitives instead of its collision
            geometry (hands whose URDF declares none, e.g. the paper's planar hand).
    """

    method: ClassVar[str] = "equilibrium"

    tol: float = option(1e-8, "relative tolerance on alpha_max", above=0, below=1)
    newton_tol: float = option(1e-6, "Newton step tolerance (scaled)", above=0, below=1)
    path_tol: float = option(1e-4, "Newton tolerance on the path points (scaled)", above=0)
    max_newton: int = option(25, "Newton iterations per corrector", kind=int, minimum=1)
    step: float = option(0.2, "initial arclength step (scaled units)", above=0)
    max_step: float = option(1.0, "largest arclength step (scaled units)", above=0)
    max_steps: int = option(2000, "continuation steps at most", kind=int, minimum=1)
    alpha_limit: float = option(ALPHA_LIMIT, "largest alpha searched [N]", above=0)
    record_path: bool = option(True, "keep the solution path in the result", kind=bool)
    collisions: bool = option(False, "collisions are events (mode collision)", kind=bool)
    collision_visual: bool = option(
        False, "check the visual geometry instead of the collision geometry", kind=bool
    )

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> EquilibriumOptions:
        """Options from keyword arguments (:meth:`SolverOptions.parse`, fields ``options.*``)."""
        return cls.parse(kwargs)


#: (an empty event block)
_EMPTY = np.zeros(0)


@dataclass(frozen=True)
class _PathConstants:
    """What every :class:`_Path` of one model shares (see :func:`_path_constants`).

    The joint and torque limits of the moving dofs, the force scale, the friction
    coefficients, the cone kind, the soft contacts: built once per model.
    """

    limits: tuple[Array, Array, NDArray[np.intp], Array]  # lo, hi, limited dofs, neutral q
    limited: tuple[Array, Array, Array]  # lo, hi and neutral q of the limited dofs
    force_scale: float
    mu: Array
    exact_cone: bool
    soft: NDArray[np.bool_] | None  # soft-finger contacts (None: the model has no moments)
    torque: tuple[Array, NDArray[np.intp], Array]  # limits (nv,), limited dofs, their limits


def _path_constants(model: EquilibriumModel) -> _PathConstants:
    """The :class:`_PathConstants` of ``model`` (cached on the model and its geometry).

    No gain enters them: the models of grasps that differ only in their gains (a kp sweep,
    :meth:`Grasp.geometry_memo`) share them (issue 12, session 5).
    """
    cached = model.solver_cache.get("path")
    if isinstance(cached, _PathConstants):
        return cached
    kind = type(model)
    key = f"equilibrium_path_constants:{kind.__module__}.{kind.__qualname__}"
    out: _PathConstants = model.grasp.geometry_memo(key, lambda: _new_path_constants(model))
    model.solver_cache["path"] = out
    return out


def _frozen(*arrays: Any) -> tuple[Any, ...]:
    """Read-only copies of arrays (shared by models), other values as they are."""
    out = []
    for a in arrays:
        if isinstance(a, np.ndarray):
            a = a.copy()
            a.setflags(write=False)
        out.append(a)
    return tuple(out)


def _new_path_constants(model: EquilibriumModel) -> _PathConstants:
    """The :class:`_PathConstants` of ``model``, built (see :func:`_path_constants`)."""
    grasp = model.grasp
    lo, hi, limited, neutral = model.joint_limit_data()
    force_scale = max(
        float(np.max(np.abs(model.phi0))) if model.phi0.size else 0.0,
        float(np.linalg.norm(grasp.base_load)),
        1.0,
    )
    moving = np.array(sorted({i for f in model.fingers for i in f.v_indices}), dtype=int)
    limits = torque_limits(grasp)
    torque_idx = limited_joints(limits, moving)
    # the model computes moments (soft fingers) when it overrides contact_moments
    has_moments = type(model).contact_moments is not EquilibriumModel.contact_moments
    soft = is_soft(grasp.contacts) if has_moments else None
    return _PathConstants(
        limits=_frozen(lo, hi, limited, neutral),
        limited=_frozen(lo[limited], hi[limited], neutral[limited]),
        force_scale=force_scale,
        mu=_frozen(np.array([c.mu for c in grasp.contacts]))[0],
        exact_cone=grasp.cone == "exact" or model.m == 2,
        soft=None if soft is None else _frozen(soft)[0],
        torque=_frozen(limits, torque_idx, limits[torque_idx]),
    )


@dataclass
class _Point:
    state: State
    alpha: float
    ev: Evaluation
    events: Array
    newton: int
    y: Array | None = None  # increments from the anchor it was corrected from
    negatives: int = 0  # negative eigenvalues of the reduced Hessian (Morse index)
    exact: bool = True  # False: ev (and the stability event) are from the last iterate
    slopes: Array | None = None  # event slopes along the path (see _Path.slopes)
    stab_slope: float = np.nan  # secant slope of the stability margin from the last point


class _Path:
    """Continuation machinery for one model and one load direction."""

    def __init__(
        self,
        model: EquilibriumModel,
        w_base: Array,
        d6: Array,
        opts: EquilibriumOptions,
        collision: CollisionChecker | None = None,
    ) -> None:
        self.model = model
        self.collision = collision  # issue 15: collision events after the torque limits
        self.w_base = w_base
        self.d6 = d6
        self.opts = opts
        self.r_alpha = model.load_derivative(d6)
        self.newton_total = 0
        self.evaluations = 0
        fixed = _path_constants(model)  # (the same for every path of this model)
        self.lo, self.hi, self.limited, self._neutral = fixed.limits
        self._lo_lim, self._hi_lim, self._neutral_lim = fixed.limited
        self.force_scale = fixed.force_scale
        self.sigma = np.ones(model.size + 1)
        self._sigma_n = self.sigma[: model.size]
        self.mu = fixed.mu
        self.exact_cone = fixed.exact_cone
        self._soft = fixed.soft
        self._negatives = 0
        self.limit_info: dict[str, Any] = {}
        self.rescue = False  # the last-resort retry of _follow (4x Newton budget) is on
        self.locate_failure = ""  # why the last event location failed
        self.last_failure = ""  # what the last failed corrector did not achieve
        self.direct_point: _Point | None = None  # the last point of _direct_root
        # issue 15: torque limits of the moving dofs (events after the joint limits)
        self.torque_limits, self.torque_idx, self._torque_lim = fixed.torque

    # ------------------------------------------------------------ pieces
    def set_scales(self, point: _Point) -> None:
        """Scale the unknowns by their response to a unit-force change of α.

        The contact forces are scaled by at least ``_FORCE_FLOOR`` of the force scale: a
        grasp whose forces barely respond at the start of a path (and much more later,
        e.g. the paper hand at kp = 4 under its weight) would otherwise have its arclength
        dominated by them and its first steps rejected for turning (issue 12, session 4).
        """
        v = self._solve(point.ev.T, -self.r_alpha)
        f = self.force_scale
        sig = np.ones(self.model.size + 1)
        floors = (1e-9, 1e-9, _FORCE_FLOOR * f)
        for sl, floor in zip(self.model.slices, floors, strict=True):
            block = np.abs(v[sl]) * f
            sig[sl] = max(float(np.max(block)) if block.size else 0.0, floor)
        sig[-1] = f
        self.sigma = sig
        self._sigma_n = sig[: self.model.size]

    @staticmethod
    def _solve(a: Array, b: Array) -> Array:
        """``a⁻¹ b`` by LAPACK's LU directly, least squares when ``a`` is singular.

        (Small systems: NumPy's wrapper costs more than the factorisation.)
        """
        _, _, x, info = lapack.dgesv(a, b)
        if info == 0 and math.isfinite(x.sum()):
            return np.asarray(x)
        return np.asarray(np.linalg.lstsq(a, b, rcond=None)[0])

    def wrench(self, alpha: float) -> Array:
        return np.asarray(self.w_base + alpha * self.d6)

    def state_events(self, state: State) -> Array:
        """:meth:`events` without the stability margin (set to +inf): the state alone."""
        out = self.events(state, None)
        return out

    def events(self, state: State, ev: Evaluation | None) -> Array:
        """Event functions (>= 0 while the grasp holds): cones, stability, joint limits.

        ``ev`` None: the stability margin is not computed (+inf).
        """
        model = self.model
        phi = model.contact_forces(state)  # in the current contact frames (rolling tips)
        if self.exact_cone:
            tang = np.sqrt((phi[:, :-1] ** 2).sum(axis=1))
            cones = (self.mu * phi[:, -1] - tang) / self.force_scale
        else:
            cones = model.grasp.cone_margins(phi.ravel()) / self.force_scale
        if self._soft is not None:
            moments = model.contact_moments(state)
            if moments is not None:  # soft fingers: the elliptic coupled cone (docs/model.md)
                stacked = join_components(phi, moments, self._soft)
                cones = model.grasp.cone_margins(stacked) / self.force_scale
        if ev is None:
            stab: tuple[float] = (np.inf,)
        else:
            margin, self._negatives = model.stability_spectrum(ev.T)
            stab = (margin,)
        if self.limited.size:
            if model._vector_q:  # tangent coordinates are the joint values themselves
                v = state.q[self.limited] - self._neutral_lim
            else:
                v = model.hand.to_tangent(state.q)[self.limited]
            dist = np.minimum(v - self._lo_lim, self._hi_lim - v)
        else:
            dist = _EMPTY
        if self.torque_idx.size or self.collision is not None:  # issue 15
            # servo torques τ = Kq (q_ref ⊖ q) within their limits; signed distances
            tau = -self.model.kq * model.joint_deflection(state)
            torque = torque_margins(tau, self.torque_limits, self.torque_idx)
            if self.collision is None:
                return np.concatenate([cones, stab, dist, torque])
            gap = self.collision.margins(state.q, state.position, state.rotation)
            return np.concatenate([cones, stab, dist, torque, gap])
        return np.concatenate([cones, stab, dist])

    def event_gradient(self, idx: int, state: State) -> Array | None:
        """Gradient of state-only event ``idx`` in the increments of :meth:`retract`, (N,).

        Exact where the event is a simple function of the unknowns: the exact friction
        cone of a contact whose forces are the multipliers themselves
        (``μ φ_n − |φ_t|``, scaled), and on vector joints the distance of a joint to its
        limit and a servo's torque margin. None otherwise (e.g. rolling tips, pyramid
        cones, collisions; a cone at zero tangential force or a servo at zero torque,
        where the event is not differentiable).
        """
        model = self.model
        n_c = model.n
        out = np.zeros(model.size)
        if idx < n_c:
            if (
                not self.exact_cone
                or self._soft is not None
                or type(model).contact_forces is not EquilibriumModel.contact_forces
            ):
                return None
            phi = state.phi[idx]
            tang = float(np.sqrt((phi[:-1] ** 2).sum()))
            if tang <= 0.0:
                return None
            m = model.m
            start = model.slices[2].start + idx * m
            out[start : start + m - 1] = -phi[:-1] / (tang * self.force_scale)
            out[start + m - 1] = self.mu[idx] / self.force_scale
            return out
        k = idx - n_c - 1
        if not model._vector_q or k < 0:
            return None
        if k < self.limited.size:
            dof = int(self.limited[k])
            v = float(state.q[dof] - self._neutral[dof])
            below = v - float(self._lo_lim[k]) <= float(self._hi_lim[k]) - v
            out[model.slices[1].start + dof] = 1.0 if below else -1.0
            return out
        k -= self.limited.size
        if k < self.torque_idx.size:  # 1 − |τ|/τ̄ with τ = −Kq (q − q_ref)
            dof = int(self.torque_idx[k])
            tau = float(-model.kq[dof] * (state.q[dof] - model.q_ref[dof]))
            if tau == 0.0:
                return None
            out[model.slices[1].start + dof] = np.sign(tau) * model.kq[dof] / self._torque_lim[k]
            return out
        return None  # collisions

    def slopes(self, pt: _Point, tan: Array) -> Array:
        """Derivatives of the events per unit scaled arclength along ``tan`` at ``pt``.

        The state-only events (cones, joint limits, ...) by a forward difference along the
        unit tangent (no model evaluation); the stability entry is NaN (it needs a tangent
        matrix: its secant between path points is used instead).
        """
        n = self.model.size
        dz = (_SLOPE_STEP * tan * self.sigma)[:n]
        moved = self.state_events(self.model.retract(pt.state, dz))
        with np.errstate(invalid="ignore"):
            out = (moved - pt.events) / _SLOPE_STEP
        out[self.model.n] = np.nan
        return np.asarray(out)

    def margin_slope(self, pt: _Point, tan: Array) -> float:
        """Derivative of the stability margin per unit scaled arclength along ``tan`` at ``pt``.

        A forward difference (one model evaluation at the state moved along the unit
        tangent; the state is off the curve only to second order). Used at the start of a
        settling path, where no secant exists yet (see :func:`_follow`).
        """
        n = self.model.size
        dz = _SLOPE_STEP * tan * self.sigma
        moved_state = self.model.retract(pt.state, dz[:n])
        ev = self.model.evaluate(moved_state, self.wrench(pt.alpha + dz[n]))
        self.evaluations += 1
        moved = self.model.stability_spectrum(ev.T)[0]
        return (moved - float(pt.events[self.model.n])) / _SLOPE_STEP

    def point(
        self, state: State, alpha: float, newton: int = 0, ev: Evaluation | None = None
    ) -> _Point:
        """The path point at ``state`` and ``alpha`` (``ev``: its evaluation, if known)."""
        if ev is None:
            ev = self.model.evaluate(state, self.wrench(alpha))
            self.evaluations += 1
        events = self.events(state, ev)
        return _Point(state, alpha, ev, events, newton, negatives=self._negatives)

    def exact(self, pt: _Point) -> _Point:
        """``pt`` itself, or (lazy) the same state evaluated: exact tangent and events."""
        if pt.exact:
            return pt
        out = self.point(pt.state, pt.alpha, pt.newton)
        out.y, out.slopes, out.stab_slope = pt.y, pt.slopes, pt.stab_slope
        return out

    def tangent(self, pt: _Point, prev: Array) -> Array:
        """Unit tangent (scaled coordinates) at a point, oriented like ``prev``."""
        n = self.model.size
        a = np.empty((n + 1, n + 1))
        a[:n, :n] = pt.ev.T
        a[:n, n] = self.r_alpha
        a[:n] *= self.sigma
        a[n] = prev
        b = np.zeros(n + 1)
        b[-1] = 1.0
        t = self._solve(a, b)
        return np.asarray(t / math.sqrt(t.dot(t)))  # (np.linalg.norm's own formula)

    def correct(
        self,
        anchor: _Point,
        tau: Array,
        ds: float,
        alpha_fixed: float | None = None,
        guess: Array | None = None,
        newton_tol: float | None = None,
        lazy: bool = False,
        max_newton: int | None = None,
        give_up: bool = False,
        estimate: bool = False,
    ) -> _Point | None:
        """Newton corrector from ``anchor`` along ``tau`` by ``ds`` (or at fixed α).

        ``guess`` replaces the predictor ``ds τ`` (increments from the anchor, unscaled).
        ``lazy``: the converged state is not evaluated again; its tangent matrix (and so its
        stability event) is the last iterate's, off by about the last Newton step, while
        the cone and joint events, which depend on the state alone, are exact (used by the
        event location for the cone events; see :meth:`exact`). ``max_newton`` replaces
        the option's iteration budget (a tentative long step gives up early).
        ``give_up``: a diverging Newton iteration (see ``_DIVERGING``) returns None at once
        (a continuation step, which the caller shortens). ``estimate`` (a lazy path point):
        Newton also stops when the error its quadratic convergence predicts after this
        step (``|Δ_k|³ / |Δ_{k−1}|²``) is below the tolerance, one evaluation earlier.
        """
        model = self.model
        n = model.size
        sig = self.sigma
        y = ds * tau * sig if guess is None else guess.copy()  # unscaled (δ, Δα)
        if alpha_fixed is not None:
            y[-1] = alpha_fixed - anchor.alpha
        budget = (max_newton or self.opts.max_newton) * (4 if self.rescue else 1)
        last = np.inf  # the previous Newton step (scaled), to detect divergence
        if self.rescue and newton_tol is not None:
            newton_tol = 10.0 * newton_tol
        for it in range(1, budget + 1):
            state = model.retract(anchor.state, y[:n])
            alpha = anchor.alpha + y[-1]
            ev = model.evaluate(state, self.wrench(alpha))
            self.evaluations += 1
            self.newton_total += 1
            if not math.isfinite(ev.r.sum()):
                self.last_failure = "the residual became NaN/inf"
                return None
            if it > 2 and self._residual_converged(ev):
                # at (or very near) a singular point, e.g. a bifurcation, Newton's step is
                # dominated by round-off amplified along the critical mode while the point
                # already is an equilibrium: accept it by its residual before stepping away
                events = self.events(state, ev)
                return _Point(state, alpha, ev, events, it, y, negatives=self._negatives)
            a = np.zeros((n + 1, n + 1))
            a[:n, :n] = ev.T
            a[:n, n] = self.r_alpha
            rhs = np.zeros(n + 1)
            rhs[:n] = -ev.r
            if alpha_fixed is None:
                a[n] = tau / sig
                rhs[n] = -(float(tau @ (y / sig)) - ds)
            else:
                a[n, n] = 1.0
                rhs[n] = -(alpha - alpha_fixed)
            step = self._solve(a, rhs)
            y = y + step
            size = float(np.abs(step / sig).max())
            tol = newton_tol or self.opts.newton_tol
            quadratic = (
                estimate
                and lazy
                and it >= 2
                and size < 0.1 * last
                and size**3 < 0.1 * tol * last**2
            )
            if size < tol or quadratic:
                state = model.retract(anchor.state, y[:n])
                if lazy:
                    events = self.events(state, ev)
                    return _Point(
                        state, anchor.alpha + y[-1], ev, events, it, y, self._negatives, False
                    )
                pt = self.point(state, anchor.alpha + y[-1], it)
                pt.y = y
                return pt
            if give_up and it >= 2 and size > _DIVERGING * max(last, ds) and not self.rescue:
                # Newton diverges (its step grows past the step before and the arclength
                # step): give up now rather than after max_newton evaluations; the caller
                # shortens the step (the last-resort retry of _follow lets it run)
                self.last_failure = (
                    f"Newton diverged (scaled steps {last:.3g} then {size:.3g} at iteration {it})"
                )
                return None
            if give_up and it >= _STAGNANT_AFTER and size > _STAGNANT * last and not self.rescue:
                # Newton stagnates (its step no longer shrinks: it wanders, typically past a
                # fold); a shorter step is cheaper than the rest of the budget
                self.last_failure = (
                    f"Newton stagnated (scaled steps {last:.3g} then {size:.3g} at iteration {it})"
                )
                return None
            last = size
        self.last_failure = (
            f"Newton did not converge within max_newton = {self.opts.max_newton} iterations "
            f"{'(x4 on the retry) ' if self.rescue else ''}"
            f"(last scaled step {float(np.max(np.abs(step / sig))):.3g})"
        )
        return None

    def _residual_converged(self, ev: Evaluation) -> bool:
        """The residual is at round-off level, each equation scaled by its tangent row.

        Row i of ``T diag(σ)`` is the change of equation i for one scaled unit of each
        unknown; a residual below ``_RESIDUAL_TOL`` of it is an equilibrium to that
        relative accuracy.
        """
        rows = np.abs(ev.T * self._sigma_n).max(axis=1)
        return bool((np.abs(ev.r) <= _RESIDUAL_TOL * np.maximum(rows, 1e-300)).all())


def _event_info(path: _Path, index: int, pt: _Point) -> tuple[str, str | None, str | None]:
    """(mode, limiting contact, limiting joint) for event ``index``."""
    model = path.model
    n = model.n
    if index < n:
        finger = model.grasp.contacts[index].finger
        fn = float(model.contact_forces(pt.state)[index, -1])
        mode = "separation" if fn <= 1e-6 * path.force_scale else "slip"
        return mode, finger, None
    if index == n:
        return "instability", None, None
    k = index - n - 1
    if k < path.limited.size:
        dof = int(path.limited[k])
        return "joint_limit", None, model.hand.joint_names[dof]
    k -= path.limited.size
    if k < path.torque_idx.size:  # issue 15: after the joint limits
        dof = int(path.torque_idx[k])
        return "torque_limit", None, model.hand.joint_names[dof]
    return "collision", None, None


def _collision_info(path: _Path, pt: _Point, index: int) -> dict[str, Any]:
    """Diagnostics of a collision: the two bodies, their distance [m] and nearest points."""
    checker = path.collision
    if checker is None:  # pragma: no cover - only called for collision events
        return {}
    k = index - path.model.n - 1 - path.limited.size - path.torque_idx.size
    pair = checker.pairs[k]
    dist = checker.distances(pt.state.q, pt.state.position, pt.state.rotation)[k]
    p1, p2 = checker.nearest_points(k)
    return {
        "collision": {
            "bodies": [pair.first, pair.second],
            "geometries": list(pair.geometries),
            "distance": float(dist),
            "points": [p1.tolist(), p2.tolist()],
        }
    }


def _torque_info(path: _Path, pt: _Point, joint: str) -> dict[str, Any]:
    """Diagnostics of a torque limit: the joint, its servo torque and its limit [N·m]."""
    model = path.model
    dof = model.hand.joint_names.index(joint)
    tau = float(-model.kq[dof] * model.joint_deflection(pt.state)[dof])
    return {
        "torque_limit": {
            "joint": joint,
            "torque": tau,
            "limit": float(path.torque_limits[dof]),
            "deflection": float(tau / model.kq[dof]),
        }
    }


def _follow(
    path: _Path, start: _Point, alpha_end: float | None
) -> tuple[list[_Point], _Point, int | None, int]:
    """Follow the path from ``start``; stop at the first event or at ``alpha_end``.

    Every step is accepted only if it is continuous (see :func:`_step_check`); a step in
    which an event changes sign is shortened until the sign change is bracketed tightly
    on one branch, and only then located (:func:`_locate`), and the located root is
    verified (a jump of the event function inside the bracket shortens the step again).

    Returns:
        (accepted points, final point, event index or None, steps). Details of the limit
        (the kind of instability) are left in ``path.limit_info``.
    """
    opts = path.opts
    points = [start]
    anchor = start
    tau = np.zeros(path.model.size + 1)
    tau[-1] = 1.0
    tau = path.tangent(anchor, tau)
    start.slopes = path.slopes(start, tau)
    # a long first step (not for a path-dependent model: see the aimed steps below)
    bold = not getattr(path.model, "path_dependent", False)
    settling = alpha_end is not None and bold  # (a settling path that is not path-dependent)
    if settling and not math.isfinite(start.stab_slope):
        # settling: the first step is aimed at the fold the stability margin's slope
        # predicts (issue 12, session 6: the Fig. 4 settling paths fold early)
        start.stab_slope = path.margin_slope(start, tau)
    ds = min(opts.step, opts.max_step)
    # per accepted point: its tangent and the step taken from it (to back up one point)
    history: list[tuple[Array, float]] = [(tau, ds)]
    steps = 0
    kappa = np.zeros_like(tau)  # curvature estimate (scaled): quadratic predictor
    # how much a margin may fall in one step beyond half its value: the cone margins are
    # scaled by the force scale; the stability margin (an eigenvalue) by its start value
    n_cones = path.model.n
    floors = np.full(n_cones + 1, _CONE_DROP_FLOOR)
    floors[n_cones] = _CONE_DROP_FLOOR * max(abs(float(start.events[n_cones])), 1e-300)
    watched = slice(0, n_cones + 1)  # the cone margins and the stability margin
    # a lazy stability margin above this is positive exactly too (its error is about the
    # last Newton step, path_tol, times the change of the reduced Hessian)
    lazy_margin = _LAZY_SAFE * abs(float(start.events[n_cones]))
    # the last bracket of a bifurcation being approached: located if the approach stalls
    # (the tangent is ill-defined at a branch point, so anchors very near it can fail)
    pending: tuple[_Point, Array, float, _Point, NDArray[np.intp], Array] | None = None
    resume: float | None = None  # after an approach step: the rest of the crossing step
    onward: float | None = None  # after a step halved for smoothness: the rest of it
    far: Array | None = None  # the cut step's far end (increments from its anchor)
    far_guess: Array | None = None  # the onward step's predictor: that far end
    aim = True  # the next step may be aimed at the first predicted event (see _aim)
    backed_up: tuple[_Point, float] | None = None  # the anchor and step of the last back-up
    while steps < opts.max_steps:
        steps += 1
        if tau[-1] <= 0 and alpha_end is not None:
            # past a fold in the settling phase: the load cannot be held
            path.limit_info = {"instability_kind": "fold"}
            return points, anchor, path.model.n, steps
        # the end of this phase: the base load (settling) or the search limit
        target = alpha_end if alpha_end is not None else opts.alpha_limit
        # the step bound grows with α (relative steps), so that alpha_limit is reachable
        ds_cap = opts.max_step * max(1.0, _STEP_GROWTH * abs(anchor.alpha) / path.force_scale)
        ds = min(ds, ds_cap)
        budget: int | None = None
        if aim and resume is None and pending is None:
            # (only the first try from an anchor: a rejected step is shortened as it says)
            if steps == 1 and bold:
                # the first step as long as allowed (unless an event is predicted before),
                # with a short Newton budget: if it fails, the usual short steps follow
                ds, budget = ds_cap, _BOLD_NEWTON
            aimed = _aim(ds, ds_cap, anchor, n_cones)
            # a path-dependent model (3D rolling tips) integrates its slip along the path:
            # longer steps there would change α_max by the path discretisation
            ds = min(aimed, ds) if getattr(path.model, "path_dependent", False) else aimed
        aim = False
        if far_guess is not None:
            # the onward step (see _onward) is predicted at the cut step's far end, an
            # equilibrium already: its arclength along the new tangent
            guess, far_guess = far_guess, None
            ds = max(float(tau @ (guess / path.sigma)), 1e-3 * ds)
        else:
            guess = (ds * tau + 0.5 * ds * ds * kappa) * path.sigma
        predicted = anchor.alpha + ds * tau[-1] * path.sigma[-1]
        ds_used = ds
        if tau[-1] > 0 and predicted >= target:
            # stop exactly at the target α; the predictor is shortened to reach it there
            # (a guess ds long in the state but shorter in α starts Newton far away)
            ds_used = min(ds, (target - anchor.alpha) / (tau[-1] * path.sigma[-1]))
            new = path.correct(anchor, tau, ds_used, alpha_fixed=target, max_newton=budget)
        else:
            # a path-dependent model (3D rolling tips) keeps every point as history: those
            # are corrected as tightly as the limit
            tol = opts.newton_tol if getattr(path.model, "path_dependent", False) else opts.path_tol
            new = path.correct(
                anchor,
                tau,
                ds,
                guess=guess,
                newton_tol=tol,
                lazy=True,
                max_newton=budget,
                give_up=True,
                estimate=not getattr(path.model, "path_dependent", False),
            )
            if new is not None and new.y is not None:
                # a corrector that lands far from its predictor may be on another branch
                # of solutions (or past an event and back): take a shorter step instead
                jump = float(np.max(np.abs((new.y - guess) / path.sigma)))
                if jump > _MAX_JUMP * ds:
                    path.last_failure = f"the corrector jumped {jump:.3g} from its predictor"
                    new = None
            if new is not None and new.alpha > target and tau[-1] > 0:
                # the corrector went past the end of the phase (it used to be accepted:
                # the settled reference was then at more than the base load): stop there
                ds_used = min(ds, (target - anchor.alpha) / (tau[-1] * path.sigma[-1]))
                new = path.correct(anchor, tau, ds_used, alpha_fixed=target)
        if new is None:
            kappa[:] = 0.0
            ds = 0.3 * ds_used
            onward = None
            if pending is not None and ds < _DS_REFINE_MIN:
                anchor, tau, ds_used, new, crossed, tau_new = pending
                located = _locate(path, anchor, tau, ds_used, new, crossed, alpha_end)
                if located is not None:
                    final, best = located
                    path.limit_info = _limit_info(path, tau, tau_new, final, best)
                    return points, final, best, steps
                pending = None
            if ds < 1e-10:
                if not path.rescue:
                    # last resort before failing: 4x the Newton budget and 10x looser path
                    # points (the located limit is still corrected to newton_tol)
                    path.rescue = True
                    ds = min(opts.step, opts.max_step) * 1e-3
                    continue
                raise SolverError(
                    f"equilibrium: continuation failed at alpha = {anchor.alpha:.6g} N "
                    f"(step {steps}, arclength step {ds_used:.3g}): {path.last_failure}, "
                    "even for tiny steps and after a retry with 4x max_newton (a singular "
                    "tangent, or max_newton too small)"
                )
            continue
        tau_new = path.tangent(new, tau)
        crossed = np.flatnonzero((anchor.events >= 0) & (new.events < 0))
        stab = n_cones
        lazy_safe = (
            stab not in crossed
            and min(float(anchor.events[stab]), float(new.events[stab])) > lazy_margin
        )
        if crossed.size and not lazy_safe:
            # path points are lazy (their stability event is the last Newton iterate's):
            # a crossing is judged on exact values at both ends (unless only state-only
            # events crossed, which are exact, with both stability margins far above 0)
            # A step whose tangent turned too far while α falls at its far end (past a
            # fold) is shortened by half whatever its far end's exact events (_step_check;
            # no bracket is kept: see below): that end is not evaluated again.
            turned = (
                float(tau_new @ tau) < _MIN_COS and ds_used > _DS_REFINE_MIN and tau_new[-1] <= 0
            )
            if not turned:
                new = path.exact(new)
            if not anchor.exact:
                exact = path.exact(anchor)
                if np.any((exact.events < 0) & (anchor.events >= 0)) and len(points) > 1:
                    # the anchor itself was past an event: back up one point and take the
                    # step that reached it again (it now crosses the event)
                    points.pop()
                    history.pop()
                    anchor = points[-1]
                    tau, ds = history[-1]
                    kappa[:] = 0.0
                    resume = onward = None
                    if backed_up is not None and backed_up[0] is anchor and backed_up[1] == ds:
                        # the same step from the same anchor again: it would reach the same
                        # lazy point, accepted as before (a loop until max_steps). Its
                        # events are not resolved at path_tol (near a fold the margin of a
                        # point off the path by path_tol is not the path's): fail now, so
                        # that the solver retries with tight path points (_follow_retrying)
                        raise SolverError(
                            f"equilibrium: the path point after alpha = {anchor.alpha:.6g} N "
                            f"(step {steps}) is past an event when evaluated exactly but "
                            f"not at path_tol = {opts.path_tol:.3g}, again after backing up"
                        )
                    backed_up = (anchor, ds)
                    continue
                anchor = exact
                points[-1] = exact
            if turned:  # (as _step_check and the shortening below would do)
                kappa[:] = 0.0
                ds = 0.5 * ds_used
                resume = onward = None
                continue
            crossed = np.flatnonzero((anchor.events >= 0) & (new.events < 0))
        shorter = _step_check(path, anchor, new, tau, tau_new, crossed, floors, ds_used)
        if shorter is not None and ds_used > _DS_REFINE_MIN:
            kappa[:] = 0.0
            ds = shorter
            resume = onward = None
            if not crossed.size and tau_new @ tau < _MIN_COS:  # (turned too far)
                onward, far = _onward(settling, ds_used, ds), new.y
            if crossed.size and tau_new[-1] > 0 and path.model.n in crossed:
                pending = (anchor, tau, ds_used, new, crossed, tau_new)
                resume = ds_used - shorter  # the next step goes back to the far end
            continue
        if crossed.size:
            if new.slopes is None:  # (a cubic start for the event location)
                new.slopes = path.slopes(new, tau_new)
            located = _locate(path, anchor, tau, ds_used, new, crossed, alpha_end)
            if located is None:
                # the event function jumped inside the bracket: two branches in one step
                if ds_used > _DS_REFINE_MIN:
                    kappa[:] = 0.0
                    ds = 0.25 * ds_used
                    onward = None
                    continue
                raise SolverError(
                    f"equilibrium: the limit near alpha = {anchor.alpha:.6g} N (step {steps}, "
                    f"arclength step {ds_used:.3g}) could not be located: "
                    f"{path.locate_failure}"
                )
            final, best = located
            path.limit_info = _limit_info(path, tau, tau_new, final, best)
            return points, final, best, steps
        new.slopes = path.slopes(new, tau_new)
        new.stab_slope = (new.events[n_cones] - anchor.events[n_cones]) / ds_used
        drop = anchor.events[watched] - new.events[watched]
        big = np.flatnonzero(drop > 0.5 * anchor.events[watched] + floors)
        if big.size and not _smooth_drop(anchor, new, big, ds_used, n_cones):
            # a margin more than halved in one step, not as its slopes predict: it may
            # have dipped below zero and come back inside the step (a skipped slip), or
            # the step may have jumped over a fold onto another branch; a shorter step
            kappa[:] = 0.0
            ds = 0.5 * ds_used
            onward, far = _onward(settling, ds_used, ds), new.y
            continue
        if alpha_end is None and new.alpha < anchor.alpha:
            # α fell: the path went over a fold that the stability test did not flag
            # (it always should: a fold makes the reduced Hessian singular); stop at the
            # top of the fold, found where the tangent's α component vanishes
            path.limit_info = {"instability_kind": "fold"}
            return points, _fold_top(path, anchor, tau, ds), path.model.n, steps
        points.append(new)
        history[-1] = (tau, ds_used)
        history.append((tau_new, ds_used))
        if new.alpha >= target - 1e-15 * max(1.0, target):
            return points, new, (None if alpha_end is not None else -1), steps
        kappa = (tau_new - tau) / ds_used
        tau = tau_new
        anchor = new
        aim = True
        if resume is not None:
            ds, resume = resume, None
        elif onward is not None:
            ds, onward, aim = onward, None, False
            if far is not None and new.y is not None:
                far_guess = far - new.y  # (both from the anchor of the cut step)
        elif new.newton <= 3:
            ds = min(ds * 1.6, ds_cap)
        elif new.newton >= 7:
            ds *= 0.6
    if alpha_end is not None:
        raise SolverError(
            f"equilibrium: the base load ({alpha_end:.6g} N) was not settled within "
            f"{opts.max_steps} continuation steps (reached {anchor.alpha:.6g} N); raise "
            "max_steps or max_step"
        )
    raise SolverError(
        f"equilibrium: no limit found within {opts.max_steps} continuation steps "
        f"(alpha = {anchor.alpha:.6g} N); raise max_steps or alpha_limit"
    )


def _follow_retrying(
    make_path: Callable[[EquilibriumOptions], _Path],
    path: _Path,
    start: _Point,
    alpha_end: float | None,
) -> tuple[_Path, list[_Point], _Point, int | None, int, str | None]:
    """:func:`_follow` on ``make_path(opts)``, retried once with tight path points.

    Near a fold whose reduced Hessian is nearly singular all along (e.g. the paper hand at
    kp ≈ 1.3-1.5 N·m/rad without its weight, issue 12), lazy path points corrected only to
    ``path_tol`` lie off the path by enough that their stability margin (evaluated exactly
    or not) is not the path's: the continuation backs up forever, or its corrector cannot
    return to the curve from such an anchor. A failure is retried with the path points
    corrected to ``_RETRY_PATH_TOL`` times ``newton_tol`` (unless ``path_tol`` already is
    that tight); a path that succeeds the first time is unchanged (bit for bit).

    ``path``: the first try's path, its scales set on ``start``; ``make_path(options)``
    builds the retry's path with other options.

    Returns:
        (the path used, then :func:`_follow`'s four values, the first failure's message or
        None when the first try succeeded).

    Raises:
        SolverError: the retry failed too (its message names both failures).
    """
    pristine = dataclasses.replace(start)  # (_follow sets the start's slopes)
    try:
        return (path, *_follow(path, start, alpha_end), None)
    except SolverError as exc:
        tight = path.opts.newton_tol * _RETRY_PATH_TOL
        if path.opts.path_tol <= tight:
            raise  # (the retry would repeat the first try)
        first = str(exc)
    retry = make_path(dataclasses.replace(path.opts, path_tol=tight))
    retry.set_scales(pristine)
    try:
        out = _follow(retry, pristine, alpha_end)
    except SolverError as exc:
        raise SolverError(
            f"{exc}; after a retry with path_tol = {retry.opts.path_tol:.3g} (first try: {first})"
        ) from exc
    retry.newton_total += path.newton_total  # (the work of both tries)
    retry.evaluations += path.evaluations
    return (retry, *out, first)


def _onward(settling: bool, rejected: float, shorter: float) -> float | None:
    """The step after ``shorter`` holds, when a step was cut to it for its smoothness.

    A step cut for a margin's fall or the tangent's turn (not for a crossing) is retried
    at half its length. On a settling path (not path-dependent) the step after that half
    goes on to the rejected step's far end, ``rejected − shorter``, checked again from
    there, instead of being aimed afresh: near a fold an aimed step is cut the same way
    each time (issue 12, session 7). Its predictor is that far end (an equilibrium
    already, so the corrector needs about one evaluation). None: no such step (the usual
    step control).
    """
    return rejected - shorter if settling else None


def _aim(ds: float, ds_cap: float, anchor: _Point, n_cones: int) -> float:
    """The next step, ending just past the first predicted event root if it would get near.

    Near: half-way to the root or farther. Each event's root is predicted linearly from
    its value and slope at ``anchor`` (the stability margin: its secant from the previous
    point); the step then ends at
    ``_AIM_PAST`` times the first root (at most ``ds_cap``), so that the crossing is
    bracketed in one step instead of being approached by halving margins.
    """
    if anchor.slopes is None:
        return ds
    slopes = anchor.slopes.copy()
    slopes[n_cones] = anchor.stab_slope
    f = anchor.events
    falling = (slopes < 0) & (f > 0) & np.isfinite(f)
    s_min = float(np.min(f[falling] / -slopes[falling])) if falling.any() else np.inf
    if np.isfinite(s_min) and ds >= 0.5 * s_min:
        return min(_AIM_PAST * s_min, ds_cap)
    return ds


#: Points of the Hermite interpolant checked for a dip below zero (fractions of the step).
_HERMITE_T = np.linspace(0.0, 1.0, 17)


def _hermite_basis(t: Any) -> tuple[Any, Any, Any, Any]:
    """The cubic Hermite basis ``h00, h10, h01, h11`` at the fractions ``t`` (array or float)."""
    return (
        2 * t**3 - 3 * t**2 + 1,
        t**3 - 2 * t**2 + t,
        -2 * t**3 + 3 * t**2,
        t**3 - t**2,
    )


#: The basis on ``_HERMITE_T`` (the same every step: computed once).
_HERMITE_BASIS = _hermite_basis(_HERMITE_T)


def _hermite(
    basis: tuple[Any, Any, Any, Any], f0: float, d0: float, f1: float, d1: float, ds: float
) -> Any:
    """The cubic with values ``f0, f1`` and slopes ``d0, d1`` over a step ``ds``, on ``basis``."""
    h00, h10, h01, h11 = basis
    return h00 * f0 + h10 * ds * d0 + h01 * f1 + h11 * ds * d1


def _smooth_drop(anchor: _Point, new: _Point, idx: NDArray[np.intp], ds: float, stab: int) -> bool:
    """Whether the large falls of margins ``idx`` over ``anchor → new`` are smooth.

    Smooth (see ``_SMOOTH_DROP``): as their slopes predict, and positive on the way.
    State-only events: the change agrees with the trapezoid rule of the end slopes and the
    cubic Hermite interpolant of values and slopes stays positive. The stability margin
    (no slope): the change agrees with the previous secant's prediction, end positive.
    """
    if anchor.slopes is None or new.slopes is None:
        return False
    for i in map(int, idx):
        f0, f1 = float(anchor.events[i]), float(new.events[i])
        change = f1 - f0
        if f1 <= 0:
            return False
        if i == stab:
            slope = anchor.stab_slope
            if not np.isfinite(slope) or abs(change - slope * ds) > _SMOOTH_DROP * abs(change):
                return False
            continue
        d0, d1 = float(anchor.slopes[i]), float(new.slopes[i])
        if not (np.isfinite(d0) and np.isfinite(d1)):
            return False
        if abs(change - 0.5 * ds * (d0 + d1)) > _SMOOTH_DROP * abs(change):
            return False
        if float(np.min(_hermite(_HERMITE_BASIS, f0, d0, f1, d1, ds))) <= 0:
            return False
    return True


def _step_check(
    path: _Path,
    anchor: _Point,
    new: _Point,
    tau: Array,
    tau_new: Array,
    crossed: NDArray[np.intp],
    floors: Array,
    ds: float,
) -> float | None:
    """Continuity of the step ``anchor → new``: None if it is accepted, else a shorter step.

    Checks: the tangent turns by less than ``acos(_MIN_COS)``; at most one eigenvalue of the
    reduced Hessian changes sign; and a crossed cone or stability margin does not overshoot
    (the root lies in the second half of the step, ``-f(new) <= f(anchor) + floor``), so
    the bracket handed to the root finder is tight and on one branch. An overshoot is
    shortened to just past the secant estimate of the root.
    """
    if float(tau_new @ tau) < _MIN_COS:
        return 0.5 * ds
    if abs(new.negatives - anchor.negatives) > 1:
        return 0.5 * ds
    n_watched = path.model.n + 1
    sharp = [int(i) for i in crossed if i < n_watched]
    if sharp:
        f0 = anchor.events[sharp]
        f1 = new.events[sharp]
        theta = float(np.min(f0 / (f0 - f1)))  # secant estimate of the first root
        over = -f1 > f0 + floors[sharp]
        if np.any(over):
            return ds * min(0.5, max(1.5 * theta, 0.02))
        stab = path.model.n
        gap = abs(new.alpha - anchor.alpha) / max(abs(new.alpha), path.force_scale)
        res = _BIFURCATION_RESOLUTION
        if stab in sharp and tau_new[-1] > 0 and gap > res and theta * gap > 2 * res:
            # the stability margin crossed zero while α still grows at the far end: a
            # bifurcation, or an imperfect one whose fold the step jumped over onto another
            # branch. Step to short of the root (leaving a tenth of the way, at least the
            # resolution) and approach it: an imperfect bifurcation then shows its fold on
            # the path's own branch, an exact one stays a bifurcation down to the
            # resolution. (Not closer: the tangent is ill-defined at a branch point.)
            dist = theta * gap  # relative α distance from the anchor to the root
            return ds * max((dist - max(0.1 * dist, res)) / gap, 0.02 * theta)
    return None


def _limit_info(
    path: _Path, tau: Array, tau_new: Array, final: _Point, best: int
) -> dict[str, Any]:
    """Diagnostics of a located limit; for an instability, fold or bifurcation.

    ``tau`` and ``tau_new`` are the unit tangents at the ends of the bracket (the far end
    is past the root). At a fold the load passes through a maximum along the path (the
    tangent's α component changes sign inside the bracket). At a bifurcation (a pitchfork:
    a symmetric grasp under a symmetric load) the reduced Hessian becomes singular while α
    still grows along the path: another branch of equilibria crosses the path there, and
    the grasp can leave the path sideways; the limit is reported at the bifurcation point.
    """
    model = path.model
    if best != model.n:
        return {}
    # the object motion of the critical mode: the null vector of the tangent matrix
    _, _, vt = np.linalg.svd(final.ev.T)
    mode = vt[-1, model.slices[0]] * path.sigma[model.slices[0]]
    norm = float(np.linalg.norm(mode))
    info: dict[str, Any] = {
        "critical_object_motion": (mode / norm if norm > 0 else mode).tolist(),
    }
    # (the tangent at the root itself is not unique at a bifurcation: use the far end)
    rising = float(tau_new[-1]) > 0.0 and float(tau[-1]) > 0
    if rising:
        info["instability_kind"] = "bifurcation"
        info["instability"] = (
            "bifurcation (pitchfork): the reduced Hessian is singular while the load still "
            "grows along the path; another branch of equilibria crosses here"
        )
    else:
        info["instability_kind"] = "fold"
        info["instability"] = "fold: the load passes through a maximum along the path"
    return info


class _Discontinuous(Exception):
    """A point inside a bracket of :func:`_locate` could not be corrected."""


def _locate(
    path: _Path,
    anchor: _Point,
    tau: Array,
    ds: float,
    new: _Point,
    crossed: NDArray[np.intp],
    alpha_end: float | None,
) -> tuple[_Point, int] | None:
    """Locate the first event between ``anchor`` (s = 0) and ``new`` (s = ds).

    Returns None when the bracket is not on one branch: the event function jumps inside it
    (the located value is not near zero) or a point inside it cannot be corrected.
    """
    cache: dict[float, _Point] = {0.0: anchor, ds: new}
    stab = path.model.n
    # the cone and joint-limit events depend on the state alone: their root search need not
    # evaluate the tangent matrix at each converged point (see _Path.correct, lazy)
    lazy = [True]

    def increments(c: float) -> Array | None:
        # increments from *this* anchor (the anchor's own y refers to its predecessor)
        return np.zeros(tau.size) if c == 0.0 else cache[c].y

    def guess_at(s: float) -> Array | None:
        below = [c for c in cache if c < s]
        above = [c for c in cache if c > s]
        y_lo = increments(max(below)) if below else None
        y_hi = increments(min(above)) if above else None
        if y_lo is not None and y_hi is not None:
            # interpolate between the bracketing solutions (exact on the arclength)
            w = (s - max(below)) / (min(above) - max(below))
            return np.asarray((1.0 - w) * y_lo + w * y_hi)
        near = min(cache, key=lambda c: abs(c - s))
        base = increments(near)
        return None if base is None else np.asarray(base + (s - near) * tau * path.sigma)

    def at(s: float) -> _Point:
        if s not in cache:
            guess = guess_at(s)
            pt = path.correct(anchor, tau, s, guess=guess, lazy=lazy[0])
            if pt is None and guess is not None:
                pt = path.correct(anchor, tau, s, lazy=lazy[0])
            if pt is None:
                path.locate_failure = (
                    f"the corrector failed inside the bracket ({path.last_failure})"
                )
                raise _Discontinuous
            cache[s] = pt
        return cache[s]

    dalpha = abs(new.alpha - anchor.alpha) / ds if ds > 0 else 1.0
    scale = max(abs(new.alpha), 1e-3 * path.force_scale)
    xtol = max(path.opts.tol * 0.1 * scale / max(dalpha, 1e-300), 1e-15 * ds)
    hi = ds
    best = -1
    candidates = list(crossed)
    done: set[int] = set()  # each event is located once (ties: two contacts slip at once)
    try:
        while candidates:
            idx = candidates.pop(0)
            f_hi = at(hi).events[idx]
            if f_hi >= 0:
                continue
            f0 = anchor.events[idx]
            lazy[0] = idx != stab
            if not lazy[0]:  # the stability event needs each point's own tangent matrix
                for c in list(cache):
                    cache[c] = path.exact(cache[c])
                f_hi = cache[hi].events[idx] if hi in cache else at(hi).events[idx]
            s_root: float | None = 0.0 if f0 == 0 else None
            if s_root is None and lazy[0]:
                s_start = None
                if hi == ds and anchor.slopes is not None and new.slopes is not None:
                    s_start = _hermite_root(
                        float(f0),
                        float(anchor.slopes[idx]),
                        float(f_hi),
                        float(new.slopes[idx]),
                        ds,
                    )
                s_first = hi * f0 / (f0 - f_hi) if s_start is None else s_start
                s_root = _direct_root(path, anchor, tau, idx, guess_at(s_first), hi)
                if s_root is not None and path.direct_point is not None:
                    cache[s_root] = path.direct_point
                else:
                    s_root = _newton_root(path, at, tau, idx, f0, hi, float(f_hi), xtol, s_start)
            if s_root is None:
                s_root = _brent_root(
                    lambda s, i=idx: float(at(s).events[i]), hi, float(f0), float(f_hi), xtol
                )
            # the root must be a zero of a continuous event function, not a jump
            if abs(float(at(s_root).events[idx])) > _ROOT_JUMP * (f0 - f_hi) + 1e-300:
                path.locate_failure = (
                    "the event function jumps inside the bracket (two branches of "
                    "equilibria) even for the shortest step"
                )
                return None
            hi, best = s_root, int(idx)
            done.add(best)
            others = np.flatnonzero((anchor.events >= 0) & (at(hi).events < -1e-14))
            candidates = [int(i) for i in others if i not in done]
    except _Discontinuous:
        return None
    final = path.exact(at(hi))
    final.events = np.maximum(
        final.events, np.where(np.arange(final.events.size) == best, 0, -np.inf)
    )
    return final, best


def _direct_root(
    path: _Path, anchor: _Point, tau: Array, idx: int, guess: Array | None, hi: float
) -> float | None:
    """Root of a state-only event on ``(0, hi)`` by Newton on the equilibrium and the event.

    The unknowns (state increments from ``anchor`` and α) solve ``r = 0`` and
    ``g_idx(state) = 0`` together, with the event's exact gradient
    (:meth:`_Path.event_gradient`) in the place of the arclength equation: one model
    evaluation per iteration, quadratic convergence from the cubic Hermite start, instead
    of a corrector on the arclength at each iterate of a root search along it (issue 12,
    session 4). The point is corrected to ``newton_tol`` like every located limit; its
    arclength ``s = τ · (y / σ)`` must lie inside the bracket, and the caller verifies it
    as any root. None (the caller then searches along the arclength) when the event has
    no exact gradient here, Newton does not converge within ``max_newton`` iterations or
    the root leaves the bracket. The point is left in ``path.direct_point``.
    """
    if guess is None:
        return None
    model = path.model
    n = model.size
    sig = path.sigma
    y = guess.copy()
    tol = path.opts.newton_tol
    last = np.inf
    for it in range(1, path.opts.max_newton + 1):
        state = model.retract(anchor.state, y[:n])
        alpha = anchor.alpha + y[-1]
        grad = path.event_gradient(idx, state)
        if grad is None:
            return None
        ev = model.evaluate(state, path.wrench(alpha))
        path.evaluations += 1
        path.newton_total += 1
        if not math.isfinite(ev.r.sum()):
            return None
        a = np.zeros((n + 1, n + 1))
        a[:n, :n] = ev.T
        a[:n, n] = path.r_alpha
        a[n, :n] = grad
        rhs = np.zeros(n + 1)
        rhs[:n] = -ev.r
        rhs[n] = -float(path.state_events(state)[idx])
        step = path._solve(a, rhs)
        y = y + step
        size = float(np.abs(step / sig).max())
        if size < tol:
            s = float(tau @ (y / sig))
            # inside the bracket, and near the curve between its ends (one branch)
            if not 0.0 < s < hi or float(np.abs((y - guess) / sig).max()) > _MAX_JUMP * hi:
                return None
            state = model.retract(anchor.state, y[:n])
            events = path.events(state, ev)
            path.direct_point = _Point(
                state, anchor.alpha + y[-1], ev, events, it, y, path._negatives, False
            )
            return s
        if size > _DIVERGING * last:
            return None
        last = size
    return None


class _RootFound(Exception):
    """An iterate of :func:`_brent_root` close enough to the root (its ``s``)."""

    def __init__(self, s: float) -> None:
        super().__init__(s)
        self.s = s


def _brent_root(fun: Any, hi: float, f_lo: float, f_hi: float, xtol: float) -> float:
    """Root of ``fun`` on ``[0, hi]`` (``fun(0) = f_lo > 0 > f_hi = fun(hi)``), Brent's method.

    Brent's method stops when its bracket is below ``xtol``, which costs one more point
    (a step of ``xtol`` to the other side of the root) after an iterate that is already
    within it: here an iterate whose value is below ``_ROOT_FTOL · xtol`` times the
    bracket's secant slope is taken at once (the root is then within a tenth of ``xtol``
    of it while the event is this close to linear; issue 12, session 4).
    """
    ftol = _ROOT_FTOL * xtol * (f_lo - f_hi) / hi

    def checked(s: float) -> float:
        value = float(fun(s))
        if 0.0 < s < hi and abs(value) <= ftol:
            raise _RootFound(s)
        return value

    try:
        return float(brentq(checked, 0.0, hi, xtol=xtol, rtol=1e-15, maxiter=200))
    except _RootFound as found:
        return found.s


def _newton_root(
    path: _Path,
    at: Any,
    tau: Array,
    idx: int,
    f_lo: float,
    hi: float,
    f_hi: float,
    xtol: float,
    start: float | None = None,
) -> float | None:
    """Root of a state-only event (cone, joint limit) on ``[0, hi]`` by safeguarded Newton.

    The event's derivative along the path is a finite difference of the event along the
    point's tangent (the event depends on the state alone, so it costs no model
    evaluation); a Newton step that leaves the bracket is replaced by bisection. Quadratic
    convergence: typically 3 corrections instead of Brent's 5 to 7. None if it does not
    converge in 12 steps (the caller then uses Brent's method). ``start``: the first
    iterate (default: the secant root); the difference step is a fixed fraction of the
    bracket it started from (a step shrinking with the bracket ends in round-off).
    """
    model = path.model
    n = model.size
    lo = 0.0
    h = 1e-7 * max(hi, xtol)
    s = hi * f_lo / (f_lo - f_hi) if start is None or not 0 < start < hi else start
    for _ in range(12):
        pt = at(s)
        f = float(pt.events[idx])
        if f >= 0:
            lo, f_lo = s, f
        else:
            hi, f_hi = s, f
        tan = path.tangent(pt, tau)
        along = float(tau @ tan)  # ds (anchor's arclength) per unit of the point's tangent
        if along <= 0:
            s_new = 0.5 * (lo + hi)
        else:
            dz = (h / along) * tan * path.sigma
            f_h = float(path.state_events(model.retract(pt.state, dz[:n]))[idx])
            der = (f_h - f) / h
            s_new = s - f / der if der != 0 else 0.5 * (lo + hi)
            if not lo < s_new < hi:
                s_new = 0.5 * (lo + hi)
        if abs(s_new - s) <= xtol:
            return s  # (corrected already; the root is within xtol of it)
        if hi - lo <= xtol:
            return s_new if lo <= s_new <= hi else 0.5 * (lo + hi)
        s = s_new
    return None


def _hermite_root(f0: float, d0: float, f1: float, d1: float, ds: float) -> float | None:
    """First root on ``(0, ds)`` of the cubic with values ``f0 > 0 > f1`` and slopes d0, d1.

    The start of the event location when both ends of the step have their slopes: on a
    long step the secant root is off by the curvature, the cubic's by much less. None if
    the cubic has no sign change on the sample grid (inconsistent slopes).
    """
    if not (np.isfinite(d0) and np.isfinite(d1)):
        return None
    t = _HERMITE_T
    p = _hermite(_HERMITE_BASIS, f0, d0, f1, d1, ds)
    below = np.flatnonzero(p < 0)
    if not below.size or below[0] == 0:
        return None
    i = int(below[0])
    a, b = float(t[i - 1]), float(t[i])
    pa, pb = float(p[i - 1]), float(p[i])
    for _ in range(3):  # secant refinements on the cubic itself (bracketed)
        c = a - pa * (b - a) / (pb - pa)
        pc = float(_hermite(_hermite_basis(c), f0, d0, f1, d1, ds))
        if pc > 0:
            a, pa = c, pc
        else:
            b, pb = c, pc
    return ds * (a - pa * (b - a) / (pb - pa))


def _fold_top(path: _Path, anchor: _Point, tau: Array, ds: float) -> _Point:
    """The point of largest α between ``anchor`` and ``anchor + ds`` (a fold)."""

    def slope(s: float) -> float:
        pt = path.correct(anchor, tau, s)
        if pt is None:
            raise SolverError(
                f"equilibrium: corrector failed near a fold at alpha = {anchor.alpha:.6g} N"
            )
        return float(path.tangent(pt, tau)[-1])

    s_top = brentq(slope, 0.0, ds, xtol=1e-12 * ds) if slope(ds) < 0 < slope(0.0) else 0.0
    top = path.correct(anchor, tau, s_top) if s_top > 0 else anchor
    if top is None:
        raise SolverError(f"equilibrium: corrector failed at a fold near {anchor.alpha:.6g} N")
    return top


def _result(
    model: EquilibriumModel,
    path: _Path,
    reference: _Point,
    final: _Point,
    points: list[_Point],
    mode: str,
    contact: str | None,
    joint: str | None,
    diagnostics: dict[str, Any],
    direction: Array,
) -> StabilityResult:
    grasp = model.grasp
    basis = model.B  # (grasp.space.object_basis, built once per model)
    if mode in ("unstable_at_rest", "base_load_not_held"):
        # no disturbance is held at all (final.alpha would be the base load's fraction)
        alpha, energy = 0.0, 0.0
    else:
        alpha = max(final.alpha, 0.0)
        energy = (
            model.elastic_energy(final.state)
            - model.elastic_energy(reference.state)
            + model.load_potential(final.state, reference.state, grasp.base_load)
        )
    record = path.opts.record_path
    pts = [*points, final] if record else []
    moments = model.contact_moments(final.state)
    if moments is not None:  # soft fingers: the pads' moments about the normals [N·m]
        diagnostics = {
            **diagnostics,
            "contact_moments": moments.tolist(),
            "path_moments": [np.asarray(model.contact_moments(p.state)).tolist() for p in pts],
        }
    return StabilityResult(
        alpha_max=alpha,
        direction=basis.T @ direction,
        wrench=basis.T @ (alpha * direction),
        base_load=basis.T @ grasp.base_load,
        displacement=model.displacement(final.state, reference.state),
        pose=_pose_matrices([final])[0],
        q=final.state.q,
        contact_forces=model.contact_forces(final.state),
        energy=energy,
        limiting_contact=contact,
        limiting_joint=joint,
        mode=mode,  # type: ignore[arg-type]
        method="equilibrium",
        diagnostics=diagnostics,
        path_alpha=np.array([p.alpha for p in pts]),
        path_q=np.array([p.state.q for p in pts]).reshape(len(pts), model.q0.size),
        path_pose=_pose_matrices(pts),
        path_forces=np.array([model.contact_forces(p.state) for p in pts]).reshape(
            len(pts), model.n, model.m
        ),
    )


def _redirected(result: StabilityResult, model: EquilibriumModel, d6: Array) -> StabilityResult:
    """``result`` (a failure at rest or under the base load) along direction ``d6``.

    The failure does not depend on the direction: only ``direction`` and ``wrench`` change
    (computed as :func:`_result` does); the read-only arrays and diagnostics are shared
    (issue 12, session 5: the six rows of a Fig. 4 grasp that fails before any direction
    built the same result six times).
    """
    basis = model.B
    return result.redirected(basis.T @ d6, basis.T @ (result.alpha_max * d6))


def _pose_matrices(pts: list[_Point]) -> Array:
    """Object poses of path points as 4 × 4 homogeneous matrices, shape (p, 4, 4).

    (Built directly from the states: a :class:`Pose` per point would validate each
    rotation again, which cost more than the solve on short paths.)
    """
    out = np.zeros((len(pts), 4, 4))
    out[:, 3, 3] = 1.0
    if pts:
        out[:, :3, :3] = [p.state.rotation for p in pts]
        out[:, :3, 3] = [p.state.position for p in pts]
    return out


#: (mode, path, final point, path points, limiting contact, limiting joint)
_Failure = tuple[str, _Path, _Point, list[_Point], str | None, str | None]


@dataclass
class _Prepared:
    """What does not depend on the disturbance direction: the model and the rest state."""

    model: EquilibriumModel
    rest: _Point
    reference: _Point | None  # settled under the base load; None if it is not held
    failure: _Failure | None
    diagnostics: dict[str, Any]
    collision: CollisionChecker | None = None  # issue 15 (option collisions)
    start: _Point | None = None  # the reference under the base load: every path's start
    failed: StabilityResult | None = None  # the failure's result (for any direction)


class EquilibriumSolver:
    """The equilibrium method for one grasp, reusable across directions.

    The rest-state stability check and the settling under the base load are done once
    (on the first :meth:`solve`) and shared by every direction.

    Args:
        grasp: the grasp.
        options: validated options (:meth:`EquilibriumOptions.parse`); None: the defaults.
        **kwargs: option values on top of ``options`` (fields ``options.*``).
    """

    def __init__(
        self, grasp: Grasp, options: EquilibriumOptions | None = None, **kwargs: Any
    ) -> None:
        self.grasp = grasp
        self.opts = (
            options
            if options is not None and not kwargs
            else EquilibriumOptions.parse(kwargs, base=options)
        )
        self._prepared: _Prepared | None = None

    def prepare(self) -> _Prepared:
        """Check stability at rest and settle the base load (cached)."""
        if self._prepared is not None:
            return self._prepared
        grasp, opts = self.grasp, self.opts
        grasp.check_determinate("equilibrium")
        model = make_model(grasp)  # rolling tips: pingrasp.stability.rolling
        zero = np.zeros(6)
        diag: dict[str, Any] = dict(rolling_notes(grasp))
        checker = None
        if opts.collisions:  # issue 15: refused when it penetrates at rest
            source = "visual" if opts.collision_visual else "collision"
            check_no_collision(grasp, source)
            checker = CollisionChecker(grasp, source)
            diag["collision_pairs"] = checker.size
        rest_path = _Path(model, zero, zero, opts, checker)
        # (the model evaluated its rest state when it was built: the same numbers)
        rest = rest_path.point(model.initial_state(), 0.0, ev=model.rest_evaluation())
        diag["stability_margin_at_rest"] = float(rest.events[model.n])
        if rest.events[model.n] <= 0:
            diag.update(steps=0, newton_iterations=0, residual=float(np.max(np.abs(rest.ev.r))))
            failure: _Failure = ("unstable_at_rest", rest_path, rest, [], None, None)
            self._prepared = _Prepared(model, rest, None, failure, diag, checker)
            return self._prepared
        reference = rest
        w0 = np.asarray(grasp.base_load, dtype=float)
        w0_norm = float(np.linalg.norm(w0))
        if w0_norm > 0:

            def settle_path(o: EquilibriumOptions) -> _Path:
                return _Path(model, zero, w0 / w0_norm, o, checker)

            settle = settle_path(opts)
            start = dataclasses.replace(rest)  # (the same state and load: zero)
            settle.set_scales(start)
            settle, pts, end, event, settle_steps, first = _follow_retrying(
                settle_path, settle, start, alpha_end=w0_norm
            )
            if first is not None:
                diag["settle_retried"] = first
            diag["settle_steps"] = settle_steps
            diag["settle_newton_iterations"] = settle.newton_total
            if event is not None:
                mode, contact, joint = _event_info(settle, event, end)
                diag.update(
                    steps=settle_steps,
                    newton_iterations=settle.newton_total,
                    base_load_fraction_held=float(end.alpha / w0_norm),
                    base_load_failure=mode,
                )
                failure = ("base_load_not_held", settle, end, pts, contact, joint)
                if mode == "collision":
                    diag.update(_collision_info(settle, end, event))
                self._prepared = _Prepared(model, rest, None, failure, diag, checker)
                return self._prepared
            reference = end
        self._prepared = _Prepared(model, rest, reference, None, diag, checker)
        return self._prepared

    def solve(self, direction: Array) -> StabilityResult:
        """Largest disturbance along a unit world wrench direction ``(f, m)``, shape (6,)."""
        prep = self.prepare()
        model, opts = prep.model, self.opts
        d6 = np.asarray(direction, dtype=float)
        diag = dict(prep.diagnostics)
        if prep.failure is not None:
            if prep.failed is not None:  # the same result, along this direction
                return _redirected(prep.failed, model, d6)
            mode, fpath, end, pts, contact, joint = prep.failure
            prep.failed = _result(model, fpath, prep.rest, end, pts, mode, contact, joint, diag, d6)
            return prep.failed
        reference = prep.reference
        if reference is None:
            raise SolverError("equilibrium: no settled reference state (internal error)")
        w_base = np.asarray(self.grasp.base_load, dtype=float)

        def make_path(o: EquilibriumOptions) -> _Path:
            return _Path(model, w_base, d6, o, prep.collision)

        path = make_path(opts)
        if prep.start is None:  # (the same for every direction: W₀ + 0 d)
            prep.start = path.point(reference.state, 0.0)
        start = dataclasses.replace(prep.start)  # (each path sets its own slopes)
        path.set_scales(start)
        if np.any(start.events < 0):
            idx = int(np.flatnonzero(start.events < 0)[0])
            mode, contact, joint = _event_info(path, idx, start)
            if mode == "torque_limit" and joint is not None:
                diag.update(_torque_info(path, start, joint))
            if mode == "collision":
                diag.update(_collision_info(path, start, idx))
            return _result(model, path, reference, start, [], mode, contact, joint, diag, d6)
        # (a failed continuation is retried with tight path points: _follow_retrying)
        path, points, final, event, steps, first = _follow_retrying(make_path, path, start, None)
        if first is not None:
            diag["retried"] = first
        if event is None or event == -1:
            mode, contact, joint = "search_limit", None, None
        else:
            mode, contact, joint = _event_info(path, event, final)
        diag.update(
            steps=steps,
            newton_iterations=path.newton_total,
            evaluations=path.evaluations,
            residual=float(np.max(np.abs(final.ev.r))),
            alpha_tolerance=opts.tol,
            stability_margin_at_limit=float(final.events[model.n]),
            **path.limit_info,
        )
        if mode == "torque_limit" and joint is not None:
            diag.update(_torque_info(path, final, joint))
        if mode == "collision" and event is not None:
            diag.update(_collision_info(path, final, event))
        return _result(model, path, reference, final, points, mode, contact, joint, diag, d6)


def solve_equilibrium(grasp: Grasp, direction: Array, **options: Any) -> StabilityResult:
    """Largest disturbance along ``direction`` on the exact model (see module docstring).

    Args:
        grasp: the grasp.
        direction: unit world wrench direction ``(f, m)``, shape (6,).
        **options: fields of :class:`EquilibriumOptions`.
    """
    return EquilibriumSolver(grasp, **options).solve(direction)
