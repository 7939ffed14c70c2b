"""Show the Ferrari–Canny ε direction in a meshcat scene.

:func:`add_epsilon_direction` draws, at the object's origin, the disturbance the grasp
resists least (the ``direction`` of a :class:`pingrasp.quality.WrenchSpace`): its force part as an
arrow and its moment part, divided by the torque scale, as a thinner arrow along the
moment axis, ``length`` long per unit. Use it on the
``vis`` of a :class:`pingrasp.viz.meshcat.scene.GraspView` or on any
``meshcat.Visualizer``::

    view = pingrasp.viz.meshcat.scene.scene(grasp, results)
    add_epsilon_direction(view.vis, grasp)
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..model.grasp import Grasp
from ..quality import DEFAULT_EDGES, WrenchSpace, ferrari_canny, torque_scale_of
from .meshcat.server import require_meshcat

Array = NDArray[np.float64]

#: Scene path of the drawing.
PATH = "/pingrasp/quality/epsilon"
#: Colour of the arrows (magenta: no other layer of the viewer uses it).
COLOR = 0xD000D0


def _rotation_y_to(v: ArrayLike) -> Array:
    """A rotation taking +y (meshcat's cylinder axis) to the unit vector of ``v``."""
    u = np.asarray(v, dtype=float)
    u = u / np.linalg.norm(u)
    y = np.array([0.0, 1.0, 0.0])
    c = float(y @ u)
    if c < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])  # half turn about x
    k = np.cross(y, u)
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.asarray(np.eye(3) + kx + kx @ kx / (1.0 + c))


def _arrow(vis: Any, path: str, origin: Array, vector: Array, radius: float) -> None:
    mg = require_meshcat().geometry
    length = float(np.linalg.norm(vector))
    rot = _rotation_y_to(vector)
    material = mg.MeshLambertMaterial(color=COLOR)
    head = min(0.3 * length, 6 * radius)
    shaft = np.eye(4)
    shaft[:3, :3] = rot
    shaft[:3, 3] = origin + rot @ np.array([0.0, 0.5 * (length - head), 0.0])
    vis[f"{path}/shaft"].set_object(mg.Cylinder(max(length - head, 1e-9), radius), material)
    vis[f"{path}/shaft"].set_transform(shaft)
    tip = np.eye(4)
    tip[:3, :3] = rot
    tip[:3, 3] = origin + rot @ np.array([0.0, length - 0.5 * head, 0.0])
    vis[f"{path}/head"].set_object(
        mg.Cylinder(head, radiusTop=0.0, radiusBottom=2.5 * radius), material
    )
    vis[f"{path}/head"].set_transform(tip)


def add_epsilon_direction(
    vis: Any,
    grasp: Grasp,
    wrench_space: WrenchSpace | None = None,
    *,
    length: float | None = None,
    edges: int = DEFAULT_EDGES,
    torque_scale: float | None = None,
) -> WrenchSpace:
    """Draw the weakest disturbance direction of the L1 Ferrari–Canny ε at the object.

    Args:
        vis: a ``meshcat.Visualizer`` (e.g. ``GraspView.vis``).
        grasp: the grasp (its object pose gives the arrow's origin).
        wrench_space: a computed :class:`~pingrasp.quality.WrenchSpace` (default: the L1
            one of :func:`~pingrasp.quality.ferrari_canny` with ``edges``).
        length: arrow length for the unit direction [m] (default: 3 bounding radii).
        edges: cone edges when ``wrench_space`` is None.
        torque_scale: torque scale when ``wrench_space`` is None [m].

    Returns:
        The wrench space drawn. Nothing is drawn when it has no direction (ε = 0 without
        a full-dimensional wrench space); the returned object says so.

    Raises:
        ViewerUnavailableError: meshcat is not installed (``pip install "pingrasp[viz]"``).
    """
    require_meshcat()
    ws = wrench_space or ferrari_canny(grasp, "l1", edges=edges, torque_scale=torque_scale)
    vis[PATH].delete()
    if ws.direction is None:
        return ws
    scale = torque_scale_of(grasp, torque_scale)
    size = 3.0 * grasp.shape.bounding_radius if length is None else float(length)
    d6 = grasp.space.object_basis @ ws.direction
    origin = np.asarray(grasp.pose.position, dtype=float)
    force, moment = d6[:3], d6[3:] / scale  # moment per torque scale: like a force
    radius = 0.02 * size
    if np.linalg.norm(force) > 1e-9:
        _arrow(vis, f"{PATH}/force", origin, size * force, radius)
    if np.linalg.norm(moment) > 1e-9:
        _arrow(vis, f"{PATH}/moment", origin, size * moment, 0.6 * radius)
    return ws
