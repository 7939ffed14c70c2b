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
   to its limits. The first event that changes sign is located by Brent's method on the
   arclength, so ``alpha_max`` is found to a relative tolerance (default 1e-8), not just
   "the last step that passed".
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from ..exceptions import InputError, SolverError
from ..grasp import Grasp
from .model import EquilibriumModel, Evaluation, State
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


@dataclass(frozen=True)
class EquilibriumOptions:
    """Options of the equilibrium solver.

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
    """

    tol: float = 1e-8
    newton_tol: float = 1e-6
    path_tol: float = 1e-4
    max_newton: int = 25
    step: float = 0.2
    max_step: float = 1.0
    max_steps: int = 2000
    alpha_limit: float = 1e4
    record_path: bool = True

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> EquilibriumOptions:
        """Options from keyword arguments; unknown names raise :class:`InputError`."""
        valid = set(cls.__dataclass_fields__)
        for key in kwargs:
            if key not in valid:
                from ..exceptions import UnknownNameError

                raise UnknownNameError("options", key, sorted(valid), what="option")
        opts = cls(**kwargs)
        for key in ("tol", "newton_tol", "path_tol", "step", "max_step", "alpha_limit"):
            value = getattr(opts, key)
            if isinstance(value, bool) or not isinstance(value, int | float | np.floating):
                raise InputError(f"options.{key}", f"expected a number, got {value!r}")
            if not (np.isfinite(value) and value > 0):
                raise InputError(f"options.{key}", f"expected a positive number, got {value}")
        for key in ("tol", "newton_tol"):
            if getattr(opts, key) >= 1:
                raise InputError(
                    f"options.{key}",
                    f"expected a relative tolerance below 1, got {getattr(opts, key)}",
                )
        for key in ("max_newton", "max_steps"):
            value = getattr(opts, key)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
                raise InputError(f"options.{key}", f"expected an integer >= 1, got {value!r}")
        if not isinstance(opts.record_path, bool | np.bool_):
            raise InputError(
                "options.record_path", f"expected True or False, got {opts.record_path!r}"
            )
        return opts


@dataclass
class _Point:
    state: State
    alpha: float
    ev: Evaluation
    events: Array
    newton: int
    y: Array | None = None  # increments from the anchor it was corrected from


class _Path:
    """Continuation machinery for one model and one load direction."""

    def __init__(
        self, model: EquilibriumModel, w_base: Array, d6: Array, opts: EquilibriumOptions
    ) -> None:
        self.model = model
        self.w_base = w_base
        self.d6 = d6
        self.opts = opts
        self.r_alpha = model.load_derivative(d6)
        self.newton_total = 0
        self.evaluations = 0
        lo, hi = model.hand.lower_limits, model.hand.upper_limits
        # joints of the fingers in contact that have limits (the others do not move)
        moving = sorted({i for f in model.fingers for i in f.v_indices})
        self.limited = np.array(
            [i for i in moving if np.isfinite(lo[i]) or np.isfinite(hi[i])], dtype=int
        )
        self.lo, self.hi = lo, hi
        grasp = model.grasp
        self.force_scale = max(
            float(np.max(np.abs(model.phi0))) if model.phi0.size else 0.0,
            float(np.linalg.norm(grasp.base_load)),
            1.0,
        )
        self.sigma = np.ones(model.size + 1)
        self.mu = np.array([c.mu for c in grasp.contacts])
        self.exact_cone = grasp.cone == "exact" or model.m == 2

    # ------------------------------------------------------------ pieces
    def set_scales(self, point: _Point) -> None:
        """Scale the unknowns by their response to a unit-force change of α."""
        v = self._solve(point.ev.T, -self.r_alpha)
        f = self.force_scale
        sig = np.ones(self.model.size + 1)
        floors = (1e-9, 1e-9, 1e-9 * f)
        for sl, floor in zip(self.model.slices, floors, strict=True):
            block = np.abs(v[sl]) * f
            sig[sl] = max(float(np.max(block)) if block.size else 0.0, floor)
        sig[-1] = f
        self.sigma = sig

    @staticmethod
    def _solve(a: Array, b: Array) -> Array:
        try:
            return np.asarray(np.linalg.solve(a, b))
        except np.linalg.LinAlgError:
            return np.asarray(np.linalg.lstsq(a, b, rcond=None)[0])

    def wrench(self, alpha: float) -> Array:
        return np.asarray(self.w_base + alpha * self.d6)

    def events(self, state: State, ev: Evaluation) -> Array:
        """Event functions (>= 0 while the grasp holds): cones, stability, joint limits."""
        model = self.model
        phi = model.contact_forces(state)  # in the current contact frames (rolling tips)
        if self.exact_cone:
            tang = np.sqrt(np.sum(phi[:, :-1] ** 2, axis=1))
            cones = (self.mu * phi[:, -1] - tang) / self.force_scale
        else:
            cones = model.grasp.cone_margins(phi.ravel()) / self.force_scale
        stab = np.array([model.stability_margin(ev.T)])
        if self.limited.size:
            v = model.hand.to_tangent(state.q)[self.limited]
            dist = np.minimum(v - self.lo[self.limited], self.hi[self.limited] - v)
        else:
            dist = np.zeros(0)
        return np.concatenate([cones, stab, dist])

    def point(self, state: State, alpha: float, newton: int = 0) -> _Point:
        ev = self.model.evaluate(state, self.wrench(alpha))
        self.evaluations += 1
        return _Point(state, alpha, ev, self.events(state, ev), newton)

    def tangent(self, pt: _Point, prev: Array) -> Array:
        """Unit tangent (scaled coordinates) at a point, oriented like ``prev``."""
        n = self.model.size
        jac = np.hstack([pt.ev.T, self.r_alpha[:, None]]) * self.sigma[None, :]
        a = np.vstack([jac, prev[None, :]])
        b = np.zeros(n + 1)
        b[-1] = 1.0
        t = self._solve(a, b)
        return np.asarray(t / np.linalg.norm(t))

    def correct(
        self,
        anchor: _Point,
        tau: Array,
        ds: float,
        alpha_fixed: float | None = None,
        guess: Array | None = None,
        newton_tol: float | None = None,
    ) -> _Point | None:
        """Newton corrector from ``anchor`` along ``tau`` by ``ds`` (or at fixed α).

        ``guess`` replaces the predictor ``ds τ`` (increments from the anchor, unscaled).
        """
        model = self.model
        n = model.size
        sig = self.sigma
        y = ds * tau * sig if guess is None else guess.copy()  # unscaled (δ, Δα)
        if alpha_fixed is not None:
            y[-1] = alpha_fixed - anchor.alpha
        for it in range(1, self.opts.max_newton + 1):
            state = model.retract(anchor.state, y[:n])
            alpha = anchor.alpha + y[-1]
            ev = model.evaluate(state, self.wrench(alpha))
            self.evaluations += 1
            self.newton_total += 1
            if not np.all(np.isfinite(ev.r)):
                return None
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
            if float(np.max(np.abs(step / sig))) < (newton_tol or self.opts.newton_tol):
                state = model.retract(anchor.state, y[:n])
                pt = self.point(state, anchor.alpha + y[-1], it)
                pt.y = y
                return pt
        return None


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
    dof = int(path.limited[index - n - 1])
    return "joint_limit", None, model.hand.joint_names[dof]


def _follow(
    path: _Path, start: _Point, alpha_end: float | None
) -> tuple[list[_Point], _Point, int | None, int]:
    """Follow the path from ``start``; stop at the first event or at ``alpha_end``.

    Returns:
        (accepted points, final point, event index or None, steps).
    """
    opts = path.opts
    points = [start]
    anchor = start
    tau = np.zeros(path.model.size + 1)
    tau[-1] = 1.0
    tau = path.tangent(anchor, tau)
    ds = min(opts.step, opts.max_step)
    steps = 0
    kappa = np.zeros_like(tau)  # curvature estimate (scaled): quadratic predictor
    # how much a margin may fall in one step beyond half its value: the cone margins are
    # scaled by the force scale; the stability margin (an eigenvalue) by its start value
    n_cones = path.model.n
    floors = np.full(n_cones + 1, _CONE_DROP_FLOOR)
    floors[n_cones] = _CONE_DROP_FLOOR * max(abs(float(start.events[n_cones])), 1e-300)
    while steps < opts.max_steps:
        steps += 1
        guess = (ds * tau + 0.5 * ds * ds * kappa) * path.sigma
        if tau[-1] <= 0 and alpha_end is not None:
            # past a fold in the settling phase: the load cannot be held
            return points, anchor, path.model.n, steps
        # the end of this phase: the base load (settling) or the search limit
        target = alpha_end if alpha_end is not None else opts.alpha_limit
        predicted = anchor.alpha + ds * tau[-1] * path.sigma[-1]
        ds_used = ds
        if tau[-1] > 0 and predicted >= target:
            # stop exactly at the target α; the predictor is shortened to reach it there
            # (a guess ds long in the state but shorter in α starts Newton far away)
            ds_used = min(ds, (target - anchor.alpha) / (tau[-1] * path.sigma[-1]))
            new = path.correct(anchor, tau, ds_used, alpha_fixed=target)
        else:
            # a path-dependent model (3D rolling tips) keeps every point as history: those
            # are corrected as tightly as the limit
            tol = opts.newton_tol if getattr(path.model, "path_dependent", False) else opts.path_tol
            new = path.correct(anchor, tau, ds, guess=guess, newton_tol=tol)
            if new is not None and new.y is not None:
                # a corrector that lands far from its predictor may be on another branch
                # of solutions (or past an event and back): take a shorter step instead
                jump = float(np.max(np.abs((new.y - guess) / path.sigma)))
                if jump > _MAX_JUMP * ds:
                    new = None
            if new is not None and new.alpha > target and tau[-1] > 0:
                # the corrector went past the end of the phase (it used to be accepted:
                # the settled reference was then at more than the base load): stop there
                ds_used = min(ds, (target - anchor.alpha) / (tau[-1] * path.sigma[-1]))
                new = path.correct(anchor, tau, ds_used, alpha_fixed=target)
        if new is None:
            kappa[:] = 0.0
            ds *= 0.3
            if ds < 1e-10:
                raise SolverError(
                    f"equilibrium: continuation failed at alpha = {anchor.alpha:.6g} N: the "
                    f"Newton corrector does not converge within max_newton = {opts.max_newton} "
                    "iterations even for tiny steps (a singular tangent, or max_newton too "
                    "small)"
                )
            continue
        crossed = np.flatnonzero((anchor.events >= 0) & (new.events < 0))
        if crossed.size:
            return points, *_locate(path, anchor, tau, ds_used, new, crossed, alpha_end), steps
        watched = slice(0, path.model.n + 1)  # the cone margins and the stability margin
        drop = anchor.events[watched] - new.events[watched]
        if np.any(drop > 0.5 * anchor.events[watched] + floors):
            # a margin more than halved in one step: it may have dipped below zero and
            # come back inside the step (a skipped slip), or the step may have jumped over
            # a fold onto another branch; take a shorter step
            kappa[:] = 0.0
            ds = 0.5 * ds_used
            continue
        if alpha_end is None and new.alpha < anchor.alpha:
            # α fell: the path went over a fold that the stability test did not flag
            # (it always should: a fold makes the reduced Hessian singular); stop at the
            # top of the fold, found where the tangent's α component vanishes
            return points, _fold_top(path, anchor, tau, ds), path.model.n, steps
        points.append(new)
        if new.alpha >= target - 1e-15 * max(1.0, target):
            return points, new, (None if alpha_end is not None else -1), steps
        tau_new = path.tangent(new, tau)
        kappa = (tau_new - tau) / ds_used
        tau = tau_new
        anchor = new
        if new.newton <= 3:
            ds = min(ds * 1.6, opts.max_step)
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


def _locate(
    path: _Path,
    anchor: _Point,
    tau: Array,
    ds: float,
    new: _Point,
    crossed: NDArray[np.intp],
    alpha_end: float | None,
) -> tuple[_Point, int]:
    """Locate the first event between ``anchor`` (s = 0) and ``new`` (s = ds)."""
    cache: dict[float, _Point] = {0.0: anchor, ds: new}

    def increments(c: float) -> Array | None:
        # increments from *this* anchor (the anchor's own y refers to its predecessor)
        return np.zeros(tau.size) if c == 0.0 else cache[c].y

    def at(s: float) -> _Point:
        if s not in cache:
            below = [c for c in cache if c < s]
            above = [c for c in cache if c > s]
            y_lo = increments(max(below)) if below else None
            y_hi = increments(min(above)) if above else None
            guess: Array | None
            if y_lo is not None and y_hi is not None:
                # interpolate between the bracketing solutions (exact on the arclength)
                w = (s - max(below)) / (min(above) - max(below))
                guess = (1.0 - w) * y_lo + w * y_hi
            else:
                near = min(cache, key=lambda c: abs(c - s))
                base = increments(near)
                guess = None if base is None else base + (s - near) * tau * path.sigma
            pt = path.correct(anchor, tau, s, guess=guess)
            if pt is None and guess is not None:
                pt = path.correct(anchor, tau, s)
            if pt is None:
                raise SolverError(
                    f"equilibrium: corrector failed while locating a limit near alpha = "
                    f"{anchor.alpha:.6g} N: Newton did not converge within max_newton = "
                    f"{path.opts.max_newton} iterations"
                )
            cache[s] = pt
        return cache[s]

    dalpha = abs(new.alpha - anchor.alpha) / ds if ds > 0 else 1.0
    scale = max(abs(new.alpha), 1e-3 * path.force_scale)
    xtol = max(path.opts.tol * 0.1 * scale / max(dalpha, 1e-300), 1e-15 * ds)
    hi = ds
    best = -1
    candidates = list(crossed)
    done: set[int] = set()  # each event is located once (ties: two contacts slip at once)
    while candidates:
        idx = candidates.pop(0)
        f_hi = at(hi).events[idx]
        if f_hi >= 0:
            continue
        f0 = anchor.events[idx]
        s_root = (
            0.0
            if f0 == 0
            else brentq(
                lambda s, i=idx: float(at(s).events[i]), 0.0, hi, xtol=xtol, rtol=1e-15, maxiter=200
            )
        )
        # keep the admissible side of the root
        s_ok = s_root
        hi, best = s_ok, int(idx)
        done.add(best)
        others = np.flatnonzero((anchor.events >= 0) & (at(hi).events < -1e-14))
        candidates = [int(i) for i in others if i not in done]
    final = at(hi)
    final.events = np.maximum(
        final.events, np.where(np.arange(final.events.size) == best, 0, -np.inf)
    )
    return final, best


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
    basis = grasp.space.object_basis
    alpha = max(final.alpha, 0.0)
    energy = (
        model.elastic_energy(final.state)
        - model.elastic_energy(reference.state)
        + model.load_potential(final.state, reference.state, grasp.base_load)
    )
    if mode in ("unstable_at_rest", "base_load_not_held"):
        # no disturbance is held at all (final.alpha would be the base load's fraction)
        alpha, energy = 0.0, 0.0
    record = path.opts.record_path
    pts = [*points, final] if record else []
    return StabilityResult(
        alpha_max=alpha,
        direction=basis.T @ direction,
        wrench=basis.T @ (alpha * direction),
        base_load=basis.T @ grasp.base_load,
        displacement=model.displacement(final.state, reference.state),
        pose=final.state.pose.matrix(),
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
        path_pose=np.array([p.state.pose.matrix() for p in pts]).reshape(len(pts), 4, 4),
        path_forces=np.array([model.contact_forces(p.state) for p in pts]).reshape(
            len(pts), model.n, model.m
        ),
    )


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


class EquilibriumSolver:
    """The equilibrium method for one grasp, reusable across directions.

    The rest-state stability check and the settling under the base load are done once
    (on the first :meth:`solve`) and shared by every direction.

    Args:
        grasp: the grasp.
        **options: fields of :class:`EquilibriumOptions`.
    """

    def __init__(self, grasp: Grasp, **options: Any) -> None:
        self.grasp = grasp
        self.opts = EquilibriumOptions.from_kwargs(**options)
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
        rest_path = _Path(model, zero, zero, opts)
        rest = rest_path.point(model.initial_state(), 0.0)
        diag["stability_margin_at_rest"] = float(rest.events[model.n])
        if rest.events[model.n] <= 0:
            diag.update(steps=0, newton_iterations=0, residual=float(np.max(np.abs(rest.ev.r))))
            failure: _Failure = ("unstable_at_rest", rest_path, rest, [], None, None)
            self._prepared = _Prepared(model, rest, None, failure, diag)
            return self._prepared
        reference = rest
        w0 = np.asarray(grasp.base_load, dtype=float)
        w0_norm = float(np.linalg.norm(w0))
        if w0_norm > 0:
            settle = _Path(model, zero, w0 / w0_norm, opts)
            start = settle.point(model.initial_state(), 0.0)
            settle.set_scales(start)
            pts, end, event, settle_steps = _follow(settle, start, alpha_end=w0_norm)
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
                self._prepared = _Prepared(model, rest, None, failure, diag)
                return self._prepared
            reference = end
        self._prepared = _Prepared(model, rest, reference, None, diag)
        return self._prepared

    def solve(self, direction: Array) -> StabilityResult:
        """Largest disturbance along a unit world wrench direction ``(f, m)``, shape (6,)."""
        prep = self.prepare()
        model, opts = prep.model, self.opts
        d6 = np.asarray(direction, dtype=float)
        diag = dict(prep.diagnostics)
        if prep.failure is not None:
            mode, fpath, end, pts, contact, joint = prep.failure
            return _result(model, fpath, prep.rest, end, pts, mode, contact, joint, diag, d6)
        reference = prep.reference
        if reference is None:
            raise SolverError("equilibrium: no settled reference state (internal error)")
        path = _Path(model, np.asarray(self.grasp.base_load, dtype=float), d6, opts)
        start = path.point(reference.state, 0.0)
        path.set_scales(start)
        if np.any(start.events < 0):
            idx = int(np.flatnonzero(start.events < 0)[0])
            mode, contact, joint = _event_info(path, idx, start)
            return _result(model, path, reference, start, [], mode, contact, joint, diag, d6)
        points, final, event, steps = _follow(path, start, alpha_end=None)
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
        )
        return _result(model, path, reference, final, points, mode, contact, joint, diag, d6)


def solve_equilibrium(grasp: Grasp, direction: Array, **options: Any) -> StabilityResult:
    """Largest disturbance along ``direction`` on the exact model (see module docstring).

    Args:
        grasp: the grasp.
        direction: unit world wrench direction ``(f, m)``, shape (6,).
        **options: fields of :class:`EquilibriumOptions`.
    """
    return EquilibriumSolver(grasp, **options).solve(direction)
