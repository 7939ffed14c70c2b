"""Reading a URDF into a hand's Pinocchio model: mimic joints, reduction, re-rooting, geometry.

URDF ``<mimic>`` joints become Pinocchio mimic joints (the coupling ``q_full = S q + offset``);
a hand inside a bigger robot is cut at a root link (``pin.buildReducedModel``) and re-rooted
so that the root link's placement is the identity; visual and collision geometry (meshes)
are read with the model. :meth:`pingrasp.model.hand.Hand.from_urdf` puts these together.
See ``docs/hands.md``.
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..exceptions import ModelLoadError, UnknownNameError

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Mimic:
    """A coupled joint: ``q[joint] = multiplier * q[mimicked] + offset``.

    Attributes:
        joint: the coupled (mimicking) joint.
        mimicked: the actuated joint it follows.
        multiplier: the coupling ratio (dimensionless for two revolute joints).
        offset: the coupling offset [rad] or [m].
    """

    joint: str
    mimicked: str
    multiplier: float
    offset: float


# ============================================================================ model helpers
def is_mimic(joint: pin.JointModel) -> bool:
    """True for a Pinocchio mimic joint."""
    return bool(joint.shortname() == "JointModelMimic")


def actuated_names(model: pin.Model) -> list[str]:
    """Names of the actuated joints, in tangent-space order."""
    pairs = [
        (int(model.joints[j].idx_v), model.names[j])
        for j in range(1, model.njoints)
        if not is_mimic(model.joints[j])
    ]
    return [name for _, name in sorted(pairs)]


def mimic_coupling(model: pin.Model) -> tuple[Array, Array]:
    """``S`` (n_full, nv) and each extended column's multiplier (n_full,)."""
    n_full = int(model.nvExtended)
    s = np.zeros((n_full, int(model.nv)))
    scale = np.ones(n_full)
    for jid in range(1, model.njoints):
        joint = model.joints[jid]
        e, v = int(joint.idx_vExtended), int(joint.idx_v)
        width = int(joint.nvExtended)
        a = float(joint.extract().scaling) if is_mimic(joint) else 1.0
        s[e : e + width, v : v + width] = a * np.eye(width)
        scale[e : e + width] = a
    return s, scale


def extended_ancestors(model: pin.Model) -> NDArray[np.bool_]:
    """``A[a, b]``: joint of extended dof a is a strict ancestor of that of dof b."""
    n_full = int(model.nvExtended)
    anc = np.zeros((n_full, n_full), dtype=bool)
    for jid in range(1, model.njoints):
        b = int(model.joints[jid].idx_vExtended)
        for sid in model.supports[jid]:
            if 0 < sid < jid:
                anc[int(model.joints[sid].idx_vExtended), b] = True
    return anc


def model_mimics(model: pin.Model) -> tuple[Mimic, ...]:
    """The mimic joints of a model, each paired with the joint it follows.

    Pinocchio 4.1 keeps ``model.mimicking_joints`` and ``model.mimicked_joints`` in
    different orders (each sorted on its own), so zipping them names the wrong leader when
    mimic joints are declared in another order than their leaders. Each pair is read from
    the mimic joint itself: a mimic joint shares the tangent index (``idx_v``) of the joint
    it follows, and that joint is the only non-mimic joint with this index.
    """
    by_v = {
        int(model.joints[j].idx_v): j
        for j in range(1, model.njoints)
        if not is_mimic(model.joints[j]) and model.joints[j].nv > 0
    }
    out = []
    for jid in range(1, model.njoints):
        if not is_mimic(model.joints[jid]):
            continue
        joint = model.joints[jid].extract()
        leader = by_v[int(joint.idx_v)]
        out.append(
            Mimic(
                joint=model.names[jid],
                mimicked=model.names[leader],
                multiplier=float(joint.scaling),
                offset=float(joint.offset),
            )
        )
    return tuple(out)


def neutral_value(model: pin.Model, jid: int) -> float:
    """Lock value of a joint by default: 0 (its neutral position)."""
    del model, jid
    return 0.0


def _body_names(model: pin.Model) -> list[str]:
    return [f.name for f in model.frames if f.type == pin.FrameType.BODY]


def root_frame(model: pin.Model, root_link: str) -> int:
    """Frame id of the link ``root_link``, or :class:`UnknownNameError`."""
    for i, f in enumerate(model.frames):
        if f.name == root_link and f.type == pin.FrameType.BODY:
            return i
    raise UnknownNameError("root_link", root_link, _body_names(model), what="link")


def frame_ancestors(model: pin.Model, fid: int) -> list[int]:
    """Frame ids from ``fid`` up to the universe frame (both included)."""
    out = [fid]
    while fid != 0 and len(out) <= len(model.frames):
        fid = int(model.frames[fid].parentFrame)
        out.append(fid)
    return out


def _joint_frames(model: pin.Model) -> dict[int, int]:
    return {
        int(f.parentJoint): i for i, f in enumerate(model.frames) if f.type == pin.FrameType.JOINT
    }


def joints_below(model: pin.Model, root_fid: int) -> set[int]:
    """Ids of the joints below the frame ``root_fid``."""
    frames = _joint_frames(model)
    return {
        j
        for j in range(1, model.njoints)
        if j in frames and root_fid in frame_ancestors(model, frames[j])
    }


def links_below(model: pin.Model, root_fid: int) -> set[str]:
    """Names of the links below the frame ``root_fid`` (itself included)."""
    return {
        f.name
        for i, f in enumerate(model.frames)
        if f.type == pin.FrameType.BODY and root_fid in frame_ancestors(model, i)
    }


# ---------------------------------------------------------------------------- mimic joints
def urdf_mimics(root: ET.Element, model: pin.Model, notes: list[tuple[str, str]]) -> list[Mimic]:
    """The ``<mimic>`` tags of a URDF, references repaired, chains composed."""
    raw: dict[str, Mimic] = {}
    for el in root.iter("joint"):
        tag = el.find("mimic")
        name = el.get("name", "")
        if tag is None or not model.existJointName(name):
            continue
        target = tag.get("joint", "")
        try:
            mult = float(tag.get("multiplier", "1"))
            off = float(tag.get("offset", "0"))
        except ValueError as exc:
            raise ModelLoadError(
                f"hand: joint '{name}': <mimic> multiplier/offset must be numbers"
            ) from exc
        resolved = _resolve_mimicked(model, name, target)
        if resolved is None:
            notes.append(
                (name, f"joint '{name}' mimics '{target}', which is not a joint: left independent")
            )
            continue
        if resolved != target:
            notes.append((name, f"joint '{name}' mimics '{target}', read as '{resolved}'"))
        raw[name] = Mimic(name, resolved, mult, off)
    out = []
    for m in raw.values():
        mult, off, primary, seen = m.multiplier, m.offset, m.mimicked, {m.joint}
        while primary in raw:  # a mimic of a mimic: compose the affine maps
            if primary in seen:
                raise ModelLoadError(f"hand: <mimic> joints form a cycle through '{primary}'")
            seen.add(primary)
            up = raw[primary]
            mult, off, primary = mult * up.multiplier, mult * up.offset + off, up.mimicked
        out.append(Mimic(m.joint, primary, mult, off))
    return out


def _resolve_mimicked(model: pin.Model, joint: str, target: str) -> str | None:
    if model.existJointName(target):
        return target
    if not target:
        return None
    names = [model.names[j] for j in range(1, model.njoints)]
    candidates = [n for n in names if n.endswith(target) and n != joint]
    chain = {model.names[j] for j in model.supports[model.getJointId(joint)]}
    on_chain = [n for n in candidates if n in chain]
    if len(on_chain) == 1:
        return on_chain[0]
    if len(candidates) == 1:
        return candidates[0]
    return None


def couple_locked(
    model: pin.Model, mimics: list[Mimic], lock: dict[int, float], notes: list[str]
) -> list[Mimic]:
    """Couplings left after locking; a coupled joint of a locked one is locked with it."""
    kept = []
    for m in mimics:
        jm, jp = int(model.getJointId(m.joint)), int(model.getJointId(m.mimicked))
        if m.multiplier == 0.0:
            lock.setdefault(jm, m.offset)
            notes.append(f"joint '{m.joint}' mimics with multiplier 0: locked at {m.offset:g}")
        elif jm in lock:
            continue
        elif jp in lock:
            lock[jm] = m.multiplier * lock[jp] + m.offset
        else:
            kept.append(m)
    return kept


def apply_mimics(model: pin.Model, mimics: list[Mimic], notes: list[str]) -> pin.Model:
    """Turn coupled joints into Pinocchio mimic joints; intersect the implied limits.

    Pinocchio needs the followed joint before its followers in the tree. When a follower
    comes first, the group (the followed joint and its followers) is re-expressed in the
    coordinate of its first joint ``r``: with ``q_x = a_x q_p + b_x`` (``a_p = 1``,
    ``b_p = 0``), every other member becomes ``q_x = (a_x / a_r) q_r + b_x − a_x b_r / a_r``
    and ``r`` is the actuated joint (noted in :attr:`Hand.notes`).
    """
    groups: dict[str, list[Mimic]] = {}
    for m in mimics:
        groups.setdefault(m.mimicked, []).append(m)
    couplings: list[Mimic] = []
    for primary, members in groups.items():
        ratio = {primary: (1.0, 0.0), **{m.joint: (m.multiplier, m.offset) for m in members}}
        first = min(ratio, key=lambda n: int(model.getJointId(n)))
        a_r, b_r = ratio[first]
        if first != primary:
            notes.append(
                f"joints coupled to '{primary}' are actuated through '{first}' (it comes "
                f"first in the tree): q[{primary}] = (q[{first}] - {b_r:g}) / {a_r:g}"
            )
        for name, (a_x, b_x) in ratio.items():
            if name != first:
                couplings.append(Mimic(name, first, a_x / a_r, b_x - a_x * b_r / a_r))
    for m in sorted(couplings, key=lambda m: int(model.getJointId(m.joint))):
        jp, jm = int(model.getJointId(m.mimicked)), int(model.getJointId(m.joint))
        for jid in (jp, jm):
            joint = model.joints[jid]
            if joint.nq != 1 or joint.nv != 1 or is_mimic(joint):
                raise ModelLoadError(
                    f"hand: coupled joint '{model.names[jid]}' is not a revolute or "
                    "prismatic joint; pingrasp couples only those (load with mimic=False)"
                )
        iq_m = int(model.joints[jm].idx_q)
        lo_m = float(model.lowerPositionLimit[iq_m])
        hi_m = float(model.upperPositionLimit[iq_m])
        model = pin.transformJointIntoMimic(model, jp, jm, m.multiplier, m.offset)
        if not (-1e10 < lo_m < hi_m < 1e10):
            continue
        bounds = sorted(((lo_m - m.offset) / m.multiplier, (hi_m - m.offset) / m.multiplier))
        iq = int(model.joints[jp].idx_q)
        lower = np.array(model.lowerPositionLimit, dtype=float)
        upper = np.array(model.upperPositionLimit, dtype=float)
        if -1e10 < lower[iq] < upper[iq] < 1e10:  # the followed joint has limits: intersect
            new_lo, new_hi = max(lower[iq], bounds[0]), min(upper[iq], bounds[1])
        else:
            new_lo, new_hi = bounds
        if new_lo >= new_hi:
            notes.append(
                f"the limits of coupled joint '{m.joint}' leave no range for "
                f"'{m.mimicked}' (inconsistent URDF): ignored"
            )
            continue
        lower[iq], upper[iq] = new_lo, new_hi
        model.lowerPositionLimit = lower
        model.upperPositionLimit = upper
    return model


# ------------------------------------------------------------------ reduction, re-rooting
def reduce_model(
    model: pin.Model,
    visual: pin.GeometryModel | None,
    collision: pin.GeometryModel | None,
    lock: Mapping[int, float],
) -> tuple[pin.Model, pin.GeometryModel | None, pin.GeometryModel | None]:
    """Lock joints at given values with ``pin.buildReducedModel`` (geometry included)."""
    q = np.asarray(pin.neutral(model), dtype=float)
    for jid, value in lock.items():
        joint = model.joints[jid]
        if joint.nq == 2:
            q[joint.idx_q : joint.idx_q + 2] = (np.cos(value), np.sin(value))
        elif joint.nq == 1:
            q[joint.idx_q] = value
    ids = sorted(int(j) for j in lock)
    geoms = [g for g in (visual, collision) if g is not None]
    if not geoms:
        reduced = pin.buildReducedModel(model, ids, q)
        _repair_parent_frames(model, reduced)
        return reduced, None, None
    reduced, new = pin.buildReducedModel(model, geoms, ids, q)
    _repair_parent_frames(model, reduced)
    it = iter(new)
    return (
        reduced,
        next(it) if visual is not None else None,
        next(it) if collision is not None else None,
    )


def _repair_parent_frames(full: pin.Model, reduced: pin.Model) -> None:
    """Give the frames of locked joints their parent frame back (the reduction loses it).

    ``pin.buildReducedModel`` turns the frame of a locked joint into a fixed-joint frame
    whose parent frame is itself; the parent is the frame of the same name's parent in
    the full model.
    """
    for i in range(1, len(reduced.frames)):
        frame = reduced.frames[i]
        if frame.parentFrame != i:
            continue
        source = [f for f in full.frames if f.name == frame.name]
        if not source:
            continue
        src = min(source, key=lambda f: f.type != pin.FrameType.JOINT)
        parent = full.frames[src.parentFrame]
        matches = [k for k, f in enumerate(reduced.frames) if f.name == parent.name and k != i]
        if matches:
            frame.parentFrame = min(
                matches, key=lambda k: reduced.frames[k].type != pin.FrameType.BODY
            )


def reroot(model: pin.Model, geoms: list[pin.GeometryModel], root_link: str) -> None:
    """Make the root link's frame the world: pre-multiply universe placements by T⁻¹."""
    fid = root_frame(model, root_link)
    frame = model.frames[fid]
    if frame.parentJoint != 0:  # cannot happen: every joint above it is locked
        raise ModelLoadError(f"hand: root link '{root_link}' still moves after locking")
    t_inv = frame.placement.inverse()
    for jid in range(1, model.njoints):
        if model.parents[jid] == 0:
            model.jointPlacements[jid] = t_inv * model.jointPlacements[jid]
    for i in range(1, len(model.frames)):
        if model.frames[i].parentJoint == 0:
            model.frames[i].placement = t_inv * model.frames[i].placement
    for g in geoms:
        for obj in g.geometryObjects:
            if obj.parentJoint == 0:
                obj.placement = t_inv * obj.placement


@functools.cache
def _mesh_loader() -> object:
    """One mesh cache for the process: a mesh file is read once, whichever hand loads it."""
    import coal

    return coal.CachedMeshLoader()


def load_geometry(
    model: pin.Model,
    path: Path,
    xml_root: ET.Element | None,
    dirs: list[str],
    keep_links: set[str] | None = None,
    mesh_dirs: tuple[str, ...] = (),
) -> tuple[pin.GeometryModel | None, pin.GeometryModel | None]:
    """Visual and collision models; meshes that cannot be found give a warning, not a failure.

    With ``keep_links`` only those links' geometry is read (a hand cut from a robot does
    not load the robot's meshes).
    """
    import warnings

    from ..safety import captured_fd2, cpp_reason

    # --- mesh files (issue 13 items 1 and 6; pingrasp.model.meshes): each URI resolved to
    # a real path inside the hand's folders (or mesh_dirs) and pre-loaded; refused or
    # unreadable meshes are skipped with one warning; Pinocchio reads only accepted files.
    from .meshes import vet_urdf_meshes

    if xml_root is None:
        warnings.warn(
            f"hand: geometry of '{path.name}' not loaded: its XML could not be checked",
            stacklevel=3,
        )
        return None, None
    text: str | None = vet_urdf_meshes(xml_root, path, dirs, mesh_dirs, keep_links, _mesh_loader())
    # --- end of the mesh checks
    out: list[pin.GeometryModel | None] = []
    for kind in (pin.GeometryType.VISUAL, pin.GeometryType.COLLISION):
        printed: list[str] = []
        try:
            loader = _mesh_loader()
            with captured_fd2() as printed:  # urdfdom's own "Error:" lines (fd 2)
                if text is None:
                    geom = pin.buildGeomFromUrdf(
                        model, str(path), kind, package_dirs=dirs, mesh_loader=loader
                    )
                else:
                    geom = pin.buildGeomFromUrdfString(
                        model, text, kind, package_dirs=dirs, mesh_loader=loader
                    )
            out.append(geom)
        except Exception as exc:  # a missing mesh must not stop an analysis
            warnings.warn(
                f"hand: {kind.name.lower()} geometry of '{path.name}' not loaded: "
                f"{_geometry_reason(exc)}",
                stacklevel=3,
            )
            out.append(None)
        if printed and kind == pin.GeometryType.VISUAL:  # the same remarks for both kinds
            warnings.warn(
                f"hand: URDF parser on '{path.name}': {cpp_reason(printed)}", stacklevel=3
            )
    return out[0], out[1]


def _geometry_reason(exc: BaseException) -> str:
    """The reason a mesh loader gave, without coal's C++ source location (issue 13.13).

    coal reports ``From file: .../assimp.cpp``, ``in function: ...``, ``at line: 91``,
    ``message: Could not load resource ...`` and the loader's own reason: the location
    lines are dropped, the message kept (one line).
    """
    from ..safety import cpp_reason

    reason = cpp_reason(str(exc))
    return reason or type(exc).__name__
