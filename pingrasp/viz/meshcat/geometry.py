"""The hand's geometry as meshcat objects: checked, optionally decimated, embedded once.

:func:`hand_parts` turns every geometry of a Pinocchio geometry model into a meshcat
geometry and material: primitives (box, sphere, cylinder, capsule) as meshcat primitives,
meshes as a binary triangle buffer (float32 positions and normals, uint32 indices) built
from the vertices Pinocchio loaded, never from the mesh file's bytes. A mesh whose file
lies outside the hand's mesh roots (:func:`pingrasp.model.meshes.mesh_roots`: the URDF's
folder, ``package_dirs``, the allowed ``mesh_dirs``) is not drawn (one warning). A mesh
with more than ``max_faces`` triangles is simplified by :func:`decimate`.
"""

from __future__ import annotations

import functools
import math
import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...model.meshes import inside_roots, mesh_roots

Array = NDArray[np.float64]


@dataclass(frozen=True)
class HandPart:
    """One geometry of the hand, ready to draw.

    Attributes:
        sub: path below the hand node (``visuals/<geometry name>``).
        index: index of the geometry in its Pinocchio geometry model.
        group: ``"visuals"`` or ``"collisions"``.
        geometry: the meshcat geometry.
        material: the meshcat material.
        intrinsic: placement of the meshcat geometry in the Pinocchio geometry frame
            (meshcat cylinders run along y, Pinocchio's along z), shape (4, 4).
        faces: triangles drawn (0 for primitives).
        source_faces: triangles of the loaded mesh (before decimation).
    """

    sub: str
    index: int
    group: str
    geometry: Any
    material: Any
    intrinsic: Array
    faces: int = 0
    source_faces: int = 0


# ----------------------------------------------------------------------- decimation
def cluster(vertices: Array, faces: NDArray[np.int_], cells: int) -> tuple[Array, NDArray[np.int_]]:
    """Vertex clustering on a grid of ``cells`` cells along the mesh's longest side.

    Every vertex moves to the mean of the vertices in its grid cell (so by at most the
    cell's diagonal, ``sqrt(3) * extent / cells``); triangles that collapse are dropped,
    duplicates kept once.

    Args:
        vertices: (n, 3) positions [m].
        faces: (m, 3) vertex indices.
        cells: grid resolution (>= 1).

    Returns:
        (vertices (n', 3), faces (m', 3)) of the simplified mesh.
    """
    v = np.asarray(vertices, dtype=float)
    lo = v.min(axis=0)
    extent = float(np.max(v.max(axis=0) - lo))
    size = extent / cells if extent > 0 else 1.0
    cell = np.clip(np.floor((v - lo) / size).astype(np.int64), 0, cells)
    span = cells + 1
    keys = (cell[:, 0] * span + cell[:, 1]) * span + cell[:, 2]  # one integer per cell
    _, inverse = np.unique(keys, return_inverse=True)
    inverse = inverse.reshape(-1)
    count = np.bincount(inverse)
    merged = np.zeros((count.size, 3))
    np.add.at(merged, inverse, v)
    merged /= count[:, None]
    f = inverse[np.asarray(faces, dtype=np.int64)]
    keep = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])
    f = f[keep]
    srt = np.sort(f, axis=1)
    n = np.int64(count.size)
    if n < 2_000_000:  # n**3 fits in int64: one integer per triangle
        _, first = np.unique((srt[:, 0] * n + srt[:, 1]) * n + srt[:, 2], return_index=True)
    else:
        _, first = np.unique(srt, axis=0, return_index=True)
    f = f[np.sort(first)]
    used, remap = np.unique(f.reshape(-1), return_inverse=True)
    return merged[used], remap.reshape(-1, 3)


def decimate(
    vertices: Array, faces: NDArray[np.int_], max_faces: int
) -> tuple[Array, NDArray[np.int_], int]:
    """A mesh with at most ``max_faces`` triangles, by vertex clustering (:func:`cluster`).

    The grid resolution is the finest (found by bisection over 1..4096 cells) whose mesh
    has at most ``max_faces`` triangles. Display only: the analysis uses the full mesh.

    Returns:
        (vertices, faces, cells): the simplified mesh and the grid resolution used (0:
        the mesh was small enough and is returned unchanged).
    """
    if len(faces) <= max_faces:
        return np.asarray(vertices, dtype=float), np.asarray(faces), 0
    best = cluster(vertices, faces, 1)
    best_cells = 1
    lo, hi = 1, 4096
    while hi - lo > 1:
        mid = (lo + hi) // 2
        cand = cluster(vertices, faces, mid)
        if len(cand[1]) <= max_faces:
            lo, best, best_cells = mid, cand, mid
        else:
            hi = mid
    return best[0], best[1], best_cells


def vertex_normals(vertices: Array, faces: NDArray[np.int_]) -> Array:
    """Area-weighted unit vertex normals, shape (n, 3) (zero for unused vertices)."""
    v = np.asarray(vertices, dtype=float)
    f = np.asarray(faces, dtype=np.int64)
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n = np.zeros_like(v)
    for i in range(3):
        np.add.at(n, f[:, i], fn)
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, norm, out=np.zeros_like(n), where=norm > 0)


# ----------------------------------------------------------------------- meshcat objects
@functools.cache
def _buffer_class() -> type:
    import meshcat.geometry as mg

    class TriangleBuffer(mg.Geometry):
        """three.js BufferGeometry with positions, normals and indices (binary)."""

        def __init__(self, vertices: Array, faces: NDArray[np.int_]) -> None:
            super().__init__()
            self.vertices = np.asarray(vertices, dtype=np.float32)
            self.normals = vertex_normals(vertices, faces).astype(np.float32)
            self.faces = np.asarray(faces, dtype=np.uint32)

        def lower(self, object_data: Any) -> dict[str, Any]:
            return {
                "uuid": self.uuid,
                "type": "BufferGeometry",
                "data": {
                    "attributes": {
                        "position": mg.pack_numpy_array(self.vertices.T),
                        "normal": mg.pack_numpy_array(self.normals.T),
                    },
                    "index": mg.pack_numpy_array(self.faces.T),
                },
            }

    return TriangleBuffer


def triangle_buffer(vertices: Array, faces: NDArray[np.int_]) -> Any:
    """A meshcat geometry of a triangle mesh, with vertex normals (smooth shading)."""
    return _buffer_class()(vertices, faces)


def object_mesh(vertices: Array, faces: NDArray[np.int_]) -> Any:
    """A meshcat geometry of a mesh object (issue 15), in its object frame.

    Args:
        vertices: the mesh's vertices in the object frame [m], shape (n, 3).
        faces: its triangles, shape (m, 3).
    """
    return triangle_buffer(np.asarray(vertices, dtype=float), np.asarray(faces, dtype=np.int64))


def _mesh_arrays(geometry: Any) -> tuple[Array, NDArray[np.int_]] | None:
    """Vertices (n, 3) and triangles (m, 3) of a coal BVH mesh, or None."""
    if not hasattr(geometry, "tri_indices") or not hasattr(geometry, "vertices"):
        return None
    v = np.asarray(geometry.vertices(), dtype=float)
    m = int(geometry.num_tris)
    if v.size == 0 or m == 0:
        return None
    f = np.empty((m, 3), dtype=np.int64)
    for i in range(m):
        t = geometry.tri_indices(i)
        f[i] = (t[0], t[1], t[2])
    return v, f


def _rot_x(angle: float) -> Array:
    c, s = math.cos(angle), math.sin(angle)
    t = np.eye(4)
    t[1:3, 1:3] = [[c, -s], [s, c]]
    return t


def capsule_mesh(radius: float, half_length: float, n: int = 16) -> tuple[Array, NDArray[np.int_]]:
    """Triangles of a capsule along z.

    A cylinder of half-length ``half_length`` [m] and two hemispheres of radius ``radius``
    [m]; ``n`` segments around and from pole to pole.
    """
    rows = []
    half = n // 2
    for i in range(n + 2):  # bottom pole .. equator (z = -h), equator (z = +h) .. top pole
        k = i if i <= half else i - 1
        phi = math.pi * k / n - math.pi / 2
        shift = -half_length if i <= half else half_length
        r, z = radius * math.cos(phi), radius * math.sin(phi) + shift
        rows.append(
            [
                (r * math.cos(2 * math.pi * j / n), r * math.sin(2 * math.pi * j / n), z)
                for j in range(n)
            ]
        )
    verts = np.array([p for row in rows for p in row], dtype=float)
    faces = []
    for i in range(len(rows) - 1):
        for j in range(n):
            a, b = i * n + j, i * n + (j + 1) % n
            faces += [[a, b, b + n], [a, b + n, a + n]]
    return verts, np.array(faces, dtype=np.int64)


def hand_parts(
    hand: Any,
    max_faces: int | None = None,
    mesh_dirs: Sequence[str | os.PathLike[str]] = (),
) -> list[HandPart]:
    """The hand's drawable geometries: visuals, or collisions when there are no visuals.

    Args:
        hand: a :class:`pingrasp.Hand`.
        max_faces: simplify meshes with more triangles than this (None: never).
        mesh_dirs: more folders meshes may come from (besides the hand's own).

    Returns:
        One :class:`HandPart` per geometry drawn. Geometries that cannot be drawn
        (a mesh outside the roots, an unknown shape) are left out with a warning.
    """
    import coal
    import meshcat.geometry as mg

    gmodel, group = hand.visual_model, "visuals"
    if gmodel is None or not gmodel.ngeoms:
        gmodel, group = hand.collision_model, "collisions"
    if gmodel is None or not gmodel.ngeoms:
        warnings.warn(f"viewer: hand '{hand.name}' has no geometry to draw", stacklevel=3)
        return []
    roots = mesh_roots(
        hand.urdf_path, hand.package_dirs, tuple(getattr(hand, "mesh_dirs", ())) + tuple(mesh_dirs)
    )
    out = []
    simplified: dict[tuple[str, tuple[float, ...]], tuple[Any, int, int]] = {}
    for i, g in enumerate(gmodel.geometryObjects):
        geom = g.geometry
        color = np.asarray(g.meshColor, dtype=float)
        rgb = int(np.clip(color[0], 0, 1) * 255) << 16
        rgb |= int(np.clip(color[1], 0, 1) * 255) << 8
        rgb |= int(np.clip(color[2], 0, 1) * 255)
        opacity = float(np.clip(color[3], 0, 1))
        material = mg.MeshPhongMaterial(color=rgb, opacity=opacity, transparent=opacity < 1.0)
        intrinsic = np.eye(4)
        faces = source = 0
        if isinstance(geom, coal.Box):
            shape = mg.Box(list(2 * np.asarray(geom.halfSide, dtype=float)))
        elif isinstance(geom, coal.Sphere):
            shape = mg.Sphere(float(geom.radius))
        elif isinstance(geom, coal.Cylinder):
            shape = mg.Cylinder(2 * float(geom.halfLength), float(geom.radius))
            intrinsic = _rot_x(math.pi / 2)  # meshcat's y axis onto Pinocchio's z
        elif isinstance(geom, coal.Capsule):
            v, f = capsule_mesh(float(geom.radius), float(geom.halfLength))
            shape, faces = triangle_buffer(v, f), len(f)
        else:
            if not inside_roots(g.meshPath, roots):
                warnings.warn(
                    f"viewer: mesh '{g.meshPath}' of '{g.name}' not drawn: outside the "
                    f"hand's folders ({', '.join(roots) or 'none'}); allow its folder "
                    "with --mesh-dir DIR (Python: mesh_dirs=[...])",
                    stacklevel=3,
                )
                continue
            key = (str(g.meshPath), tuple(np.asarray(g.meshScale, dtype=float)))
            if key not in simplified:  # a mesh used by several links is simplified once
                arrays = _mesh_arrays(geom)
                if arrays is None:
                    warnings.warn(
                        f"viewer: geometry '{g.name}' ({type(geom).__name__}) not drawn: "
                        "no triangles",
                        stacklevel=3,
                    )
                    continue
                v, f = arrays
                source = len(f)
                if max_faces is not None:
                    v, f, _ = decimate(v, f, max_faces)
                simplified[key] = (triangle_buffer(v, f), len(f), source)
            shape, faces, source = simplified[key]
        out.append(
            HandPart(f"{group}/{g.name}", i, group, shape, material, intrinsic, faces, source)
        )
    return out
