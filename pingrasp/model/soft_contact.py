"""Soft-finger contacts (3D): the first-order model with a torsional moment per contact.

A soft-finger contact transmits, besides the force ``(f_t1, f_t2, f_n)``, a moment ``m_n``
about the contact normal (SynGrasp's contact type 2, GraspIt!'s soft contacts, MuJoCo's
``condim = 4``). Per contact, in the contact frame C_k (docs/model.md, "Soft-finger
contacts"):

- grasp map block ``G_k = [[R_k, 0], [[r_k]× R_k, n_k]]`` (6 × 4): the wrench of
  ``(f_t1, f_t2, f_n, m_n)`` on the object about its origin, world axes;
- hand Jacobian rows ``J_c,k = [R_kᵀ J_v,k ; n_kᵀ J_w,k]`` (4 × nv): the contact point's
  velocity in contact axes and the tip's angular velocity about the normal;
- compliance ``diag(cs_t1, cs_t2, cs_n, c_τ)``, ``c_τ`` the torsional compliance of the
  pad [rad/(N·m)]; ``Kc = (Cs + J_c Cq J_cᵀ)⁻¹`` (4n × 4n), ``Ko = G Kc Gᵀ``;
- friction limit: the elliptic coupled cone ``‖f_t‖²/μ² + m_n²/γ² ≤ f_n²`` with ``γ`` [m]
  the torsional friction coefficient (the largest moment per unit normal force), the
  limit surface approximation of Howe and Cutkosky (1996), "Practical force-motion models
  for sliding manipulation", IJRR 15(6). Its margin is ``μ f_n − ‖(f_t, (μ/γ) m_n)‖``.

This module is the soft-finger algebra and its closed-form (linear) limit; the exact
equilibrium and incremental solvers and the grasp file do not take soft contacts yet.
A contact with ``c_τ → ∞`` transmits no moment: the point contact.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import null_space

from ..exceptions import InputError
from .grasp import Grasp
from .spatial import skew
from .stiffness import saddle_solve

Array = NDArray[np.float64]


def _check_spatial(grasp: Grasp) -> None:
    if grasp.space.is_planar:
        raise InputError(
            "contacts.model",
            "a soft-finger contact needs a spatial grasp: in the plane the moment about the "
            "contact normal is out of the plane (use space = 'spatial' or point contacts)",
        )
    if grasp.space.n_object != 6:
        raise InputError("object_dofs", "soft-finger contacts: all six object motions free")


def _per_contact(value: ArrayLike, n: int, field: str, positive: bool) -> Array:
    arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    bad = ~np.isfinite(arr) | (arr <= 0 if positive else arr < 0)
    if np.any(bad):
        what = "> 0" if positive else ">= 0"
        raise InputError(field, f"expected finite values {what}, got {arr.tolist()}")
    return arr


def soft_grasp_map(grasp: Grasp) -> Array:
    """Grasp map of soft-finger contacts, shape (6, 4n), components (t1, t2, n, m_n).

    Raises:
        InputError: a planar grasp (soft fingers are 3D only).
    """
    _check_spatial(grasp)
    frames = grasp.contact_frames()
    arms = grasp.contact_points() - grasp.pose.position
    blocks = []
    for rot, arm in zip(frames, arms, strict=True):
        block = np.zeros((6, 4))
        block[:3, :3] = rot
        block[3:, :3] = skew(arm) @ rot
        block[3:, 3] = rot[:, 2]
        blocks.append(block)
    return np.hstack(blocks)


def soft_hand_jacobian(grasp: Grasp) -> Array:
    """Hand Jacobian of soft-finger contacts ``[Rᵀ J_v ; nᵀ J_w]`` per contact, (4n, nv)."""
    _check_spatial(grasp)
    rows = []
    frames = grasp.contact_frames()
    for rot, c in zip(frames, grasp.contacts, strict=True):
        _, jv, jw = grasp.hand.point_jacobians(grasp.q, grasp.hand.finger(c.finger), c.local_point)
        rows.append(np.vstack([rot.T @ jv, rot[:, 2] @ jw]))
    return np.vstack(rows)


def soft_contact_compliance(grasp: Grasp, torsion_compliance: ArrayLike) -> Array:
    """``C = Cs + J_c Cq J_cᵀ`` with the torsional compliances, shape (4n, 4n).

    Args:
        grasp: a spatial grasp.
        torsion_compliance: ``c_τ`` [rad/(N·m)], one or one per contact, >= 0.
    """
    n = grasp.n_contacts
    ctor = _per_contact(torsion_compliance, n, "torsion_compliance", positive=False)
    cs = np.concatenate([np.append(c.compliance, ctor[k]) for k, c in enumerate(grasp.contacts)])
    jc = soft_hand_jacobian(grasp)
    return np.asarray(np.diag(cs) + jc @ np.diag(1.0 / np.asarray(grasp.gains)) @ jc.T)


def soft_object_stiffness(grasp: Grasp, torsion_compliance: ArrayLike) -> Array:
    """``Ko = G Kc Gᵀ`` of soft-finger contacts, shape (6, 6) (x, y, z, rx, ry, rz).

    Raises:
        InputError: a planar grasp, or a singular contact compliance (rigid pads on
            fingers that cannot move that way).
    """
    g = soft_grasp_map(grasp)
    c = soft_contact_compliance(grasp, torsion_compliance)
    try:
        kc = np.linalg.inv(c)
    except np.linalg.LinAlgError:
        raise InputError(
            "torsion_compliance",
            "the soft-finger contact compliance is singular: give the pads a torsional "
            "compliance or fingers that can turn about the normals",
        ) from None
    return np.asarray(g @ kc @ g.T)


def soft_internal_force_basis(grasp: Grasp, rtol: float = 1e-10) -> Array:
    """Orthonormal basis of null(G) for soft-finger contacts, shape (4n, k), k = 4n − rank."""
    return np.asarray(null_space(soft_grasp_map(grasp), rcond=rtol))


def soft_friction_margin(phi: ArrayLike, mu: ArrayLike, torsion_mu: ArrayLike) -> Array:
    """Elliptic-cone margin ``μ f_n − ‖(f_t, (μ/γ) m_n)‖`` [N] per contact (>= 0 holds).

    Args:
        phi: contact wrenches ``(t1, t2, n, m_n)`` [N, N·m], shape (n, 4).
        mu: friction coefficient(s), scalar or (n,).
        torsion_mu: torsional friction coefficient(s) γ [m], scalar or (n,), > 0.
    """
    f = np.atleast_2d(np.asarray(phi, dtype=float))
    if f.shape[1] != 4:
        raise InputError("phi", f"expected shape (n, 4): (t1, t2, n, m_n), got {f.shape}")
    n = f.shape[0]
    mu_a = _per_contact(mu, n, "mu", positive=True)
    gam = _per_contact(torsion_mu, n, "torsion_mu", positive=True)
    scaled = np.column_stack([f[:, :2], (mu_a / gam) * f[:, 3]])
    return np.asarray(mu_a * f[:, 2] - np.linalg.norm(scaled, axis=1))


def soft_linear_limit(
    grasp: Grasp,
    direction: ArrayLike,
    torsion_mu: ArrayLike,
    torsion_compliance: ArrayLike,
    preload_moments: ArrayLike = 0.0,
) -> tuple[float, int, Array]:
    """Closed-form limit of the first-order model with soft-finger contacts.

    ``dX = Co W`` and ``φ = φ₀ + Δφ`` from the saddle-point system with the 6 × 4n grasp
    map, ``W = W₀ + α d`` (the grasp's base load ``W₀``); the first α >= 0 where some
    contact leaves its elliptic cone (a quadratic per contact, as the exact cone of
    :mod:`pingrasp.stability.linear`).

    Args:
        grasp: a spatial grasp (its preload gives φ₀'s forces).
        direction: unit world wrench direction (f, m), shape (6,).
        torsion_mu: γ [m], one or one per contact.
        torsion_compliance: c_τ [rad/(N·m)], one or one per contact.
        preload_moments: internal moments about the normals at rest [N·m] (0 by default;
            with the forces they must be internal).

    Returns:
        ``(alpha_max [N], limiting contact index, contact wrenches at the limit (n, 4))``;
        ``alpha_max`` is inf when no cone is ever left, 0 when the base load is not held.
    """
    n = grasp.n_contacts
    g = soft_grasp_map(grasp)
    c = soft_contact_compliance(grasp, torsion_compliance)
    m0 = np.broadcast_to(np.asarray(preload_moments, dtype=float), (n,))
    phi0 = np.concatenate([np.append(ct.preload, m0[k]) for k, ct in enumerate(grasp.contacts)])
    if np.linalg.norm(g @ phi0) > 1e-9 * max(float(np.linalg.norm(phi0)), 1.0):
        raise InputError("preload_moments", "the soft-finger preload is not internal (G φ₀ ≠ 0)")
    d = np.asarray(direction, dtype=float)
    _, dphi_base = saddle_solve(g, c, grasp.base_load[None, :])
    _, dphi_dir = saddle_solve(g, c, d[None, :])
    fb = (phi0 + dphi_base[0]).reshape(n, 4)
    fd = dphi_dir[0].reshape(n, 4)
    mu = np.array([ct.mu for ct in grasp.contacts])
    gam = _per_contact(torsion_mu, n, "torsion_mu", positive=True)
    if np.any(soft_friction_margin(fb, mu, gam) < 0):
        return 0.0, int(np.argmin(soft_friction_margin(fb, mu, gam))), fb
    # μ² f_n² − ‖(f_t, (μ/γ) m)‖² = a + b α + c α², with f_n >= 0 on the way
    scale = np.column_stack([np.ones((n, 2)), (mu / gam)[:, None]])
    tb = np.column_stack([fb[:, :2], fb[:, 3:]]) * scale
    td = np.column_stack([fd[:, :2], fd[:, 3:]]) * scale
    a = (mu * fb[:, 2]) ** 2 - np.sum(tb**2, axis=1)
    b = 2 * (mu**2 * fb[:, 2] * fd[:, 2] - np.sum(tb * td, axis=1))
    cc = (mu * fd[:, 2]) ** 2 - np.sum(td**2, axis=1)
    roots = np.full(n, np.inf)
    for k in range(n):
        cands = np.roots([cc[k], b[k], a[k]]) if abs(cc[k]) > 1e-300 else np.roots([b[k], a[k]])
        real = [float(x.real) for x in np.atleast_1d(cands) if abs(x.imag) < 1e-12 and x.real > 0]
        sep = -fb[k, 2] / fd[k, 2] if fd[k, 2] < 0 else np.inf  # f_n reaches 0
        roots[k] = min([*real, sep]) if real else sep
    k = int(np.argmin(roots))
    alpha = float(roots[k])
    at = fb + (alpha if np.isfinite(alpha) else 0.0) * fd
    return alpha, k, at
