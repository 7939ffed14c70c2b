"""The engine's object trajectory beside pingrasp's quasi-static path, in the viewer.

:func:`trace_points` turns a :class:`~pingrasp.sim.SimulationResult` into two polylines of
the object origin in the world (the engine's samples, and pingrasp's path at the same
loads); :func:`add_sim_trace` draws them into a viewer scene
(:func:`pingrasp.viz.meshcat.scene.scene` or ``show``): the engine orange, the
quasi-static path blue.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..exceptions import InputError

Array = NDArray[np.float64]

#: Line colours (0xRRGGBB): the engine, pingrasp's quasi-static path.
ENGINE_COLOR = 0xE67E22
PATH_COLOR = 0x2E86DE


def trace_points(result: Any) -> tuple[Array, Array]:
    """World positions of the object origin along a simulation.

    Args:
        result: a :class:`~pingrasp.sim.SimulationResult` (planar or spatial).

    Returns:
        ``(engine, quasi_static)``: shapes (p, 3) and (q, 3) [m]; the quasi-static samples
        past the end of pingrasp's path (NaN) are dropped.
    """
    disp = np.asarray(result.displacements, dtype=float)
    qs = np.asarray(result.qs_displacements, dtype=float)
    diag = result.diagnostics
    if "settled_position" not in diag or disp.ndim != 2 or disp.shape[1] < 2:
        raise InputError("result", "a simulation result with its settled position is needed")
    k = disp.shape[1]
    trans = [0, 1] if k == 3 else [0, 1, 2]  # planar (x, y, θz) or spatial
    engine = np.tile(np.asarray(diag["settled_position"], dtype=float), (disp.shape[0], 1))
    engine[:, trans] += disp[:, trans]
    ref = np.asarray(diag.get("qs_reference_position", diag["settled_position"]), dtype=float)
    keep = np.all(np.isfinite(qs), axis=1) if qs.size else np.zeros(0, dtype=bool)
    path = np.tile(ref, (int(np.count_nonzero(keep)), 1))
    if path.size:
        path[:, trans] += qs[keep][:, trans]
    return engine, path


def add_sim_trace(view: Any, result: Any, name: str = "sim_trace") -> list[str]:
    """Draw :func:`trace_points` into a viewer scene under ``/pingrasp/<name>``.

    Args:
        view: a :class:`~pingrasp.viz.meshcat.scene.GraspView`.
        result: the :class:`~pingrasp.sim.SimulationResult`.
        name: the scene folder.

    Returns:
        The scene paths drawn.
    """
    from .meshcat.server import require_meshcat

    require_meshcat()
    import meshcat.geometry as mg

    engine, path = trace_points(result)
    out = []
    for label, pts, color in (("engine", engine, ENGINE_COLOR), ("quasi_static", path, PATH_COLOR)):
        if pts.shape[0] < 2:
            continue
        where = f"/pingrasp/{name}/{label}"
        view.vis[where].set_object(
            mg.Line(mg.PointsGeometry(pts.T.astype(np.float32)), mg.LineBasicMaterial(color=color))
        )
        out.append(where)
    return out
