"""Point contacts with friction: contact frames, grasp maps, friction cones, internal forces.

Conventions (docs/model.md): the contact normal ``n`` points **into** the object; the contact
frame is ``(t1, t2, n)``, right-handed; contact forces are the forces the fingers apply to
the object, in contact-frame components. Object wrenches are ``(f, m)`` with the moment about
the object origin, world axes.

Planar grasps use the same 3D objects restricted to the world x-y plane (:class:`Space`):
object motions ``(x, y, θz)``, contact components ``(t, n)`` with ``t = Rz(+90°) n`` (which is
the ``t1`` of :func:`contact_frame` for an in-plane normal, ``t2 = +z``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import null_space

from ..exceptions import InputError
from .spatial import safe_unit

Array = NDArray[np.float64]
ConeModel = Literal["exact", "pyramid"]

#: Names of the six object motion / wrench components, in order.
DOF_NAMES = ("x", "y", "z", "rx", "ry", "rz")


def contact_frame(normal: ArrayLike) -> Array:
    """Right-handed contact frame ``(t1, t2, n)`` for an inward unit normal, shape (3, 3).

    ``t1 = normalize(ez × n)`` (for an in-plane normal: ``Rz(+90°) n``, and then
    ``t2 = +z``); when ``n`` is along ±z, ``t1 = normalize(ey × n)``.

    Args:
        normal: inward surface normal, shape (3,), any frame (the result is in that frame).

    Returns:
        The rotation whose columns are ``t1, t2, n``.
    """
    n = np.asarray(normal, dtype=float)
    unit = safe_unit(n)  # scaled first: no overflow to a zero normal
    if unit is None:
        raise InputError("normal", f"expected a non-zero finite 3-vector, got {n}")
    n = unit
    t1 = np.cross([0.0, 0.0, 1.0], n)
    if np.linalg.norm(t1) < 1e-9:
        t1 = np.cross([0.0, 1.0, 0.0], n)
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    return np.column_stack([t1, t2, n])


@dataclass(frozen=True)
class Space:
    """Which object motions and contact-force components a grasp analysis uses.

    Attributes:
        object_dofs: indices into ``(x, y, z, rx, ry, rz)`` of the object motions that are
            free (the others are held fixed); planar: ``(0, 1, 5)``.
        contact_components: indices into ``(t1, t2, n)`` of the contact-force components;
            planar: ``(0, 2)`` i.e. ``(t, n)``; spatial: ``(0, 1, 2)``.
    """

    object_dofs: tuple[int, ...]
    contact_components: tuple[int, ...]

    @classmethod
    def planar(cls) -> Space:
        """The world x-y plane: motions (x, y, θz), contact forces (t, n)."""
        return cls((0, 1, 5), (0, 2))

    @classmethod
    def spatial(cls, object_dofs: tuple[int, ...] = (0, 1, 2, 3, 4, 5)) -> Space:
        """Full 3D point contacts; optionally hold some object motions fixed."""
        dofs = tuple(sorted(set(object_dofs)))
        if not dofs or any(d not in range(6) for d in dofs):
            raise InputError("object_dofs", f"expected indices in 0..5, got {object_dofs}")
        return cls(dofs, (0, 1, 2))

    @property
    def is_planar(self) -> bool:
        """True for the planar space (two contact components)."""
        return self.contact_components == (0, 2)

    @property
    def n_object(self) -> int:
        """Number of free object motions (size of a wrench / displacement)."""
        return len(self.object_dofs)

    @property
    def n_components(self) -> int:
        """Number of force components per contact (2 planar, 3 spatial)."""
        return len(self.contact_components)

    @property
    def object_basis(self) -> Array:
        """``B`` mapping reduced object motions to 6D twists, shape (6, n_object)."""
        return np.eye(6)[:, list(self.object_dofs)]

    @property
    def component_basis(self) -> Array:
        """``S`` selecting contact components from ``(t1, t2, n)``, shape (3, n_components)."""
        return np.eye(3)[:, list(self.contact_components)]

    @property
    def dof_names(self) -> tuple[str, ...]:
        """Names of the free object motions, e.g. ``("x", "y", "rz")``."""
        return tuple(DOF_NAMES[i] for i in self.object_dofs)

    def embed_wrench(self, w: ArrayLike, field: str = "wrench") -> Array:
        """A reduced wrench (n_object,) as a 6D world wrench (f, m) (zeros elsewhere)."""
        arr = np.asarray(w, dtype=float)
        if arr.shape == (6,):
            return arr.copy()
        if arr.shape != (self.n_object,):
            raise InputError(
                field, f"expected {self.n_object} components {self.dof_names} or 6, got {arr.shape}"
            )
        return self.object_basis @ arr


def grasp_map_blocks(points: Array, frames: Array, origin: Array) -> Array:
    """Full grasp-map blocks ``G_k = [R_k ; [r_k]× R_k]`` for each contact, shape (n, 6, 3).

    Args:
        points: contact points, world [m], shape (n, 3).
        frames: contact frames ``(t1, t2, n)`` in world axes, shape (n, 3, 3).
        origin: object origin, world [m], shape (3,).
    """
    arms = np.asarray(points, float) - np.asarray(origin, float)
    rot = np.asarray(frames, float)
    top = rot
    bottom = np.cross(arms[:, :, None], rot, axis=1)  # r × (each column)
    return np.concatenate([top, bottom], axis=1)


def grasp_map(points: Array, frames: Array, origin: Array, space: Space) -> Array:
    """Grasp map G (object wrench from contact forces), shape (n_object, n * n_components).

    ``G φ`` is the wrench (about the object origin, world axes) that contact forces ``φ``
    (contact-frame components, stacked per contact) apply to the object. Planar: (3, 2n);
    spatial: (6, 3n).

    Args:
        points: contact points, world [m], shape (n, 3).
        frames: contact frames in world axes, shape (n, 3, 3).
        origin: object origin, world [m], shape (3,).
        space: the motions / components kept.

    Stacked inputs (points (k, n, 3), frames (k, n, 3, 3), origins (k, 3)) give k maps,
    shape (k, n_object, n * n_components), each the same bits as alone.
    """
    # only the kept rows of [R_k ; [r_k]× R_k] (grasp_map_blocks), each moment row with
    # the products and difference np.cross rounds: the same bits (issue 12: Algorithm 1
    # builds G at every step); leading dimensions: one map per grasp, elementwise
    origin = np.asarray(origin, float)
    a = np.asarray(points, float) - origin[..., None, :]  # (..., n, 3)
    b = np.asarray(frames, float)[..., list(space.contact_components)]  # (..., n, 3, m)
    a0, a1, a2 = a[..., 0, None], a[..., 1, None], a[..., 2, None]
    rows = []
    for dof in space.object_dofs:
        if dof < 3:
            rows.append(b[..., dof, :])
        elif dof == 3:
            rows.append(a1 * b[..., 2, :] - a2 * b[..., 1, :])
        elif dof == 4:
            rows.append(a2 * b[..., 0, :] - a0 * b[..., 2, :])
        else:
            rows.append(a0 * b[..., 1, :] - a1 * b[..., 0, :])
    out = np.stack(rows, axis=-3)  # (..., rows, n, m)
    return out.reshape(*out.shape[:-2], -1)


def friction_margin(
    phi: ArrayLike, mu: ArrayLike, cone: ConeModel = "exact", facets: int = 4
) -> Array:
    """Friction-cone margin of each contact [N]; >= 0 inside the cone.

    Exact cone: ``μ φ_n − ‖φ_t‖``. Pyramid: the inscribed pyramid with ``facets`` faces,
    ``min_j (μ cos(π/m) φ_n − u_jᵀ φ_t)``; in the plane both are ``μ φ_n − |φ_t|``.
    A non-negative margin implies ``φ_n >= 0`` (no separation).

    Args:
        phi: contact forces, shape (n, 2) planar ``(t, n)`` or (n, 3) ``(t1, t2, n)``.
        mu: friction coefficient(s), scalar or shape (n,).
        cone: ``"exact"`` (default) or ``"pyramid"``.
        facets: number of pyramid faces (>= 3).

    Returns:
        Margins, shape (n,).
    """
    f = np.atleast_2d(np.asarray(phi, dtype=float))
    if f.ndim != 2 or f.shape[1] not in (2, 3):
        raise InputError("phi", f"expected shape (n, 2) or (n, 3) [N], got {f.shape}")
    if cone not in ("exact", "pyramid"):
        raise InputError("cone", f"expected 'exact' or 'pyramid', got {cone!r}")
    mu_arr = np.broadcast_to(np.asarray(mu, dtype=float), (f.shape[0],))
    fn = f[:, -1]
    ft = f[:, :-1]
    if cone == "exact" or ft.shape[1] == 1:
        return np.asarray(mu_arr * fn - np.linalg.norm(ft, axis=1))
    if facets < 3:
        raise InputError("facets", f"expected >= 3 pyramid faces, got {facets}")
    ang = 2 * np.pi * (np.arange(facets) + 0.5) / facets
    u = np.column_stack([np.cos(ang), np.sin(ang)])
    return np.asarray(
        np.min(mu_arr[:, None] * np.cos(np.pi / facets) * fn[:, None] - ft @ u.T, axis=1)
    )


def internal_force_basis(grasp_matrix: Array, rtol: float = 1e-10) -> Array:
    """Orthonormal basis of null(G), the internal forces, shape (n * n_components, k)."""
    return np.asarray(null_space(np.asarray(grasp_matrix, float), rcond=rtol))


def internal_force_residual(grasp_matrix: Array, phi: ArrayLike, length: float) -> float:
    """Relative size of the net wrench of contact forces ``phi``: ``‖G φ‖ / (‖φ‖ (1 + L))``.

    ``length`` [m] scales moments so that forces and moments weigh alike (use the largest
    contact lever arm). 0 for an exactly internal force.
    """
    f = np.asarray(phi, dtype=float).ravel()
    scale = max(float(np.linalg.norm(f)) * (1.0 + length), 1e-300)
    return float(np.linalg.norm(np.asarray(grasp_matrix) @ f) / scale)


def describe_twist(twist: ArrayLike, origin: ArrayLike) -> str:
    """Plain-words description of a 6D object twist (linear first, world axes).

    A rotation is described by its axis and a point on the axis, a translation by its
    direction. ``origin`` is the object origin the twist's linear part refers to [m].
    """
    t = np.asarray(twist, dtype=float)
    v, w = t[:3], t[3:]
    o = np.asarray(origin, dtype=float)
    if np.linalg.norm(w) > 1e-9 * max(1.0, float(np.linalg.norm(v))):
        axis = w / np.linalg.norm(w)
        point = o + np.cross(w, v) / float(w @ w)
        pitch = float(w @ v) / float(w @ w)
        extra = f" with pitch {pitch:.3g} m/rad" if abs(pitch) > 1e-9 else ""
        return (
            f"rotation about axis {np.round(axis, 4).tolist()} through point "
            f"{np.round(point, 4).tolist()}{extra}"
        )
    d = v / max(float(np.linalg.norm(v)), 1e-300)
    return f"translation along {np.round(d, 4).tolist()}"
