"""Collisions of the hand with the object and with itself, as signed distances (coal).

Issue 15 item 3. The hand's collision geometry (Pinocchio's ``GeometryModel``, read from
the URDF's ``<collision>`` elements) and the object as a coal shape are put in one
geometry model; every checked pair has a *signed* distance (coal: > 0 apart, < 0 the
penetration depth), computed by ``pin.computeDistances`` at the hand's configuration and
the object's pose. The exact solver follows ``d + COLLISION_TOL >= 0`` as an event (mode
``collision``) and locates where it reaches zero.

Which pairs are checked (the rule; docs/model.md "Collisions"):

- hand–object: every hand geometry against the object, except the geometries of a
  *contact body* — the rigid body (Pinocchio joint) carrying a declared contact: its
  fingertip link and every link fixed to it (e.g. Allegro's ``link_3.0`` and
  ``link_3.0_tip``), which touch the object by definition;
- finger–finger (hand–hand): geometries on two different bodies, except adjacent bodies
  (one joint the parent of the other; the palm, the universe body, is adjacent to the first
  link of every finger), pairs of which neither body moves (the bodies of the fingers in
  contact move; a pair of two still bodies keeps its distance), and pairs that already
  overlap at the hand's neutral configuration (``q = 0``): a geometry artifact of the URDF
  (Allegro's palm box overlaps the thumb's ``link_13.0``), like the pairs an SRDF disables
  by default.

Geometry: spheres, boxes, cylinders, capsules and other convex primitives as they are; a
mesh is checked as its convex hull (coal computes a signed distance only for convex
shapes). The object: a disc is a cylinder of its radius, as long as its diameter, about
the world z axis (a planar hand lives in the plane z = 0); sphere, cylinder and box as
themselves. A shape class may provide ``coal_geometry(convex=True)`` (returning a convex
``coal.CollisionGeometry`` in the object frame): that hook is used first (mesh objects,
:meth:`pingrasp.model.mesh_object.Mesh.coal_geometry`, checked as their convex hull).

``source = "visual"`` checks the hand's visual primitives instead, for hands whose URDF
declares no collision geometry (the paper's planar hand: cylinders along the links,
spheres at the joints), without changing the URDF (its collision geometry would change
the fingertip spheres read from it, :mod:`pingrasp.model.tips`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..exceptions import InputError
from .objects import Box, Cylinder, Disc, Shape, Sphere

if TYPE_CHECKING:  # pragma: no cover
    from .grasp import Grasp
    from .hand import Hand

Array = NDArray[np.float64]

#: Penetration tolerated before a collision [m] (the contact tolerance of a grasp):
#: geometry that just touches at rest is not a collision.
COLLISION_TOL = 1e-6

#: Tolerance of coal's GJK and EPA iterations [m] (the signed distance is that accurate).
GJK_TOL = 1e-10

#: Where the hand's geometry comes from.
SOURCES = ("collision", "visual")

#: Name of the object in pairs.
OBJECT = "object"


@dataclass(frozen=True)
class CollisionPair:
    """Two bodies whose geometries are checked.

    Attributes:
        first: link name of the first body (the hand link, for hand–object pairs).
        second: link name of the second body, or ``"object"``.
        geometries: names of the two geometries.
    """

    first: str
    second: str
    geometries: tuple[str, str]

    def label(self) -> str:
        """``"link_a / link_b"`` (the object last)."""
        return f"{self.first} / {self.second}"


def object_geometry(shape: Shape) -> Any:
    """The object's shape as a coal geometry in the object frame.

    Raises:
        InputError: (field ``object``) a shape with no collision geometry (give the shape a
            ``coal_geometry()`` method, or switch collisions off).
    """
    hook = getattr(shape, "coal_geometry", None)
    if callable(hook):  # mesh objects: their convex hull (signed distances need convexity)
        return hook(convex=True)
    if isinstance(shape, Disc):
        return coal.Cylinder(shape.radius, 2.0 * shape.radius)
    if isinstance(shape, Sphere):
        return coal.Sphere(shape.radius)
    if isinstance(shape, Cylinder):
        return coal.Cylinder(shape.radius, shape.length)
    if isinstance(shape, Box):
        return coal.Box(shape.size_x, shape.size_y, shape.size_z)
    raise InputError(
        "object",
        f"no collision geometry for a {type(shape).__name__} object; analyse it with "
        "collisions = false ([analysis.equilibrium] or --no-collisions)",
    )


def hand_geometry(hand: Hand, source: str = "collision") -> pin.GeometryModel:
    """The hand's collision (or visual) geometry; an empty model when it has none."""
    if source not in SOURCES:
        raise InputError("collision_geometry", f"expected one of {SOURCES}, got {source!r}")
    geom = hand.collision_model if source == "collision" else hand.visual_model
    if geom is None and source == "visual" and hand.urdf_path is not None:
        # a pickled hand travels without its visual meshes: read them again (a hand cut
        # out of a bigger robot or with locked joints has a reduced model: not rebuilt)
        if hand.root_link is None and not hand.locked:
            geom = pin.buildGeomFromUrdf(
                hand.model,
                str(hand.urdf_path),
                pin.GeometryType.VISUAL,
                package_dirs=list(hand.package_dirs),
            )
    return geom if geom is not None else pin.GeometryModel()


def _convex(geometry: Any) -> Any:
    """A convex geometry coal can give a signed distance for (a mesh: its convex hull)."""
    if isinstance(geometry, coal.BVHModelBase):
        geometry.buildConvexHull(True, "Qt")
        return geometry.convex
    return geometry


def contact_bodies(grasp: Grasp) -> set[int]:
    """Joint ids of the bodies carrying a declared contact (the fingertip links).

    (A contact that names a link other than a fingertip provides ``link``: its body is used.)
    """
    model = grasp.hand.model
    out = set()
    for c in grasp.contacts:
        link = getattr(c, "link", None)
        fid = model.getFrameId(link) if link else grasp.hand.finger(c.finger).tip_frame_id
        out.add(int(model.frames[fid].parentJoint))
    return out


class CollisionChecker:
    """Signed distances of the checked pairs of one grasp (see the module docstring).

    Args:
        grasp: the grasp (hand, object shape, contacts).
        source: ``"collision"`` (the URDF's collision geometry) or ``"visual"``.

    Attributes:
        pairs: the checked pairs, in the order of :meth:`distances`.
        ignored: hand–hand pairs not checked because they overlap at the neutral
            configuration.
    """

    def __init__(self, grasp: Grasp, source: str = "collision") -> None:
        self._args = (grasp, source)
        hand = grasp.hand
        self.hand = hand
        model = hand.model
        src = hand_geometry(hand, source)
        gm = pin.GeometryModel()
        bodies: list[int] = []
        names: list[str] = []
        for g in src.geometryObjects:
            obj = pin.GeometryObject(
                g.name, int(g.parentJoint), int(g.parentFrame), g.placement, _convex(g.geometry)
            )
            gm.addGeometryObject(obj)
            bodies.append(int(g.parentJoint))
            names.append(model.frames[int(g.parentFrame)].name)
        n_hand = len(bodies)
        self._object = gm.addGeometryObject(
            pin.GeometryObject(OBJECT, 0, 0, pin.SE3.Identity(), object_geometry(grasp.shape))
        )
        touching = contact_bodies(grasp)
        moving = {
            int(j)
            for f in grasp.fingers
            for j in model.supports[model.frames[hand.finger(f).tip_frame_id].parentJoint]
        }
        moving.discard(0)
        parents = [int(p) for p in model.parents]
        pairs: list[CollisionPair] = []
        pair_ids: list[tuple[int, int]] = []
        for i in range(n_hand):
            if bodies[i] not in touching:
                gm.addCollisionPair(pin.CollisionPair(i, self._object))
                pair_ids.append((i, self._object))
                pairs.append(CollisionPair(names[i], OBJECT, (src.geometryObjects[i].name, OBJECT)))
        for i in range(n_hand):
            for j in range(i + 1, n_hand):
                a, b = bodies[i], bodies[j]
                if a == b or parents[a] == b or parents[b] == a:
                    continue
                if a not in moving and b not in moving:
                    continue
                gm.addCollisionPair(pin.CollisionPair(i, j))
                pair_ids.append((i, j))
                pairs.append(
                    CollisionPair(
                        names[i],
                        names[j],
                        (src.geometryObjects[i].name, src.geometryObjects[j].name),
                    )
                )
        self.geometry = gm
        self.data = pin.GeometryData(gm)
        self._tighten()
        self.pairs = tuple(pairs)
        # hand–hand pairs that overlap at the neutral configuration are geometry artifacts
        # of the URDF (an SRDF's "Default" disabled pairs): not checked
        far = np.full(3, 1e3)  # the object out of the way
        d0 = self.distances(hand.neutral(), far, np.eye(3))
        keep = [k for k, p in enumerate(pairs) if p.second == OBJECT or d0[k] + COLLISION_TOL >= 0]
        self.ignored = tuple(pairs[k] for k in range(len(pairs)) if k not in set(keep))
        if len(keep) < len(pairs):
            gm.removeAllCollisionPairs()
            for k in keep:
                cp = pair_ids[k]
                gm.addCollisionPair(pin.CollisionPair(cp[0], cp[1]))
            self.data = pin.GeometryData(gm)
            self._tighten()
            self.pairs = tuple(pairs[k] for k in keep)

    def _tighten(self) -> None:
        """Signed distances, accurate to ~1e-10 m (coal's defaults: ~1 µm)."""
        for req in self.data.distanceRequests:
            req.enable_signed_distance = True
            req.gjk_tolerance = GJK_TOL
            req.epa_tolerance = GJK_TOL
            req.gjk_max_iterations = 256
            req.epa_max_iterations = 256
            req.gjk_variant = coal.GJKVariant.NesterovAcceleration

    def __reduce__(self) -> tuple[Any, ...]:
        # Pinocchio's GeometryData does not pickle: a copy is built again from the grasp
        return (type(self), self._args)

    @property
    def size(self) -> int:
        """Number of checked pairs."""
        return len(self.pairs)

    def distances(self, q: Array, position: Array, rotation: Array) -> Array:
        """Signed distance of each pair [m] (< 0: penetration), shape (pairs,).

        Args:
            q: joint configuration, shape (nq,).
            position: object origin in the world [m], shape (3,).
            rotation: object rotation in the world, shape (3, 3).
        """
        if not self.pairs:
            return np.zeros(0)
        hand = self.hand
        hand._update(np.asarray(q, dtype=float))  # the hand's cached forward kinematics
        pin.updateGeometryPlacements(hand.model, hand.data, self.geometry, self.data)
        self.data.oMg[self._object] = pin.SE3(np.asarray(rotation), np.asarray(position))
        pin.computeDistances(self.geometry, self.data)
        return np.array([r.min_distance for r in self.data.distanceResults])

    def margins(self, q: Array, position: Array, rotation: Array) -> Array:
        """Collision events ``d + COLLISION_TOL`` [m] (>= 0: no collision), shape (pairs,)."""
        return self.distances(q, position, rotation) + COLLISION_TOL

    def nearest_points(self, index: int) -> tuple[Array, Array]:
        """World points of pair ``index`` that achieve its distance (after :meth:`distances`)."""
        res = self.data.distanceResults[index]
        return np.asarray(res.getNearestPoint1()), np.asarray(res.getNearestPoint2())

    def penetrating(self, grasp: Grasp) -> list[tuple[CollisionPair, float]]:
        """Pairs that penetrate at the grasp's rest state, deepest first."""
        d = self.distances(grasp.q, grasp.pose.position, grasp.pose.rotation)
        bad = np.flatnonzero(d + COLLISION_TOL < 0)
        return sorted(((self.pairs[i], float(d[i])) for i in bad), key=lambda t: t[1])


def check_no_collision(grasp: Grasp, source: str = "collision") -> None:
    """Refuse a grasp whose hand already penetrates the object or itself at rest.

    Raises:
        InputError: (field ``collision``) the deepest pair and its penetration [m].
    """
    found = CollisionChecker(grasp, source).penetrating(grasp)
    if found:
        pair, d = found[0]
        more = f" (and {len(found) - 1} more pair(s))" if len(found) > 1 else ""
        raise InputError(
            "collision",
            f"{pair.label()} penetrate by {-d * 1e3:.3g} mm at rest{more}: geometry that is not "
            "a declared contact overlaps (move the object or the joints, or switch collisions "
            "off)",
        )
