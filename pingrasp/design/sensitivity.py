"""Sensitivities of α_max to named grasp parameters (issue 18; docs/model.md, "Sensitivities").

:func:`sensitivity` solves α_max along one direction (or takes a given result) and returns
``dα_max/dp`` for the parameters of :mod:`pingrasp.design.parameters` plus ``mass``, by
implicit differentiation of the equilibrium equations and the limiting event
(:mod:`pingrasp.stability.sensitivity`), not by differences of α_max.

The partial derivatives of the residual ``F`` and the event ``e`` at the fixed limit state:

=========================  ===============================================================
parameter                  ``∂F/∂p``, ``∂e/∂p`` (point tips, joints that are vector spaces)
=========================  ===============================================================
``gain*`` (joint j)        ``∂r_q,j/∂kp_j = (q − q₀)_j`` (``q_ref = q₀ + Kq⁻¹ J₀ᵀ λ₀``)
``compliance*``            ``∂r_φ,k/∂c = −(φ_k − φ₀_k)`` (every analysed component)
``mu*``                    ``∂e/∂μ_k = φ_n,k`` for the limiting cone (exact cone)
``squeeze``, ``rms_force`` ``φ₀ ∝ p``: ``∂r_q/∂p = −Kq (q_ref − q₀)/p``, ``∂r_φ/∂p = Cs φ₀/p``
``mass``                   ``∂r_X/∂m = −Bᵀ W₀/m`` (the base load taken as the weight m g)
``contact.*``, ``pose.*``  central differences of ``F`` and ``e`` at the fixed state
=========================  ===============================================================

Rolling tips, coupled or non-vector joints and pyramid cones use the central differences
for every parameter. The differences are of the *residual at a fixed state* (one model
build per side, no solve), with relative step :data:`FD_STEP`; the tests check them
against the analytic columns and against steps of half the size to 1e-7.

α_max is not differentiable at a tie between two events, a bifurcation, a grasp unstable at
rest or not holding its base load, at the search limit, with 3D rolling tips (the limit
depends on the path), and at a separation in a parameter that moves the separating
contact's tangential force off zero (a kink: :func:`pingrasp.stability.sensitivity.apex_kinks`);
the result then says why (:attr:`Sensitivity.reason`).

A compliance of 0 (rigid tips) can only grow: its derivative there is the one-sided one
(the residual is linear in the compliance, so the analytic column is that derivative).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InputError
from ..model.grasp import Grasp
from ..stability.model import EquilibriumModel
from ..stability.result import StabilityResult, json_value
from ..stability.rolling import RollingModel, make_model
from ..stability.sensitivity import (
    TIE_TOL,
    LimitPoint,
    NotDifferentiable,
    apex_kinks,
    implicit_derivative,
    limit_point,
    residual,
)
from ..stability.solver import Solver, direction_6d, make_solver
from .grasp_parameters import MASS, GraspParameters
from .parameters import Parameter

Array = NDArray[np.float64]

#: Relative step of the central differences of the residual in a parameter (of
#: ``max(|p|, 1)`` in the parameter's unit): truncation ~1e-10 relative, the IK of moved
#: contacts converges far below its 1e-10 m tolerance (measured: columns with h and h/2
#: agree to < 1e-8).
FD_STEP = 1e-5


@dataclass(frozen=True)
class Sensitivity:
    """dα_max/dp along one direction.

    Attributes:
        names: parameter names, in order.
        values: their values at the grasp, shape (p,).
        alpha_max: α_max [N] (refined for state events: see ``alpha_refined``).
        mode: the limit's mode (``slip``, ``instability``, ...).
        gradient: dα_max/dp [N per unit of each parameter], shape (p,); None when
            α_max is not differentiable.
        reason: why there is no gradient ("not differentiable: ..."), else None.
        event: the limiting event kind (``cone``, ``normal``, ``joint_lower``,
            ``joint_upper``, ``fold``), or None.
        partials: how each column ``∂F/∂p`` was obtained (``"analytic"`` or
            ``"finite difference of the residual"``).
        result: the solver's result.
        alpha_refined: α at the refined limit point [N] (None without a gradient).
    """

    names: tuple[str, ...]
    values: Array
    alpha_max: float
    mode: str
    gradient: Array | None
    reason: str | None
    event: str | None
    partials: tuple[str, ...]
    result: StabilityResult = field(repr=False)
    alpha_refined: float | None = None

    @property
    def differentiable(self) -> bool:
        """True when :attr:`gradient` is a number."""
        return self.gradient is not None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (without the full result)."""
        out: dict[str, Any] = {
            "direction": json_value(self.result.direction),
            "alpha_max": self.alpha_max,
            "mode": self.mode,
            "event": self.event,
            "differentiable": self.differentiable,
            "reason": self.reason,
            "alpha_refined": self.alpha_refined,
            "parameters": {},
        }
        for i, name in enumerate(self.names):
            out["parameters"][name] = {
                "value": float(self.values[i]),
                "d_alpha_max": None if self.gradient is None else float(self.gradient[i]),
                "partial": self.partials[i] if self.partials else None,
            }
        return out


def _effective(params: GraspParameters, name: str, n_all: int, of: str) -> list[int]:
    """Joints (``of="joint"``) or contacts a parameter sets, after more specific names."""
    p = params.parameter(name)
    base = params.base
    if p is None:
        return []
    rank = {"all": 0, "finger": 1, "joint": 2}

    def targets(q: Parameter) -> set[int]:
        if of == "joint":
            if q.scope == "all":
                return set(range(n_all))
            if q.scope == "finger":
                return set(base.hand.finger(str(q.target)).v_indices)
            return {list(base.hand.joint_names).index(str(q.target))}
        if q.scope == "all":
            return set(range(n_all))
        return {list(base.fingers).index(str(q.target))}

    own = targets(p)
    for other in params.names:
        q = params.parameter(other)
        if q is not None and q.kind == p.kind and rank[q.scope] > rank[p.scope]:
            own -= targets(q)
    return sorted(own)


def _analytic(model: EquilibriumModel) -> bool:
    """The analytic columns apply: point model, joints that are vector spaces, exact cone."""
    return (
        type(model) is EquilibriumModel
        and model._vector_q
        and (model.grasp.cone == "exact" or model.m == 2)
    )


def partial_derivatives(
    point: LimitPoint,
    params: GraspParameters,
    fd_step: float = FD_STEP,
    analytic: bool = True,
    values: ArrayLike | None = None,
) -> tuple[Array, Array, tuple[str, ...]]:
    """``∂F/∂p`` (N, p) and ``∂e/∂p`` (p,) at the limit point, and how each was found.

    Args:
        point: the limit point of the grasp ``params.apply(values)`` (:func:`limit_point`).
        params: the parameters.
        fd_step: relative step of the central differences (see :data:`FD_STEP`).
        analytic: use the analytic columns where they apply (False: differences for all,
            the check of the analytic ones).
        values: the parameter values of the point's grasp (default: the base grasp's).
    """
    model = point.model
    grasp = model.grasp
    n = model.size
    sx, sq, sf = model.slices
    values = params.base_values() if values is None else np.array(values, dtype=float).reshape(-1)
    f_p = np.zeros((n, params.size))
    e_p = np.zeros(params.size)
    how: list[str] = []
    # a torque-limit event depends on the gains and q_ref too: its e_p by differences
    use = analytic and _analytic(model) and point.kind != "torque"
    state = point.state
    for j, name in enumerate(params.names):
        p = params.parameter(name)
        kind = name if p is None else p.kind  # "mass" or "pose.<axis>"
        if use and kind == "gain":
            idx = _effective(params, name, model.nv, "joint")
            f_p[sq.start + np.asarray(idx, dtype=int), j] = (state.q - model.q0)[idx]
        elif use and kind == "compliance":
            for k in _effective(params, name, model.n, "contact"):
                rows = slice(sf.start + k * model.m, sf.start + (k + 1) * model.m)
                f_p[rows, j] = -(state.phi[k] - model.phi0[k])
        elif use and kind == "mu":
            if point.kind == "cone" and point.index in _effective(params, name, model.n, "contact"):
                e_p[j] = float(model.contact_forces(state)[point.index, -1])
        elif use and kind in ("squeeze", "rms_force") and values[j] > 0:
            f_p[sq, j] = -model.kq * (model.q_ref - model.q0) / values[j]
            f_p[sf, j] = (model.cs * model.phi0).ravel() / values[j]
        elif use and kind == MASS:
            f_p[sx, j] = -model.B.T @ np.asarray(grasp.base_load) / values[j]
        else:
            f_p[:, j], e_p[j] = _difference(point, params, values, j, fd_step)
            how.append("finite difference of the residual")
            continue
        if model.inactive_idx.size:
            f_p[model.inactive_idx, j] = 0.0
        how.append("analytic")
    return f_p, e_p, tuple(how)


def _difference(
    point: LimitPoint, params: GraspParameters, values: Array, j: int, fd_step: float
) -> tuple[Array, float]:
    """Central differences of ``F`` and ``e`` in parameter j at the fixed limit state."""
    if not np.isfinite(values[j]):
        raise InputError(
            "params", f"{params.names[j]}: the grasp has no single value to differentiate at"
        )
    h = fd_step * max(abs(float(values[j])), 1.0)
    q = params.parameter(params.names[j])
    name = params.names[j]
    positive = name == MASS or (q is not None and q.kind != "contact")  # sizes, gains, μ, ... >= 0
    out = []
    for sign in (1.0, -1.0):
        v = values.copy()
        v[j] += sign * h
        if positive and v[j] < 0:
            v[j] = 0.0  # a compliance of 0: a one-sided difference (F is linear in it)
        g = params.apply(v)
        m = make_model(g)
        if type(m) is not type(point.model):
            raise InputError(
                "params",
                f"{params.names[j]}: the model changes kind at this value (rolling tips "
                "switch to fixed contacts when compliant in shear); not differentiable",
            )
        w = np.asarray(g.base_load) + point.alpha * point.direction
        out.append((v[j], residual(m, point.state, w), point.event_value(m, _anchored(m, point))))
    (a, fa, ea), (b, fb, eb) = out
    return (fa - fb) / (a - b), (ea - eb) / (a - b)


def _apex_kinks(
    point: LimitPoint, params: GraspParameters, values: Array, f_p: Array, e_p: Array, grad: Array
) -> str | None:
    """Why α_max is kinked at a separation in some of the parameters, or None.

    docs/model.md, "Separation": the parameters that move the separating contact's
    tangential force off zero give one-sided derivatives ``g ∓ kink``.
    """
    t_p = None
    if type(point.model) is not EquilibriumModel:  # contact forces of rolling tips: κ φ_t
        t_p = np.zeros((point.model.m - 1, params.size))
        for j in range(params.size):
            h = FD_STEP * max(abs(float(values[j])), 1.0)
            sides = []
            for sign in (1.0, -1.0):
                v = values.copy()
                v[j] += sign * h
                m = make_model(params.apply(v))
                sides.append(m.contact_forces(_anchored(m, point))[point.index, :-1])
            t_p[:, j] = (sides[0] - sides[1]) / (2.0 * h)
    kinks = apex_kinks(point, f_p, e_p, t_p)
    scale = np.maximum(np.abs(grad), abs(point.alpha) / np.maximum(np.abs(values), 1.0))
    bad = np.flatnonzero(kinks > TIE_TOL * scale)
    if bad.size == 0:
        return None
    finger = point.model.grasp.contacts[point.index].finger
    listed = ", ".join(
        f"{params.names[j]}: right {grad[j] - kinks[j]:.6g}, left {grad[j] + kinks[j]:.6g}"
        for j in bad
    )
    return (
        f"not differentiable: contact {finger} separates at the apex of its friction cone and "
        f"these parameters move its tangential force off zero (a kink; one-sided "
        f"derivatives {listed})"
    )


def _anchored(model: EquilibriumModel, point: LimitPoint) -> Any:
    if isinstance(model, RollingModel):
        return model.anchored_at(point.state)
    return point.state


def sensitivity(
    grasp: Grasp,
    direction: ArrayLike,
    params: Sequence[str] | GraspParameters,
    *,
    result: StabilityResult | None = None,
    solver: Solver | None = None,
    at: ArrayLike | None = None,
    **options: Any,
) -> Sensitivity:
    """dα_max/dp of the equilibrium solver's α_max along ``direction``.

    Args:
        grasp: the grasp.
        direction: wrench direction (planar ``(Fx, Fy, Mz)`` or 6D), normalised.
        params: parameter names (see :class:`GraspParameters`) or the parameters.
        result: the equilibrium result along ``direction`` if already solved.
        solver: an equilibrium solver of ``grasp`` to reuse (its base load is settled
            once for every direction).
        at: the parameter values of ``grasp`` when it is ``params.apply(at)`` rather
            than the parameters' base grasp (the derivatives are then those of
            ``params.apply`` at ``at``: an optimiser's iterate).
        **options: equilibrium solver options (when it is built here).

    Returns:
        The gradient, or the reason there is none (:class:`Sensitivity`).

    Raises:
        InputError, UnknownNameError: a bad direction or parameter name.
    """
    gp = params if isinstance(params, GraspParameters) else GraspParameters(grasp, params)
    if at is None and gp.base is not grasp:
        raise InputError("params", "the parameters are of another grasp (give at=)")
    values = gp.base_values() if at is None else np.array(at, dtype=float).reshape(-1)
    if values.shape != (gp.size,):
        raise InputError("at", f"expected {gp.size} values {gp.names}, got {values.shape}")
    if result is None:
        d6 = direction_6d(grasp, direction)
        if solver is None:
            solver = make_solver(grasp, "equilibrium", **options)
        elif solver.method != "equilibrium":
            raise InputError(
                "solver", f"sensitivities need the equilibrium method, got {solver.method}"
            )
        result = solver.solve(d6)
    point = limit_point(grasp, result)
    if isinstance(point, NotDifferentiable):
        return Sensitivity(
            gp.names, values, result.alpha_max, result.mode, None, point.reason, None, (), result
        )
    bad = [n for n, v in zip(gp.names, values, strict=True) if not np.isfinite(v)]
    if bad:
        raise InputError(
            "params", f"{bad}: the grasp has no single value of these to differentiate at"
        )
    f_p, e_p, how = partial_derivatives(point, gp, values=values)
    grad = implicit_derivative(point, f_p, e_p)
    if point.kind == "normal":
        kinked = _apex_kinks(point, gp, values, f_p, e_p, grad)
        if kinked:
            return Sensitivity(
                gp.names, values, result.alpha_max, result.mode, None, kinked, None, (), result
            )
    return Sensitivity(
        gp.names,
        values,
        result.alpha_max,
        result.mode,
        grad,
        None,
        point.kind,
        how,
        result,
        alpha_refined=point.alpha,
    )


def sensitivities(
    grasp: Grasp,
    directions: Iterable[ArrayLike],
    params: Sequence[str],
    **options: Any,
) -> list[Sensitivity]:
    """:func:`sensitivity` for several directions, one solver (the base load settled once)."""
    gp = GraspParameters(grasp, params)
    solver = make_solver(grasp, "equilibrium", **options)
    return [sensitivity(grasp, d, gp, solver=solver) for d in directions]
