"""Fingers: the kinematic chains of a hand, fingertip detection and tip geometry.

A finger is a chain from the hand root to a fingertip frame (:class:`Finger`); users may
name the tips (:class:`FingerSpec`), else :func:`tip_frames` finds one per terminal joint.
:func:`hand_roots` finds the hands inside a bigger robot (at least two finger chains below a
link). The tip of a finger is a sphere (radius and centre read from its collision
geometry when there is one).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..exceptions import FingerDetectionError, InputError, UnknownNameError
from .urdf import actuated_names, frame_ancestors

Array = NDArray[np.float64]


#: A chain of more joints than this is not a finger: a model without ``root_link`` whose
#: chains are longer is a whole robot, and loading it asks for a root link.
MAX_FINGER_JOINTS = 6


@dataclass(frozen=True)
class Finger:
    """One finger: a kinematic chain from the hand root to a fingertip frame.

    Attributes:
        name: finger name (the tip frame name unless the user named it).
        tip_frame: name of the Pinocchio frame of the fingertip link.
        tip_frame_id: its id in the model.
        joint_names: the actuated joints that move the tip, root first.
        v_indices: their indices in the tangent space, shape (m,).
        tip_radius: radius of the fingertip sphere [m]; 0 for a point tip.
        tip_center: centre of the tip sphere in the tip frame [m], shape (3,).
    """

    name: str
    tip_frame: str
    tip_frame_id: int
    joint_names: tuple[str, ...]
    v_indices: tuple[int, ...]
    tip_radius: float = 0.0
    tip_center: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class FingerSpec:
    """A user's description of a finger (overrides automatic detection).

    Attributes:
        frame: name of the fingertip frame in the model.
        name: finger name (defaults to ``frame``).
        tip_radius: radius of the tip sphere [m] (None: from the collision geometry).
        tip_center: centre of the tip sphere in the tip frame [m] (None: from geometry).
    """

    frame: str
    name: str | None = None
    tip_radius: float | None = None
    tip_center: tuple[float, float, float] | None = None


# ------------------------------------------------------------------------ finger detection
def tip_frames(model: pin.Model, collision: pin.GeometryModel | None = None) -> list[int]:
    """Fingertip frame ids: one per terminal joint (a joint without child joints).

    On each terminal joint the tip is a leaf link (a body frame with no body below it):
    one with a sphere or capsule collision if any, else the one farthest from the joint.

    Args:
        model: the Pinocchio model.
        collision: its collision geometry (None: kinematics only).

    Returns:
        Frame ids, in joint order.
    """
    n = len(model.frames)
    has_body_below = [False] * n
    for i, f in enumerate(model.frames):
        if f.type == pin.FrameType.BODY:
            for a in frame_ancestors(model, i)[1:]:
                has_body_below[a] = True
    parents = {int(model.parents[j]) for j in range(1, model.njoints)}
    out = []
    for jid in range(1, model.njoints):
        if jid in parents:
            continue
        bodies = [
            i
            for i, f in enumerate(model.frames)
            if f.type == pin.FrameType.BODY and f.parentJoint == jid
        ]
        leaves = [i for i in bodies if not has_body_below[i]] or bodies
        if not leaves:
            continue
        rounded = [i for i in leaves if _round_tip(model, collision, i) is not None]
        pool = rounded or leaves
        out.append(
            max(pool, key=lambda i: float(np.linalg.norm(model.frames[i].placement.translation)))
            if len(pool) > 1
            else pool[0]
        )
    return out


def chain_joints(model: pin.Model, frame_id: int) -> list[int]:
    """Joint ids (universe excluded) that move a frame, root first."""
    return [int(j) for j in model.supports[model.frames[frame_id].parentJoint] if j > 0]


def detect_fingertips(
    model: pin.Model, collision: pin.GeometryModel | None, name: str, whole_urdf: bool
) -> list[FingerSpec]:
    """One :class:`FingerSpec` per detected fingertip; a whole robot needs a root link."""
    tips = tip_frames(model, collision)
    if whole_urdf and tips:
        longest = max(tips, key=lambda i: len(chain_joints(model, i)))
        n_long = len(chain_joints(model, longest))
        if n_long > MAX_FINGER_JOINTS:
            from .fingers import hand_roots  # lazy: robots imports this module

            roots = [r.link for r in hand_roots(model)]
            hint = f", e.g. {', '.join(roots[:6])}" if roots else ""
            raise FingerDetectionError(
                f"hand: '{name}' is a whole robot (a chain of {n_long} joints ends at "
                f"'{model.frames[longest].name}'); cut the hand out with root_link "
                f"(--hand-root){hint}, or give the fingertip frames"
            )
    return [FingerSpec(frame=model.frames[i].name) for i in tips]


def _frame_id(model: pin.Model, name: str) -> int:
    """Id of frame ``name``, preferring the link (BODY) frame when a joint has the same name."""
    if model.existFrame(name, pin.FrameType.BODY):
        return int(model.getFrameId(name, pin.FrameType.BODY))
    return int(model.getFrameId(name))


def make_finger(model: pin.Model, collision: pin.GeometryModel | None, spec: FingerSpec) -> Finger:
    """The :class:`Finger` of ``spec``: its chain, tangent indices and tip sphere."""
    if not model.existFrame(spec.frame):
        raise UnknownNameError(
            "fingers", spec.frame, [f.name for f in model.frames], what="fingertip frame"
        )
    fid = int(_frame_id(model, spec.frame))
    joints = chain_joints(model, fid)
    if not joints:
        raise FingerDetectionError(
            f"fingers: frame '{spec.frame}' is not moved by any joint; it cannot be a fingertip"
        )
    names = actuated_names(model)
    v_indices: list[int] = []
    for j in joints:
        v = int(model.joints[j].idx_v)  # a mimic joint has the index of the joint it follows
        if v not in v_indices:
            v_indices.append(v)
    tip = _tip_geometry(model, collision, fid)
    radius = spec.tip_radius if spec.tip_radius is not None else (tip[0] if tip else 0.0)
    center = (
        spec.tip_center if spec.tip_center is not None else (tip[1] if tip else (0.0, 0.0, 0.0))
    )
    if not (np.isfinite(radius) and radius >= 0):
        raise InputError(f"fingers.{spec.frame}.tip_radius", f"expected >= 0 m, got {radius}")
    return Finger(
        name=spec.name or spec.frame,
        tip_frame=spec.frame,
        tip_frame_id=fid,
        joint_names=tuple(names[v] for v in v_indices),
        v_indices=tuple(v_indices),
        tip_radius=float(radius),
        tip_center=tuple(float(c) for c in center),  # type: ignore[arg-type]
    )


# ---------------------------------------------------------------------------- tip geometry
_Tip = tuple[float, tuple[float, float, float]]


def _as_tuple(p: Array) -> tuple[float, float, float]:
    return (float(p[0]), float(p[1]), float(p[2]))


def _round_tip(model: pin.Model, collision: pin.GeometryModel | None, fid: int) -> _Tip | None:
    """A sphere (or a capsule's far cap) attached to frame ``fid``: (radius, centre in frame)."""
    if collision is None:
        return None
    frame = model.frames[fid]
    for geom in collision.geometryObjects:
        if geom.parentFrame != fid:
            continue
        kind = type(geom.geometry).__name__
        if kind == "Sphere":
            # geometry placement is relative to the parent joint; express it in the frame
            c = frame.placement.actInv(geom.placement).translation
            return float(geom.geometry.radius), _as_tuple(c)
        if kind == "Capsule":
            c = _capsule_cap(geom)
            return float(geom.geometry.radius), _as_tuple(frame.placement.actInv(c))
    return None


def _capsule_cap(geom: pin.GeometryObject) -> Array:
    """Centre of a capsule's end cap farthest from its joint, in the joint frame [m]."""
    half = float(geom.geometry.halfLength)
    caps = [geom.placement.act(np.array([0.0, 0.0, s * half])) for s in (1.0, -1.0)]
    return np.asarray(max(caps, key=lambda c: float(np.linalg.norm(c))))


def _tip_geometry(model: pin.Model, collision: pin.GeometryModel | None, fid: int) -> _Tip | None:
    """Tip sphere of a fingertip frame from the collision geometry of its link.

    In order: a sphere or capsule on the frame itself; a sphere (the farthest from the
    joint) or capsule (its far end cap) on the same joint; else the shapes on that joint
    (meshes, boxes, cylinders): the sphere that fits the end of the link along its
    direction (:func:`_sphere_in_tip`). None when the joint carries no geometry.
    """
    if collision is None:
        return None
    own = _round_tip(model, collision, fid)
    if own is not None:
        return own
    frame = model.frames[fid]
    jid = frame.parentJoint
    on_joint = [g for g in collision.geometryObjects if g.parentJoint == jid]
    spheres = [g for g in on_joint if type(g.geometry).__name__ == "Sphere"]
    if spheres:
        g = max(spheres, key=lambda g: float(np.linalg.norm(g.placement.translation)))
        c = frame.placement.actInv(g.placement.translation)
        return float(g.geometry.radius), _as_tuple(c)
    capsules = [g for g in on_joint if type(g.geometry).__name__ == "Capsule"]
    if capsules:
        g = max(capsules, key=lambda g: float(np.linalg.norm(_capsule_cap(g))))
        return float(g.geometry.radius), _as_tuple(frame.placement.actInv(_capsule_cap(g)))
    clouds = [_shape_points(g) for g in on_joint]
    points = [c for c in clouds if c is not None and c.shape[0] > 0]
    if not points:
        return None
    fit = _sphere_in_tip(np.vstack(points))
    if fit is None:
        return None
    radius, centre = fit
    return radius, _as_tuple(frame.placement.actInv(centre))


def _shape_points(geom: pin.GeometryObject) -> Array | None:
    """Points of a collision shape in its joint frame [m], shape (k, 3), or None."""
    shape = geom.geometry
    kind = type(shape).__name__
    if kind.startswith("BVHModel"):
        pts = np.asarray(shape.vertices(), dtype=float).reshape(-1, 3)
    elif kind.startswith("Convex"):
        pts = np.asarray(shape.points(), dtype=float).reshape(-1, 3)
    elif kind == "Box":
        h = np.asarray(shape.halfSide, dtype=float)
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
        pts = signs * h
    elif kind == "Cylinder":
        ang = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)
        ring = np.stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)], axis=1) * shape.radius
        half = float(shape.halfLength)
        shift = np.array([0.0, 0.0, half])
        pts = np.vstack([ring + shift, ring - shift])
    else:
        return None
    rot, trans = geom.placement.rotation, geom.placement.translation
    return np.asarray(pts @ rot.T + trans)


def _sphere_in_tip(points: Array) -> tuple[float, Array] | None:
    """The sphere inside the far end of a link, from points in its joint frame.

    The link direction ``u`` goes from the joint origin to the centre of the points'
    bounding box. The sphere touches the farthest point along ``u``; its radius is half the
    smaller width of the link's cross-section near that end (the points within one radius
    of the end, found by fixed-point iteration), centred in that cross-section.

    Returns:
        ``(radius [m], centre in the joint frame [m])``, or None for degenerate points.
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = 0.5 * (lo + hi)
    if float(np.linalg.norm(centre)) < 1e-9:
        _, _, vt = np.linalg.svd(points - points.mean(axis=0), full_matrices=False)
        u = vt[0]
        if (points @ u).max() < -(points @ u).min():
            u = -u
    else:
        u = centre / np.linalg.norm(centre)
    s = points @ u
    s_max, length = float(s.max()), float(s.max() - s.min())
    if length <= 0.0:
        return None
    depth = 0.25 * length
    radius, middle = 0.0, np.zeros(3)
    for _ in range(5):
        slab = points[s >= s_max - depth]
        perp = slab - np.outer(slab @ u, u)
        mean = perp.mean(axis=0)
        _, _, vt = np.linalg.svd(perp - mean, full_matrices=False)
        axes = vt[:2] if vt.shape[0] >= 2 else np.vstack([vt, np.cross(u, vt[0])])
        coords = (perp - mean) @ axes.T
        c_lo, c_hi = coords.min(axis=0), coords.max(axis=0)
        middle = mean + 0.5 * (c_lo + c_hi) @ axes
        radius = 0.5 * float(np.min(c_hi - c_lo))
        if radius <= 1e-6:
            return None
        depth = min(radius, length)
    return radius, np.asarray(middle + (s_max - radius) * u)


#: A hand's fingers are short: the joint-to-joint lengths of each chain below the hand's
#: first joint (plus the tip offset) add up to at most this [m]; legs and arms are longer.
MAX_FINGER_LENGTH = 0.25


@dataclass(frozen=True)
class HandRoot:
    """A hand found in a kinematic model.

    Attributes:
        link: the root link (the hand's world frame once cut out).
        tips: the fingertip frames below it.
        n_joints: number of joints below it (coupled ones included).
        whole: True when every joint of the model is below it (the model is a hand).
    """

    link: str
    tips: tuple[str, ...]
    n_joints: int
    whole: bool


def hand_roots(model: pin.Model) -> list[HandRoot]:
    """The hands in a kinematic model (see the module docstring for the rule).

    Args:
        model: a Pinocchio model (kinematics only is enough).

    Returns:
        The hands, in frame order.
    """
    tips = tip_frames(model)
    ancestors = {t: frame_ancestors(model, t) for t in tips}
    tip_joints = {t: set(chain_joints(model, t)) for t in tips}
    candidates: list[int] = []
    for b, frame in enumerate(model.frames):
        if frame.type != pin.FrameType.BODY:
            continue
        below = [t for t in tips if b in ancestors[t]]
        if len(below) < 2:
            continue
        above = set(chain_joints(model, b)) if b > 0 else set()
        counts = [len(tip_joints[t] - above) for t in below]
        if min(counts) < 1 or max(counts) > MAX_FINGER_JOINTS:
            continue
        branches = {ancestors[t][ancestors[t].index(b) - 1] for t in below}
        if len(branches) >= 2 and all(_finger_like(model, t, above) for t in below):
            candidates.append(b)
    out = []
    for b in candidates:
        if any(c != b and c in frame_ancestors(model, b) for c in candidates):
            continue  # nested in a higher hand
        below = [t for t in tips if b in ancestors[t]]
        joints = [j for j in range(1, model.njoints) if frame_below(model, j, b)]
        out.append(
            HandRoot(
                link=model.frames[b].name,
                tips=tuple(model.frames[t].name for t in below),
                n_joints=len(joints),
                whole=len(joints) == model.njoints - 1,
            )
        )
    return out


# ------------------------------------------------------------------------------- helpers
def _finger_like(model: pin.Model, tip: int, above: set[int]) -> bool:
    """A chain below the hand root that is short and has a joint with limits (not a rotor)."""
    joints = [j for j in chain_joints(model, tip) if j not in above]
    length = sum(float(np.linalg.norm(model.jointPlacements[j].translation)) for j in joints[1:])
    length += float(np.linalg.norm(model.frames[tip].placement.translation))
    limited = False
    for j in joints:
        if model.joints[j].nq == 1:
            lo = float(model.lowerPositionLimit[model.joints[j].idx_q])
            hi = float(model.upperPositionLimit[model.joints[j].idx_q])
            limited |= -1e10 < lo < hi < 1e10
    return length <= MAX_FINGER_LENGTH and limited and not _SENSOR.search(model.frames[tip].name)


def frame_below(model: pin.Model, jid: int, root_fid: int) -> bool:
    """True when joint ``jid`` hangs below the frame ``root_fid``."""
    for i, f in enumerate(model.frames):
        if f.type == pin.FrameType.JOINT and f.parentJoint == jid:
            return root_fid in frame_ancestors(model, i)
    return False


#: Leaf links that are sensors or propulsion, not fingertips.
_SENSOR = re.compile(r"camera|velodyne|lidar|laser|imu|rotor|propeller|wheel|kinect|sensor", re.I)
