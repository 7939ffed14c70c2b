"""Grasp files: a grasp (and the analysis to run on it) as a small TOML document.

:func:`load_grasp` reads a file into a validated :class:`~pingrasp.Grasp`;
:func:`load_grasp_file` also returns the ``[analysis]`` section (:class:`GraspFile`);
:func:`dump_grasp` writes a grasp back, so that reading the file again gives the same
grasp (q, contacts, preload, gains, base load) to round-off. :func:`grasp_from_dict` and
:func:`grasp_to_dict` do the same on the parsed dict. Units are SI (m, rad, N, N·m, kg);
frames and signs follow docs/model.md (world = the hand's base frame).

Schema (the full reference, with every default, is ``docs/grasp_file.md``)::

    name = "paper"                 # optional label (default: the file name)
    space = "planar"               # "planar" or "spatial" (default: planar for a disc)

    [hand]
    urdf = "planar_two_finger"     # URDF path (relative to this file) or a hand name
    fingers = ["finger1_tip", "finger2_tip"]   # optional: fingertip frames, or tables
                                   # {frame, name, tip_radius [m], tip_center [m]}
    position = [0.0, 0.0, 0.0]     # optional: the hand base in the world [m] (and rpy,
                                   #   quat_xyzw or rotation); object, load, preload_world
                                   #   and directions are then in world axes (issue 15)

    [object]
    shape = "disc"                 # disc | sphere | cylinder | box, sizes as keys below,
    radius = 0.1                   #   or an inline table {type = "box", size_x = ..., ...}
    position = [0.0, 0.2732, 0.0]  # [m], world
    rpy = [0.0, 0.0, 0.0]          # optional [rad]; or quat_xyzw, or rotation (3x3)
    mass = 1.0                     # optional [kg] (default 0)

    [grasp]
    q = [...]                      # [rad] (nq); absent: IK places each contacts[].surface
                                   #   or a table {joint = value, default = 0.0} (issue 15)
    q_start = [...]                # optional IK start (only without q)
    gains = 5.0                    # required [N·m/rad]: one, nv values, or a table
                                   #   {default = 5.0, finger1_joint1 = 3.0}
    mu = 1.0                       # required friction coefficient
    compliance = 0.0               # optional [m/N]: scalar, [t, n] or [t1, t2, n]
    squeeze = 5.0                  # optional [N]: instead of contacts[].preload
    cone = "exact"                 # optional: "exact" or "pyramid"
    object_dofs = [0, 1, 2, 3, 4, 5]   # optional, spatial only
    contact_tol = 1e-6             # optional [m]: allowed tip-surface gap
    tip_geometry = "centre"        # optional: what hand.fingers[].tip_radius r means:
                                   #   "centre" (default): the finger's tip point is the
                                   #   sphere centre, r from the surface; "surface": the
                                   #   tip point touches, the centre is r outward
    rolling = true                 # optional: tip spheres roll (default) or stay fixed
    effort = {finger1_joint1 = 2.0}    # optional [N·m] torque limits by joint name,
                                   #   overriding the URDF's effort (inf: no limit)
    contact_model = "point"        # optional: "point" (default) or "soft" (3D), every
                                   #   contact; torsional_friction [m] and
                                   #   torsional_compliance [rad/(N·m)] as defaults too

    [[contacts]]                   # one table per contact
    finger = "finger1_tip"
    preload = [0.0, 5.0]           # [N] (t, n) planar or (t1, t2, n) spatial
    surface = [0.0]                # surface parameters; only (and required) without q
    mu = 1.0                       # optional per-contact override
    compliance = 0.0               # optional per-contact override
    model = "soft"                 # optional per-contact override: a soft-finger pad
    torsional_friction = 0.005     #   γ [m] (> 0 for soft), torsional_compliance
    torsional_compliance = 1.0     #   c_τ [rad/(N·m)], preload_moment [N·m] (default 0)

    [[contacts]]                   # a contact on any link (issue 15), instead of finger
    link = "palm"                  #   a link of the hand (named "palm", "palm#2", ...)
    point = [0.0, 0.0, 0.01]       #   optional [m], link frame; absent: the closest point
                                   #   of the link's collision geometry to the object
    radius = 0.0                   #   optional [m]: a sphere there (rolls)
    preload_world = [0.0, 1.0, 0.0]    # [N] instead of preload: world axes

    [load]
    gravity = [0.0, -9.81, 0.0]    # optional [m/s²]; the weight is object.mass * gravity
    wrench = [0.0, 0.0, 0.0]       # optional constant world wrench: (Fx, Fy, Mz) planar
                                   #   or (Fx, Fy, Fz, Mx, My, Mz) [N, N·m]

    [analysis]
    method = "equilibrium"         # "equilibrium" | "incremental" | "linear"
    directions = [[-1.0, 0.0, 0.0]]    # optional (k, n_object), normalised by the solver
    [analysis.incremental]         # optional solver options, one table per method
    step = 0.01

Every key is checked: an unknown key is an :class:`~pingrasp.UnknownNameError` that
suggests the closest valid key, and every other error is an :class:`~pingrasp.InputError`
(or a subclass) whose ``field`` is the TOML path of the value, e.g.
``contacts[1].preload``. A file that is missing, larger than :data:`MAX_FILE_BYTES` or not
valid TOML raises :class:`~pingrasp.ModelLoadError` with the file name (and the line).
"""

from __future__ import annotations

import dataclasses
import difflib
import os
import re
import types
import warnings
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..exceptions import IKError, InputError, ModelLoadError, PinGraspError, UnknownNameError
from ..model.fingers import FingerSpec
from ..model.grasp import MAX_COMPLIANCE, MAX_MU, MIN_COMPLIANCE, TIP_GEOMETRIES, Grasp
from ..model.hand import Hand
from ..model.links import (
    SITE_SEPARATOR,
    LinkPoint,
    body_frame_id,
    check_link_point,
    link_names,
    site_name,
)
from ..model.objects import SHAPES, Pose, Shape, shape_from_dict
from ..model.spatial import safe_unit
from ..model.torque import effort_overrides
from ..safety import check_urdf_file, read_toml_file
from ..stability.options import SolverOptions
from ..stability.solver import OPTIONS, parse_options
from .fields import (
    choice,
    describe_value,
    integer,
    is_number,
    list_value,
    matrix,
    number,
    string,
    vector,
)
from .mesh_file import MESH_KEYS, read_mesh_object, snapped_params
from .soft_fields import SOFT_CONTACT_KEYS, SOFT_GRASP_KEYS, read_soft_contact, soft_grasp_kwargs
from .toml_writer import join_key, key_text

Array = NDArray[np.float64]

#: Largest grasp file read [bytes] (1 MiB); a grasp file is a few hundred lines at most.
MAX_FILE_BYTES = 1 << 20
#: Solver options each ``[analysis.<method>]`` table accepts (every option of the method).
METHOD_OPTIONS: dict[str, tuple[str, ...]] = {m: o.names() for m, o in OPTIONS.items()}

#: Keys of [hand] that give the hand base frame's pose in the world (issue 15).
_BASE_POSE_KEYS = ("position", "rpy", "quat_xyzw", "rotation")
_TOP_KEYS = ("name", "space", "hand", "object", "grasp", "contacts", "load", "analysis")
_HAND_KEYS = ("urdf", "fingers", "root_link", "locked", *_BASE_POSE_KEYS)
_FINGER_KEYS = ("frame", "name", "tip_radius", "tip_center")
_POSE_KEYS = ("position", "rpy", "quat_xyzw", "rotation")
_GRASP_KEYS = (
    "q",
    "q_start",
    "gains",
    "mu",
    "compliance",
    "squeeze",
    "cone",
    "object_dofs",
    "contact_tol",
    "tip_geometry",
    "rolling",
    "effort",
    *SOFT_GRASP_KEYS,
)
#: Keys of a [[contacts]] table on any link and in world axes (issue 15).
_LINK_CONTACT_KEYS = ("link", "point", "radius", "preload_world")
_CONTACT_KEYS = (
    "finger",
    "preload",
    "surface",
    "mu",
    "compliance",
    "surface_point",
    *_LINK_CONTACT_KEYS,
    *SOFT_CONTACT_KEYS,
)
_LOAD_KEYS = ("gravity", "wrench")
_ANALYSIS_KEYS = ("method", "directions", *METHOD_OPTIONS)
_TABLES = ("hand", "object", "grasp", "load", "analysis", *METHOD_OPTIONS)


@dataclass(frozen=True)
class GraspFile:
    """A grasp file read by :func:`load_grasp_file`.

    Attributes:
        grasp: the grasp.
        directions: the ``[analysis]`` disturbance directions, shape (k, n_object), as
            written (the solvers normalise them), or None when the file gives none.
        method: the stability method to run (``"equilibrium"`` unless the file says).
        options: solver options per method, e.g. ``{"incremental": {"step": 0.01}}``
            (read-only mappings; methods without options are absent).
        path: the file read (None for :func:`grasp_file_from_dict`).
    """

    grasp: Grasp
    directions: Array | None
    method: str
    options: Mapping[str, Mapping[str, float | int | bool]]
    path: Path | None = None

    def options_for(self, method: str) -> dict[str, float | int | bool]:
        """The file's options for ``method`` (an empty dict if none), as a new dict."""
        return dict(self.options.get(method, {}))

    def solver_options(self, method: str) -> SolverOptions:
        """The validated options of ``method``: the file's values over the defaults.

        Errors found later (e.g. a load step too small for this grasp) name the TOML path
        of the value, ``analysis.<method>.<option>``.
        """
        return parse_options(method, self.options_for(method), prefix=f"analysis.{method}.")


# ======================================================================================
# Reading
# ======================================================================================


def load_grasp(path: str | os.PathLike[str]) -> Grasp:
    """Read a grasp file (or a shipped example by name, e.g. ``"paper_planar"``).

    Args:
        path: a ``.toml`` grasp file, or the name of a file in ``pingrasp.examples``.

    Returns:
        The validated grasp.

    Raises:
        ModelLoadError: the file is missing, too large or not valid TOML, or its hand
            cannot be loaded.
        InputError: a value in the file is invalid (``field`` is its TOML path).
    """
    return load_grasp_file(path).grasp


def load_grasp_file(path: str | os.PathLike[str]) -> GraspFile:
    """Read a grasp file with its ``[analysis]`` section.

    Args:
        path: a ``.toml`` grasp file, or the name of a file in ``pingrasp.examples``.

    Returns:
        The grasp, the directions, the method and the solver options.

    Raises:
        ModelLoadError: the file is missing, too large or not valid TOML, or its hand
            cannot be loaded.
        InputError: a value in the file is invalid (``field`` is its TOML path; the
            message ends with the file name).
    """
    file = resolve_grasp_path(path)
    data = _read_toml(file)
    try:
        return grasp_file_from_dict(data, file.parent, path=file)
    except InputError as exc:
        raise _relabel(exc, exc.field, f" (in {file})") from exc


def grasp_from_dict(data: Mapping[str, Any], base_dir: str | os.PathLike[str] = ".") -> Grasp:
    """Build a grasp from a parsed grasp file (see the module docstring for the schema).

    Args:
        data: the parsed TOML document.
        base_dir: folder that relative URDF paths are read from.

    Raises:
        InputError: a value is invalid (``field`` is its TOML path).
        ModelLoadError: the hand cannot be loaded.
    """
    return grasp_file_from_dict(data, base_dir).grasp


def grasp_file_from_dict(
    data: Mapping[str, Any],
    base_dir: str | os.PathLike[str] = ".",
    path: Path | None = None,
) -> GraspFile:
    """Build a :class:`GraspFile` from a parsed grasp file.

    Args:
        data: the parsed TOML document.
        base_dir: folder that relative URDF paths are read from.
        path: the file the document came from (recorded in the result; also the default
            grasp name).

    Raises:
        InputError: a value is invalid (``field`` is its TOML path).
        ModelLoadError: the hand cannot be loaded.
    """
    top = _table(data, "", _TOP_KEYS, required=("hand", "object", "grasp", "contacts"))
    name = string(top["name"], "name") if "name" in top else (path.stem if path else "grasp")
    hand = _read_hand(top["hand"], Path(base_dir))
    shape, pose, mass = _read_object(top["object"], Path(base_dir))
    space = (
        choice(top["space"], "space", ("planar", "spatial"), "space") if "space" in top else None
    )
    is_planar = shape.planar if space is None else space == "planar"
    m = 2 if is_planar else 3
    grasp_t = _table(top["grasp"], "grasp", _GRASP_KEYS, required=("gains", "mu"))
    contacts = _read_contacts(top["contacts"], hand, shape, has_q="q" in grasp_t, m=m)
    fingers = [c["finger"] for c in contacts]
    kwargs = _grasp_kwargs(grasp_t, hand, contacts, is_planar, m)
    gravity, wrench = _read_load(top.get("load"), is_planar, has_mass=mass is not None)
    base = _read_base_pose(top["hand"])  # the hand base in the world (issue 15)
    rot = np.eye(3)
    if base is not None:
        pose, rot = _to_base(base, pose, is_planar)
        gravity = None if gravity is None else rot @ gravity
        wrench = None if wrench is None else np.concatenate([rot @ wrench[:3], rot @ wrench[3:]])
        for c in contacts:
            if "preload_world" in c:
                c["preload_world"] = rot @ c["preload_world"]
    kwargs.update(mass=mass or 0.0, gravity=gravity, base_load=wrench, name=name, planar=is_planar)
    links = {c["finger"]: c["link_point"] for c in contacts if "link_point" in c}
    if links:
        kwargs["link_points"] = links
    labels = _library_labels(fingers, squeeze="squeeze" in grasp_t)
    with _labelled(labels):
        if "q" in grasp_t:
            q = _configuration(grasp_t["q"], hand)
            grasp = Grasp.from_configuration(hand, q, shape, pose, fingers, **kwargs)
            if any("preload_world" in c for c in contacts):
                _world_preloads(grasp, contacts, kwargs)
                grasp = Grasp.from_configuration(hand, q, shape, pose, fingers, **kwargs)
        else:
            q_start = (
                vector(grasp_t["q_start"], "grasp.q_start", hand.nq)
                if "q_start" in grasp_t
                else None
            )
            surfaces = {c["finger"]: c["surface"] for c in contacts}
            try:
                grasp = Grasp.from_contact_points(hand, shape, pose, surfaces, q_start, **kwargs)
            except IKError as exc:
                raise IKError(f"contacts[*].surface: {exc}", exc.residual, exc.q) from exc
    method, directions, options = _read_analysis(top.get("analysis"), grasp)
    if base is not None and directions is not None:  # world axes -> the hand base's
        directions = _rotate_wrenches(
            directions, rot, grasp.space.object_dofs, "analysis.directions"
        )
        directions.setflags(write=False)
    return GraspFile(grasp, directions, method, options, path)


def resolve_grasp_path(path: str | os.PathLike[str]) -> Path:
    """The grasp file ``path`` names: the file itself or a shipped example.

    Args:
        path: a file path, or the name (with or without ``.toml``) of a file in the
            ``pingrasp.examples`` package, e.g. ``"paper_planar"``.

    Raises:
        ModelLoadError: neither exists (the message lists the shipped examples).
    """
    if not os.fspath(path):
        raise ModelLoadError("grasp file: expected a file path or a shipped example name, got ''")
    given = Path(path).expanduser()
    if given.is_file():
        return given
    if given.exists():
        raise ModelLoadError(f"grasp file '{given}' is not a regular file")
    text = os.fspath(path)
    examples = shipped_examples()
    if given.name == text and given.suffix in ("", ".toml"):
        stem = given.stem if given.suffix else text
        if stem in examples:
            return _example_path(stem)
    close = difflib.get_close_matches(given.stem, examples, n=1)
    hint = f" (did you mean '{close[0]}'?)" if close else ""
    raise ModelLoadError(
        f"grasp file '{text}' not found{hint}; shipped examples: {', '.join(examples) or 'none'}"
    )


def shipped_examples() -> list[str]:
    """Names of the grasp files shipped in ``pingrasp.examples`` (without ``.toml``)."""
    from importlib.resources import files

    try:
        folder = files("pingrasp.examples")
    except ModuleNotFoundError:  # pragma: no cover - broken install
        return []
    return sorted(p.name[: -len(".toml")] for p in folder.iterdir() if p.name.endswith(".toml"))


def _example_path(stem: str) -> Path:
    from importlib.resources import files

    return Path(str(files("pingrasp.examples").joinpath(f"{stem}.toml")))


def _read_toml(file: Path) -> dict[str, Any]:
    # a regular file of at most 1 MiB, UTF-8, nested at most MAX_TOML_DEPTH deep
    return read_toml_file(file, MAX_FILE_BYTES, "grasp file")


# --------------------------------------------------------------------------- sections


def _read_hand(value: Any, base_dir: Path) -> Hand:
    t = _table(value, "hand", _HAND_KEYS, required=("urdf",))
    spec = string(t["urdf"], "hand.urdf")
    root_link = string(t["root_link"], "hand.root_link") if "root_link" in t else None
    locked: dict[str, float] | None = None
    if "locked" in t:
        if not isinstance(t["locked"], Mapping):
            raise InputError(
                "hand.locked",
                f"expected a table {{joint = value}}, got {describe_value(t['locked'])}",
            )
        locked = {str(k): number(v, f"hand.locked.{k}") for k, v in t["locked"].items()}
    fingers: list[str | FingerSpec] | None = None
    if "fingers" in t:
        fingers = [
            _finger_spec(v, f"hand.fingers[{i}]")
            for i, v in enumerate(list_value(t["fingers"], "hand.fingers"))
        ]
        if not fingers:
            raise InputError("hand.fingers", "expected at least one fingertip frame")
    candidate = Path(spec).expanduser()
    if not candidate.is_absolute():
        candidate = base_dir / candidate
    looks_like_path = spec.lower().endswith((".urdf", ".xml")) or "/" in spec or os.sep in spec
    labels = {
        "hand": "hand.urdf",
        "fingers": "hand.fingers",
        "root_link": "hand.root_link",
        "locked": "hand.locked",
    }
    with _labelled(labels):
        if candidate.is_file():
            # a grasp file may come from anywhere: size cap, no DOCTYPE/ENTITY, a valid
            # tree, before the C++ URDF parser reads the file (pingrasp.model.mjcf checks MJCF)
            if candidate.suffix.lower() != ".xml":
                check_urdf_file(candidate, field="hand.urdf")
            try:
                return Hand.load(candidate, fingers=fingers, root_link=root_link, locked=locked)
            except ValueError as exc:  # Pinocchio's, e.g. a joint and a link of one name
                if isinstance(exc, PinGraspError):
                    raise
                detail = " ".join(str(exc).split())
                raise ModelLoadError(f"hand.urdf: cannot load '{candidate}': {detail}") from exc
        if candidate.exists():  # a device (/dev/zero), a FIFO, a folder
            raise ModelLoadError(f"hand.urdf: '{candidate}' is not a regular file")
        if looks_like_path:
            raise ModelLoadError(
                f"hand.urdf: URDF file '{candidate}' not found (a relative path is read from "
                f"the grasp file's folder '{base_dir}')"
            )
        # Hand.load knows more names than available_hands() lists (robot:LINK, any hand
        # `pingrasp hands` finds); it raises UnknownNameError("hand", ...) for the others
        return Hand.load(spec, fingers=fingers, root_link=root_link, locked=locked)


def _finger_spec(value: Any, field: str) -> str | FingerSpec:
    if isinstance(value, str):
        return value
    if not isinstance(value, Mapping):
        raise InputError(
            field, f"expected a frame name or a table {{frame, ...}}, got {describe_value(value)}"
        )
    t = _table(value, field, _FINGER_KEYS, required=("frame",))
    radius = (
        number(t["tip_radius"], f"{field}.tip_radius", minimum=0.0) if "tip_radius" in t else None
    )
    centre = vector(t["tip_center"], f"{field}.tip_center", 3) if "tip_center" in t else None
    return FingerSpec(
        frame=string(t["frame"], f"{field}.frame"),
        name=string(t["name"], f"{field}.name") if "name" in t else None,
        tip_radius=radius,
        tip_center=None
        if centre is None
        else (float(centre[0]), float(centre[1]), float(centre[2])),
    )


def _read_object(value: Any, base_dir: Path | None = None) -> tuple[Shape, Pose, float | None]:
    if not isinstance(value, Mapping):
        raise InputError("object", f"expected a table [object], got {describe_value(value)}")
    if "shape" not in value:
        raise InputError("object.shape", f"missing; expected one of {', '.join(SHAPES)}, mesh")
    kind = value["shape"]
    sizes: tuple[str, ...] = ()
    mesh_mass: float | None = None
    shape: Shape
    if kind == "mesh":  # issue 15: a mesh file (pingrasp/io/mesh_file.py)
        t = _table(value, "object", ("shape", *MESH_KEYS, *_POSE_KEYS, "mass"), ("position",))
        shape, mesh_mass = read_mesh_object(t, Path(".") if base_dir is None else base_dir)
    elif isinstance(kind, str):
        if kind not in SHAPES:
            raise UnknownNameError("object.shape", kind, (*SHAPES, "mesh"), what="shape type")
        sizes = tuple(f.name for f in dataclasses.fields(SHAPES[kind]))  # type: ignore[arg-type]
    elif not isinstance(kind, Mapping):
        raise InputError(
            "object.shape",
            f"expected a shape name or an inline table {{type = ...}}, got {describe_value(kind)}",
        )
    if kind != "mesh":
        t = _table(
            value, "object", ("shape", *sizes, *_POSE_KEYS, "mass"), required=("position", *sizes)
        )
    if isinstance(kind, str) and kind != "mesh":
        dims = {s: number(t[s], f"object.{s}") for s in sizes}
        with _labelled({s: f"object.{s}" for s in sizes}):
            shape = SHAPES[kind](**dims)
    elif kind != "mesh":
        with _labelled(
            {"shape": "object.shape", "shape.type": "object.shape.type"}, prefix="object.shape."
        ):
            shape = shape_from_dict(kind)
    position = vector(t["position"], "object.position", 3)
    given = [k for k in _POSE_KEYS[1:] if k in t]
    if len(given) > 1:
        raise InputError(f"object.{given[1]}", f"give one rotation, not both {' and '.join(given)}")
    with _labelled(
        {"pose": f"object.{given[0] if given else 'position'}", "quat_xyzw": "object.quat_xyzw"}
    ):
        if "rpy" in t:
            pose = Pose.from_xyz_rpy(position, vector(t["rpy"], "object.rpy", 3))
        elif "quat_xyzw" in t:
            pose = Pose.from_xyz_quat(position, vector(t["quat_xyzw"], "object.quat_xyzw", 4))
        elif "rotation" in t:
            pose = Pose(position, matrix(t["rotation"], "object.rotation", 3, rows=3))
        else:
            pose = Pose(position, np.eye(3))
    mass = number(t["mass"], "object.mass", minimum=0.0) if "mass" in t else None
    return shape, pose, mesh_mass if kind == "mesh" else mass


def _read_contacts(
    value: Any, hand: Hand, shape: Shape, has_q: bool, m: int
) -> list[dict[str, Any]]:
    if not isinstance(value, list):
        raise InputError(
            "contacts", f"expected a list of [[contacts]] tables, got {describe_value(value)}"
        )
    items = value
    if not items:
        raise InputError("contacts", "expected at least one [[contacts]] table")
    out: list[dict[str, Any]] = []
    seen: dict[str, int] = {}
    for k, item in enumerate(items):
        field = f"contacts[{k}]"
        t = _table(item, field, _CONTACT_KEYS)
        c: dict[str, Any]
        if "link" in t or "finger" not in t:
            c = _link_contact(t, field, hand, seen, has_q)  # a contact on any link (issue 15)
        else:
            for key in ("point", "radius"):
                if key in t:
                    raise InputError(
                        f"{field}.{key}",
                        "only for a contact on a link (contacts[].link); a finger's contact "
                        "point is its tip sphere's",
                    )
            finger = string(t["finger"], f"{field}.finger")
            if finger not in hand.finger_names:
                raise UnknownNameError(f"{field}.finger", finger, hand.finger_names, what="finger")
            c = {"finger": finger}
        finger = c["finger"]
        if finger in seen:
            raise InputError(
                f"{field}.finger", f"finger '{finger}' is already used by contacts[{seen[finger]}]"
            )
        seen[finger] = k
        if "preload" in t and "preload_world" in t:
            raise InputError(
                f"{field}.preload_world", "give either preload or preload_world, not both"
            )
        if "preload" in t:
            c["preload"] = vector(t["preload"], f"{field}.preload", m, what=_components(m) + " [N]")
        if "preload_world" in t:  # world axes (issue 15), turned into contact axes later
            c["preload_world"] = vector(
                t["preload_world"], f"{field}.preload_world", 3, what="(fx, fy, fz) [N]"
            )
        if "mu" in t:
            c["mu"] = number(t["mu"], f"{field}.mu", positive=True, maximum=MAX_MU)
        if "compliance" in t:
            c["compliance"] = _compliance(t["compliance"], f"{field}.compliance", m)
        c.update(read_soft_contact(t, field))  # soft-finger pads (docs/model.md)
        if has_q and "surface" in t:
            raise InputError(
                f"{field}.surface",
                "only used when grasp.q is absent (IK places the contact); remove one",
            )
        if "surface_point" in t:  # issue 15: a point snapped to the surface
            if has_q or "surface" in t:
                other = "grasp.q" if has_q else f"{field}.surface"
                raise InputError(
                    f"{field}.surface_point", f"give surface_point or {other}, not both"
                )
            where = f"{field}.surface_point"
            point = vector(t["surface_point"], where, 3, what="a point (x, y, z) [m]")
            c["surface"], moved = snapped_params(shape, point, where)
            if moved > 0.0:
                warnings.warn(
                    f"{where}: snapped to the object's surface, moved {moved:.3g} m",
                    stacklevel=2,
                )
            out.append(c)
            continue
        if not has_q:
            if "surface" not in t:
                raise InputError(
                    f"{field}.surface",
                    f"missing: without grasp.q every contact needs its surface parameters "
                    f"({', '.join(shape.param_names)})",
                )
            raw = t["surface"]
            params = vector(
                [raw] if is_number(raw) else raw,
                f"{field}.surface",
                shape.n_params,
                what=f"{shape.n_params} surface parameter(s) ({', '.join(shape.param_names)})",
            )
            with _labelled({"params": f"{field}.surface"}):
                shape.surface_point(params)
            c["surface"] = params
        out.append(c)
    return out


def _link_contact(
    t: Mapping[str, Any], field: str, hand: Hand, seen: Mapping[str, int], has_q: bool
) -> dict[str, Any]:
    """A ``[[contacts]]`` table on a link (issue 15): its site name and :class:`LinkPoint`.

    The site is the link's name, or ``link#2``, ``link#3``, ... for further contacts on
    the same link (and for a contact on a fingertip link named like its finger).
    """
    if "link" not in t:
        raise InputError(f"{field}.finger", "missing: name the contact's finger or its link")
    if "finger" in t:
        raise InputError(f"{field}.link", "give either finger or link, not both")
    link = string(t["link"], f"{field}.link")
    if SITE_SEPARATOR in link or body_frame_id(hand.model, link) is None:
        raise UnknownNameError(f"{field}.link", link, link_names(hand.model), what="link")
    if not has_q:
        raise InputError(
            f"{field}.link",
            "a contact on a link needs grasp.q (IK places fingertips only); give the "
            "configuration, or author the grasp with `pingrasp grasp --links`",
        )
    point = None
    if "point" in t:
        arr = vector(
            t["point"], f"{field}.point", 3, what="a point (x, y, z) in the link frame [m]"
        )
        point = (float(arr[0]), float(arr[1]), float(arr[2]))
    radius = number(t["radius"], f"{field}.radius", minimum=0.0) if "radius" in t else None
    spec = check_link_point(LinkPoint(point, radius), field)
    index = 0
    while site_name(link, index) in seen or site_name(link, index) in hand.finger_names:
        index += 1
    return {"finger": site_name(link, index), "link_point": spec}


def _configuration(value: Any, hand: Hand) -> Array:
    """``grasp.q``: nq values, or a table joint name -> value (issue 15) [rad or m].

    A table names the actuated joints (``pingrasp inspect`` lists them); ``default``
    gives the value of the joints it does not name.
    """
    field = "grasp.q"
    if not isinstance(value, Mapping):
        return vector(value, field, hand.nq)
    names = hand.joint_names
    valid = ["default", *names]
    v = np.full(hand.nv, np.nan)
    for key, val in value.items():
        if key not in valid:
            shown = key_text(str(key))
            raise UnknownNameError(f"{field}.{shown}", shown, valid, what="joint")
        if key != "default":
            v[names.index(key)] = number(val, f"{field}.{key_text(str(key))}")
    if "default" in value:
        v[np.isnan(v)] = number(value["default"], f"{field}.default")
    missing = [names[i] for i in np.flatnonzero(np.isnan(v))]
    if missing:
        raise InputError(field, f"no value for joints {missing}; give 'default' or each joint")
    return hand.from_tangent(v)


def _read_base_pose(t: Mapping[str, Any]) -> Pose | None:
    """``[hand] position/rpy/quat_xyzw/rotation``: the hand base frame in the world, or None."""
    given = [k for k in _BASE_POSE_KEYS if k in t]
    if not given:
        return None
    if given[0] != "position" and "position" not in t:
        position = np.zeros(3)
    else:
        position = vector(t["position"], "hand.position", 3)
    rotations = [k for k in given if k != "position"]
    if len(rotations) > 1:
        raise InputError(
            f"hand.{rotations[1]}", f"give one rotation, not both {' and '.join(rotations)}"
        )
    with _labelled({"pose": f"hand.{given[-1]}", "quat_xyzw": "hand.quat_xyzw"}):
        if "rpy" in t:
            return Pose.from_xyz_rpy(position, vector(t["rpy"], "hand.rpy", 3))
        if "quat_xyzw" in t:
            return Pose.from_xyz_quat(position, vector(t["quat_xyzw"], "hand.quat_xyzw", 4))
        if "rotation" in t:
            return Pose(position, matrix(t["rotation"], "hand.rotation", 3, rows=3))
        return Pose(position, np.eye(3))


def _to_base(base: Pose, pose: Pose, is_planar: bool) -> tuple[Pose, Array]:
    """The object's pose in the hand base frame and the rotation world -> base axes.

    Raises:
        InputError: (``hand.rpy``...) a planar grasp whose base is not turned about z only.
    """
    rot = base.rotation.T  # world axes -> base axes
    if is_planar and (abs(rot[2, 2] - 1.0) > 1e-12 or abs(base.position[2]) > 0.0):
        raise InputError(
            "hand.position",
            "a planar grasp's hand base may move in the x-y plane and turn about z only",
        )
    return base.inverse().compose(pose), np.asarray(rot)


def _rotate_wrenches(rows: Array, rot: Array, dofs: Sequence[int], field: str) -> Array:
    """World-axis wrench rows (k, n_object) in base axes (forces and moments rotated)."""
    full = np.zeros((rows.shape[0], 6))
    full[:, list(dofs)] = rows
    out = np.hstack([full[:, :3] @ rot.T, full[:, 3:] @ rot.T])
    rest = [i for i in range(6) if i not in dofs]
    if rest and np.max(np.abs(out[:, rest])) > 1e-12 * max(1.0, float(np.max(np.abs(out)))):
        raise InputError(
            field,
            "a direction turned into the hand base frame (hand.rpy) has components the "
            "analysed object motions do not include; give the directions in the base frame",
        )
    return np.asarray(out[:, list(dofs)])


def _world_preloads(grasp: Grasp, contacts: list[dict[str, Any]], kwargs: dict[str, Any]) -> None:
    """Turn ``contacts[].preload_world`` (world axes [N]) into contact components in kwargs."""
    if not any("preload_world" in c for c in contacts):
        return
    frames = grasp.contact_frames()  # base axes; preload_world was rotated there
    sel = grasp.space.component_basis
    pre = np.array(kwargs["preload"], dtype=float)
    for k, c in enumerate(contacts):
        if "preload_world" in c:
            pre[k] = sel.T @ frames[k].T @ c["preload_world"]
    kwargs["preload"] = pre


def _grasp_kwargs(
    t: Mapping[str, Any], hand: Hand, contacts: list[dict[str, Any]], is_planar: bool, m: int
) -> dict[str, Any]:
    n = len(contacts)
    if "q_start" in t and "q" in t:
        raise InputError("grasp.q_start", "only used without grasp.q (as the IK start); remove one")
    mu = number(t["mu"], "grasp.mu", positive=True, maximum=MAX_MU)
    cs = _compliance(t["compliance"], "grasp.compliance", m) if "compliance" in t else np.zeros(m)
    kwargs: dict[str, Any] = {
        "gains": _gains(t["gains"], hand),
        "mu": [c.get("mu", mu) for c in contacts],
        "compliance": np.array([c.get("compliance", cs) for c in contacts]).reshape(n, m),
    }
    with_preload = [k for k, c in enumerate(contacts) if "preload" in c or "preload_world" in c]
    if "squeeze" in t:
        if with_preload:
            raise InputError(
                "grasp.squeeze",
                f"give either grasp.squeeze or contacts[].preload, not both "
                f"(contacts[{with_preload[0]}].preload is given)",
            )
        kwargs["squeeze"] = number(t["squeeze"], "grasp.squeeze", positive=True)
    else:
        missing = [k for k in range(n) if k not in with_preload]
        if missing:
            raise InputError(
                f"contacts[{missing[0]}].preload",
                f"missing: give {_components(m)} [N] for every contact, or grasp.squeeze [N]",
            )
        kwargs["preload"] = np.array([c.get("preload", np.zeros(m)) for c in contacts])
    if "cone" in t:
        kwargs["cone"] = choice(t["cone"], "grasp.cone", ("exact", "pyramid"), "cone model")
    if "object_dofs" in t:
        if is_planar:
            raise InputError("grasp.object_dofs", "planar grasps always use (x, y, rz); remove it")
        kwargs["object_dofs"] = _dofs(t["object_dofs"], "grasp.object_dofs")
    if "contact_tol" in t:
        kwargs["contact_tol"] = number(t["contact_tol"], "grasp.contact_tol", positive=True)
    if "tip_geometry" in t:  # what a tip radius means (docs/model.md, "Rolling fingertips")
        kwargs["tip_geometry"] = choice(
            t["tip_geometry"], "grasp.tip_geometry", TIP_GEOMETRIES, "tip geometry"
        )
    if "rolling" in t:
        if not isinstance(t["rolling"], bool):
            raise InputError("grasp.rolling", f"expected true or false, got {t['rolling']!r}")
        kwargs["rolling"] = t["rolling"]
    if "effort" in t:  # issue 15: torque limits by joint name
        kwargs["effort"] = _effort(t["effort"], hand)
    kwargs.update(soft_grasp_kwargs(t, contacts, is_planar))
    return kwargs


def _effort(value: Any, hand: Hand) -> Array:
    """``grasp.effort``: joint name -> torque limit [N·m] (``inf``: none), as an (nv,) array."""
    if not isinstance(value, Mapping):
        raise InputError(
            "grasp.effort",
            "expected a table of torque limits by joint name {<joint> = limit [N·m]}, got "
            f"{describe_value(value)}",
        )
    table: dict[str, float] = {}
    for key, limit in value.items():
        if isinstance(limit, bool) or not isinstance(limit, (int, float)):
            raise InputError(
                f"grasp.effort.{key_text(str(key))}",
                f"expected a torque limit [N·m] > 0 or inf, got {describe_value(limit)}",
            )
        table[str(key)] = float(limit)
    return effort_overrides(hand, table, field="grasp.effort")


def _gains(value: Any, hand: Hand) -> float | Array | dict[str, float]:
    field = "grasp.gains"
    if is_number(value):
        return number(value, field, positive=True)
    if isinstance(value, Mapping):
        valid = ["default", *hand.joint_names]
        out: dict[str, float] = {}
        for key, kp in value.items():
            if key not in valid:
                shown = key_text(str(key))
                raise UnknownNameError(f"{field}.{shown}", shown, valid, what="joint")
            out[key] = number(kp, f"{field}.{key}", positive=True)
        missing = [j for j in hand.joint_names if j not in out]
        if missing and "default" not in out:
            raise InputError(field, f"no gain for joints {missing}; give 'default' or each joint")
        return out
    if not isinstance(value, list):
        raise InputError(
            field,
            f"expected one gain, a list of {hand.nv} gains [N·m/rad] or a table "
            f"{{default = ..., <joint> = ...}}, got {describe_value(value)}",
        )
    arr = vector(value, field, hand.nv, what=f"one gain or {hand.nv} gains [N·m/rad]")
    bad = [hand.joint_names[i] for i in np.flatnonzero(arr <= 0)]
    if bad:
        raise InputError(field, f"expected positive gains [N·m/rad], got <= 0 for {bad}")
    return arr


def _read_load(value: Any, is_planar: bool, has_mass: bool) -> tuple[Array | None, Array | None]:
    if value is None:
        return None, None
    t = _table(value, "load", _LOAD_KEYS)
    gravity = (
        vector(t["gravity"], "load.gravity", 3, what="a gravity vector (3,) [m/s²]")
        if "gravity" in t
        else None
    )
    if gravity is not None and not has_mass:
        raise InputError(
            "object.mass", "missing: load.gravity is given, so give the mass [kg] (0 for no weight)"
        )
    wrench = None
    if "wrench" in t:
        sizes = (3, 6) if is_planar else (6,)
        names = "(Fx, Fy, Mz) or 6 components" if is_planar else "(Fx, Fy, Fz, Mx, My, Mz)"
        w = vector(t["wrench"], "load.wrench", sizes, what=f"{names} [N, N·m]")
        wrench = np.array([w[0], w[1], 0.0, 0.0, 0.0, w[2]]) if w.shape == (3,) else w
    return gravity, wrench


def _read_analysis(
    value: Any, grasp: Grasp
) -> tuple[str, Array | None, Mapping[str, Mapping[str, float | int | bool]]]:
    if value is None:
        return "equilibrium", None, types.MappingProxyType({})
    t = _table(value, "analysis", _ANALYSIS_KEYS)
    method = (
        choice(t["method"], "analysis.method", tuple(METHOD_OPTIONS), "method")
        if "method" in t
        else "equilibrium"
    )
    directions = None
    if "directions" in t:
        space = grasp.space
        directions = matrix(
            t["directions"],
            "analysis.directions",
            space.n_object,
            what=f"{space.n_object} components {wrench_names(space.dof_names)}",
        )
        if directions.shape[0] == 0:
            raise InputError(
                "analysis.directions", "expected at least one direction, or remove the key"
            )
        for i, d in enumerate(directions):
            if safe_unit(d) is None:  # any finite non-zero vector is a direction
                raise InputError(
                    f"analysis.directions[{i}]", "a direction must have a non-zero norm"
                )
        directions.setflags(write=False)
    options: dict[str, Mapping[str, float | int | bool]] = {}
    for name in METHOD_OPTIONS:
        if name in t:
            field = f"analysis.{name}"
            sub = _table(t[name], field, METHOD_OPTIONS[name])  # keys as TOML writes them
            given = parse_options(name, sub, prefix=f"{field}.").to_dict()
            options[name] = types.MappingProxyType({k: given[k] for k in sub})
    return method, directions, types.MappingProxyType(options)


# --------------------------------------------------------------------------- primitives


def _compliance(value: Any, field: str, m: int) -> Array:
    if is_number(value):
        x = number(value, field, minimum=0.0, maximum=MAX_COMPLIANCE)
        if 0 < x < MIN_COMPLIANCE:
            raise InputError(
                field, f"expected 0 (rigid) or a compliance >= {MIN_COMPLIANCE:g} m/N, got {x:g}"
            )
        return np.full(m, x)
    arr = vector(value, field, m, what=f"one compliance or {_components(m)} [m/N]")
    if np.any(arr < 0):
        raise InputError(field, f"expected compliances >= 0 m/N, got {arr.tolist()}")
    if np.any(arr > MAX_COMPLIANCE):
        raise InputError(
            field, f"expected compliances <= {MAX_COMPLIANCE:g} m/N, got {arr.tolist()}"
        )
    if np.any((arr > 0) & (arr < MIN_COMPLIANCE)):
        raise InputError(
            field,
            f"expected compliances of 0 (rigid) or >= {MIN_COMPLIANCE:g} m/N, got {arr.tolist()}",
        )
    return arr


def _dofs(value: Any, field: str) -> tuple[int, ...]:
    items = list_value(value, field)
    out = [integer(v, f"{field}[{i}]", minimum=0) for i, v in enumerate(items)]
    if not out or any(d > 5 for d in out) or len(set(out)) != len(out):
        raise InputError(
            field, f"expected distinct indices in 0..5 (x, y, z, rx, ry, rz), got {out}"
        )
    return tuple(out)


def wrench_names(dofs: Sequence[str]) -> str:
    """``("x", "y", "rz")`` -> ``"(Fx, Fy, Mz)"``."""
    return "(" + ", ".join("M" + d[1] if d.startswith("r") else "F" + d for d in dofs) + ")"


def _components(m: int) -> str:
    return "(t, n)" if m == 2 else "(t1, t2, n)"


# --------------------------------------------------------------------------- relabelling


def _relabel(exc: InputError, field: str, note: str = "") -> InputError:
    """A copy of ``exc`` (same class and data) whose field is ``field``, message + note."""
    text = str(exc)
    prefix = f"{exc.field}: "
    body = text[len(prefix) :] if text.startswith(prefix) else text
    new = type(exc).__new__(type(exc))
    InputError.__init__(new, field, body + note)
    for attr in ("name", "valid"):
        if hasattr(exc, attr):
            setattr(new, attr, getattr(exc, attr))
    return new


@contextmanager
def _labelled(labels: Mapping[str, str], prefix: str | None = None) -> Iterator[None]:
    """Rename the field of InputErrors raised inside: library names -> TOML paths.

    ``labels`` maps exact field names; ``prefix`` (if given) is put before any other
    field name.
    """
    try:
        yield
    except InputError as exc:
        target = labels.get(exc.field)
        if target is None:
            for pattern, repl in labels.items():
                if pattern.startswith("^") and re.match(pattern, exc.field):
                    target = re.sub(pattern, repl, exc.field)
                    break
        if target is None and prefix is not None:
            target = prefix + exc.field
        if target is None or target == exc.field:
            raise
        raise _relabel(exc, target) from exc


def _library_labels(fingers: Sequence[str], squeeze: bool) -> dict[str, str]:
    """Field names that :class:`Grasp` uses -> TOML paths of the values they came from."""
    labels = {
        "q": "grasp.q",
        "q_start": "grasp.q_start",
        "gains": "grasp.gains",
        "compliance": "grasp.compliance",
        "preload": "grasp.squeeze" if squeeze else "contacts[*].preload",
        "squeeze": "grasp.squeeze",
        "gravity": "load.gravity",
        "base_load": "load.wrench",
        "cone": "grasp.cone",
        "object_dofs": "grasp.object_dofs",
        "params": "contacts[*].surface",
        "finger": "contacts[*].finger",
        "effort": "grasp.effort",
        "^effort\\.": "grasp.effort.",
    }
    for k, f in enumerate(fingers):
        labels[f"^contacts\\[{re.escape(f)}\\]"] = f"contacts[{k}]"
    return labels


# ======================================================================================
# Writing
# ======================================================================================


# --------------------------------------------------------------------------- TOML writer


def _table(
    value: Any, field: str, valid: Sequence[str], required: Sequence[str] = ()
) -> dict[str, Any]:
    """``value`` as a dict with keys among ``valid`` and every ``required`` key."""
    if not isinstance(value, Mapping):
        what = f"[{field}]" if field else "a TOML document"
        raise InputError(field or "file", f"expected a table {what}, got {describe_value(value)}")
    for key in value:
        if key not in valid:
            shown = key_text(str(key))
            raise UnknownNameError(join_key(field, shown), shown, valid, what="key")
    for key in required:
        if key not in value:
            what = "table" if key in _TABLES else "key"
            raise InputError(join_key(field, key), f"missing required {what}")
    return dict(value)
