"""The meshcat viewer: a grasp, its perturbed equilibria and why each direction fails.

:func:`show` draws a grasp and its stability results (one
:class:`~pingrasp.stability.StabilityResult` per disturbance direction) in a meshcat
viewer (a local server on 127.0.0.1, or a viewer you pass), :func:`static_html` returns
the same scene as meshcat's self-contained HTML page (no server, works from ``file://``)
and :func:`save_html` writes it. The viewer only reads the results; it never changes them.

Scene tree (toggle any node in the viewer's "Open Controls" -> Scene panel)::

    /pingrasp                                 shifted so that the middle of the scene is at
                                              the viewer origin (the orbit centre)
    /pingrasp/world                           hand base frame (triad)
    /pingrasp/rest/object/{shape,frame}       the object at rest (grey ghost)
    /pingrasp/rest/object/contacts/<finger>/{point,cone,force}   preload forces
    /pingrasp/rest/load/base                  base load (weight) at the object centre
    /pingrasp/hand/visuals/<geometry>         the hand, drawn once (each mesh embedded once):
                                              at direction ``visible``'s limit, animated
                                              along the tour (at rest without results)
    /pingrasp/directions/<k>                  direction k (only k = ``visible`` shown)
        object/{shape,frame}                  the object at alpha_max
        object/contacts/<finger>/{point,cone,force}   contact forces, friction cones
        load/{base,disturbance}               base load and alpha d at the object centre
        limit/<mode>                          text label: mode, limiting contact, alpha_max
        collision/{first,second}              mode collision: the nearest points of the
                                              colliding pair (magenta), at the limit
    /pingrasp/region/{fill,boundary,points}   P_move: object centres at the limits
    /pingrasp/region/wrenches/<k>             max-wrench arrows alpha_max d from the settled
                                              object centre (the paper's Fig. 5a in 3D)

The animation is a tour: direction k is animated from α = 0 (the settled state) to α_max
along the solver's recorded path during its own segment of time
(:attr:`GraspView.segments`), the hand following it, and its group is visible only then
(frames between the solver's points are interpolated in α: joints and object position
linearly, its rotation on the geodesic). Results without a path (``method="linear"``,
``record_path=False``) hold their limit state for their segment. The camera is framed on
the hand and the object (:meth:`_Drawer.camera_position`).

Colours: contact forces orange ``0xff8000``; friction cones translucent cyan, the limiting
contact's cone red and its point magenta; base load purple; disturbance red; P_move green.
Force arrows are ``force_scale`` [m/N] long per newton; wrench arrows (base load,
disturbance, max wrenches) ``wrench_scale`` [m/N], moments as double-headed arrows of
``wrench_scale / L`` [m/(N·m)] with L the object's bounding radius.

meshcat is optional (``pip install "pingrasp[viz]"``); it is imported only when a scene
is built.
"""

from __future__ import annotations

import functools
import math
import os
import webbrowser
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ...exceptions import InputError
from ...io.atomic import atomic_write_bytes
from ...model.grasp import Grasp
from ...model.mesh_object import Mesh
from ...model.objects import Box, Cylinder, Disc, Sphere
from ...stability.result import StabilityResult
from .geometry import HandPart, hand_parts, object_mesh
from .recorder import SceneRecorder, _TeeWindow
from .server import LocalServer, connect, require_meshcat

Array = NDArray[np.float64]


#: Colours (0xRRGGBB). Contact forces are pure orange so that they stand out.
FORCE_COLOR = 0xFF8000
MOMENT_COLOR = 0xC06000  # a soft pad's moment about its normal (double-headed arrow)
CONE_COLOR = 0x4FD0E0
LIMIT_CONE_COLOR = 0xFF2020
POINT_COLOR = 0x202020
LIMIT_POINT_COLOR = 0xFF00FF
OBJECT_COLOR = 0xA0A8B4
REST_COLOR = 0x808080
BASE_LOAD_COLOR = 0x7A30C0
DISTURBANCE_COLOR = 0xD01010
WRENCH_COLOR = 0xA0108C
REGION_COLOR = 0x10A050
#: Opacity of the friction cones.
CONE_OPACITY = 0.3
#: Vertical field of view of meshcat's default camera [deg] (meshcat 0.3.2's viewer).
CAMERA_FOV_DEG = 75.0

_HEAD = 0.25  # arrow head length as a fraction of the arrow
_FPS = 30  # animation time unit: key frame times are in 1/_FPS s
_TRACKS = (("position", "vector3"), ("quaternion", "quaternion"), ("scale", "vector3"))
_ROOT = "/pingrasp"


# ======================================================================================
# Options
# ======================================================================================


@dataclass(frozen=True)
class SceneOptions:
    """How the scene is drawn.

    Attributes:
        force_scale: arrow length per contact force [m/N]; None: the largest contact
            force over all results is 0.8 of the object's bounding radius L.
        wrench_scale: arrow length per wrench force [m/N] (moments: per N·m divided by
            L); None: the largest max-wrench or base load is 1.2 L.
        duration: animation length from α = 0 to α_max [s].
        frames: animation key frames per direction (>= 2).
        play: start the animation when the page opens.
        visible: index of the direction shown at first (None: all).
        max_faces: simplify every hand mesh with more triangles than this, for display
            (vertex clustering, :func:`~pingrasp.viz.meshcat.geometry.decimate`); None:
            draw the meshes as loaded.
        mesh_dirs: more folders the hand's meshes may come from (besides the URDF's
            folder, the hand's ``package_dirs`` and ``Hand.mesh_dirs``); a mesh from
            anywhere else is not drawn.
    """

    force_scale: float | None = None
    wrench_scale: float | None = None
    duration: float = 3.0
    frames: int = 41
    play: bool = True
    visible: int | None = 0
    max_faces: int | None = None
    mesh_dirs: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name in ("force_scale", "wrench_scale"):
            value = getattr(self, name)
            if value is not None and not (np.isfinite(value) and value > 0):
                raise InputError(name, f"expected a positive arrow scale [m/N], got {value}")
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise InputError("duration", f"expected a positive duration [s], got {self.duration}")
        if int(self.frames) != self.frames or self.frames < 2:
            raise InputError("frames", f"expected an integer >= 2, got {self.frames}")
        if self.max_faces is not None and (
            int(self.max_faces) != self.max_faces or self.max_faces < 4
        ):
            raise InputError("max_faces", f"expected an integer >= 4, got {self.max_faces}")
        if isinstance(self.mesh_dirs, (str, os.PathLike)):
            object.__setattr__(self, "mesh_dirs", (os.fspath(self.mesh_dirs),))
        else:
            object.__setattr__(self, "mesh_dirs", tuple(os.fspath(d) for d in self.mesh_dirs))


# ======================================================================================
# A meshcat "window" that keeps the scene in memory
# ======================================================================================


# ======================================================================================
# A meshcat server bound to 127.0.0.1
# ======================================================================================


# ======================================================================================
# The handle
# ======================================================================================


@dataclass
class GraspView:
    """A drawn scene: the meshcat visualizer, its URL and the recorded scene.

    Attributes:
        vis: the ``meshcat.Visualizer`` the scene was drawn into (draw more with
            ``vis["/pingrasp/..."]``).
        recorder: the scene as recorded (paths, transforms; :meth:`static_html`).
        url: the viewer's web address, or None without a server.
        server: the server started by :func:`show` (None for a viewer you passed).
        force_scale: contact-force arrow length per newton [m/N].
        wrench_scale: wrench arrow length per newton [m/N].
        directions: scene path of each result's group, in the results' order.
        segments: (start, end) [s] of each direction's part of the animation (the tour).
        hand_faces: (path below ``/pingrasp/hand``, triangles drawn, triangles loaded) of
            each hand geometry drawn (0 for primitives).
        camera: the camera position (viewer coordinates, world axes) [m].
    """

    vis: Any
    recorder: SceneRecorder
    url: str | None = None
    server: LocalServer | None = None
    force_scale: float = 0.0
    wrench_scale: float = 0.0
    directions: tuple[str, ...] = field(default_factory=tuple)
    segments: tuple[tuple[float, float], ...] = field(default_factory=tuple)
    hand_faces: tuple[tuple[str, int, int], ...] = field(default_factory=tuple)
    camera: Array = field(default_factory=lambda: np.zeros(3))

    @property
    def paths(self) -> list[str]:
        """Paths of the scene nodes that hold geometry."""
        return self.recorder.paths()

    def static_html(self) -> str:
        """The scene as meshcat's self-contained HTML page (opens from ``file://``)."""
        return self.recorder.get_scene()

    def save_html(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`static_html` to ``path`` (atomically: :mod:`pingrasp.io.atomic`)."""
        out = Path(path)
        atomic_write_bytes(out, self.static_html().encode("utf-8"), "--html")
        return out

    def open(self) -> GraspView:
        """Open the live viewer in the default web browser."""
        if self.url is None:
            raise InputError("viewer", "no live viewer to open; use save_html() instead")
        webbrowser.open(self.url, new=2)
        return self

    def jupyter_cell(self, height: int = 500) -> Any:
        """The scene in a Jupyter cell (``IPython.display.HTML``; last line of a cell)."""
        from IPython.display import HTML

        return HTML(self._repr_html_(height))

    def _repr_html_(self, height: int = 500) -> str:
        style = f"height: {height}px; width: 100%; overflow: hidden; resize: both"
        if self.url is not None:
            frame = f'<iframe src="{self.url}" style="width:100%;height:100%;border:none"></iframe>'
        else:
            doc = self.static_html().replace("&", "&amp;").replace('"', "&quot;")
            frame = f'<iframe srcdoc="{doc}" style="width:100%;height:100%;border:none"></iframe>'
        return f'<div style="{style}">{frame}</div>'

    def close(self) -> None:
        """Stop the server :func:`show` started (if any)."""
        window = getattr(self.vis, "window", None)
        live = getattr(window, "live", None)
        sock = getattr(live, "zmq_socket", None)
        if sock is not None and self.server is not None:
            sock.close(linger=0)
        if self.server is not None:
            self.server.close()
            self.server = None

    def __enter__(self) -> GraspView:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ======================================================================================
# Public entry points
# ======================================================================================


def show(
    grasp: Grasp,
    results: Sequence[StabilityResult],
    viewer: Any | None = None,
    open: bool = False,
    **options: Any,
) -> GraspView:
    """Draw a grasp and its perturbed equilibria in a live meshcat viewer.

    Args:
        grasp: the grasp the results belong to.
        results: one stability result per direction (:func:`pingrasp.analyse`); may be
            empty (the grasp at rest only).
        viewer: a ``meshcat.Visualizer`` to draw into; None starts a server on 127.0.0.1
            (stop it with :meth:`GraspView.close`) and prints its URL.
        open: open the viewer in the default web browser.
        **options: :class:`SceneOptions` fields (force_scale, wrench_scale, duration,
            frames, play, visible).

    Returns:
        The handle (URL, static HTML, the server to close).

    Raises:
        ViewerUnavailableError: meshcat is not installed.
        InputError: a result does not fit the grasp, or a bad option.
    """
    meshcat = require_meshcat()
    opts = SceneOptions(**options)
    _check_results(grasp, results, opts)
    server = None
    live = viewer.window if viewer is not None else None
    if viewer is None:
        server = LocalServer()
        try:
            live = connect(server).window
        except BaseException:
            server.close()
            raise
    recorder = SceneRecorder()
    vis = meshcat.Visualizer(window=_TeeWindow(recorder, live))
    try:
        view = _draw(vis, recorder, grasp, results, opts)
    except BaseException:
        if server is not None:
            server.close()
        raise
    view.server = server
    view.url = getattr(live, "web_url", None)
    if server is not None:
        print(f"meshcat viewer: {view.url}", flush=True)
    if open and view.url:
        view.open()
    return view


def scene(grasp: Grasp, results: Sequence[StabilityResult], **options: Any) -> GraspView:
    """Build the scene in memory, without a server (see :func:`show` for the arguments)."""
    meshcat = require_meshcat()
    opts = SceneOptions(**options)
    _check_results(grasp, results, opts)
    recorder = SceneRecorder()
    vis = meshcat.Visualizer(window=_TeeWindow(recorder, None))
    return _draw(vis, recorder, grasp, results, opts)


def static_html(grasp: Grasp, results: Sequence[StabilityResult], **options: Any) -> str:
    """The scene of :func:`show` as meshcat's self-contained static HTML page.

    The page embeds meshcat's viewer and every drawing command: it needs no server and no
    network, opens from ``file://`` and keeps the animation and the scene controls.

    Raises:
        ViewerUnavailableError: meshcat is not installed.
        InputError: a result does not fit the grasp, or a bad option.
    """
    return scene(grasp, results, **options).static_html()


def save_html(
    grasp: Grasp,
    results: Sequence[StabilityResult],
    path: str | os.PathLike[str],
    **options: Any,
) -> Path:
    """Write :func:`static_html` to ``path`` (UTF-8); returns the path."""
    return scene(grasp, results, **options).save_html(path)


def direction_label(result: StabilityResult, index: int) -> tuple[str, str]:
    """The two lines of a direction's text label: what limits it, and α_max."""
    what = result.mode.replace("_", " ")
    if result.limiting_contact is not None:
        what += f" at {result.limiting_contact}"
    elif result.limiting_joint is not None:
        what += f" at {result.limiting_joint}"
    hit = result.diagnostics.get("collision") if result.mode == "collision" else None
    if isinstance(hit, dict) and "bodies" in hit:  # issue 15: the colliding pair
        what += f" of {' / '.join(str(b) for b in hit['bodies'])}"
    return f"d{index}: {what}", f"α_max = {result.alpha_max:.4g} N"


# ======================================================================================
# Drawing
# ======================================================================================


def _check_results(grasp: Grasp, results: Sequence[StabilityResult], opts: SceneOptions) -> None:
    n, m = grasp.n_contacts, grasp.space.n_components
    if opts.visible is not None and results and not 0 <= opts.visible < len(results):
        raise InputError(
            "visible", f"expected a direction index 0..{len(results) - 1}, got {opts.visible}"
        )
    for k, r in enumerate(results):
        if not isinstance(r, StabilityResult):
            raise InputError(f"results[{k}]", f"expected a StabilityResult, got {type(r).__name__}")
        if r.q.shape != (grasp.hand.nq,) or r.contact_forces.shape != (n, m):
            raise InputError(
                f"results[{k}]",
                f"does not fit the grasp (q {r.q.shape}, forces {r.contact_forces.shape}; "
                f"expected ({grasp.hand.nq},) and ({n}, {m})): analyse this grasp",
            )
        if r.pose.shape != (4, 4):
            raise InputError(f"results[{k}].pose", f"expected a 4x4 matrix, got {r.pose.shape}")


@dataclass(frozen=True)
class _State:
    """The grasp's state at one α: joints, object pose, contact forces."""

    alpha: float
    q: Array
    pose: Array
    forces: Array
    time: float = 0.0  # animation time [1/_FPS s]
    moments: Array | None = None  # soft-finger pads: moments about the normals [N·m], (n,)


class _Placer:
    """World placements of the drawn hand geometries (own Pinocchio data, not the hand's)."""

    def __init__(self, grasp: Grasp, parts: Sequence[HandPart]) -> None:
        hand = grasp.hand
        self.model = hand.model
        self.data = hand.model.createData()
        self.parts = list(parts)
        gmodel = None
        if self.parts:
            gmodel = hand.visual_model if self.parts[0].group == "visuals" else hand.collision_model
        self.gmodel = gmodel
        self.gdata = pin.GeometryData(gmodel) if gmodel is not None else None

    def _update(self, q: Array) -> None:
        pin.forwardKinematics(self.model, self.data, q)
        if self.gmodel is not None:
            pin.updateGeometryPlacements(self.model, self.data, self.gmodel, self.gdata)

    def placements(self, q: Array) -> list[tuple[str, Array]]:
        """(path below the hand node, 4x4 transform) of every drawn geometry.

        The transform is Pinocchio's placement of the geometry times the part's intrinsic
        placement (mesh vertices are already scaled by the URDF's ``scale``).
        """
        self._update(q)
        if self.gdata is None:
            return []
        return [
            (p.sub, np.array(self.gdata.oMg[p.index].homogeneous) @ p.intrinsic) for p in self.parts
        ]

    def frame_positions(self, q: Array) -> Array:
        """World positions of every frame of the model, shape (nframes, 3)."""
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        return np.array([np.asarray(p.translation) for p in self.data.oMf])

    def extents(self, q: Array) -> Array:
        """Frame origins and the corners of the geometries' bounding boxes, shape (k, 3)."""
        pts = [self.frame_positions(q)]
        self._update(q)
        if self.gmodel is None or self.gdata is None:
            return np.vstack(pts)
        corners = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], float)
        for p in self.parts:
            g = self.gmodel.geometryObjects[p.index]
            try:
                g.geometry.computeLocalAABB()  # a cache of the geometry's bounds
                lo = np.asarray(g.geometry.aabb_local.min_, dtype=float)
                hi = np.asarray(g.geometry.aabb_local.max_, dtype=float)
            except (AttributeError, RuntimeError, TypeError):
                continue
            local = lo + corners * (hi - lo)
            t = np.array(self.gdata.oMg[p.index].homogeneous)
            pts.append(local @ t[:3, :3].T + t[:3, 3])
        return np.vstack(pts)


class _Drawer:
    """Draws one scene into a meshcat visualizer."""

    def __init__(
        self, vis: Any, grasp: Grasp, results: Sequence[StabilityResult], opts: SceneOptions
    ) -> None:
        import meshcat.animation as ma
        import meshcat.geometry as mg

        self.mg = mg
        self.ma = ma
        self.vis = vis
        self.grasp = grasp
        self.results = list(results)
        self.opts = opts
        self.parts = hand_parts(grasp.hand, opts.max_faces, opts.mesh_dirs)
        self.placer = _Placer(grasp, self.parts)
        self.size = float(grasp.shape.bounding_radius)  # L [m]
        self.anim = ma.Animation(default_framerate=_FPS)
        # The tour: direction k is animated over [start_k, start_k + seg] (1/_FPS s), one
        # after the other, so one hand (each mesh embedded once) shows every direction.
        seg = _FPS * opts.duration
        self.states = []
        self.segments: list[tuple[float, float]] = []
        for k, r in enumerate(self.results):
            start = k * (seg + 1.0)
            states = self._states(r)
            if len(states) == 1:  # no path: the limit for the whole segment
                states = [replace(states[0], time=start), replace(states[0], time=start + seg)]
            else:
                top = states[-1].alpha
                states = [replace(st, time=start + seg * st.alpha / top) for st in states]
            self.states.append(states)
            self.segments.append((start / _FPS, (start + seg) / _FPS))
        self.force_scale = opts.force_scale or self._auto_force_scale()
        self.wrench_scale = opts.wrench_scale or self._auto_wrench_scale()
        self.eye, self.up = self._view_axes()
        pts = self._key_points()
        self.centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))  # the viewer's orbit centre
        self.radius = float(np.max(np.linalg.norm(pts - self.centre, axis=1)))

    # ----------------------------------------------------------- scales, states
    def _auto_force_scale(self) -> float:
        mags = [np.linalg.norm(self._force_o(c, c.preload)) for c in self.grasp.contacts]
        for r in self.results:
            for forces in (r.contact_forces, *np.asarray(r.path_forces)):
                mags += [np.linalg.norm(f) for f in forces]
        peak = max([m for m in mags if np.isfinite(m)] + [0.0])
        return float(0.8 * self.size / peak) if peak > 1e-12 else 0.01

    def _auto_wrench_scale(self) -> float:
        mags = [np.linalg.norm(self.grasp.base_load[:3])]
        mags += [np.linalg.norm(self.grasp.base_load[3:]) / self.size]
        for r in self.results:
            w = self._wrench6(r) * r.alpha_max
            mags += [np.linalg.norm(w[:3]), np.linalg.norm(w[3:]) / self.size]
        peak = max([m for m in mags if np.isfinite(m)] + [0.0])
        return float(1.2 * self.size / peak) if peak > 1e-12 else 0.01

    def _wrench6(self, r: StabilityResult) -> Array:
        d = np.asarray(r.direction, dtype=float)
        return d if d.shape == (6,) else self.grasp.space.embed_wrench(d)

    def _states(self, r: StabilityResult) -> list[_State]:
        """Animation states from α = 0 to α_max, the last one exactly the limit."""
        moments = r.diagnostics.get("contact_moments")  # soft-finger pads (docs/model.md)
        limit = _State(
            r.alpha_max,
            np.array(r.q),
            np.array(r.pose),
            np.array(r.contact_forces),
            moments=None if moments is None else np.asarray(moments, dtype=float),
        )
        path_moments = np.asarray(r.diagnostics.get("path_moments", []), dtype=float)
        pa = np.asarray(r.path_alpha, dtype=float)
        ok = (
            pa.size >= 2
            and r.path_q.shape[0] == pa.size
            and r.path_pose.shape[0] == pa.size
            and r.path_forces.shape[0] == pa.size
            and np.isfinite(r.alpha_max)
            and r.alpha_max > 0
        )
        if not ok:
            return [limit]
        order = np.argsort(pa, kind="stable")
        pa = pa[order]
        tq = np.array([self.grasp.hand.to_tangent(q) for q in np.asarray(r.path_q)[order]])
        poses = np.asarray(r.path_pose)[order]
        forces = np.asarray(r.path_forces)[order]
        with_moments = path_moments.shape[0] == pa.size
        if with_moments:
            path_moments = path_moments[order]
        alphas = np.linspace(0.0, r.alpha_max, self.opts.frames)
        out = []
        for a in alphas[:-1]:
            j = int(np.clip(np.searchsorted(pa, a, side="right") - 1, 0, pa.size - 2))
            span = pa[j + 1] - pa[j]
            t = float(np.clip((a - pa[j]) / span, 0.0, 1.0)) if span > 0 else 0.0
            q = self.grasp.hand.from_tangent((1 - t) * tq[j] + t * tq[j + 1])
            out.append(
                _State(
                    float(a),
                    q,
                    _interp_pose(poses[j], poses[j + 1], t),
                    (1 - t) * forces[j] + t * forces[j + 1],
                    moments=(1 - t) * path_moments[j] + t * path_moments[j + 1]
                    if with_moments
                    else limit.moments,
                )
            )
        out.append(limit)
        return out

    def _force_o(self, contact: Any, phi: Array) -> Array:
        """Contact force in the object frame [N] from its contact components."""
        full = np.zeros(3)
        phi = np.asarray(phi, dtype=float)
        if phi.shape == (3,):
            full = phi
        else:
            full[list(self.grasp.space.contact_components)] = phi
        return np.asarray(contact.frame @ full)

    def _view_axes(self) -> tuple[Array, Array]:
        """Unit vector from the scene centre to the camera, and the screen's up vector.

        Planar: from above (+z), x right and y up on the screen. Spatial: from the side
        where the object leaves the hand (hand frames' centroid to the object), raised.
        """
        if self.grasp.space.is_planar:
            eye = np.array([0.0, -0.12, 1.0])
        else:
            frames = self.placer.frame_positions(self.grasp.q)
            out = np.asarray(self.grasp.pose.position) - frames.mean(axis=0)
            norm = float(np.linalg.norm(out))
            eye = out / norm if norm > 1e-9 else np.array([0.6, -0.6, 0.5])
            eye = eye + np.array([0.0, 0.0, 0.6])
            if np.linalg.norm(eye[:2]) < 1e-6:
                eye[0] += 0.3
        eye /= np.linalg.norm(eye)
        up = np.array([0.0, 0.0, 1.0]) - eye[2] * eye
        return eye, up / np.linalg.norm(up)

    # ----------------------------------------------------------- primitives
    def node(self, path: str) -> Any:
        return self.vis[f"{_ROOT}/{path}" if path else _ROOT]

    def material(self, color: int, opacity: float = 1.0, basic: bool = False) -> Any:
        cls = self.mg.MeshBasicMaterial if basic else self.mg.MeshPhongMaterial
        return cls(color=color, opacity=opacity, transparent=opacity < 1.0)

    def arrow(self, path: str, color: int, radius: float, double: bool = False) -> None:
        """A unit arrow along the node's +y (shaft + cone head); scale y = length [m]."""
        mg = self.mg
        mat = self.material(color, basic=True)  # flat colour: arrows read at any angle
        shaft = 1.0 - (2 if double else 1) * _HEAD
        node = self.node(path)
        node["shaft"].set_object(mg.Cylinder(shaft, radius), mat)
        node["shaft"].set_transform(_translate([0.0, shaft / 2, 0.0]))
        head = mg.Cylinder(_HEAD, radiusTop=0.0, radiusBottom=2.5 * radius)
        node["head"].set_object(head, mat)
        node["head"].set_transform(_translate([0.0, 1.0 - _HEAD / 2, 0.0]))
        if double:
            node["head2"].set_object(head, mat)
            node["head2"].set_transform(_translate([0.0, shaft + _HEAD / 2, 0.0]))

    def text(self, path: str, line: str, width: float, transform: Array) -> None:
        mg = self.mg
        material = mg.MeshBasicMaterial(map=_TextTexture(line), transparent=True, depthTest=False)
        self.node(path).set_object(mg.Mesh(_Plane(width, width), material))
        self.node(path).set_transform(transform)

    # ----------------------------------------------------------- scene parts
    def draw(self) -> None:
        vis = self.vis
        vis["/Background"].set_property("visible", False)  # transparent: the page shows
        vis["/Grid"].set_property("visible", False)
        vis["/Axes"].set_property("visible", False)
        self.node("").set_transform(_translate(-self.centre))
        self.node("world").set_object(self.mg.triad(0.5 * self.size))
        self.draw_rest()
        self.draw_hand()
        for k, r in enumerate(self.results):
            self.draw_direction(k, r)
            shown = self.opts.visible is None or self.opts.visible == k
            if not shown:
                self.node(f"directions/{k}").set_property("visible", False)
        if self.results:
            self.draw_region()
        if self.anim.clips:
            self.tour_visibility()
            vis.set_animation(self.anim, play=self.opts.play, repetitions=1)
        self.set_camera()

    def _key_points(self) -> Array:
        """Points the view must hold: hand frames, object extents, limits, shape (k, 3)."""
        pts = [self.placer.extents(self.grasp.q)]
        pts += [self.placer.extents(s[-1].q) for s in self.states]
        centres = [np.asarray(self.grasp.pose.position)] + [r.position for r in self.results]
        for c in centres:
            pts.append(np.asarray(c) + self.size * np.vstack([np.eye(3), -np.eye(3)]))
        return np.vstack(pts)

    def camera_position(self) -> Array:
        """Where the camera goes (viewer coordinates, world axes; it looks at the origin).

        Along the view axis ``eye``, at the smallest distance at which every key point
        (hand geometry, object extents, limits) is inside meshcat's default camera's
        field of view (75 degrees vertically; the same taken horizontally, true for any
        window at least as wide as high) with a 10 % margin on the half-angle.
        """
        pts = self._key_points() - self.centre  # viewer coordinates (the root is shifted)
        right = np.cross(self.up, self.eye)
        depth = pts @ self.eye
        spread = np.maximum(np.abs(pts @ right), np.abs(pts @ self.up))
        tan_half = math.tan(0.9 * math.radians(CAMERA_FOV_DEG) / 2)
        distance = float(np.max(depth + spread / tan_half))
        return self.eye * max(distance, 1e-3)

    def set_camera(self) -> None:
        eye_w = self.camera_position()
        # The camera lives in meshcat's "rotated" frame (y up): world (a, b, c) -> (a, c, -b).
        local = [float(eye_w[0]), float(eye_w[2]), float(-eye_w[1])]
        self.vis["/Cameras/default/rotated/<object>"].set_property("position", local)

    def draw_hand(self) -> None:
        """The hand, once: its geometries at ``/pingrasp/hand``, animated along the tour."""
        for p in self.parts:
            self.node(f"hand/{p.sub}").set_object(p.geometry, p.material)
        shown = self.opts.visible
        q = self.grasp.q if shown is None or not self.results else self.results[shown].q
        for sub, t in self.placer.placements(q):
            self.node(f"hand/{sub}").set_transform(t)
        states = [st for states in self.states for st in states]
        if len(states) > 1 and self.parts:
            frames = [self.placer.placements(st.q) for st in states]
            for i, (sub, _) in enumerate(frames[0]):
                self.animate(f"hand/{sub}", states, [f[i][1] for f in frames])

    def tour_visibility(self) -> None:
        """Direction k's group is visible during its segment of the tour only."""
        if len(self.results) < 2:
            return
        last = len(self.results) - 1
        for k, states in enumerate(self.states):
            start, end = states[0].time, states[-1].time
            keys: list[tuple[float, bool]] = [(0.0, k == 0)]
            if k > 0:
                keys.append((start, True))
            if k < last:
                keys.append((end + 0.5, False))
            clip = self.ma.AnimationClip(fps=_FPS)
            clip.tracks["visible"] = self.ma.AnimationTrack(
                "visible", "boolean", [t for t, _ in keys], [v for _, v in keys]
            )
            self.anim.clips[self.node(f"directions/{k}").path] = clip

    def draw_object(self, path: str, pose: Array, rest: bool) -> None:
        mg = self.mg
        shape = self.grasp.shape
        mat = self.material(REST_COLOR, 0.18) if rest else self.material(OBJECT_COLOR, 0.25)
        rot_y_to_z = _rotation_matrix(np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]]))
        if isinstance(shape, Disc):
            geom, intrinsic = mg.Cylinder(0.15 * shape.radius, shape.radius), rot_y_to_z
        elif isinstance(shape, Cylinder):
            geom, intrinsic = mg.Cylinder(shape.length, shape.radius), rot_y_to_z
        elif isinstance(shape, Sphere):
            geom, intrinsic = mg.Sphere(shape.radius), np.eye(4)
        elif isinstance(shape, Box):
            geom, intrinsic = mg.Box([shape.size_x, shape.size_y, shape.size_z]), np.eye(4)
        elif isinstance(shape, Mesh):
            geom, intrinsic = object_mesh(shape.vertices, shape.faces), np.eye(4)
        else:
            geom, intrinsic = mg.Sphere(self.size), np.eye(4)
        self.node(f"{path}/shape").set_object(geom, mat)
        self.node(f"{path}/shape").set_transform(intrinsic)
        self.node(f"{path}/frame").set_object(mg.triad(0.6 * self.size))
        self.node(path).set_transform(pose)

    def draw_contacts(self, path: str, states: list[_State], limiting: str | None) -> None:
        mg = self.mg
        h = 0.5 * self.size
        for j, c in enumerate(self.grasp.contacts):
            base = f"{path}/contacts/{c.finger}"
            hot = c.finger == limiting
            point = mg.Sphere(0.035 * self.size)
            self.node(f"{base}/point").set_object(
                point, self.material(LIMIT_POINT_COLOR if hot else POINT_COLOR)
            )
            self.node(f"{base}/point").set_transform(_translate(c.point))
            cone = mg.Cylinder(h, radiusTop=0.0, radiusBottom=h * c.mu)
            color = LIMIT_CONE_COLOR if hot else CONE_COLOR
            self.node(f"{base}/cone").set_object(cone, self.material(color, CONE_OPACITY))
            n = np.asarray(c.normal, dtype=float)
            cone_t = np.eye(4)
            cone_t[:3, :3] = _rotation_y_to(-n)
            cone_t[:3, 3] = np.asarray(c.point) + n * h / 2  # apex (local +y/2) at the point
            self.node(f"{base}/cone").set_transform(cone_t)
            self.arrow(f"{base}/force", FORCE_COLOR, 0.035 * self.size)
            mats = [
                _arrow_matrix(c.point, self._force_o(c, s.forces[j]), self.force_scale)
                for s in states
            ]
            self.node(f"{base}/force").set_transform(mats[-1])
            if len(states) > 1:
                self.animate(f"{base}/force", states, mats)
            if c.model == "soft":
                self._draw_pad_moment(f"{base}/moment", j, c, states)

    def _draw_pad_moment(self, path: str, j: int, contact: Any, states: list[_State]) -> None:
        """A soft pad's moment about its normal: a double-headed arrow along ``m_n n``.

        Its length is ``m_n / size`` on the force scale (a moment ``size`` [N·m] is drawn
        like a force of 1 N), pointing into the object for ``m_n > 0``.
        """
        self.arrow(path, MOMENT_COLOR, 0.03 * self.size, double=True)
        n = np.asarray(contact.normal, dtype=float)

        def vector(s: _State) -> Array:
            m = 0.0 if s.moments is None else float(s.moments[j])
            return np.asarray(n * m / self.size)

        mats = [_arrow_matrix(contact.point, vector(s), self.force_scale) for s in states]
        self.node(path).set_transform(mats[-1])
        if len(states) > 1:
            self.animate(path, states, mats)

    def draw_loads(self, path: str, states: list[_State], r: StabilityResult | None) -> None:
        w0 = np.asarray(self.grasp.base_load, dtype=float)
        parts: list[tuple[str, int, Array, float]] = []
        if np.linalg.norm(w0[:3]) > 0:
            parts.append(("base", BASE_LOAD_COLOR, w0[:3], 0.0))
        if np.linalg.norm(w0[3:]) > 0:
            parts.append(("base_moment", BASE_LOAD_COLOR, w0[3:] / self.size, 0.0))
        if r is not None:
            d = self._wrench6(r)
            if np.linalg.norm(d[:3]) > 0:
                parts.append(("disturbance", DISTURBANCE_COLOR, d[:3], 1.0))
            if np.linalg.norm(d[3:]) > 0:
                parts.append(("disturbance_moment", DISTURBANCE_COLOR, d[3:] / self.size, 1.0))
        if not parts:
            return
        centres = [np.asarray(s.pose[:3, 3]) for s in states]
        self.node(path).set_transform(_translate(centres[-1]))
        if len(states) > 1:
            self.animate(path, states, [_translate(p) for p in centres])
        for name, color, vec, grows in parts:
            sub = f"{path}/{name}"
            self.arrow(sub, color, 0.03 * self.size, double=name.endswith("moment"))
            mats = [
                _arrow_matrix(np.zeros(3), vec * (s.alpha if grows else 1.0), self.wrench_scale)
                for s in states
            ]
            self.node(sub).set_transform(mats[-1])
            if grows and len(states) > 1:
                self.animate(sub, states, mats)

    def draw_rest(self) -> None:
        g = self.grasp
        rest = _State(
            0.0,
            np.array(g.q),
            g.pose.matrix(),
            np.array([c.preload[list(g.space.contact_components)] for c in g.contacts]),
            moments=np.array([c.preload_moment for c in g.contacts]),
        )
        self.draw_object("rest/object", rest.pose, rest=True)
        self.draw_contacts("rest/object", [rest], None)
        self.draw_loads("rest/load", [rest], None)

    def draw_direction(self, k: int, r: StabilityResult) -> None:
        states = self.states[k]
        base = f"directions/{k}"
        self.draw_object(f"{base}/object", states[-1].pose, rest=False)
        if len(states) > 1:
            self.animate(f"{base}/object", states, [s.pose for s in states])
        self.draw_contacts(f"{base}/object", states, r.limiting_contact)
        self.draw_loads(f"{base}/load", states, r)
        line1, line2 = direction_label(r, k)
        width = 0.7 * self.radius
        place = np.eye(4)  # facing the camera, near the top of the view
        right = np.cross(self.up, self.eye)
        place[:3, :3] = np.column_stack([right, self.up, self.eye])
        place[:3, 3] = self.centre + self.up * (0.85 * self.radius)
        label = f"{base}/limit/{r.mode}"
        self.text(label, line1, width, place)
        self.text(f"{label}/alpha", line2, width, _translate([0.0, -0.14 * width, 0.0]))
        self.draw_collision(base, r)

    def draw_collision(self, base: str, r: StabilityResult) -> None:
        """Issue 15: mark the colliding pair at the limit (its two nearest points, world)."""
        hit = r.diagnostics.get("collision") if r.mode == "collision" else None
        if not isinstance(hit, dict) or "points" not in hit:
            return
        for name, p in zip(("first", "second"), hit["points"], strict=True):
            path = f"{base}/collision/{name}"
            self.node(path).set_object(
                self.mg.Sphere(0.05 * self.size), self.material(LIMIT_POINT_COLOR)
            )
            self.node(path).set_transform(_translate(p))

    def draw_region(self) -> None:
        mg = self.mg
        pts = np.array([r.position for r in self.results], dtype=float)
        ref = np.asarray(self.states[0][0].pose[:3, 3])
        radius = 0.02 * self.size
        dot = mg.Sphere(radius)
        for k, p in enumerate(pts):
            self.node(f"region/points/{k}").set_object(dot, self.material(REGION_COLOR))
            self.node(f"region/points/{k}").set_transform(_translate(p))
        fill = self.material(REGION_COLOR, 0.25)
        if self.grasp.space.is_planar and len(pts) >= 2:
            rel = pts - ref
            order = np.argsort(np.arctan2(rel[:, 1], rel[:, 0]), kind="stable")
            loop = pts[order]
            if len(loop) >= 3:
                verts = np.vstack([ref, loop])
                m = len(loop)
                faces = [[0, 1 + i, 1 + (i + 1) % m] for i in range(m)]
                self.node("region/fill").set_object(mg.TriangularMeshGeometry(verts, faces), fill)
            segs = [(loop[i], loop[(i + 1) % len(loop)]) for i in range(len(loop))]
            if len(loop) == 2:
                segs = segs[:1]
            for i, (a, b) in enumerate(segs):
                length = float(np.linalg.norm(b - a))
                if length < 1e-12:
                    continue
                self.node(f"region/boundary/{i}").set_object(
                    mg.Cylinder(length, 0.5 * radius), self.material(REGION_COLOR)
                )
                t = np.eye(4)
                t[:3, :3] = _rotation_y_to(b - a)
                t[:3, 3] = (a + b) / 2
                self.node(f"region/boundary/{i}").set_transform(t)
        elif len(pts) >= 4:
            hull = _hull(pts)
            if hull is not None:
                self.node("region/fill").set_object(mg.TriangularMeshGeometry(pts, hull), fill)
        for k, r in enumerate(self.results):
            w = self._wrench6(r) * r.alpha_max
            if np.linalg.norm(w[:3]) > 0:
                self.arrow(f"region/wrenches/{k}", WRENCH_COLOR, 0.01 * self.size)
                self.node(f"region/wrenches/{k}").set_transform(
                    _arrow_matrix(ref, w[:3], self.wrench_scale)
                )
            if np.linalg.norm(w[3:]) > 0:
                sub = f"region/wrenches/{k}_moment"
                self.arrow(sub, WRENCH_COLOR, 0.01 * self.size, double=True)
                self.node(sub).set_transform(
                    _arrow_matrix(ref, w[3:] / self.size, self.wrench_scale)
                )

    def animate(self, path: str, states: list[_State], matrices: Sequence[Array]) -> None:
        """Key frames of a node at each state's time (tracks that do not change are left out).

        Each state carries its time (direction k's segment of the tour: ``duration``
        seconds from α = 0 to α_max, proportional to α).
        """
        times = [s.time for s in states]
        parts = [_decompose(t) for t in matrices]
        clip = self.ma.AnimationClip(fps=_FPS)
        for i, (name, jstype) in enumerate(_TRACKS):
            values = [p[i] for p in parts]
            if np.ptp(np.array(values), axis=0).max() <= 1e-12:
                continue  # constant: the node's static transform already has it
            track = self.ma.AnimationTrack(name, jstype, list(times), values)
            clip.tracks[name] = track
        if clip.tracks:
            self.anim.clips[self.node(path).path] = clip


def _draw(
    vis: Any,
    recorder: SceneRecorder,
    grasp: Grasp,
    results: Sequence[StabilityResult],
    opts: SceneOptions,
) -> GraspView:
    drawer = _Drawer(vis, grasp, results, opts)
    drawer.draw()
    return GraspView(
        vis=vis,
        recorder=recorder,
        force_scale=drawer.force_scale,
        wrench_scale=drawer.wrench_scale,
        directions=tuple(f"{_ROOT}/directions/{k}" for k in range(len(results))),
        segments=tuple(drawer.segments),
        hand_faces=tuple((p.sub, p.faces, p.source_faces) for p in drawer.parts),
        camera=drawer.camera_position(),
    )


# ======================================================================================
# Geometry helpers
# ======================================================================================


def _translate(p: ArrayLike) -> Array:
    t = np.eye(4)
    t[:3, 3] = np.asarray(p, dtype=float)
    return t


def _rotation_matrix(r: Array) -> Array:
    t = np.eye(4)
    t[:3, :3] = r
    return t


def _rotation_y_to(v: ArrayLike) -> Array:
    """The smallest rotation taking +y to the direction of v, shape (3, 3)."""
    u = np.asarray(v, dtype=float)
    norm = float(np.linalg.norm(u))
    if norm < 1e-15:
        return np.eye(3)
    u = u / norm
    y = np.array([0.0, 1.0, 0.0])
    c = float(np.dot(y, u))
    if c < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])  # half turn about x
    axis = np.cross(y, u)
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + k + k @ k / (1.0 + c)


def _arrow_matrix(origin: ArrayLike, vector: ArrayLike, scale: float) -> Array:
    """Transform of a unit +y arrow: at ``origin``, along ``vector``, ``scale |vector|`` long."""
    v = np.asarray(vector, dtype=float)
    length = max(float(np.linalg.norm(v)) * scale, 1e-9)
    t = np.eye(4)
    t[:3, :3] = _rotation_y_to(v) @ np.diag([1.0, length, 1.0])
    t[:3, 3] = np.asarray(origin, dtype=float)
    return t


def _decompose(t: Array) -> tuple[list[float], list[float], list[float]]:
    """Position, quaternion (x, y, z, w) and per-axis scale of ``R diag(s)`` + p."""
    m = np.asarray(t[:3, :3], dtype=float)
    scale = np.linalg.norm(m, axis=0)
    quat = pin.Quaternion(m / np.where(scale > 0, scale, 1.0))
    quat.normalize()
    return (
        [float(x) for x in t[:3, 3]],
        [float(quat.x), float(quat.y), float(quat.z), float(quat.w)],
        [float(x) for x in scale],
    )


def _interp_pose(a: Array, b: Array, t: float) -> Array:
    """Pose between two 4x4 poses: position linear, rotation along the geodesic."""
    out = np.eye(4)
    ra, rb = np.asarray(a[:3, :3]), np.asarray(b[:3, :3])
    out[:3, :3] = ra @ pin.exp3(t * pin.log3(ra.T @ rb))
    out[:3, 3] = (1 - t) * np.asarray(a[:3, 3]) + t * np.asarray(b[:3, 3])
    return out


def _hull(points: Array) -> Array | None:
    """Triangles of the convex hull of points (k, 3), or None when degenerate."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        return np.asarray(ConvexHull(points).simplices)
    except (QhullError, ValueError):
        return None


@functools.cache
def _plane_class() -> type:
    import meshcat.geometry as mg

    class Plane(mg.Geometry):
        """three.js PlaneGeometry (meshcat 0.3.2 has none in Python)."""

        def __init__(self, width: float, height: float) -> None:
            super().__init__()
            self.width = width
            self.height = height

        def lower(self, object_data: Any) -> dict[str, Any]:
            return {
                "uuid": self.uuid,
                "type": "PlaneGeometry",
                "width": float(self.width),
                "height": float(self.height),
                "widthSegments": 1,
                "heightSegments": 1,
            }

    return Plane


@functools.cache
def _texture_class() -> type:
    import meshcat.geometry as mg

    class TextTexture(mg.Texture):
        """meshcat's ``_text`` canvas texture (drawn by the viewer; no Python class in 0.3.2)."""

        def __init__(self, text: str, font_size: int = 40, font_face: str = "sans-serif") -> None:
            super().__init__()
            self.text = text
            self.font_size = font_size
            self.font_face = font_face

        def lower(self, object_data: Any) -> dict[str, Any]:
            return {
                "uuid": self.uuid,
                "type": "_text",
                "text": self.text,
                "font_size": self.font_size,
                "font_face": self.font_face,
            }

    return TextTexture


def _Plane(width: float, height: float) -> Any:
    return _plane_class()(width, height)


def _TextTexture(text: str) -> Any:
    return _texture_class()(text)
