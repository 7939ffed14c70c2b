"""The first-order (linear) model: closed form, no stepping, vectorised over directions.

``dX = Co W`` and ``φ = φ₀ + Δφ`` from the saddle-point system
``[[0, G], [Gᵀ, C]] [dX; Δφ] = [−W; 0]`` (``Co = Ko⁻¹`` and ``Δφ = −Kc Gᵀ dX`` when ``Kc``
exists), at the grasp's rest configuration. Under ``W = W₀ + α d`` the forces are affine in
α, ``φ(α) = φ_b + α φ_d``, so each cone constraint gives α in closed form: linear in the
plane (and for pyramid faces), a quadratic per contact for the exact 3D cone.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ..constants import ALPHA_LIMIT
from ..model.grasp import Grasp
from ..model.soft_contact import cone_coordinates, is_soft, split_components
from ..model.stiffness import saddle_solve
from ..model.torque import limited_joints, torque_limits
from .options import SolverOptions, option
from .result import StabilityResult
from .rolling import rolling_linear_solve, uses_rolling

Array = NDArray[np.float64]


def _first_root(a: Array, b: Array, c: Array) -> Array:
    """Smallest α >= 0 where ``a + b α + c α²`` becomes negative (inf if never), elementwise.

    Assumes ``a >= 0`` (feasible at α = 0).
    """
    out = np.full(np.broadcast(a, b, c).shape, np.inf)
    a, b, c = np.broadcast_arrays(a, b, c)
    lin = np.abs(c) <= 1e-14 * (np.abs(a) + np.abs(b) + 1e-300)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # inf: no root
        # linear case: a + b α
        root_lin = np.where(b < 0, -a / b, np.inf)
        disc = b * b - 4 * a * c
        sq = np.sqrt(np.maximum(disc, 0.0))
        r1 = (-b - sq) / (2 * c)
        r2 = (-b + sq) / (2 * c)
        lo = np.minimum(r1, r2)
        hi = np.maximum(r1, r2)
        # c < 0: negative beyond the positive root hi; c > 0: negative between lo and hi
        quad = np.where(
            c < 0,
            np.where(hi >= 0, hi, 0.0),
            np.where((disc > 0) & (hi > 0), np.maximum(lo, 0.0), np.inf),
        )
    out = np.where(lin, root_lin, quad)
    return np.where(a < 0, 0.0, out)


def _polish_cone_roots(roots: Array, mu: Array, fb: Array, fd: Array) -> Array:
    """Newton-polish roots of ``g(α) = μ φ_n(α) − ‖φ_t(α)‖`` found from its square.

    The quadratic ``μ²φ_n² − ‖φ_t‖²`` has a (near) double root where the force reaches the
    cone's apex (``φ_n`` and ``φ_t`` vanish together, e.g. a contact that lets go with no
    tangential force), and its roots are then accurate only to ``√ε``; ``g`` itself is
    concave and has a simple root there. Roots on the ``φ_n < 0`` branch are left alone.

    Args:
        roots: roots from the quadratic, shape (k, n) (inf where none).
        mu: friction coefficients, shape (n,).
        fb: base forces, shape (n, m).
        fd: forces per unit α, shape (k, n, m).
    """
    out = roots.copy()
    ok = np.isfinite(out) & (out > 0)
    if not np.any(ok):
        return out
    x = np.where(ok, out, 0.0)
    for _ in range(3):
        fn = fb[None, :, -1] + x * fd[:, :, -1]
        ft = fb[None, :, :-1] + x[:, :, None] * fd[:, :, :-1]
        nt = np.linalg.norm(ft, axis=2)
        g = mu[None, :] * fn - nt
        with np.errstate(divide="ignore", invalid="ignore"):
            dg = mu[None, :] * fd[:, :, -1] - np.sum(ft * fd[:, :, :-1], axis=2) / nt
            step = np.where(ok & (nt > 0) & (fn >= 0) & (dg < 0), -g / dg, 0.0)
        x = x + np.where(np.isfinite(step), step, 0.0)
    # keep a polished value only if it stayed close (a safeguard against a wrong branch)
    close = np.abs(x - out) <= 1e-6 * np.maximum(np.abs(out), 1e-300)
    return np.where(ok & close, np.maximum(x, 0.0), out)


def linear_limits(grasp: Grasp, directions: Array) -> dict[str, Array]:
    """Closed-form limits for many directions at once.

    Args:
        grasp: the grasp.
        directions: unit reduced wrench directions, shape (k, mo).

    Returns:
        Dict of arrays: ``alpha`` (k,), ``contact`` (k,) index of the limiting contact,
        ``separation`` (k,) bool, ``phi_base`` (n m,), ``phi_dir`` (k, n m), ``dx_dir``
        (k, mo) displacement per unit α, ``dx_base`` (mo,), ``base_ok`` bool; with rolling
        tips also ``dq_dir`` (k, nv) and ``dq_base`` (nv,), the joint deflections.

    Raises:
        DegenerateGraspError: an object motion is unresisted, a contact force is
            indeterminate, or ``Kc`` does not exist (a rigid fingertip on a finger that
            cannot move that way, e.g. stretched): the first-order model does not hold.
    """
    grasp.check_contact_stiffness("linear")
    d = np.atleast_2d(np.asarray(directions, dtype=float))
    basis = grasp.space.object_basis
    w0 = basis.T @ grasp.base_load
    g, c = grasp.grasp_map(), grasp.contact_compliance()
    extra: dict[str, Array] = {}
    if uses_rolling(grasp):  # the first-order rolling stiffness (docs/model.md)
        dx0, dq0, dphi0 = rolling_linear_solve(grasp, w0[None, :])
        dxd, dqd, dphid = rolling_linear_solve(grasp, d)
        extra = {"dq_base": dq0[0], "dq_dir": dqd}
    else:
        dx0, dphi0 = saddle_solve(g, c, w0[None, :])
        dxd, dphid = saddle_solve(g, c, d)
    n, m = grasp.n_contacts, grasp.space.n_components
    phib = grasp.preload_vector() + dphi0[0]
    base_ok = bool(np.all(grasp.cone_margins(phib) >= 0))
    if grasp.has_soft_contacts:  # the elliptic cone is round in (f_t, (μ/γ) m_n, f_n)
        fb, fd = cone_coordinates(grasp.contacts, phib, dphid)
    else:
        fb = phib.reshape(n, m)
        fd = dphid.reshape(-1, n, m)
    mu = np.array([c.mu for c in grasp.contacts])
    k = d.shape[0]
    roots = np.full((k, n), np.inf)
    sep = np.zeros((k, n), dtype=bool)
    # separation: φ_n >= 0
    r_sep = _first_root(fb[None, :, -1], fd[:, :, -1], np.zeros((1, n)))
    if m == 2 or grasp.cone == "pyramid":
        if m == 2:
            normals = np.array([[1.0], [-1.0]])
            cosine = 1.0
        else:
            facets = 4
            ang = 2 * np.pi * (np.arange(facets) + 0.5) / facets
            normals = np.column_stack([np.cos(ang), np.sin(ang)])
            cosine = float(np.cos(np.pi / facets))
        for u in normals:
            a = mu * cosine * fb[:, -1] - fb[:, :-1] @ u
            b = mu[None, :] * cosine * fd[:, :, -1] - fd[:, :, :-1] @ u
            roots = np.minimum(roots, _first_root(a[None, :], b, np.zeros_like(b)))
    else:
        # exact cone: μ² φ_n² − ‖φ_t‖² >= 0 together with φ_n >= 0
        a = (mu * fb[:, -1]) ** 2 - np.sum(fb[:, :-1] ** 2, axis=1)
        b = 2 * (mu**2 * fb[:, -1] * fd[:, :, -1] - np.sum(fb[None, :, :-1] * fd[:, :, :-1], 2))
        c = (mu**2) * fd[:, :, -1] ** 2 - np.sum(fd[:, :, :-1] ** 2, axis=2)
        roots = _first_root(a[None, :], b, c)
        roots = _polish_cone_roots(roots, mu, fb, fd)
    sep = r_sep <= roots * (1 + 1e-12)
    roots = np.minimum(roots, r_sep)
    contact = np.argmin(roots, axis=1)
    alpha = roots[np.arange(k), contact]
    return {
        "alpha": alpha,
        "contact": contact,
        "separation": sep[np.arange(k), contact],
        "phi_base": phib,
        "phi_dir": dphid,
        "dx_dir": dxd,
        "dx_base": dx0[0],
        "base_ok": np.array(base_ok),
        **extra,
    }


@dataclass(frozen=True)
class LinearOptions(SolverOptions):
    """Options of the linear model (validated by :meth:`SolverOptions.parse`).

    Attributes:
        alpha_limit: largest α searched [N]; beyond it the mode is ``search_limit``.
    """

    method: ClassVar[str] = "linear"

    alpha_limit: float = option(ALPHA_LIMIT, "largest alpha searched [N]", above=0)


class LinearSolver:
    """The linear model for one grasp (closed form; nothing to share between directions).

    Args:
        grasp: the grasp.
        options: validated options.
    """

    def __init__(self, grasp: Grasp, options: LinearOptions) -> None:
        self.grasp = grasp
        self.options = options

    def solve(self, direction: Array) -> StabilityResult:
        """Largest disturbance along a unit world wrench direction ``(f, m)``, shape (6,)."""
        return _linear_limit(self.grasp, direction, self.options.alpha_limit)


def solve_linear(grasp: Grasp, direction: Array, **options: Any) -> StabilityResult:
    """Linear-model limit along one direction (6D world wrench direction ``(f, m)``).

    Args:
        grasp: the grasp.
        direction: unit world wrench direction ``(f, m)``, shape (6,).
        **options: fields of :class:`LinearOptions` (``alpha_limit`` [N]).
    """
    return LinearSolver(grasp, LinearOptions.parse(options)).solve(direction)


def _linear_limit(grasp: Grasp, direction: Array, alpha_limit: float) -> StabilityResult:
    basis = grasp.space.object_basis
    d = basis.T @ np.asarray(direction, dtype=float)
    lim = linear_limits(grasp, d[None, :])
    n, m = grasp.n_contacts, grasp.space.n_components
    torque = _torque_limit(grasp, lim)  # issue 15: (α, dof, τ_b, τ_d) or None
    joint: str | None = None
    diagnostics: dict[str, Any] = {"steps": 0, "newton_iterations": 0, "closed_form": True}
    # the base load itself may already need more than a limit (first order): not held
    base_torque_ok = torque is None or torque[0] > 0
    if not bool(lim["base_ok"]) or not base_torque_ok:
        alpha, mode, contact = 0.0, "base_load_not_held", None
        if bool(lim["base_ok"]) and torque is not None:
            diagnostics["base_load_failure"] = "torque_limit"
            joint = grasp.hand.joint_names[torque[1]]
    else:
        alpha = float(lim["alpha"][0])
        k = int(lim["contact"][0])
        contact = grasp.contacts[k].finger
        mode = "separation" if bool(lim["separation"][0]) else "slip"
        if torque is not None and torque[0] < alpha:
            alpha, mode, contact = torque[0], "torque_limit", None
            joint = grasp.hand.joint_names[torque[1]]
            tau = torque[2][torque[1]] + alpha * torque[3][torque[1]]
            diagnostics["torque_limit"] = {
                "joint": joint,
                "torque": float(tau),
                "limit": float(torque_limits(grasp)[torque[1]]),
                "deflection": float(tau / grasp.gains[torque[1]]),
            }
        if not np.isfinite(alpha) or alpha > alpha_limit:
            alpha, mode, contact, joint = alpha_limit, "search_limit", None, None
            diagnostics.pop("torque_limit", None)
    phi = lim["phi_base"] + alpha * lim["phi_dir"][0]
    dx = alpha * lim["dx_dir"][0]
    # joint deflection, first order: Kq dq = −J_cᵀ Δφ
    jc = grasp.hand_jacobian()
    dphi = phi - grasp.preload_vector()
    dq = -(jc.T @ dphi) / grasp.gains
    if "dq_dir" in lim:  # rolling tips: the joints from the full first-order system
        dq = lim["dq_base"] + alpha * lim["dq_dir"][0]
    q = grasp.hand.from_tangent(grasp.hand.to_tangent(grasp.q) + dq)
    pose = grasp.pose.moved(basis @ (lim["dx_base"] + dx)).matrix()
    energy = 0.5 * alpha**2 * float(d @ lim["dx_dir"][0])
    if grasp.has_soft_contacts:  # forces (n, 3) and the pads' moments [N·m]
        forces, moments = split_components(phi, is_soft(grasp.contacts))
        phi = forces.ravel()
        diagnostics["contact_moments"] = moments.tolist()
    return StabilityResult(
        alpha_max=alpha,
        direction=d,
        wrench=alpha * d,
        base_load=basis.T @ grasp.base_load,
        displacement=dx,
        pose=pose,
        q=q,
        contact_forces=phi.reshape(n, m),
        energy=energy,
        limiting_contact=contact,
        limiting_joint=joint,
        mode=mode,  # type: ignore[arg-type]
        method="linear",
        diagnostics=diagnostics,
    )


def _torque_limit(grasp: Grasp, lim: dict[str, Array]) -> tuple[float, int, Array, Array] | None:
    """First α where a servo torque reaches its limit, first order (issue 15).

    The servo torque is affine in α, ``τ(α) = τ_b + α τ_d`` with ``τ = τ₀ − Kq dq``
    (``τ₀ = J_cᵀ φ₀``; without rolling tips ``dq = −Kq⁻¹ J_cᵀ Δφ``, so ``τ = J_cᵀ φ``), and
    each limit ``|τ_i| <= τ̄_i`` gives α in closed form. Returns (α, dof, τ_b, τ_d), or None
    when no moving joint has a limit.
    """
    limits = torque_limits(grasp)
    moving = np.array(sorted({i for f in grasp.fingers for i in grasp.hand.finger(f).v_indices}))
    idx = limited_joints(limits, moving.astype(np.intp))
    if idx.size == 0:
        return None
    kq = np.asarray(grasp.gains, dtype=float)
    jc = grasp.hand_jacobian()
    tau0 = jc.T @ grasp.preload_vector()
    if "dq_dir" in lim:  # rolling tips: the joints from the full first-order system
        dq_b, dq_d = lim["dq_base"], lim["dq_dir"][0]
    else:
        dq_b = -(jc.T @ (lim["phi_base"] - grasp.preload_vector())) / kq
        dq_d = -(jc.T @ lim["phi_dir"][0]) / kq
    tau_b = tau0 - kq * dq_b
    tau_d = -kq * dq_d
    lo = limits[idx]
    zero = np.zeros(idx.size)
    up = _first_root(lo - tau_b[idx], -tau_d[idx], zero)  # τ <= τ̄
    down = _first_root(lo + tau_b[idx], tau_d[idx], zero)  # τ >= −τ̄
    roots = np.minimum(up, down)
    j = int(np.argmin(roots))
    return float(roots[j]), int(idx[j]), tau_b, tau_d
