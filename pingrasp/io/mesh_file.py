"""The ``[object]`` section of a grasp file for a mesh object (docs/grasp_file.md).

``shape = "mesh"`` with ``file`` (STL, OBJ or PLY, relative to the grasp file), an optional
``scale`` (file units to metres) and at most one of ``mass`` [kg] or ``density`` [kg/m³]
(the mass is then ``density × volume``). Grasp files are untrusted (docs/reliability.md,
"Threat model"): the mesh file must lie inside the grasp file's folder (its real path,
symlinks resolved), be a regular file of at most
:data:`~pingrasp.model.mesh_object.MAX_MESH_FILE_BYTES`, and only that file is read.

Contacts may give ``surface_point = [x, y, z]`` (object frame [m]) instead of ``surface``:
the point is snapped to the nearest surface point (any shape), the distance it moved is
returned (and reported by the reader), and a point further than ``snap_tol`` is refused.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..exceptions import InputError
from ..model.mesh_object import SNAP_TOL, Mesh
from ..model.objects import Shape
from .fields import number, string

Array = NDArray[np.float64]

#: The keys of ``[object]`` that a mesh object adds to the pose keys and ``mass``.
MESH_KEYS = ("file", "scale", "density")


def mesh_path(spec: str, base_dir: Path, field: str = "object.file") -> Path:
    """The file a grasp file names, confined to the grasp file's folder.

    Args:
        spec: the path as written (relative to ``base_dir``, or absolute).
        base_dir: the grasp file's folder.
        field: the key, for messages.

    Returns:
        The real path of the file.

    Raises:
        InputError: (field ``field``) the real path lies outside ``base_dir``.
    """
    candidate = Path(spec).expanduser()
    if not candidate.is_absolute():
        candidate = base_dir / candidate
    real = Path(os.path.realpath(candidate))
    root = os.path.realpath(base_dir)
    if not (str(real) == root or str(real).startswith(root.rstrip(os.sep) + os.sep)):
        raise InputError(
            field,
            f"'{spec}' resolves to '{real}', outside the grasp file's folder '{root}'; "
            "put the mesh next to the grasp file (or in a sub-folder)",
        )
    return real


def mesh_file_spec(source: str, base_dir: str | os.PathLike[str] | None) -> str:
    """How a grasp file written in ``base_dir`` names the mesh file ``source``.

    Relative to ``base_dir`` (POSIX separators) when the file lies inside it, else the
    absolute path (which the reader then refuses: copy the mesh next to the grasp file).
    """
    real = Path(os.path.realpath(source))
    if base_dir is not None:
        root = Path(os.path.realpath(base_dir))
        if real.is_relative_to(root):
            return real.relative_to(root).as_posix()
    return str(real)


def read_mesh_object(table: Mapping[str, Any], base_dir: Path) -> tuple[Mesh, float | None]:
    """The mesh and its mass from an ``[object]`` table with ``shape = "mesh"``.

    Args:
        table: the ``[object]`` table (keys already checked against the valid ones).
        base_dir: the grasp file's folder.

    Returns:
        ``(mesh, mass)``: the mesh object (origin at its centre of mass) and the mass [kg]
        (from ``mass``, or ``density`` × volume, or None when neither is given).

    Raises:
        InputError: (field ``object.file``, ``object.scale``, ``object.density`` or
            ``object.mass``) a missing key, a bad value, a file outside the folder, an
            unknown format, an unreadable or open (non-watertight) mesh.
    """
    if "file" not in table:
        raise InputError("object.file", 'missing: a mesh object needs file = "<mesh.stl>"')
    spec = string(table["file"], "object.file")
    scale = number(table["scale"], "object.scale", positive=True) if "scale" in table else 1.0
    if "mass" in table and "density" in table:
        raise InputError("object.density", "give mass or density, not both")
    mesh = Mesh.from_file(mesh_path(spec, base_dir), scale=scale)
    if "density" in table:
        density = number(table["density"], "object.density", positive=True)
        return mesh, density * mesh.volume
    mass = number(table["mass"], "object.mass", minimum=0.0) if "mass" in table else None
    return mesh, mass


def snapped_params(
    shape: Shape, point: Array, field: str, tol: float = SNAP_TOL
) -> tuple[Array, float]:
    """Surface parameters of a given contact point snapped to the surface.

    Args:
        shape: the object shape.
        point: the point in the object frame o [m], shape (3,).
        field: the key, for messages (e.g. ``"contacts[0].surface_point"``).
        tol: largest accepted move [m].

    Returns:
        ``(params, moved)``: the surface parameters of the nearest surface point, shape
        (n_params,), and how far the point moved to reach it [m].

    Raises:
        InputError: (field ``field``) the point is further than ``tol`` from the surface.
    """
    p = np.asarray(point, dtype=float)
    if isinstance(shape, Mesh):
        snapped, moved = shape.snap(p, tol, field)
        return shape.surface_params(snapped), moved
    nearest, _, distance = shape.closest_point(p)
    moved = abs(float(distance))
    if moved > tol:
        raise InputError(
            field,
            f"the point is {moved:.3g} m from the object's surface (tolerance {tol:g} m); "
            "give a point on the surface",
        )
    return shape.surface_params(nearest), moved
