"""Compliance and stiffness of a compliant grasp (the paper's Eq. 16-17, docs/model.md).

``Kc = (Cs + J_c Cq J_cᵀ)⁻¹`` (contact stiffness) and ``Ko = G Kc Gᵀ`` (object stiffness),
computed with Cholesky solves. When ``Cs = 0`` and ``J_c Cq J_cᵀ`` is singular (a fingertip
that cannot move in some direction is rigid there), ``Kc`` does not exist but the grasp may
still be well defined: :func:`object_compliance` solves the saddle-point system
``[[0, G], [Gᵀ, C]]`` instead, which needs no inverse of ``C``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import LinAlgError, cho_factor, cho_solve, null_space

from ..exceptions import DegenerateGraspError, InputError

Array = NDArray[np.float64]


def joint_compliance(gains: ArrayLike) -> Array:
    """Servo compliance ``Cq = diag(1 / kp)``, shape (nv, nv).

    Args:
        gains: joint servo gains kp, shape (nv,) [N·m/rad for revolute, N/m for prismatic].

    Raises:
        InputError: a gain is not finite and positive.
    """
    kp = np.asarray(gains, dtype=float)
    if kp.ndim != 1 or not np.all(np.isfinite(kp)) or np.any(kp <= 0):
        raise InputError("gains", f"expected finite positive joint gains, got {kp}")
    return np.diag(1.0 / kp)


def contact_compliance_matrix(compliances: ArrayLike) -> Array:
    """``Cs = blockdiag(diag(cs_k))`` from per-contact compliances, shape (n m, n m).

    Args:
        compliances: shape (n, m): each contact's compliance in its frame's kept components
            [m/N] (planar ``(cs_t, cs_n)``, spatial ``(cs_t1, cs_t2, cs_n)``); 0 = rigid.
    """
    cs = np.asarray(compliances, dtype=float)
    if cs.ndim != 2 or not np.all(np.isfinite(cs)) or np.any(cs < 0):
        raise InputError("compliance", f"expected finite non-negative compliances, got {cs}")
    return np.diag(cs.ravel())


def contact_compliance(jc: Array, cq: Array, cs: Array) -> Array:
    """Total contact compliance ``C = Cs + J_c Cq J_cᵀ``, shape (n m, n m) [m/N].

    (Stacked ``jc`` (k, n m, nv): one ``C`` per grasp, the same operations.)
    """
    c = cs + jc @ cq @ jc.swapaxes(-1, -2)
    return np.asarray(0.5 * (c + c.swapaxes(-1, -2)))


def contact_stiffness(jc: Array, cq: Array, cs: Array) -> Array:
    """Contact stiffness ``Kc = (Cs + J_c Cq J_cᵀ)⁻¹``, shape (n m, n m) [N/m].

    Args:
        jc: hand Jacobian in contact components, shape (n m, nv).
        cq: joint compliance, shape (nv, nv).
        cs: fingertip compliance, shape (n m, n m).

    Raises:
        DegenerateGraspError: ``C`` is singular (rigid fingertips whose finger cannot move
            in some contact direction: a stretched finger, or a direction the joints do not
            reach); the message names the contact components concerned.
    """
    c = contact_compliance(jc, cq, cs)
    try:
        factor = cho_factor(c)
        eigmin = float(np.min(np.linalg.eigvalsh(c)))
        if eigmin <= 1e-12 * max(float(np.max(np.abs(np.diag(c)))), 1e-300):
            raise LinAlgError
    except LinAlgError:
        rigid = null_space(c, rcond=1e-10)
        raise DegenerateGraspError(
            "stiffness: the contact compliance Cs + J Cq Jᵀ is singular: "
            f"{rigid.shape[1]} contact direction(s) are rigid (Cs = 0 and the finger cannot "
            "move there); give those fingertips a compliance or use the equilibrium solver",
            motions=rigid.T,
        ) from None
    return np.asarray(cho_solve(factor, np.eye(c.shape[0])))


def object_stiffness(grasp_matrix: Array, kc: Array) -> Array:
    """Object stiffness ``Ko = G Kc Gᵀ``, shape (n_object, n_object), symmetrised."""
    ko = grasp_matrix @ kc @ grasp_matrix.T
    return np.asarray(0.5 * (ko + ko.T))


def unresisted_motions(grasp_matrix: Array, rtol: float = 1e-9) -> Array:
    """Object motions that move no contact point in a constrained direction: null(Gᵀ).

    Returns:
        Orthonormal basis, one motion per row, shape (k, n_object); k = 0 when every motion
        is resisted.
    """
    g = np.asarray(grasp_matrix, dtype=float)
    return np.asarray(null_space(g.T, rcond=rtol).T)


def saddle_solve(grasp_matrix: Array, c: Array, wrenches: Array) -> tuple[Array, Array]:
    """First-order response to external wrenches, without inverting ``C``.

    Solves ``[[0, G], [Gᵀ, C]] [dX; Δφ] = [−W; 0]`` (equilibrium ``G Δφ + W = 0`` and
    compatibility ``Gᵀ dX + C Δφ = 0``), so that ``dX = Ko⁻¹ W`` and
    ``Δφ = −Kc Gᵀ dX`` whenever ``Kc`` exists, and rigid directions (``C`` singular) are
    handled too. Statically indeterminate force components get the minimum-norm answer.

    Args:
        grasp_matrix: G, shape (mo, nf).
        c: contact compliance ``Cs + J_c Cq J_cᵀ``, shape (nf, nf) [m/N].
        wrenches: external wrenches, one per row, shape (k, mo).

    Returns:
        ``(dX, Δφ)``: object displacements (k, mo) and contact-force changes (k, nf).

    Raises:
        DegenerateGraspError: the system is singular (an unresisted object motion).
    """
    g = np.asarray(grasp_matrix, dtype=float)
    mo, nf = g.shape
    w = np.atleast_2d(np.asarray(wrenches, dtype=float))
    kkt = np.block([[np.zeros((mo, mo)), g], [g.T, c]])
    rhs = np.vstack([-w.T, np.zeros((nf, w.shape[0]))])
    try:
        sol = np.linalg.solve(kkt, rhs)
    except np.linalg.LinAlgError:
        sol = np.linalg.lstsq(kkt, rhs, rcond=1e-12)[0]
        residual = np.linalg.norm(kkt @ sol - rhs)
        if residual > 1e-8 * max(1.0, float(np.linalg.norm(rhs))):
            raise DegenerateGraspError(
                "stiffness: the grasp's saddle-point system [[0, G], [Gᵀ, C]] is singular"
            ) from None
    return np.asarray(sol[:mo].T), np.asarray(sol[mo:].T)


def object_compliance(grasp_matrix: Array, c: Array) -> Array:
    """Object compliance ``Co`` with ``dX = Co W``, shape (n_object, n_object).

    Uses :func:`saddle_solve` with unit wrenches (so ``C`` may be singular). Equals
    ``Ko⁻¹`` when Ko exists.
    """
    mo = np.asarray(grasp_matrix).shape[0]
    co = saddle_solve(grasp_matrix, c, np.eye(mo))[0].T
    return np.asarray(0.5 * (co + co.T))
