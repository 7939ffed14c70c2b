"""Contact kinematics of a spherical fingertip on the object shapes (docs/model.md, "Rolling").

A fingertip sphere of radius ``r`` and centre ``y`` (object frame) touches a convex shape at
the surface point nearest to its centre. :func:`sphere_contact` returns that point, the
inward normal there, the signed distance of the centre from the surface and the derivative
of the normal with respect to the centre, ``∂n/∂y = −∇²d(y)``: the curvature of the surface
offset by the distance, the term that makes a rolling contact differ from a fixed one. For
a surface with principal curvatures ``κ_i`` the non-zero eigenvalues of ``−∂n/∂y`` are
``κ_i / (1 + κ_i d)`` (a sphere or a disc of radius R: ``1 / (R + d)``; a flat face: 0).

The tip touches (rigid) when ``d = r``; the penetration is ``r − d``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..exceptions import InputError
from .mesh_object import EDGE, FACE, ON_SURFACE, Mesh
from .objects import Box, Cylinder, Disc, Shape, Sphere

Array = NDArray[np.float64]

_PLANE = np.diag([1.0, 1.0, 0.0])
_PLANE_DIAG = np.array([1.0, 1.0, 0.0])
_EYE3 = np.eye(3)


class SphereContact(NamedTuple):
    """Where a sphere centred at ``y`` touches a shape (everything in the object frame o).

    Attributes:
        point: the surface point nearest to the centre [m], shape (3,).
        normal: the unit inward normal there, shape (3,).
        distance: signed distance of the centre from the surface [m] (> 0 outside).
        normal_derivative: ``∂normal/∂y`` [1/m], shape (3, 3), symmetric.
    """

    point: Array
    normal: Array
    distance: float
    normal_derivative: Array


def _radial_derivative(e: Array, rho: float) -> Array:
    """``∂(−e)/∂y`` for ``e`` the in-plane radial unit vector at distance ``rho`` from z."""
    return np.asarray(-(_PLANE - np.outer(e, e)) / rho)


def _gap_derivative(normal: Array, dpoint: Array, distance: float) -> Array:
    """``∂n/∂y`` for ``n = (c(y) − y) / |c(y) − y|`` with ``∂c/∂y = dpoint`` (an edge)."""
    proj = np.eye(3) - np.outer(normal, normal)
    out = proj @ (dpoint - np.eye(3)) / distance
    return np.asarray(0.5 * (out + out.T))


def sphere_contact(shape: Shape, y: Array) -> SphereContact:
    """Contact of a sphere centred at ``y`` (object frame) with ``shape``.

    Args:
        shape: a :class:`Disc` (in the o x-y plane, z ignored), :class:`Sphere`,
            :class:`Cylinder`, :class:`Box` or a mesh (:func:`mesh_sphere_contact`).
        y: the sphere centre in o [m], shape (3,).

    Returns:
        The contact point, inward normal, signed distance and normal derivative.

    Raises:
        InputError: a shape this module does not know, or a centre on the shape's axis or
            centre (where the nearest point is not unique).
    """
    y = np.asarray(y, dtype=float)
    if isinstance(shape, Disc | Sphere):
        v = y * np.array([1.0, 1.0, 0.0]) if isinstance(shape, Disc) else y
        rho = float(np.linalg.norm(v))
        if rho <= 1e-12 * shape.radius:
            raise InputError("tip_radius", "the fingertip centre is at the object's centre")
        e = v / rho
        proj = _PLANE if isinstance(shape, Disc) else np.eye(3)
        dn = -(proj - np.outer(e, e)) / rho
        return SphereContact(shape.radius * e, -e, rho - shape.radius, np.asarray(dn))
    if isinstance(shape, Cylinder):
        half = 0.5 * shape.length
        rho = math.hypot(y[0], y[1])
        point, normal, distance = shape.closest_point(y)
        out_side, out_cap = rho - shape.radius, abs(y[2]) - half
        if out_side > 0.0 and out_cap > 0.0:  # the rim circle
            e = np.array([y[0] / rho, y[1] / rho, 0.0])
            dpoint = shape.radius * (_PLANE - np.outer(e, e)) / rho
            return SphereContact(point, normal, distance, _gap_derivative(normal, dpoint, distance))
        if out_side >= out_cap:  # the side
            if rho <= 1e-12 * shape.radius:
                raise InputError("tip_radius", "the fingertip centre is on the cylinder's axis")
            e = np.array([y[0] / rho, y[1] / rho, 0.0])
            return SphereContact(point, normal, distance, _radial_derivative(e, rho))
        return SphereContact(point, normal, distance, np.zeros((3, 3)))  # a cap (flat)
    if isinstance(shape, Box):
        halves = shape.half_sizes
        point, normal, distance = shape.closest_point(y)
        clipped = np.abs(y) > halves
        if distance > 0.0 and int(np.count_nonzero(clipped)) > 1:  # an edge or a corner
            dpoint = np.diag((~clipped).astype(float))
            return SphereContact(point, normal, distance, _gap_derivative(normal, dpoint, distance))
        return SphereContact(point, normal, distance, np.zeros((3, 3)))  # a face (flat)
    if isinstance(shape, Mesh):
        return mesh_sphere_contact(shape, y)
    raise InputError("object.shape", f"rolling fingertips on a {shape.name} are not supported")


def mesh_sphere_contact(mesh: Mesh, y: Array) -> SphereContact:
    """Contact of a sphere centred at ``y`` (object frame, outside) with a mesh object.

    The nearest feature decides the derivative (docs/model.md, "Mesh objects"): inside a
    face the surface is flat (``∂n/∂y = 0``); on an edge of unit direction ``e`` the
    nearest point slides along the edge (``∂c/∂y = e eᵀ``); at a vertex it stays
    (``∂c/∂y = 0``); both give ``∂n/∂y`` by :func:`_gap_derivative`.

    A centre inside the object (a corrector iterate) gets the same formulas with the
    signed distance (the normal ``(y − c)/|y − c|`` then points inward from the surface).

    Raises:
        InputError: the centre is on an edge or a vertex of the surface (its normal is not
            defined there; a rolling tip of radius r > 0 is never there).
    """
    feature = mesh.nearest(y)
    if feature.kind == FACE:
        return SphereContact(feature.point, feature.normal, feature.distance, np.zeros((3, 3)))
    if abs(feature.distance) <= ON_SURFACE * mesh.bounding_radius:
        raise InputError("tip_radius", "the fingertip centre is on an edge of the mesh surface")
    dpoint = np.outer(feature.edge, feature.edge) if feature.kind == EDGE else np.zeros((3, 3))
    dn = _gap_derivative(feature.normal, dpoint, feature.distance)
    return SphereContact(feature.point, feature.normal, feature.distance, dn)


def frame_derivative(normal: Array) -> Array:
    """Derivative of :func:`pingrasp.model.contact.contact_frame` with respect to the normal.

    The frame ``(t1, t2, n)``: ``t1 = (e × n)/|e × n|`` with ``e = e_z`` (``e_y`` when n is
    along ±z), ``t2 = n × t1``; for a unit normal ``n``.

    Args:
        normal: the unit normal, shape (3,).

    Returns:
        ``D`` with ``D[:, c, j] = ∂F[:, c]/∂n_j``, shape (3, 3, 3).
    """
    n = np.asarray(normal, dtype=float)
    e = np.array([0.0, 0.0, 1.0])
    u = np.cross(e, n)
    if np.linalg.norm(u) < 1e-9:
        e = np.array([0.0, 1.0, 0.0])
        u = np.cross(e, n)
    norm = float(np.linalg.norm(u))
    t1 = u / norm
    cross_e = np.array([np.cross(e, col) for col in np.eye(3)]).T  # ∂u/∂n = [e]×
    dt1 = (np.eye(3) - np.outer(t1, t1)) @ cross_e / norm
    skew_n = np.array([[0.0, -n[2], n[1]], [n[2], 0.0, -n[0]], [-n[1], n[0], 0.0]])
    skew_t1 = np.array([[0.0, -t1[2], t1[1]], [t1[2], 0.0, -t1[0]], [-t1[1], t1[0], 0.0]])
    dt2 = -skew_t1 + skew_n @ dt1  # d(n × t1) = dn × t1 + n × dt1
    out = np.empty((3, 3, 3))
    out[:, 0, :] = dt1
    out[:, 1, :] = dt2
    out[:, 2, :] = np.eye(3)
    return out


# ------------------------------------------------------------ stacked (vectorised) variants
class SphereContacts(NamedTuple):
    """:class:`SphereContact` of several sphere centres at once (object frame o).

    Attributes:
        point: the surface points nearest to the centres [m], shape (k, 3).
        normal: the unit inward normals there, shape (k, 3).
        distance: signed distances of the centres from the surface [m], shape (k,).
        normal_derivative: ``∂normal/∂y`` [1/m], shape (k, 3, 3), each symmetric.
    """

    point: Array
    normal: Array
    distance: Array
    normal_derivative: Array


def sphere_contacts(shape: Shape, ys: Array) -> SphereContacts:
    """:func:`sphere_contact` for the centres ``ys`` (k, 3), stacked (same numbers).

    Discs and spheres are computed for all centres at once; cylinders and boxes (whose
    nearest feature, side/rim/cap or face/edge/corner, differs between centres) centre by
    centre through :func:`sphere_contact`.

    Raises:
        InputError: as :func:`sphere_contact`.
    """
    ys = np.asarray(ys, dtype=float).reshape(-1, 3)
    if isinstance(shape, Disc | Sphere):
        disc = isinstance(shape, Disc)
        v = ys * _PLANE_DIAG if disc else ys
        rho = np.sqrt(np.einsum("ki,ki->k", v, v))
        if (rho <= 1e-12 * shape.radius).any():
            raise InputError("tip_radius", "the fingertip centre is at the object's centre")
        e = v / rho[:, None]
        dn = (e[:, :, None] * e[:, None, :] - (_PLANE if disc else _EYE3)) / rho[:, None, None]
        return SphereContacts(shape.radius * e, -e, rho - shape.radius, dn)
    parts = [sphere_contact(shape, y) for y in ys]
    return SphereContacts(
        np.array([p.point for p in parts]).reshape(-1, 3),
        np.array([p.normal for p in parts]).reshape(-1, 3),
        np.array([p.distance for p in parts], dtype=float),
        np.array([p.normal_derivative for p in parts]).reshape(-1, 3, 3),
    )


_ROLL1 = np.array([1, 2, 0])
_ROLL2 = np.array([2, 0, 1])


def _cross(a: Array, b: Array) -> Array:
    """Row-wise cross products of stacked 3-vectors (same shapes, or one of shape (1, 3))."""
    return np.asarray(a[..., _ROLL1] * b[..., _ROLL2] - a[..., _ROLL2] * b[..., _ROLL1])


def _reference_axes(n: Array) -> tuple[Array, Array, NDArray[np.bool_]]:
    """The axis ``e`` of the contact-frame convention and ``u = e × n``, per row.

    ``e = e_z``, or ``e_y`` where ``n`` is along ±z (``|e_z × n| < 1e-9``); the rows
    using ``e_y`` are flagged.
    """
    u = np.zeros_like(n)
    u[:, 0], u[:, 1] = -n[:, 1], n[:, 0]  # e_z × n
    near = u[:, 0] ** 2 + u[:, 1] ** 2 < 1e-18
    e = np.zeros_like(n)
    e[:, 2] = 1.0
    if near.any():
        e[near] = (0.0, 1.0, 0.0)
        u[near] = _cross(e[near], n[near])
    return e, u, near


def contact_frames(normals: Array) -> Array:
    """:func:`pingrasp.model.contact.contact_frame` of unit normals (k, 3), shape (k, 3, 3).

    The normals must be unit vectors (those of :func:`sphere_contacts` are); the scalar
    function normalises its argument first, which changes the result only at round-off.
    """
    n = np.asarray(normals, dtype=float).reshape(-1, 3)
    _, u, _ = _reference_axes(n)
    t1 = u / np.sqrt(np.einsum("ki,ki->k", u, u))[:, None]
    out = np.empty((n.shape[0], 3, 3))
    out[:, :, 0] = t1
    out[:, :, 1] = _cross(n, t1)
    out[:, :, 2] = n
    return out


#: ``[v]×`` flattened row-major is ``v @ _SKEW_BASIS`` (each entry ±one component or 0,
#: so the product is exact).
_SKEW_BASIS = np.zeros((3, 9))
_SKEW_BASIS[2, 1], _SKEW_BASIS[1, 2], _SKEW_BASIS[2, 3] = -1.0, 1.0, 1.0
_SKEW_BASIS[0, 5], _SKEW_BASIS[1, 6], _SKEW_BASIS[0, 7] = -1.0, -1.0, 1.0


#: ``u = e_z × n`` is ``n @ _EZ_CROSS`` and ``w = (n_x, n_y, 0)`` is ``n @ _XY`` (exact).
_EZ_CROSS = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
_XY = np.diag([1.0, 1.0, 0.0])


def contact_frames_and_derivatives(normals: Array) -> tuple[Array, Array]:
    """:func:`contact_frames` and :func:`frame_derivatives` of unit normals (k, 3) at once.

    Closed form for ``e = e_z`` (the general functions where some normal is along ±z):
    ``u = e × n = (−n_y, n_x, 0)``, ``ρ = |u|``, ``t1 = u / ρ``,
    ``t2 = n × t1 = (−n_z n_x, −n_z n_y, ρ²) / ρ``, and with ``w = t1 × e = (n_x, n_y, 0) / ρ``
    ``∂t1/∂n = ([e]× − t1 wᵀ) / ρ``, ``∂t2/∂n = −[t1]× + [n]× ∂t1/∂n``; equal to the two
    functions to round-off. Shapes (k, 3, 3) and (k, 3, 3, 3).
    """
    n = np.asarray(normals, dtype=float).reshape(-1, 3)
    rho2 = n[:, 0] * n[:, 0] + n[:, 1] * n[:, 1]
    if (rho2 < 1e-18).any():  # (some normal along ±z: the other reference axis)
        return contact_frames(n), frame_derivatives(n)
    inv = 1.0 / np.sqrt(rho2)
    t1 = (n @ _EZ_CROSS) * inv[:, None]
    w = (n @ _XY) * inv[:, None]
    frames = np.empty((n.shape[0], 3, 3))
    frames[:, :, 0] = t1
    frames[:, :, 1] = -n[:, 2:3] * w
    frames[:, 2, 1] = rho2 * inv
    frames[:, :, 2] = n
    dt1 = (_SKEW_EZ - t1[:, :, None] * w[:, None, :]) * inv[:, None, None]
    out = np.empty((n.shape[0], 3, 3, 3))
    out[:, :, 0, :] = dt1
    out[:, :, 1, :] = skew_stack(n) @ dt1 - skew_stack(t1)
    out[:, :, 2, :] = np.eye(3)
    return frames, out


def skew_stack(v: Array) -> Array:
    """Cross-product matrices ``[v_k]×`` of stacked 3-vectors (k, 3), shape (k, 3, 3).

    One product with a constant basis (exact: every entry is ±one component or 0).
    """
    v = np.asarray(v, dtype=float).reshape(-1, 3)
    return np.asarray((v @ _SKEW_BASIS).reshape(-1, 3, 3))


_SKEW_EZ = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])


def frame_derivatives(normals: Array) -> Array:
    """:func:`frame_derivative` of unit normals (k, 3), shape (k, 3, 3, 3)."""
    n = np.asarray(normals, dtype=float).reshape(-1, 3)
    e, u, near = _reference_axes(n)
    norm = np.sqrt(np.einsum("ki,ki->k", u, u))
    t1 = u / norm[:, None]
    # ∂u/∂n = [e]× (one matrix unless some normal is along ±z)
    cross_e = skew_stack(e) if near.any() else _SKEW_EZ
    proj = np.eye(3) - t1[:, :, None] * t1[:, None, :]
    dt1 = proj @ cross_e / norm[:, None, None]
    dt2 = -skew_stack(t1) + skew_stack(n) @ dt1  # d(n × t1) = dn × t1 + n × dt1
    out = np.empty((n.shape[0], 3, 3, 3))
    out[:, :, 0, :] = dt1
    out[:, :, 1, :] = dt2
    out[:, :, 2, :] = np.eye(3)
    return out
