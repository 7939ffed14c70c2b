"""Soft-finger contacts (3D): the contact model with a torsional moment per contact.

A soft-finger contact transmits, besides the force ``(f_t1, f_t2, f_n)``, a moment ``m_n``
about the contact normal (SynGrasp's contact type 2, GraspIt!'s soft contacts, MuJoCo's
``condim = 4``). Per contact, in the contact frame C_k (docs/model.md, "Soft-finger
contacts"):

- grasp map block ``G_k = [[R_k, 0], [[r_k]× R_k, n_k]]`` (6 × 4): the wrench of
  ``(f_t1, f_t2, f_n, m_n)`` on the object about its origin, world axes;
- hand Jacobian rows ``J_c,k = [R_kᵀ J_v,k ; n_kᵀ J_w,k]`` (4 × nv): the contact point's
  velocity in contact axes and the tip's angular velocity about the normal;
- compliance ``diag(cs_t1, cs_t2, cs_n, c_τ)``, ``c_τ`` the torsional compliance of the
  pad [rad/(N·m)]; ``Kc = (Cs + J_c Cq J_cᵀ)⁻¹``, ``Ko = G Kc Gᵀ``;
- friction limit: the elliptic coupled cone ``‖f_t‖²/μ² + m_n²/γ² ≤ f_n²`` with ``γ`` [m]
  the torsional friction coefficient (the largest moment per unit normal force), the
  limit surface approximation of Howe and Cutkosky (1996), "Practical force-motion models
  for sliding manipulation", IJRR 15(6). Its margin is ``μ f_n − ‖(f_t, (μ/γ) m_n)‖``.

A :class:`~pingrasp.model.grasp.Contact` with ``model = "soft"`` carries ``γ``, ``c_τ`` and
its preload moment; a :class:`~pingrasp.model.grasp.Grasp` with soft contacts stacks
``(t1, t2, n)`` per point contact and ``(t1, t2, n, m_n)`` per soft one, through the
array-level functions here (``mixed_*``). The functions taking a grasp and a ``c_τ``
(``soft_grasp_map``, ``soft_object_stiffness``, ``soft_linear_limit``, ...) treat every
contact of a point-contact grasp as soft ("what if the pads were soft"). A contact with
``c_τ → ∞`` transmits no moment: the point contact.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import null_space

from ..exceptions import InputError
from .contact import ConeModel, Space, friction_margin
from .spatial import skew
from .stiffness import saddle_solve

if TYPE_CHECKING:
    from .grasp import Contact, Grasp

Array = NDArray[np.float64]

#: The contact models: ``"point"`` (force only) and ``"soft"`` (force and normal moment).
ContactModel = Literal["point", "soft"]
CONTACT_MODELS: tuple[str, ...] = ("point", "soft")
#: Largest torsional friction coefficient γ [m] and torsional compliance c_τ [rad/(N·m)]
#: accepted (a pad is millimetres; a compliance beyond 1e9 is the point contact, say so).
MAX_TORSIONAL_FRICTION = 1e3
MAX_TORSIONAL_COMPLIANCE = 1e9


def check_contact_model(
    where: str,
    model: str,
    torsional_friction: float,
    torsional_compliance: float,
    preload_moment: float,
    tip_radius: float,
    rolling: bool,
) -> None:
    """Validate the contact-model fields of one contact (raises :class:`InputError`).

    Args:
        where: the contact's field path, e.g. ``"contacts[thumb]"``.
        model: ``"point"`` or ``"soft"``.
        torsional_friction: γ [m], > 0 for a soft contact, 0 for a point one.
        torsional_compliance: c_τ [rad/(N·m)], >= 0 (0: rigid in torsion).
        preload_moment: m_n0 [N·m] (0 for a point contact).
        tip_radius: the tip sphere's radius [m].
        rolling: whether the tip sphere rolls.
    """
    if model not in CONTACT_MODELS:
        raise InputError(
            f"{where}.model", f"expected one of {', '.join(CONTACT_MODELS)}, got {model!r}"
        )
    values = {
        "torsional_friction": torsional_friction,
        "torsional_compliance": torsional_compliance,
        "preload_moment": preload_moment,
    }
    for name, value in values.items():
        if not isinstance(value, int | float | np.floating | np.integer) or not np.isfinite(value):
            raise InputError(f"{where}.{name}", f"expected a finite number, got {value!r}")
    if model == "point":
        given = [k for k, v in values.items() if v != 0]
        if given:
            raise InputError(
                f"{where}.{given[0]}",
                f"{given[0]} is for soft-finger contacts; set model = 'soft' or leave it out",
            )
        return
    if not 0 < torsional_friction <= MAX_TORSIONAL_FRICTION:
        raise InputError(
            f"{where}.torsional_friction",
            f"expected a torsional friction coefficient γ in (0, {MAX_TORSIONAL_FRICTION:g}] m "
            f"for a soft contact, got {torsional_friction:g} (a pad without torsional friction "
            "is model = 'point')",
        )
    if not 0 <= torsional_compliance <= MAX_TORSIONAL_COMPLIANCE:
        raise InputError(
            f"{where}.torsional_compliance",
            f"expected a torsional compliance c_τ in [0, {MAX_TORSIONAL_COMPLIANCE:g}] "
            f"rad/(N·m) (0: rigid in torsion), got {torsional_compliance:g}",
        )
    if tip_radius > 0 and rolling:
        raise InputError(
            f"{where}.model",
            "a soft-finger contact on a rolling tip sphere is not modelled (in 3D the pad's "
            "twist about a moving contact point depends on the path); set rolling = false "
            "to keep the contact at a fixed material point of the pad",
        )


def is_soft(contacts: Sequence[Contact]) -> NDArray[np.bool_]:
    """Which contacts are soft fingers, shape (n,)."""
    return np.array([c.model == "soft" for c in contacts], dtype=bool)


def component_offsets(soft: NDArray[np.bool_], m: int = 3) -> NDArray[np.intp]:
    """Start of each contact's components in the stacked vector, shape (n + 1,).

    ``m`` force components per contact, plus one moment per soft contact.
    """
    sizes = m + np.asarray(soft, dtype=int)
    return np.concatenate([[0], np.cumsum(sizes)]).astype(np.intp)


def split_components(flat: ArrayLike, soft: NDArray[np.bool_], m: int = 3) -> tuple[Array, Array]:
    """Stacked contact components as forces (n, m) [N] and normal moments (n,) [N·m].

    Point contacts get a zero moment.
    """
    f = np.asarray(flat, dtype=float).ravel()
    off = component_offsets(soft, m)
    if f.size != off[-1]:
        raise InputError("phi", f"expected {off[-1]} stacked contact components, got {f.size}")
    forces = np.array([f[off[k] : off[k] + m] for k in range(soft.size)]).reshape(soft.size, m)
    moments = np.array([f[off[k] + m] if soft[k] else 0.0 for k in range(soft.size)])
    return forces, moments


def join_components(forces: ArrayLike, moments: ArrayLike, soft: NDArray[np.bool_]) -> Array:
    """The inverse of :func:`split_components`: stacked (t1, t2, n[, m_n]) per contact."""
    f = np.atleast_2d(np.asarray(forces, dtype=float))
    mom = np.broadcast_to(np.asarray(moments, dtype=float), (soft.size,))
    parts = [np.append(f[k], mom[k]) if soft[k] else f[k] for k in range(soft.size)]
    return np.concatenate(parts) if parts else np.zeros(0)


def mixed_grasp_map(
    points: Array, frames: Array, origin: Array, space: Space, soft: NDArray[np.bool_]
) -> Array:
    """Grasp map with 6 × 3 point and 6 × 4 soft blocks, rows of the free motions.

    Args:
        points: contact points, world [m], shape (n, 3).
        frames: contact frames ``(t1, t2, n)`` in world axes, shape (n, 3, 3).
        origin: object origin, world [m], shape (3,).
        space: the object motions kept (spatial).
        soft: which contacts are soft, shape (n,).

    Returns:
        G, shape (n_object, 3n + n_soft).
    """
    arms = np.asarray(points, float) - np.asarray(origin, float)
    cols = []
    for k, (rot, arm) in enumerate(zip(np.asarray(frames, float), arms, strict=True)):
        block = np.zeros((6, 4 if soft[k] else 3))
        block[:3, :3] = rot
        block[3:, :3] = skew(arm) @ rot
        if soft[k]:
            block[3:, 3] = rot[:, 2]
        cols.append(block)
    return np.hstack(cols)[list(space.object_dofs)]


def mixed_hand_jacobian(frames: Array, jv: Array, jw: Array, soft: NDArray[np.bool_]) -> Array:
    """Hand Jacobian ``[Rᵀ J_v]`` per point and ``[Rᵀ J_v ; nᵀ J_w]`` per soft contact.

    Args:
        frames: contact frames in world axes, shape (n, 3, 3).
        jv: contact-point linear-velocity Jacobians, world axes, shape (n, 3, nv).
        jw: tip angular-velocity Jacobians, world axes, shape (n, 3, nv).
        soft: which contacts are soft, shape (n,).

    Returns:
        Shape (3n + n_soft, nv).
    """
    rows = []
    for k, rot in enumerate(np.asarray(frames, float)):
        rows.append(rot.T @ jv[k])
        if soft[k]:
            rows.append((rot[:, 2] @ jw[k])[None, :])
    return np.vstack(rows)


def mixed_compliance(contacts: Sequence[Contact]) -> Array:
    """Fingertip compliance diagonal ``(cs_t1, cs_t2, cs_n[, c_τ])`` stacked, (3n + n_soft,)."""
    parts = [
        np.append(c.compliance, c.torsional_compliance) if c.model == "soft" else c.compliance
        for c in contacts
    ]
    return np.concatenate(parts).astype(float)


def mixed_preload(contacts: Sequence[Contact]) -> Array:
    """Internal forces and pad moments at rest, stacked, shape (3n + n_soft,) [N, N·m]."""
    parts = [
        np.append(c.preload, c.preload_moment) if c.model == "soft" else c.preload for c in contacts
    ]
    return np.concatenate(parts).astype(float)


def mixed_margins(phi: ArrayLike, contacts: Sequence[Contact], cone: ConeModel) -> Array:
    """Cone margins [N] of stacked components: elliptic for soft, ``cone`` for point contacts."""
    soft = is_soft(contacts)
    forces, moments = split_components(phi, soft)
    mu = np.array([c.mu for c in contacts])
    out = friction_margin(forces, mu, cone)
    if np.any(soft):
        gam = np.array([c.torsional_friction for c in contacts])[soft]
        out[soft] = soft_friction_margin(
            np.column_stack([forces[soft], moments[soft]]), mu[soft], gam
        )
    return np.asarray(out)


def cone_coordinates(
    contacts: Sequence[Contact], phi_base: ArrayLike, phi_dir: ArrayLike
) -> tuple[Array, Array]:
    """Stacked contact components as ``(f_t1, f_t2, (μ/γ) m_n, f_n)`` per contact.

    In these coordinates the elliptic cone of a soft contact is the round cone
    ``‖(f_t, (μ/γ) m_n)‖ ≤ μ f_n`` and a point contact's cone is unchanged (third entry 0),
    so the exact-cone formulas of the linear model apply to both.

    Args:
        contacts: the contacts.
        phi_base: stacked components at α = 0, shape (3n + n_soft,).
        phi_dir: their change per unit α, one direction per row, shape (k, 3n + n_soft).

    Returns:
        ``(fb (n, 4), fd (k, n, 4))``.
    """
    soft = is_soft(contacts)
    scale = np.array([c.mu / c.torsional_friction if c.model == "soft" else 0.0 for c in contacts])

    def coords(flat: Array) -> Array:
        forces, moments = split_components(flat, soft)
        return np.column_stack([forces[:, :2], scale * moments, forces[:, 2]])

    fb = coords(np.asarray(phi_base, dtype=float))
    fd = np.array([coords(row) for row in np.atleast_2d(np.asarray(phi_dir, dtype=float))])
    return fb, fd.reshape(-1, soft.size, 4)


def _sphere_directions(facets: int) -> tuple[Array, float]:
    """Unit directions in (t1, t2, m') and the shrink of the polyhedral cone they bound.

    ``facets`` azimuths on each of five latitudes (0, ±30°, ±60°) and the two poles; the
    shrink factor ``cos`` of their covering angle (measured on 20 000 seeded random
    directions, less 1e-3) makes ``u·x <= shrink μ f_n`` for every ``u`` an inscribed
    cone of ``‖x‖ <= μ f_n``.
    """
    dirs = [np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0])]
    for lat in np.deg2rad([-60.0, -30.0, 0.0, 30.0, 60.0]):
        for az in np.arange(facets) * 2 * np.pi / facets:
            dirs.append(np.array([np.cos(lat) * np.cos(az), np.cos(lat) * np.sin(az), np.sin(lat)]))
    u = np.array(dirs)
    probe = np.random.default_rng(0).normal(size=(20000, 3))
    probe /= np.linalg.norm(probe, axis=1, keepdims=True)
    shrink = float(np.min(np.max(probe @ u.T, axis=1))) - 1e-3
    return u, shrink


def inscribed_cone_rows(contacts: Sequence[Contact], facets: int) -> Array:
    """Rows ``a`` with ``a·φ <= 0`` inside the cones, stacked components (point and soft).

    A point contact: ``facets`` faces of a pyramid inscribed in the round cone; a soft
    contact: the faces of :func:`_sphere_directions` in ``(f_t1, f_t2, (μ/γ) m_n)``, a
    polyhedral cone inscribed in the elliptic one.

    Returns:
        Shape (r, 3n + n_soft).
    """
    soft = is_soft(contacts)
    off = component_offsets(soft)
    ang = np.arange(facets) * 2 * np.pi / facets
    flat_dirs = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    flat_shrink = float(np.cos(np.pi / facets))
    round_dirs, round_shrink = _sphere_directions(facets)
    rows = []
    for k, c in enumerate(contacts):
        o = off[k]
        if soft[k]:
            for u in round_dirs:
                row = np.zeros(off[-1])
                row[o : o + 2] = u[:2]
                row[o + 3] = u[2] * c.mu / c.torsional_friction
                row[o + 2] = -c.mu * round_shrink
                rows.append(row)
        else:
            for d in flat_dirs:
                row = np.zeros(off[-1])
                row[o : o + 2] = d
                row[o + 2] = -c.mu * flat_shrink
                rows.append(row)
    return np.array(rows)


def _jacobi(sub: Array) -> Array:
    """Symmetric Jacobi scaling ``1/√diag`` of a PSD matrix (1 where the diagonal is 0)."""
    d = np.diag(sub).astype(float)
    return np.where(d > 0, 1.0 / np.sqrt(np.where(d > 0, d, 1.0)), 1.0)


def scaled_null_rows(sub: Array, active: list[int], size: int, rtol: float) -> Array:
    """Directions x with ``C x = 0`` of a compliance with mixed units, one per row.

    The soft-finger counterpart of the relative test of
    :meth:`pingrasp.model.grasp.Grasp.rigid_contact_directions`: ``C`` is scaled by
    ``D = diag(C)^(-1/2)`` first (its diagonal becomes 1), so a torsional compliance of
    1e9 rad/(N·m) beside fingertip compliances of 1e-3 m/N does not make the forces look
    rigid. Null vectors ``y`` of ``D C D`` give ``x = D y`` (normalised).

    Args:
        sub: the compliance of the active components, shape (a, a).
        active: their indices in the stacked components.
        size: number of stacked components.
        rtol: eigenvalues below ``rtol`` (the scaled diagonal being 1) count as zero.

    Returns:
        Shape (k, size).
    """
    if not active:
        return np.zeros((0, size))
    s = _jacobi(sub)
    scaled = s[:, None] * sub * s[None, :]
    w, v = np.linalg.eigh(0.5 * (scaled + scaled.T))
    null = s[:, None] * v[:, w <= rtol]
    null = null / np.maximum(np.linalg.norm(null, axis=0, keepdims=True), 1e-300)
    out = np.zeros((null.shape[1], size))
    out[:, active] = null.T
    return out


def scaled_null_space(basis: Array, sub: Array, rtol: float) -> Array:
    """Directions of ``span(basis)`` on which the compliance ``sub`` vanishes, as columns.

    ``Nᵀ C N`` (N = ``basis``) scaled by its own Jacobi diagonal (mixed units, see
    :func:`scaled_null_rows`); eigenvalues below ``rtol`` count as zero.

    Returns:
        Shape (a, k).
    """
    reduced = basis.T @ sub @ basis
    s = _jacobi(reduced)
    scaled = s[:, None] * reduced * s[None, :]
    w, v = np.linalg.eigh(0.5 * (scaled + scaled.T))
    y = s[:, None] * v[:, w <= rtol]
    null = basis @ y
    return np.asarray(null / np.maximum(np.linalg.norm(null, axis=0, keepdims=True), 1e-300))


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
