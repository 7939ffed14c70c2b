"""Mesh objects: a closed triangle mesh as an object shape (docs/model.md, "Mesh objects").

A :class:`Mesh` is a :class:`~pingrasp.model.objects.Shape` given by a watertight triangle
mesh. Two well-kept libraries share the work:

- ``trimesh`` (the optional extra ``pingrasp[mesh]``) reads STL, OBJ and PLY, merges the
  duplicated vertices of STL files, drops degenerate faces, checks that the surface is
  closed and consistently wound, and gives the volume, centre of mass and inertia of the
  solid (``Trimesh.mass_properties``) and the face angles for the vertex normals;
- ``coal`` (shipped with Pinocchio) holds the triangles in a bounding-volume hierarchy
  (``BVHModelOBBRSS``) and answers the nearest-triangle query of every closest-point
  call in C++ (about 15 µs on a 5120-face mesh against about 1 ms for a Python query); the
  same BVH (or its convex hull) is what :meth:`Mesh.coal_geometry` hands to collision
  checks.

Only the last step of a closest-point query is written here: the nearest point of the one
triangle coal found, with the feature it lies on (the face inside, one of its edges or one
of its vertices), because that feature decides the normal and its derivative.

**Normal model: face normals, the exact geometry of the polyhedron.** Inside a face the
inward normal is the face's; at an edge or a vertex, for a point outside, it is the unit
vector from the point to its nearest surface point (the gradient of the distance), and on
the surface itself the pseudo-normal (the sum of the two face normals at an edge, the
angle-weighted vertex normal at a vertex: Bærentzen and Aanæs, IEEE TVCG 2005), which also
gives the sign of the distance. So the normal is always the gradient of the mesh's signed
distance: a rolling fingertip of radius r > 0 touches the surface where the mesh really is,
its normal turns continuously as it rolls over an edge (the offset surface at distance r
is C¹) and the rolling potential stays conservative. The curvature of a flat face is zero
and that of the mesh is concentrated at its edges and vertices (``∂n/∂y`` of
:func:`pingrasp.model.contact_kinematics.sphere_contact`); a smoothed (Phong) normal
would round the faces but is not the gradient of any distance, so it was not chosen.

**The object frame** of a mesh has its origin at the centre of mass of the solid (uniform
density; the weight acts there, as at the centre of the primitive shapes) and the axes of
the file; :attr:`Mesh.file_origin` is that centre in the file's coordinates (scaled).

Surface parameters ``(face, u, v)``: the point ``a + u (b − a) + v (c − a)`` of face
``face`` with vertices ``(a, b, c)``, ``u, v ≥ 0``, ``u + v ≤ 1``; inward normal minus the
face's outward normal.

Example:
    >>> import trimesh
    >>> ball = Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=2, radius=0.05))
    >>> round(ball.closest_point([0.1, 0.0, 0.0])[2], 4)
    0.05
"""

from __future__ import annotations

import io
import math
import os
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InputError
from ..safety import read_capped
from .objects import EDGE_TOL, Shape

Array = NDArray[np.float64]

#: File formats read, by file-name suffix (lower case), and trimesh's name for each.
MESH_FORMATS: dict[str, str] = {".stl": "stl", ".obj": "obj", ".ply": "ply"}
#: Largest mesh file read [bytes] (32 MiB: about 650 000 triangles of binary STL).
MAX_MESH_FILE_BYTES = 32 << 20
#: Default largest distance [m] a given contact point may move when snapped to the surface.
SNAP_TOL = 1e-3
#: Distance from an edge or vertex, relative to the mesh size (:attr:`Mesh.bounding_radius`),
#: below which a point counts as on it: its normal is then the feature's pseudo-normal (a
#: point tip placed on an edge gets the mean normal of its faces, not the direction of a
#: round-off gap).
ON_SURFACE = 1e-6

#: Angle [rad] below which the faces meeting at an edge or a vertex count as coplanar: the
#: point is then treated as inside a face (flat, no curvature). Generated and CAD meshes
#: have coplanar triangles to round-off (below 1e-9 rad) and real edges above 1e-2 rad.
FLAT_ANGLE = 1e-7

#: Feature kinds of a nearest point (the values of :attr:`MeshFeature.kind`).
FACE, EDGE, VERTEX = "face", "edge", "vertex"


def _trimesh() -> Any:
    """The trimesh module, or InputError naming the extra to install."""
    try:
        import trimesh
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise InputError(
            "object.file", "mesh objects need trimesh: pip install 'pingrasp[mesh]'"
        ) from exc
    return trimesh


@dataclass(frozen=True)
class MeshFeature:
    """The surface point of a mesh nearest to a query point, and where it lies.

    Attributes:
        point: the nearest surface point in o [m], shape (3,).
        normal: the unit inward normal there (see the module docstring), shape (3,).
        distance: signed distance [m] of the query point (positive outside).
        face: index of the triangle the point lies on (one of them at an edge or vertex).
        kind: ``"face"`` (inside the triangle), ``"edge"`` or ``"vertex"``.
        edge: unit direction of the edge when ``kind == "edge"`` (else zero), shape (3,).
        barycentric: ``(u, v)`` of the point on ``face`` (the surface parameters).
    """

    point: Array
    normal: Array
    distance: float
    face: int
    kind: str
    edge: Array
    barycentric: tuple[float, float]


def _closest_on_triangle(p: Array, a: Array, b: Array, c: Array) -> tuple[Array, str, int, Array]:
    """Nearest point of triangle (a, b, c) to p, by Voronoi region (Ericson 2005, §5.1.5).

    Returns:
        ``(point, kind, index, uvw)``: the point, ``"face"``/``"edge"``/``"vertex"``, the
        vertex (0, 1, 2) or the edge (0: ab, 1: bc, 2: ca) it lies on (-1 for a face), and
        its barycentric coordinates (weights of a, b, c).
    """
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = float(ab @ ap), float(ac @ ap)
    if d1 <= 0.0 and d2 <= 0.0:
        return a.copy(), VERTEX, 0, np.array([1.0, 0.0, 0.0])
    bp = p - b
    d3, d4 = float(ab @ bp), float(ac @ bp)
    if d3 >= 0.0 and d4 <= d3:
        return b.copy(), VERTEX, 1, np.array([0.0, 1.0, 0.0])
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        t = d1 / (d1 - d3)
        return a + t * ab, EDGE, 0, np.array([1.0 - t, t, 0.0])
    cp = p - c
    d5, d6 = float(ab @ cp), float(ac @ cp)
    if d6 >= 0.0 and d5 <= d6:
        return c.copy(), VERTEX, 2, np.array([0.0, 0.0, 1.0])
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        t = d2 / (d2 - d6)
        return a + t * ac, EDGE, 2, np.array([1.0 - t, 0.0, t])
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return b + t * (c - b), EDGE, 1, np.array([0.0, 1.0 - t, t])
    denom = 1.0 / (va + vb + vc)
    v, w = vb * denom, vc * denom
    return a + v * ab + w * ac, FACE, -1, np.array([1.0 - v - w, v, w])


@dataclass(frozen=True, eq=False, repr=False)
class Mesh(Shape):
    """A closed triangle mesh (a solid of uniform density) in its object frame o.

    Build it with :meth:`from_file` or :meth:`from_trimesh` (which put the origin of o at
    the centre of mass); the constructor takes vertices already in o.

    Attributes:
        vertices: vertex positions in o [m], shape (nv, 3), read-only.
        faces: vertex indices of each triangle, counter-clockwise seen from outside,
            shape (nf, 3), read-only.
        source: the file it was read from ("" when built in memory).
        scale: the factor the file's coordinates were multiplied by (to metres).
        file_origin: the origin of o (the centre of mass) in the file's scaled coordinates
            [m], shape (3,).

    Raises:
        InputError: (field ``"object.file"``) a surface that is not closed, not
            consistently wound, or encloses no volume; the message says which and how to fix.
    """

    vertices: Array
    faces: NDArray[np.int64]
    source: str = ""
    scale: float = 1.0
    file_origin: Array = field(default_factory=lambda: np.zeros(3))
    name: ClassVar[str] = "mesh"
    n_params: ClassVar[int] = 3
    param_names: ClassVar[tuple[str, ...]] = ("face", "u", "v")

    def __post_init__(self) -> None:
        vertices = np.array(self.vertices, dtype=float)
        faces = np.array(self.faces, dtype=np.int64)
        if vertices.ndim != 2 or vertices.shape[1] != 3 or not np.all(np.isfinite(vertices)):
            raise InputError("object.file", "expected finite vertices of shape (n, 3)")
        if faces.ndim != 2 or faces.shape[1] != 3 or faces.size == 0:
            raise InputError("object.file", "expected at least one triangle")
        if faces.min() < 0 or faces.max() >= len(vertices):
            raise InputError("object.file", "a face names a vertex that does not exist")
        trimesh = _trimesh()
        tm = trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
        _check_closed(tm, self.source or "the mesh")
        vertices.setflags(write=False)
        faces.setflags(write=False)
        object.__setattr__(self, "vertices", vertices)
        object.__setattr__(self, "faces", faces)
        object.__setattr__(self, "file_origin", np.array(self.file_origin, dtype=float))
        props = tm.mass_properties  # unit density: mass = volume
        object.__setattr__(self, "_volume", float(props.volume))
        object.__setattr__(self, "_unit_inertia", np.asarray(props.inertia, dtype=float))
        normals = np.asarray(tm.face_normals, dtype=float)  # outward
        object.__setattr__(self, "_face_normals", normals)
        # edge pseudo-normals (sum of the two faces' normals), per face edge ab, bc, ca
        edge_of = np.asarray(tm.faces_unique_edges)
        sums = np.zeros((len(tm.edges_unique), 3))
        for col in range(3):
            np.add.at(sums, edge_of[:, col], normals)
        object.__setattr__(self, "_edge_normals", sums[edge_of])  # (nf, 3, 3)
        # the largest angle between a feature's faces: edges (two faces), vertices (a fan)
        # (a closed surface: every edge has exactly two faces, found by sorting edge ids)
        order = np.argsort(edge_of.ravel(), kind="stable")
        pairs = np.repeat(np.arange(len(faces)), 3)[order].reshape(-1, 2)
        n1, n2 = normals[pairs[:, 0]], normals[pairs[:, 1]]
        edge_angle = np.empty(len(tm.edges_unique))
        edge_angle[edge_of.ravel()[order][::2]] = np.arctan2(
            np.linalg.norm(np.cross(n1, n2), axis=1), np.einsum("ij,ij->i", n1, n2)
        )
        object.__setattr__(self, "_flat_edge", edge_angle[edge_of] < FLAT_ANGLE)  # (nf, 3)
        # vertex pseudo-normals weighted by the face angles (the sign-correct choice)
        angles = np.asarray(tm.face_angles, dtype=float)
        vsum = np.zeros((len(vertices), 3))
        for col in range(3):
            np.add.at(vsum, faces[:, col], normals * angles[:, col : col + 1])
        object.__setattr__(self, "_vertex_normals", vsum)
        unit = vsum / np.linalg.norm(vsum, axis=1, keepdims=True)
        spread = np.zeros(len(vertices))
        for col in range(3):
            v_idx = faces[:, col]
            cross = np.linalg.norm(np.cross(normals, unit[v_idx]), axis=1)
            dots = np.einsum("ij,ij->i", normals, unit[v_idx])
            np.maximum.at(spread, v_idx, np.arctan2(cross, dots))
        object.__setattr__(self, "_flat_vertex", spread < FLAT_ANGLE)
        object.__setattr__(self, "_size", float(np.max(np.linalg.norm(vertices, axis=1))))
        self._build_queries()

    def _build_queries(self) -> None:
        object.__setattr__(self, "_bvh", self.coal_geometry())
        object.__setattr__(self, "_local", threading.local())

    def _queries(self) -> tuple[Any, ...]:
        """This thread's coal query objects (a functor and its buffers are not shareable)."""
        local = self._local  # type: ignore[attr-defined]
        found = getattr(local, "queries", None)
        if found is None:
            import coal

            point = coal.Sphere(0.0)  # a radius-0 sphere: the distance of a point
            query = coal.ComputeDistance(point, self._bvh)  # type: ignore[attr-defined]
            # ComputeDistance keeps C++ pointers to both geometries: keep them alive with it
            found = (query, coal.DistanceRequest(), coal.DistanceResult(), coal.Transform3s())
            local.queries = (*found, coal.Transform3s(), point)
            found = local.queries
        return tuple(found)

    def __repr__(self) -> str:
        where = f"'{self.source}', " if self.source else ""
        return f"Mesh({where}{len(self.faces)} faces, scale={self.scale:g})"

    def __reduce__(self) -> tuple[Any, ...]:
        # the coal objects do not pickle: rebuild them from the arrays
        args = (np.array(self.vertices), np.array(self.faces), self.source, self.scale)
        return (_rebuild, (*args, np.array(self.file_origin)))

    # ------------------------------------------------------------ construction
    @classmethod
    def from_trimesh(
        cls, tm: Any, source: str = "", scale: float = 1.0, field: str = "object.file"
    ) -> Mesh:
        """A mesh object from a ``trimesh.Trimesh``, its origin moved to the centre of mass.

        Args:
            tm: the mesh (already in metres; ``scale`` is only recorded).
            source: where it came from (for messages and :meth:`to_dict`).
            scale: the factor already applied to the file's coordinates.
            field: what the mesh is, for messages.

        Raises:
            InputError: (field ``field``) the mesh is not a closed solid.
        """
        trimesh = _trimesh()
        tm = trimesh.Trimesh(vertices=tm.vertices, faces=tm.faces, process=True)
        tm.update_faces(tm.nondegenerate_faces())
        tm.remove_unreferenced_vertices()
        _check_closed(tm, source or "the mesh", field)
        centre = np.asarray(tm.center_mass, dtype=float)
        return cls(np.asarray(tm.vertices) - centre, np.asarray(tm.faces), source, scale, centre)

    @classmethod
    def from_file(
        cls,
        path: str | os.PathLike[str],
        scale: float = 1.0,
        field: str = "object.file",
        max_bytes: int = MAX_MESH_FILE_BYTES,
        scale_field: str = "object.scale",
    ) -> Mesh:
        """Read an STL, OBJ or PLY file (the format from its suffix).

        Only the named file is read (an OBJ's material library is not opened).

        Args:
            path: the file.
            scale: factor from the file's units to metres (0.001 for a file in mm), > 0.
            field: what the file is, for messages.
            max_bytes: largest accepted file size [bytes].
            scale_field: what the scale is, for messages.

        Raises:
            InputError: (field ``field`` or ``scale_field``) a missing, unreadable or too
                large file, an unknown format, a file trimesh cannot read, a bad scale, or
                a surface that is not a closed solid.
        """
        if isinstance(scale, bool) or not isinstance(scale, int | float | np.number):
            raise InputError(scale_field, f"expected a positive number, got {scale!r}")
        if not math.isfinite(float(scale)) or float(scale) <= 0.0:
            raise InputError(scale_field, f"expected a positive finite number, got {scale!r}")
        file = Path(path)
        kind = MESH_FORMATS.get(file.suffix.lower())
        if kind is None:
            raise InputError(
                field,
                f"'{file}': unknown mesh format '{file.suffix}'; expected one of "
                f"{', '.join(MESH_FORMATS)}",
            )
        try:
            data = read_capped(file, max_bytes, field)
        except Exception as exc:  # ModelLoadError: missing, not regular, too large
            raise InputError(field, str(exc).removeprefix(f"{field}: ")) from exc
        trimesh = _trimesh()
        try:
            loaded = trimesh.load(
                io.BytesIO(data), file_type=kind, force="mesh", process=True, resolver=None
            )
        except Exception as exc:  # the format readers raise many kinds
            raise InputError(field, f"'{file}' cannot be read as {kind}: {exc}") from exc
        if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
            raise InputError(field, f"'{file}' holds no triangles")
        loaded.apply_scale(float(scale))
        return cls.from_trimesh(loaded, str(file), float(scale), field)

    # ------------------------------------------------------------ mass
    @property
    def volume(self) -> float:
        """Volume of the solid [m³]."""
        return float(self._volume)  # type: ignore[attr-defined]

    def inertia(self, mass: float) -> Array:
        """Inertia tensor [kg·m²] about the centre of mass (o axes) of a uniform body.

        Args:
            mass: the body's mass [kg], ≥ 0.

        Returns:
            Shape (3, 3).
        """
        return np.asarray(self._unit_inertia * (float(mass) / self.volume))  # type: ignore[attr-defined]

    # ------------------------------------------------------------ geometry
    @property
    def bounding_radius(self) -> float:
        """Radius [m] of the smallest sphere about the origin of o that holds the shape."""
        return float(self._size)  # type: ignore[attr-defined]

    @property
    def face_normals(self) -> Array:
        """Outward unit normals of the faces, o axes, shape (nf, 3)."""
        return np.asarray(self._face_normals)  # type: ignore[attr-defined]

    def nearest(self, p_o: ArrayLike) -> MeshFeature:
        """The nearest surface point to ``p_o`` (o, [m], shape (3,)) and its feature.

        Raises:
            InputError: (field ``"p_o"``) wrong shape, NaN or inf.
        """
        p = np.asarray(p_o, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise InputError("p_o", "expected a finite point of shape (3,) [m]")
        return self._nearest(p)

    def _nearest(self, p: Array) -> MeshFeature:
        query, request, res, at, identity, _ = self._queries()
        res.clear()
        at.setTranslation(p)
        query(at, identity, request, res)
        face = int(res.b2 if res.b2 >= 0 else res.b1)
        a, b, c = (self.vertices[i] for i in self.faces[face])
        point, kind, index, uvw = _closest_on_triangle(p, a, b, c)
        if (kind == EDGE and self._flat_edge[face, index]) or (  # type: ignore[attr-defined]
            kind == VERTEX and self._flat_vertex[self.faces[face][index]]  # type: ignore[attr-defined]
        ):
            kind = FACE  # coplanar faces meet there: the surface is flat
        gap = p - point
        dist = float(np.linalg.norm(gap))
        edge = np.zeros(3)
        if kind == FACE:
            pseudo = self._face_normals[face]  # type: ignore[attr-defined]
        elif kind == EDGE:
            pseudo = self._edge_normals[face, index]  # type: ignore[attr-defined]
            ends = self.faces[face][[index, (index + 1) % 3]]
            step = self.vertices[ends[1]] - self.vertices[ends[0]]
            edge = step / np.linalg.norm(step)
        else:
            pseudo = self._vertex_normals[self.faces[face][index]]  # type: ignore[attr-defined]
        pseudo = pseudo / np.linalg.norm(pseudo)
        outside = float(gap @ pseudo) >= 0.0
        if kind == FACE:
            normal = -pseudo
            distance = float(gap @ pseudo)
        elif dist > ON_SURFACE * self.bounding_radius:
            normal = -gap / dist if outside else gap / dist
            distance = dist if outside else -dist
        else:
            normal, distance = -pseudo, 0.0
        return MeshFeature(
            point, normal, distance, face, kind, edge, (float(uvw[1]), float(uvw[2]))
        )

    def _surface_point(self, params: Array) -> tuple[Array, Array]:
        face_f, u, v = (float(x) for x in params)
        if face_f != round(face_f) or not 0 <= face_f < len(self.faces):
            raise InputError(
                "params", f"expected face an integer in 0..{len(self.faces) - 1}, got {face_f:g}"
            )
        if min(u, v) < -EDGE_TOL or u + v > 1.0 + EDGE_TOL:
            raise InputError("params", f"expected u, v >= 0 and u + v <= 1, got ({u:g}, {v:g})")
        u, v = max(u, 0.0), max(v, 0.0)
        if u + v > 1.0:
            u, v = u / (u + v), v / (u + v)
        face = int(face_f)
        a, b, c = (self.vertices[i] for i in self.faces[face])
        return a + u * (b - a) + v * (c - a), -self._face_normals[face].copy()  # type: ignore[attr-defined]

    def _closest_point(self, p_o: Array) -> tuple[Array, Array, float]:
        feature = self._nearest(p_o)
        return feature.point, feature.normal, feature.distance

    def _surface_params(self, p_o: Array) -> Array:
        feature = self._nearest(p_o)
        return np.array([float(feature.face), *feature.barycentric])

    def snap(
        self, p_o: ArrayLike, tol: float = SNAP_TOL, field: str = "point"
    ) -> tuple[Array, float]:
        """A point moved onto the surface, and how far it moved.

        Args:
            p_o: a point in o [m], shape (3,).
            tol: largest accepted move [m].
            field: the point's name, for the message.

        Returns:
            ``(point, moved)``: the nearest surface point [m], shape (3,), and the distance
            from ``p_o`` to it [m].

        Raises:
            InputError: (field ``field``) the point is further than ``tol`` from the surface.
        """
        feature = self.nearest(p_o)
        moved = abs(feature.distance)
        if moved > tol:
            side = "outside" if feature.distance > 0 else "inside"
            raise InputError(
                field,
                f"the point is {moved:.3g} m {side} the mesh surface (tolerance {tol:g} m); "
                "give a point on the surface",
            )
        return feature.point, moved

    # ------------------------------------------------------------ other libraries
    def coal_geometry(self, convex: bool = False) -> Any:
        """The mesh as a coal collision geometry in the object frame o.

        Args:
            convex: False: the triangle mesh itself (``coal.BVHModelOBBRSS``, exact,
                concave parts included); True: its convex hull (``coal.Convex``, faster
                GJK/EPA distances and penetration depths, but it fills concave parts).

        Returns:
            A new coal geometry (the caller may keep or modify it); place it with the
            object's pose ``X`` (``coal.Transform3s(pose.rotation, pose.position)``).
        """
        import coal

        bvh = coal.BVHModelOBBRSS()
        bvh.beginModel(len(self.faces), len(self.vertices))
        bvh.addVertices(np.asarray(self.vertices, dtype=float))
        bvh.addTriangles(np.asarray(self.faces, dtype=np.int64))
        bvh.endModel()
        if not convex:
            return bvh
        bvh.buildConvexRepresentation(False)
        return bvh.convex

    def to_dict(self) -> dict[str, str | float]:
        """``{"type": "mesh", "file": <source>, "scale": <scale>}`` (the file is re-read)."""
        return {"type": self.name, "file": self.source, "scale": float(self.scale)}


def _rebuild(
    vertices: Array, faces: NDArray[np.int64], source: str, scale: float, origin: Array
) -> Mesh:
    return Mesh(vertices, faces, source, scale, origin)


def _check_closed(tm: Any, what: str, field: str = "object.file") -> None:
    """InputError(field) unless ``tm`` is a closed, consistently wound solid."""
    where = f"'{what}'" if what != "the mesh" else what
    if not tm.is_watertight:
        edges = np.asarray(tm.edges_sorted)
        _, counts = np.unique(edges, axis=0, return_counts=True)
        open_edges = int(np.count_nonzero(counts != 2))
        raise InputError(
            field,
            f"{where} is not watertight ({open_edges} edges not shared by exactly two "
            "faces): a mesh object must be a closed surface, since pingrasp needs its inside "
            "(signed distances) and its volume (centre of mass, inertia); close the holes "
            "first (e.g. trimesh.repair.fill_holes, or MeshLab's Close Holes)",
        )
    if not tm.is_winding_consistent:
        raise InputError(
            field,
            f"{where} has inconsistently wound faces (some normals point in, some out); "
            "fix them first (e.g. trimesh.repair.fix_winding)",
        )
    if not float(tm.volume) > 0.0:
        raise InputError(
            field,
            f"{where} encloses a volume of {float(tm.volume):.3g} m³: its faces must be "
            "wound counter-clockwise seen from outside (e.g. trimesh.repair.fix_inversion)",
        )
