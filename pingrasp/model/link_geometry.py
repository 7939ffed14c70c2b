"""Closest points of a link's collision geometry to the object (coal), for link contacts.

A contact on a link (:mod:`pingrasp.model.links`) that gives no point lies where the link's
collision geometry (the primitives or meshes of the hand's Pinocchio ``GeometryModel`` on
that link) comes closest to the object: :func:`link_distance` asks ``coal`` (the collision
library Pinocchio ships) for the signed distance and the two nearest points, over every
geometry of the link. The object is given to ``coal`` as the primitive of its shape
(:func:`object_collision_geometry`; a planar disc is a long cylinder along o z).
:func:`link_touch` turns that into the contact a grasp is built with (the object's surface
point, its inward normal, the gap and the contact radius), and :func:`link_gap` gives the
gap and its derivative with respect to the joints for closing a finger until the link
touches (:mod:`pingrasp.model.authoring`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import coal
import numpy as np
from numpy.typing import NDArray

from ..exceptions import InputError
from .fingers import Finger
from .links import LinkPoint
from .objects import Box, Cylinder, Disc, Pose, Shape, Sphere

if TYPE_CHECKING:  # pragma: no cover - typing only
    from .hand import Hand

Array = NDArray[np.float64]

#: Length given to ``coal`` for a planar disc's cylinder [m] (its distance ignores o z).
DISC_LENGTH = 10.0
#: GJK/EPA tolerance of the distance queries [m]: far below the contact tolerance (1e-6 m)
#: and the closing accuracy (1e-9 m).
GJK_TOLERANCE = 1e-12


@dataclass(frozen=True)
class LinkDistance:
    """The nearest points of a link and the object.

    Attributes:
        distance: signed distance [m] (negative: penetration depth).
        link_point: nearest point on the link's geometry, world [m], shape (3,).
        object_point: nearest point on the object, world [m], shape (3,).
        geometry: name of the link's geometry object that is nearest.
        radius: its radius when it is a sphere [m], else 0.
    """

    distance: float
    link_point: Array
    object_point: Array
    geometry: str
    radius: float


def object_collision_geometry(shape: Shape) -> coal.CollisionGeometry:
    """The ``coal`` geometry of an object shape, in the object frame o.

    Raises:
        InputError: (field ``"object"``) a shape ``coal`` is not given here.
    """
    if isinstance(shape, Sphere):
        return coal.Sphere(shape.radius)
    if isinstance(shape, Cylinder):
        return coal.Cylinder(shape.radius, shape.length)
    if isinstance(shape, Box):
        return coal.Box(shape.size_x, shape.size_y, shape.size_z)
    if isinstance(shape, Disc):
        return coal.Cylinder(shape.radius, DISC_LENGTH)
    own = getattr(shape, "collision_geometry", None)
    if callable(own):  # shapes that know their own coal geometry (meshes)
        return own()
    raise InputError(
        "object",
        f"a contact at the closest point of a link needs a sphere, cylinder, box or "
        f"disc object, got a {shape.name}; give the contact's point instead",
    )


def _transform(rotation: Array, translation: Array) -> coal.Transform3s:
    tf = coal.Transform3s()
    tf.setRotation(np.asarray(rotation, dtype=float))
    tf.setTranslation(np.asarray(translation, dtype=float))
    return tf


def link_distance(
    hand: Hand, q: Array, finger: Finger, shape: Shape, pose: Pose, field: str = "link"
) -> LinkDistance:
    """Signed distance and nearest points of a link's collision geometry and the object.

    Args:
        hand: the hand (with its collision geometry).
        q: configuration, shape (nq,).
        finger: the link site (or finger: its tip link) whose geometry counts.
        shape: the object's shape.
        pose: the object's pose in the world.
        field: the field named in an error.

    Returns:
        The smallest signed distance over the link's geometries, with its points.

    Raises:
        InputError: the link has no collision geometry (name ``field``), or the object
            has no ``coal`` geometry.
    """
    geoms = []
    if hand.collision_model is not None:
        geoms = [
            g for g in hand.collision_model.geometryObjects if g.parentFrame == finger.tip_frame_id
        ]
    if not geoms:
        raise InputError(
            field,
            f"link '{finger.tip_frame}' has no collision geometry to find the closest point "
            "on; give the contact's point in the link frame (point = [x, y, z])",
        )
    obj = object_collision_geometry(shape)
    tf_obj = _transform(pose.rotation, pose.position)
    oMf = hand.frame_placement(q, finger.tip_frame_id)
    best: LinkDistance | None = None
    for g in geoms:
        oMg = oMf * g.placement
        request = coal.DistanceRequest()
        request.gjk_tolerance = GJK_TOLERANCE
        request.enable_signed_distance = True
        result = coal.DistanceResult()
        dist = coal.distance(
            g.geometry, _transform(oMg.rotation, oMg.translation), obj, tf_obj, request, result
        )
        radius = float(g.geometry.radius) if isinstance(g.geometry, coal.Sphere) else 0.0
        cand = LinkDistance(
            float(dist),
            np.array(result.getNearestPoint1(), dtype=float),
            np.array(result.getNearestPoint2(), dtype=float),
            str(g.name),
            radius,
        )
        if best is None or cand.distance < best.distance:
            best = cand
    assert best is not None
    return best


def link_touch(
    hand: Hand,
    q: Array,
    finger: Finger,
    shape: Shape,
    pose: Pose,
    spec: LinkPoint | None,
    field: str = "link",
) -> tuple[Array, Array, float, float]:
    """Where a link contact touches the object at ``q``.

    Args:
        hand: the hand.
        q: configuration, shape (nq,).
        finger: the link site.
        shape: the object's shape.
        pose: the object's pose in the world.
        spec: the point on the link (None: the closest point of its collision geometry).
        field: the field named in an error.

    Returns:
        ``(point_o, normal_o, gap, radius)``: the object's surface point [m] and inward
        normal in o, shape (3,) each; the gap between the link and the object [m]
        (positive: apart; a given point's signed distance from the surface); the
        contact's radius [m] (:class:`~pingrasp.model.links.LinkPoint`).
    """
    spec = spec or LinkPoint()
    if spec.point is not None:
        p_w = hand.point_position(q, finger, spec.point)
        point_o, normal_o, gap = shape.closest_point(pose.inverse_point(p_w))
        radius = 0.0 if spec.radius is None else spec.radius
        return point_o, normal_o, float(gap), float(radius)
    near = link_distance(hand, q, finger, shape, pose, f"{field}.link")
    point_o, normal_o, _ = shape.closest_point(pose.inverse_point(near.object_point))
    radius = near.radius if spec.radius is None else spec.radius
    return point_o, normal_o, near.distance, float(radius)


def link_gap(
    hand: Hand, q: Array, finger: Finger, shape: Shape, pose: Pose, field: str = "link"
) -> tuple[float, Array]:
    """Gap between a link's collision geometry and the object, and its joint derivative.

    ``d gap / dq = -n_wᵀ J_v(p)``: the inward object normal ``n_w`` at the nearest object
    point and the Jacobian of the link's nearest point ``p`` taken as a material point of
    the link (the motion of the nearest points along the surfaces changes the distance at
    second order only).

    Returns:
        ``(gap, jac)``: the signed distance [m] and its derivative, shape (nv,) [m/rad].
    """
    near = link_distance(hand, q, finger, shape, pose, field)
    _, normal_o, _ = shape.closest_point(pose.inverse_point(near.object_point))
    local = hand.frame_placement(q, finger.tip_frame_id).actInv(near.link_point)
    jv = hand.point_jacobians(q, finger, local).linear
    return near.distance, -pose.transform_vector(normal_o) @ jv
