"""Writing a grasp file: a grasp back to the dict and TOML text that read it again.

:func:`dump_grasp` writes a grasp so that :func:`~pingrasp.io.grasp_reader.load_grasp` gives
the same grasp (q, contacts, preload, gains, base load) to round-off; :func:`grasp_to_dict`
does the same on the dict. See ``docs/grasp_file.md``.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..constants import STANDARD_GRAVITY
from ..exceptions import InputError, ModelLoadError
from ..model.catalogue import EXAMPLE_ROBOT_DATA_HANDS, HAND_ROOT_LINKS, available_hands
from ..model.grasp import CONTACT_TOL, Grasp
from ..model.hand import Hand
from ..model.links import is_link_site
from .atomic import atomic_write_text
from .grasp_reader import wrench_names
from .mesh_file import mesh_file_spec
from .soft_fields import write_soft_fields
from .toml_writer import dumps_toml

Array = NDArray[np.float64]


def grasp_to_dict(
    grasp: Grasp,
    *,
    base_dir: str | os.PathLike[str] | None = None,
    directions: ArrayLike | None = None,
    method: str | None = None,
    options: Mapping[str, Mapping[str, float | int]] | None = None,
) -> dict[str, Any]:
    """The grasp as a grasp-file dict (TOML-ready: str, float, int, list, dict).

    The grasp is written by its configuration ``q`` (never by surface parameters), with
    each contact's preload, μ and compliance, so that :func:`grasp_from_dict` rebuilds it.

    Args:
        grasp: the grasp.
        base_dir: folder the file will be in; a URDF path is written relative to it
            (default: absolute). Hands loaded by name are written by name.
        directions: ``[analysis].directions`` to write, shape (k, n_object).
        method: ``[analysis].method`` to write.
        options: ``[analysis.<method>]`` solver options to write.

    Raises:
        InputError: (field ``"hand"``) the hand was not read from a URDF file, or a
            direction has the wrong size.
    """
    hand = grasp.hand
    space = grasp.space
    comp = list(space.contact_components)
    out: dict[str, Any] = {"name": grasp.name, "space": "planar" if space.is_planar else "spatial"}
    out["hand"] = {
        "urdf": _hand_spec(hand, base_dir),
        "fingers": [_finger_dict(f) for f in hand.fingers],
    }
    if hand.root_link is not None and HAND_ROOT_LINKS.get(out["hand"]["urdf"]) != hand.root_link:
        out["hand"]["root_link"] = hand.root_link
    if hand.locked:
        out["hand"]["locked"] = {k: float(v) for k, v in hand.locked.items()}

    obj: dict[str, Any] = dict(grasp.shape.to_dict())
    obj["shape"] = obj.pop("type")
    obj = {"shape": obj["shape"], **{k: v for k, v in obj.items() if k != "shape"}}
    if obj["shape"] == "mesh":  # issue 15: the mesh file named relative to the grasp file
        obj["file"] = mesh_file_spec(str(obj["file"]), base_dir)
    obj["position"] = _floats(grasp.pose.position)
    rot = np.asarray(grasp.pose.rotation)
    if np.array_equal(rot, np.eye(3)):
        obj["rpy"] = [0.0, 0.0, 0.0]
    else:
        obj["rotation"] = [_floats(r) for r in rot]
    obj["mass"] = float(grasp.mass)
    out["object"] = obj

    mus = [float(c.mu) for c in grasp.contacts]
    cs = [np.asarray(c.compliance)[comp] for c in grasp.contacts]
    g: dict[str, Any] = {"q": _floats(grasp.q), "gains": _gains_value(grasp)}
    g["mu"] = mus[0]
    g["compliance"] = _compliance_value(cs[0])
    g["cone"] = grasp.cone
    if not space.is_planar and tuple(space.object_dofs) != tuple(range(6)):
        g["object_dofs"] = [int(d) for d in space.object_dofs]
    gap = _max_gap(grasp)
    if gap > CONTACT_TOL:
        g["contact_tol"] = float(2.0 * gap)
    geometry = _tip_geometry(grasp)
    if geometry != "centre":
        g["tip_geometry"] = geometry
    if any(not c.rolling for c in grasp.contacts):
        g["rolling"] = False
    if grasp.effort is not None:  # issue 15: torque-limit overrides (TOML has no inf here:
        # a lifted limit is written as 1e30, above pingrasp.model.torque.UNLIMITED)
        g["effort"] = {
            name: (float(v) if np.isfinite(v) else 1e30)
            for name, v in zip(grasp.hand.joint_names, grasp.effort, strict=True)
            if not np.isnan(v)
        }
    out["grasp"] = g

    contacts = []
    for k, c in enumerate(grasp.contacts):
        entry: dict[str, Any] = {
            "finger": c.finger,
            "preload": _floats(np.asarray(c.preload)[comp]),
        }
        site = hand.finger(c.finger)
        if is_link_site(site):  # a contact on any link (issue 15): link, point, radius
            entry = {"link": site.tip_frame, "point": _floats(c.local_point), **entry}
            del entry["finger"]
            if c.tip_radius > 0:
                entry["radius"] = float(c.tip_radius)
        if mus[k] != mus[0]:
            entry["mu"] = mus[k]
        if not np.array_equal(cs[k], cs[0]):
            entry["compliance"] = _compliance_value(cs[k])
        contacts.append(entry)
    write_soft_fields(grasp, g, contacts)  # soft-finger pads; nothing for point contacts
    out["contacts"] = contacts

    load = _load_dict(grasp)
    if load:
        out["load"] = load

    analysis: dict[str, Any] = {}
    if method is not None:
        analysis["method"] = method
    if directions is not None:
        d = np.asarray(directions, dtype=float)
        if d.ndim != 2 or d.shape[1] != space.n_object:
            raise InputError(
                "directions",
                f"expected shape (k, {space.n_object}) {wrench_names(space.dof_names)}, "
                f"got {d.shape}",
            )
        analysis["directions"] = [_floats(r) for r in d]
    for name, opts in (options or {}).items():
        analysis[name] = dict(opts)
    if analysis:
        out["analysis"] = analysis
    return out


def dump_grasp(
    grasp: Grasp,
    path: str | os.PathLike[str],
    *,
    directions: ArrayLike | None = None,
    method: str | None = None,
    options: Mapping[str, Mapping[str, float | int]] | None = None,
    option: str | None = None,
) -> Path:
    """Write the grasp as a TOML grasp file that :func:`load_grasp` reads back.

    Args:
        grasp: the grasp.
        path: the file to write (a URDF path in it is made relative to its folder).
        directions: ``[analysis].directions`` to write, shape (k, n_object).
        method: ``[analysis].method`` to write.
        options: ``[analysis.<method>]`` solver options to write.
        option: the option that named ``path`` (``"--save-grasp"``), for messages.

    Returns:
        The path written (atomically: :func:`pingrasp.io.atomic.atomic_write_text`).

    Raises:
        InputError: see :func:`grasp_to_dict`.
        OutputError: the file cannot be written (the message names ``option`` and it).
    """
    file = Path(path)
    data = grasp_to_dict(
        grasp, base_dir=file.parent, directions=directions, method=method, options=options
    )
    header = (
        "# pingrasp grasp file (written by pingrasp.io.grasp_writer.dump_grasp).\n"
        "# Units: m, rad, N, N*m, kg; frames: world = hand base. Schema: docs/grasp_file.md\n"
    )
    return atomic_write_text(file, header + dumps_toml(data), option or "path")


def _hand_spec(hand: Hand, base_dir: str | os.PathLike[str] | None) -> str:
    if hand.urdf_path is None:
        raise InputError("hand", "this hand was not read from a URDF file; it cannot be written")
    urdf = Path(hand.urdf_path).resolve()
    if hand.name in available_hands():
        try:
            from ..model.catalogue import example_robot_data_share, shipped_urdf

            if hand.name in EXAMPLE_ROBOT_DATA_HANDS:
                known = (
                    example_robot_data_share()
                    / "example-robot-data"
                    / "robots"
                    / EXAMPLE_ROBOT_DATA_HANDS[hand.name]
                )
            else:
                known = shipped_urdf(hand.name)
            if known.resolve() == urdf:
                return hand.name
        except ModelLoadError:  # pragma: no cover - example-robot-data vanished
            pass
    if base_dir is None:
        return str(urdf)
    try:
        return Path(os.path.relpath(urdf, Path(base_dir).resolve())).as_posix()
    except ValueError:  # another drive (Windows)
        return str(urdf)


def _tip_geometry(grasp: Grasp) -> str:
    """``"surface"`` when every tip sphere's finger point is its contact point, else centre."""
    rounded = [
        c
        for c in grasp.contacts
        if c.tip_radius > 0 and not is_link_site(grasp.hand.finger(c.finger))
    ]
    if rounded and all(
        np.allclose(grasp.hand.finger(c.finger).tip_center, c.local_point, rtol=0, atol=1e-9)
        for c in rounded
    ):
        return "surface"
    return "centre"


def _finger_dict(finger: Any) -> dict[str, Any]:
    d: dict[str, Any] = {"frame": finger.tip_frame}
    if finger.name != finger.tip_frame:
        d["name"] = finger.name
    d["tip_radius"] = float(finger.tip_radius)
    d["tip_center"] = [float(c) for c in finger.tip_center]
    return d


def _gains_value(grasp: Grasp) -> float | dict[str, float]:
    gains = np.asarray(grasp.gains, dtype=float)
    if np.all(gains == gains[0]):
        return float(gains[0])
    return {name: float(kp) for name, kp in zip(grasp.hand.joint_names, gains, strict=True)}


def _compliance_value(cs: Array) -> float | list[float]:
    return float(cs[0]) if np.all(cs == cs[0]) else _floats(cs)


def _max_gap(grasp: Grasp) -> float:
    """Largest |tip sphere to surface| gap of the grasp's contacts [m]."""
    worst = 0.0
    for c in grasp.contacts:
        finger = grasp.hand.finger(c.finger)
        if is_link_site(finger):  # its point is the object's, to CONTACT_TOL (issue 15)
            continue
        centre = grasp.pose.inverse_point(grasp.hand.tip_center(grasp.q, finger))
        worst = max(worst, abs(grasp.shape.closest_point(centre)[2] - finger.tip_radius))
    return worst


def _load_dict(grasp: Grasp) -> dict[str, Any]:
    w = np.asarray(grasp.base_load, dtype=float)
    if not np.any(w):
        return {}
    if grasp.mass > 0 and not np.any(w[3:]):
        g = w[:3] / grasp.mass
        if abs(
            float(np.linalg.norm(g)) - STANDARD_GRAVITY
        ) <= 1e-9 * STANDARD_GRAVITY and np.array_equal(grasp.mass * g, w[:3]):
            return {"gravity": _floats(g)}
    if grasp.space.is_planar:
        return {"wrench": [float(w[0]), float(w[1]), float(w[5])]}
    return {"wrench": _floats(w)}


def _floats(a: ArrayLike) -> list[float]:
    return [float(x) + 0.0 for x in np.asarray(a, dtype=float).ravel()]
