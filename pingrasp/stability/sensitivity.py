"""Derivatives of α_max by implicit differentiation of the located limit (issue 18).

The equilibrium solver locates α_max as an event on a smooth path of equilibria
``F(z, α, p) = 0`` (``z`` the state, ``p`` parameters of the grasp). At the limit one more
equation holds, and the pair is differentiated (docs/model.md, "Sensitivities of α_max"):

- a **state event** ``e(z, p) = 0`` (a cone margin ``μ φ_n − ‖φ_t‖`` at slip, the normal
  force ``φ_n`` at separation, a joint's distance to its limit)::

      [ F_z  F_α ] [ dz/dp ]     [ F_p ]
      [ e_z   0  ] [ dα/dp ] = − [ e_p ]

- a **fold** (the reduced Hessian singular while α passes through its maximum): with ``ℓ``
  the left null vector of ``F_z``, ``dα/dp = −(ℓᵀ F_p) / (ℓᵀ F_α)``.

A bifurcation, two events at once, a grasp unstable at rest, a base load not held, the
search limit and path-dependent models (3D rolling tips: the state carries history) have no
derivative; :func:`limit_point` says why instead. At a separation (the force at the
cone's apex) α_max is kinked in every parameter that moves the contact's tangential force
off zero: :func:`apex_kinks` measures the kink. This module owns the limit point, the
event kinds and the solve; the partial derivatives ``F_p``, ``e_p`` of named grasp
parameters are built in :mod:`pingrasp.design.sensitivity`.

A new event kind is one :class:`EventKind` entry in :data:`EVENT_KINDS` (its value as a
function of the state) and one line in :func:`_event_of` mapping the result's mode to it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..model.grasp import Grasp
from ..model.torque import torque_limits
from .model import EquilibriumModel, Evaluation, State
from .result import StabilityResult
from .rolling import RollingModel, RollingState, make_model

Array = NDArray[np.float64]

#: Another event this close to zero at the limit (cone margins relative to the force
#: scale, joint distances in rad, the stability margin relative to its value at rest) is a
#: tie: α_max is then the minimum of two smooth functions, with a kink.
TIE_TOL = 1e-6
#: Step of the central differences of state-only event functions along each state
#: increment (units of the increment: m, rad, N). Their error is ~h² ‖e'''‖ ≈ 1e-12
#: relative, far below the 1e-5 of the checks.
EVENT_STEP = 1e-6
#: Newton refinement of a state event's limit point: iterations and the relative size of
#: the last α correction that stops it.
REFINE_ITERATIONS = 4
REFINE_TOL = 1e-14
#: A fold's tangent matrix must be this singular (smallest / largest singular value);
#: otherwise the located point is not a fold of this model.
FOLD_SINGULAR = 1e-5


@dataclass(frozen=True)
class EventKind:
    """One kind of limiting event.

    Attributes:
        name: the kind (``"cone"``, ``"normal"``, ``"joint_lower"``, ``"joint_upper"``,
            ``"torque"``).
        value: ``(model, state, index) -> e`` (zero at the limit, > 0 while it holds),
            a smooth function of the state alone.
    """

    name: str
    value: Callable[[EquilibriumModel, State, int], float]


def _cone(model: EquilibriumModel, state: State, k: int) -> float:
    phi = model.contact_forces(state)[k]
    if model.grasp.cone == "exact" or model.m == 2:
        return float(model.grasp.contacts[k].mu * phi[-1] - np.linalg.norm(phi[:-1]))
    flat = np.zeros(model.n * model.m)
    flat[k * model.m : (k + 1) * model.m] = phi
    return float(model.grasp.cone_margins(flat)[k])


def _normal(model: EquilibriumModel, state: State, k: int) -> float:
    return float(model.contact_forces(state)[k, -1])


def _joint_value(model: EquilibriumModel, state: State, dof: int) -> float:
    if model._vector_q:
        return float(state.q[dof])
    return float(model.hand.to_tangent(state.q)[dof])


def _joint_lower(model: EquilibriumModel, state: State, dof: int) -> float:
    return _joint_value(model, state, dof) - float(model.hand.lower_limits[dof])


def _joint_upper(model: EquilibriumModel, state: State, dof: int) -> float:
    return float(model.hand.upper_limits[dof]) - _joint_value(model, state, dof)


def _torque(model: EquilibriumModel, state: State, dof: int) -> float:
    """The relative torque margin ``1 − |τ_j| / τ̄_j`` of the servo torque ``τ = Kq (q_ref ⊖ q)``.

    Besides the state it depends on the gains and ``q_ref`` (squeeze): its parameter
    partials come from the perturbed models (:func:`pingrasp.design.sensitivity`).
    """
    tau = -model.kq * model.joint_deflection(state)
    limit = float(torque_limits(model.grasp)[dof])
    return float(1.0 - abs(float(tau[dof])) / limit)


#: The state events, by kind (a new solver event: one entry here, one line in _event_of).
EVENT_KINDS: dict[str, EventKind] = {
    k.name: k
    for k in (
        EventKind("cone", _cone),
        EventKind("normal", _normal),
        EventKind("joint_lower", _joint_lower),
        EventKind("joint_upper", _joint_upper),
        EventKind("torque", _torque),  # issue 15: torque limits
    )
}


@dataclass(frozen=True)
class LimitPoint:
    """The located limit, ready to be differentiated.

    Attributes:
        model: the exact model of the grasp.
        state: the state at the limit (refined for state events).
        alpha: α_max at it [N].
        direction: unit world wrench direction ``d`` (6,).
        kind: ``"fold"`` or a key of :data:`EVENT_KINDS`.
        index: the contact or joint (dof) index of a state event (-1 for a fold).
        evaluation: residual and tangent at ``state``.
        refined: relative change of α by the refinement (0 for a fold).
    """

    model: EquilibriumModel
    state: State
    alpha: float
    direction: Array
    kind: str
    index: int
    evaluation: Evaluation
    refined: float

    def wrench(self, base_load: Array) -> Array:
        """``W₀ + α d`` for a base load ``W₀`` (6,)."""
        return np.asarray(base_load + self.alpha * self.direction)

    def event_value(
        self, model: EquilibriumModel | None = None, state: State | None = None
    ) -> float:
        """The limiting event's value (0 at the limit) for ``model`` and ``state``."""
        if self.kind == "fold":
            return 0.0
        return EVENT_KINDS[self.kind].value(model or self.model, state or self.state, self.index)


@dataclass(frozen=True)
class NotDifferentiable:
    """Why α_max has no derivative at this limit.

    Attributes:
        reason: one sentence, starting with "not differentiable:".
    """

    reason: str


def state_at_limit(model: EquilibriumModel, result: StabilityResult) -> State:
    """The model state of a result's limit (rolling models: anchored at itself)."""
    pose = np.asarray(result.pose)
    state = State(
        q=np.array(result.q, dtype=float),
        position=pose[:3, 3].copy(),
        rotation=pose[:3, :3].copy(),
        phi=np.array(result.contact_forces, dtype=float),
    )
    if isinstance(model, RollingModel):
        return model.anchored_at(state)
    return state


def residual(model: EquilibriumModel, state: State, wrench: Array) -> Array:
    """The model's residual ``F`` at a state, as a function of the state alone.

    Rolling tips in the plane: the slip is the holonomic function measured from the
    model's own grasp at rest (its rest anchor), so that a model with moved contacts
    (another rest contact point on the object and the tip) gives its own residual at the
    same state; re-anchoring at the state would set the slip from the forces and lose
    where the contact was at rest.
    """
    if isinstance(model, RollingModel):
        anchor = model.initial_state().anchor
        state = RollingState(state.q, state.position, state.rotation, state.phi, anchor)
    return model.evaluate(state, wrench).r


def _event_of(
    grasp: Grasp, model: EquilibriumModel, result: StabilityResult, state: State
) -> tuple[str, int] | NotDifferentiable:
    """(kind, index) of the result's limiting event, or why there is no derivative."""
    mode = result.mode
    fingers = list(grasp.fingers)
    if mode == "slip" and result.limiting_contact in fingers:
        return "cone", fingers.index(str(result.limiting_contact))
    if mode == "separation" and result.limiting_contact in fingers:
        k = fingers.index(str(result.limiting_contact))
        phi = model.contact_forces(state)[k]
        # the force reaches zero as a whole (the cone's apex): its normal component is the
        # smooth event; a tangential force left at φ_n = 0 is the cone's kink
        if np.linalg.norm(phi[:-1]) > TIE_TOL * _force_scale(grasp, model):
            return NotDifferentiable(
                "not differentiable: the contact separates with a tangential force left "
                "(the apex of the friction cone)"
            )
        return "normal", k
    if mode == "joint_limit" and result.limiting_joint in grasp.hand.joint_names:
        dof = list(grasp.hand.joint_names).index(str(result.limiting_joint))
        lower = _joint_lower(model, state, dof)
        upper = _joint_upper(model, state, dof)
        return ("joint_lower", dof) if abs(lower) <= abs(upper) else ("joint_upper", dof)
    if mode == "torque_limit" and result.limiting_joint in grasp.hand.joint_names:
        return "torque", list(grasp.hand.joint_names).index(str(result.limiting_joint))
    if mode == "instability":
        kind = result.diagnostics.get("instability_kind", "fold")
        if kind == "fold":
            return "fold", -1
        return NotDifferentiable(
            f"not differentiable: the limit is a {kind} (another branch of equilibria "
            "crosses the path; α_max has a kink there)"
        )
    reasons = {
        "unstable_at_rest": "the grasp is unstable at rest (α_max = 0 for every nearby value)",
        "base_load_not_held": "the grasp does not hold its base load (α_max = 0)",
        "search_limit": "no limit was found below alpha_limit (α_max is the search bound)",
    }
    if mode in reasons:
        return NotDifferentiable(f"not differentiable: {reasons[mode]}")
    return NotDifferentiable(
        f"not differentiable: no derivative is implemented for limits of mode '{mode}'"
    )


def _force_scale(grasp: Grasp, model: EquilibriumModel) -> float:
    """The solver's force scale: the largest preload or base-load size, at least 1 N."""
    return max(
        float(np.max(np.abs(model.phi0))) if model.phi0.size else 0.0,
        float(np.linalg.norm(grasp.base_load)),
        1.0,
    )


def _ties(
    grasp: Grasp,
    model: EquilibriumModel,
    state: State,
    kind: str,
    index: int,
    result: StabilityResult,
) -> str | None:
    """The other event at zero at the limit (a tie), or None."""
    scale = _force_scale(grasp, model)
    for k in range(model.n):
        if kind in ("cone", "normal") and k == index:
            continue
        margin = _cone(model, state, k) / scale
        if abs(margin) <= TIE_TOL:
            return f"the cone of contact {grasp.contacts[k].finger} is also at its limit"
    limited = model.joint_limit_data()[2]
    for dof in map(int, limited):
        for name, fn in (("joint_lower", _joint_lower), ("joint_upper", _joint_upper)):
            if kind == name and dof == index:
                continue
            value = fn(model, state, dof)
            if np.isfinite(value) and abs(value) <= TIE_TOL:
                return f"joint {grasp.hand.joint_names[dof]} is also at its limit"
    limits = torque_limits(grasp)
    for dof in map(int, np.flatnonzero(np.isfinite(limits))):
        if kind == "torque" and dof == index:
            continue
        if abs(_torque(model, state, dof)) <= TIE_TOL:
            return f"joint {grasp.hand.joint_names[dof]} is also at its torque limit"
    if kind != "fold":
        rest = float(result.diagnostics.get("stability_margin_at_rest", np.inf))
        at = float(result.diagnostics.get("stability_margin_at_limit", np.inf))
        if np.isfinite(rest) and abs(at) <= TIE_TOL * max(abs(rest), 1e-300):
            return "the grasp also loses stability there (a fold at the same α)"
    return None


def event_gradient(point: LimitPoint, model: EquilibriumModel | None = None) -> Array:
    """``∂e/∂z`` of the limiting state event at the limit, shape (N,).

    Central differences of the event along each state increment (``retract``), step
    :data:`EVENT_STEP`: the event is a function of the state alone and costs no model
    evaluation.
    """
    model = model or point.model
    size = model.size
    out = np.zeros(size)
    for i in range(size):
        dz = np.zeros(size)
        dz[i] = EVENT_STEP
        plus = point.event_value(model, model.retract(point.state, dz))
        minus = point.event_value(model, model.retract(point.state, -dz))
        out[i] = (plus - minus) / (2.0 * EVENT_STEP)
    return out


def limit_point(grasp: Grasp, result: StabilityResult) -> LimitPoint | NotDifferentiable:
    """The limit of an equilibrium result as a point to differentiate, or why it has none.

    State events are refined by Newton's method on ``(F, e) = 0`` from the located point
    (at most :data:`REFINE_ITERATIONS` evaluations; the located point already solves them to
    the solver's tolerances). A fold is checked to be a singular point of ``F_z``.

    Args:
        grasp: the grasp the result is for.
        result: its equilibrium result along one direction.
    """
    if result.method != "equilibrium":
        return NotDifferentiable(
            f"not differentiable: sensitivities need the equilibrium method, got '{result.method}'"
        )
    model = make_model(grasp)
    if getattr(model, "path_dependent", False):
        return NotDifferentiable(
            "not differentiable: 3D rolling tips make the limit depend on the path "
            "(the state carries history); set rolling = false or use a planar grasp"
        )
    state = state_at_limit(model, result)
    found = _event_of(grasp, model, result, state)
    if isinstance(found, NotDifferentiable):
        return found
    kind, index = found
    tie = _ties(grasp, model, state, kind, index, result)
    if tie is not None:
        return NotDifferentiable(f"not differentiable: two events at once ({tie})")
    d6 = np.asarray(grasp.space.object_basis @ result.direction, dtype=float)
    w0 = np.asarray(grasp.base_load, dtype=float)
    alpha = float(result.alpha_max)
    ev = model.evaluate(state, w0 + alpha * d6)
    point = LimitPoint(model, state, alpha, d6, kind, index, ev, 0.0)
    if kind == "fold":
        s = np.linalg.svd(ev.T, compute_uv=False)
        if s[-1] > FOLD_SINGULAR * s[0]:
            return NotDifferentiable(
                "not differentiable here: the located instability is not a singular point "
                f"of the tangent (σ_min/σ_max = {s[-1] / s[0]:.2g})"
            )
        return point
    return _refine(point, w0)


def _refine(point: LimitPoint, w0: Array) -> LimitPoint:
    """Newton on ``F(z, α) = 0, e(z) = 0`` from a located state-event limit."""
    model = point.model
    n = model.size
    r_alpha = model.load_derivative(point.direction)
    start = point.alpha
    for _ in range(REFINE_ITERATIONS):
        ez = event_gradient(point)
        a = np.zeros((n + 1, n + 1))
        a[:n, :n] = point.evaluation.T
        a[:n, n] = r_alpha
        a[n, :n] = ez
        rhs = -np.concatenate([point.evaluation.r, [point.event_value()]])
        step = np.linalg.solve(a, rhs)
        state = model.retract(point.state, step[:n])
        if isinstance(model, RollingModel):
            state = model.anchored_at(state)
        alpha = point.alpha + float(step[n])
        ev = model.evaluate(state, w0 + alpha * point.direction)
        point = LimitPoint(model, state, alpha, point.direction, point.kind, point.index, ev, 0.0)
        if abs(step[n]) <= REFINE_TOL * max(abs(alpha), 1.0):
            break
    rel = abs(point.alpha - start) / max(abs(start), 1e-300)
    return LimitPoint(
        model,
        point.state,
        point.alpha,
        point.direction,
        point.kind,
        point.index,
        point.evaluation,
        rel,
    )


def implicit_derivative(point: LimitPoint, f_p: Array, e_p: Array) -> Array:
    """``dα_max/dp`` from the partial derivatives at the limit point.

    Args:
        point: the limit (:func:`limit_point`).
        f_p: ``∂F/∂p`` at fixed state and α, shape (N, p).
        e_p: ``∂e/∂p`` of the limiting event at fixed state, shape (p,) (ignored at a fold).

    Returns:
        dα_max/dp, shape (p,) [N per unit of each parameter].
    """
    model = point.model
    n = model.size
    r_alpha = model.load_derivative(point.direction)
    t = point.evaluation.T
    f_p = np.asarray(f_p, dtype=float).reshape(n, -1)
    if point.kind == "fold":
        u, _, _ = np.linalg.svd(t)
        left = u[:, -1]
        return np.asarray(-(left @ f_p) / float(left @ r_alpha))
    a = np.zeros((n + 1, n + 1))
    a[:n, :n] = t
    a[:n, n] = r_alpha
    a[n, :n] = event_gradient(point)
    rhs = -np.vstack([f_p, np.asarray(e_p, dtype=float).reshape(1, -1)])
    return np.asarray(np.linalg.solve(a, rhs)[n])


def tangential_gradient(point: LimitPoint) -> Array:
    """``∂φ_t/∂z`` of the limiting contact's tangential force at the limit, shape (m−1, N).

    Central differences along each state increment like :func:`event_gradient` (the
    force is a function of the state alone).
    """
    model = point.model
    out = np.zeros((model.m - 1, model.size))
    for i in range(model.size):
        dz = np.zeros(model.size)
        dz[i] = EVENT_STEP
        plus = model.contact_forces(model.retract(point.state, dz))[point.index, :-1]
        minus = model.contact_forces(model.retract(point.state, -dz))[point.index, :-1]
        out[:, i] = (plus - minus) / (2.0 * EVENT_STEP)
    return out


def apex_kinks(point: LimitPoint, f_p: Array, e_p: Array, t_p: Array | None = None) -> Array:
    """The kink of α_max in each parameter at a separation (docs/model.md, "Separation").

    At a separation the limiting contact's whole force is at the cone's apex (its
    tangential force ``φ_t`` stays 0 on the path). A parameter that moves ``φ_t`` off zero
    at the rate ``D = dφ_t/dp`` turns the limit into the cone ``μ φ_n = ‖φ_t‖``, reached
    at ``φ_n ≈ ‖D δp‖/μ``: α_max changes by ``g δp − ‖D δp‖/(μ |A|)``, ``A = dφ_n/dα``.

    Args:
        point: the limit (:func:`limit_point`).
        f_p: ``∂F/∂p`` at fixed state and α, shape (N, p).
        e_p: ``∂e/∂p`` of the limiting event, shape (p,).
        t_p: ``∂φ_t/∂p`` at the fixed state, shape (m−1, p) (None: 0, point tips).

    Returns:
        ``‖D_j‖ / (μ |A|)`` per parameter [N per unit]: the one-sided derivatives are
        ``g_j ∓`` this; zeros for any other event than a separation.
    """
    f_p = np.asarray(f_p, dtype=float).reshape(point.model.size, -1)
    if point.kind != "normal":
        return np.zeros(f_p.shape[1])
    model = point.model
    n = model.size
    r_alpha = model.load_derivative(point.direction)
    t = point.evaluation.T
    ez = event_gradient(point)
    a = np.zeros((n + 1, n + 1))
    a[:n, :n] = t
    a[:n, n] = r_alpha
    a[n, :n] = ez
    rhs = -np.vstack([f_p, np.asarray(e_p, dtype=float).reshape(1, -1)])
    dz_dp = np.linalg.solve(a, rhs)[:n]  # along the limit: e = 0 held
    tz = tangential_gradient(point)
    d = tz @ dz_dp + (0.0 if t_p is None else np.asarray(t_p, dtype=float))
    slope = float(ez @ np.linalg.solve(t, -r_alpha))  # A = dφ_n/dα along the path
    mu = float(model.grasp.contacts[point.index].mu)
    size = np.linalg.norm(d.reshape(model.m - 1, -1), axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(size > 0, size / (mu * abs(slope)), 0.0)
    return np.asarray(out, dtype=float)
