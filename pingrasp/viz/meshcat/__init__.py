"""The meshcat viewer: a grasp, its perturbed equilibria and why each direction fails.

:mod:`~pingrasp.viz.meshcat.scene` draws the scene (:func:`show`, :func:`static_html`,
:func:`save_html`), :mod:`~pingrasp.viz.meshcat.recorder` keeps it in memory (static HTML,
inspection) and :mod:`~pingrasp.viz.meshcat.server` runs a meshcat server bound to
127.0.0.1. See ``docs/viewer.md``.
"""

from __future__ import annotations

from ...exceptions import ViewerUnavailableError
from .recorder import SceneRecorder
from .scene import (
    BASE_LOAD_COLOR,
    CAMERA_FOV_DEG,
    CONE_COLOR,
    CONE_OPACITY,
    DISTURBANCE_COLOR,
    FORCE_COLOR,
    LIMIT_CONE_COLOR,
    LIMIT_POINT_COLOR,
    OBJECT_COLOR,
    POINT_COLOR,
    REGION_COLOR,
    REST_COLOR,
    WRENCH_COLOR,
    GraspView,
    SceneOptions,
    direction_label,
    save_html,
    scene,
    show,
    static_html,
)
from .server import INSTALL_HINT, SERVER_HOST, LocalServer, require_meshcat

__all__ = [
    "BASE_LOAD_COLOR",
    "CAMERA_FOV_DEG",
    "CONE_COLOR",
    "CONE_OPACITY",
    "DISTURBANCE_COLOR",
    "FORCE_COLOR",
    "INSTALL_HINT",
    "LIMIT_CONE_COLOR",
    "LIMIT_POINT_COLOR",
    "OBJECT_COLOR",
    "POINT_COLOR",
    "REGION_COLOR",
    "REST_COLOR",
    "SERVER_HOST",
    "WRENCH_COLOR",
    "GraspView",
    "LocalServer",
    "SceneOptions",
    "SceneRecorder",
    "ViewerUnavailableError",
    "direction_label",
    "require_meshcat",
    "save_html",
    "scene",
    "show",
    "static_html",
]
