"""Hands: a URDF read by Pinocchio, its fingers, kinematics and inverse kinematics.

A :class:`Hand` owns a Pinocchio model (and its data), the fingers found in it and the
geometry of their tips. The world frame is the URDF root (the hand's base frame), or, for a
hand inside a bigger robot, the frame of the link the hand is cut at (``root_link``): the
joints below that link are kept, every other joint is locked and the placements are
re-rooted so that the root link's placement is the identity (see :meth:`Hand.from_urdf`).

Coupled (URDF ``<mimic>``) joints are Pinocchio mimic joints: the configuration ``q`` and
the tangent space hold the *actuated* joints only (``nq``, ``nv``), and every joint follows
``q_full = S q + offset`` (:meth:`Hand.coupling_matrix`). Jacobians are ``J_full S``,
joint limits are those of the actuated joints intersected with the limits the coupled
joints imply, and servo gains act on the actuated joints. Continuous joints have
``nq = 2`` and ``nv = 1`` (use :meth:`Hand.from_tangent` / :meth:`Hand.to_tangent`).
See ``docs/hands.md``.
"""

from __future__ import annotations

import dataclasses
import math
import os
import types
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..exceptions import FingerDetectionError, InputError, ModelLoadError, UnknownNameError
from . import ik
from .catalogue import (
    EXAMPLE_ROBOT_DATA_HANDS,
    HAND_ROOT_LINKS,
    available_hands,
    example_robot_data_share,
    hand_name,
    shipped_urdf,
    shipped_urdfs,
)
from .fingers import Finger, FingerSpec, detect_fingertips, make_finger
from .ik import IKResult
from .links import body_frame_id, link_finger, site_link
from .spatial import skew
from .tips import TipEstimate, TipWarning, tip_warning
from .urdf import (
    Mimic,
    actuated_names,
    apply_mimics,
    couple_locked,
    extended_ancestors,
    is_mimic,
    joints_below,
    links_below,
    load_geometry,
    mimic_coupling,
    model_mimics,
    neutral_value,
    reduce_model,
    reroot,
    root_frame,
    urdf_mimics,
)

Array = NDArray[np.float64]

#: Largest accepted deviation of a continuous joint's (cos, sin) pair from unit length
#: (six printed digits give ~1e-6); such a pair is normalised, any other is refused.
UNIT_PAIR_TOL = 1e-5


def _continuous_pairs(model: pin.Model) -> NDArray[np.int_]:
    """Indices ``(i, i + 1)`` in q of every (cos, sin) pair (continuous joints), (p, 2)."""
    pairs = [
        (int(model.joints[j].idx_q), int(model.joints[j].idx_q) + 1)
        for j in range(1, model.njoints)
        if model.joints[j].nq == 2 and model.joints[j].nv == 1
    ]
    return np.array(pairs, dtype=int).reshape(-1, 2)


class PointJacobians(NamedTuple):
    """Position and Jacobians of points fixed on fingertip links (world axes).

    For one point (:meth:`Hand.point_jacobians`) the shapes are (3,), (3, nv), (3, nv);
    for the n contacts of a grasp (:meth:`pingrasp.model.grasp.Grasp.point_jacobians`)
    they are stacked: (n, 3), (n, 3, nv), (n, 3, nv).

    Attributes:
        position: world position of the point [m].
        linear: Jacobian of its world-axis linear velocity w.r.t. the actuated joint
            velocities (``J_full S`` with coupled joints) [m/rad or 1].
        angular: angular-velocity Jacobian of the tip link in world axes [1 or rad/m].
    """

    position: Array
    linear: Array
    angular: Array


def _override_tips(
    model: pin.Model, specs: Sequence[FingerSpec], tips: Sequence[FingerSpec]
) -> list[FingerSpec]:
    """Finger specs with user tips applied (see :meth:`Hand.from_model`)."""
    out = list(specs)
    for k, tip in enumerate(tips):
        field = f"tips[{k}]"
        if not model.existFrame(tip.frame):
            raise UnknownNameError(
                field,
                tip.frame,
                [f.name for f in model.frames if f.type == pin.FrameType.BODY],
                what="tip link",
            )
        if tip.tip_radius is None:
            raise InputError(f"{field}.tip_radius", "missing: give the tip radius [m]")
        joint = model.frames[model.getFrameId(tip.frame)].parentJoint
        same = [
            i
            for i, s in enumerate(out)
            if s.frame == tip.frame
            or (
                model.existFrame(s.frame)
                and model.frames[model.getFrameId(s.frame)].parentJoint == joint
            )
        ]
        center = tip.tip_center if tip.tip_center is not None else (0.0, 0.0, 0.0)
        if same:
            old = out[same[0]]
            out[same[0]] = FingerSpec(
                tip.frame, tip.name or old.name or old.frame, tip.tip_radius, center
            )
        else:
            out.append(FingerSpec(tip.frame, tip.name, tip.tip_radius, center))
    return out


@dataclass(frozen=True, eq=False)
class Hand:
    """A hand model: Pinocchio model + data, fingers and tip geometry.

    Build it with :meth:`load`, :meth:`from_urdf` or :meth:`from_model`.

    Attributes:
        model: the Pinocchio model (root = world; coupled joints are mimic joints).
        data: its data (owned by this object; do not share across threads).
        fingers: the fingers, in order.
        name: a label (the URDF file stem or the example-robot-data name).
        urdf_path: the URDF this hand was read from, if any.
        package_dirs: folders where ``package://`` URIs resolve.
        visual_model: Pinocchio visual geometry (None when not loaded).
        collision_model: Pinocchio collision geometry (None when not loaded).
        root_link: the link the hand was cut at in a bigger robot (its frame is the
            world), or None when the hand is the whole URDF.
        mimics: the coupled joints (read from the model's mimic joints).
        notes: remarks made while loading (e.g. a repaired ``<mimic>`` reference).
        locked: the joint values the user locked when loading (joint name -> value [rad or
            m], read-only); the joints outside the hand are locked too but are not listed.
        mesh_dirs: folders the user allowed meshes from, besides the URDF's folder and
            ``package_dirs`` (:mod:`pingrasp.model.meshes`; the viewer checks them too).

    A hand is immutable (its Pinocchio data is a scratch space for the kinematics, and its
    caches are not fields) and compares by identity: two loads of the same URDF are two
    hands. It pickles without its Pinocchio data (rebuilt) and its visual meshes.
    """

    model: pin.Model
    data: pin.Data
    fingers: tuple[Finger, ...]
    name: str = "hand"
    urdf_path: Path | None = None
    package_dirs: tuple[str, ...] = ()
    visual_model: pin.GeometryModel | None = None
    collision_model: pin.GeometryModel | None = None
    root_link: str | None = None
    mimics: tuple[Mimic, ...] = ()
    notes: tuple[str, ...] = ()
    locked: Mapping[str, float] = field(default_factory=dict)
    mesh_dirs: tuple[str, ...] = ()
    # kinematics caches (not constructor parameters, not compared, not pickled)
    _cache_q: bytes = field(default=b"", init=False, repr=False)
    _coupling: Array = field(init=False, repr=False)
    _anc_ext_t: NDArray[np.bool_] = field(init=False, repr=False)
    _ext_cols: dict[int, NDArray[np.int_]] = field(init=False, repr=False)
    _ext_scale: Array = field(init=False, repr=False)
    _unit_pairs: NDArray[np.int_] = field(init=False, repr=False)
    _sites: dict[str, Finger] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._init_caches()
        locked = {str(k): float(v) for k, v in self.locked.items()}
        object.__setattr__(self, "locked", types.MappingProxyType(locked))

    def _init_caches(self) -> None:
        coupling, ext_scale = mimic_coupling(self.model)
        object.__setattr__(self, "_cache_q", b"")
        object.__setattr__(self, "_coupling", coupling)
        object.__setattr__(self, "_ext_scale", ext_scale)
        object.__setattr__(self, "_unit_pairs", _continuous_pairs(self.model))
        object.__setattr__(self, "_anc_ext_t", extended_ancestors(self.model).T)
        object.__setattr__(self, "_ext_cols", {})
        object.__setattr__(self, "_sites", {})  # link contact sites (issue 15), by name

    # pickling: the model, fingers and collision geometry travel; the Pinocchio data is
    # rebuilt from the model and the caches recomputed; the visual meshes (tens of MB for
    # a robot hand, only viewers need them) stay behind
    def __getstate__(self) -> dict[str, Any]:
        state = {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if f.init and f.name not in ("data", "visual_model")
        }
        state["locked"] = dict(self.locked)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        for name, value in state.items():
            object.__setattr__(self, name, value)
        object.__setattr__(self, "data", self.model.createData())
        object.__setattr__(self, "visual_model", None)
        object.__setattr__(self, "locked", types.MappingProxyType(dict(state["locked"])))
        self._init_caches()

    # ------------------------------------------------------------------ loading
    @classmethod
    def load(
        cls,
        spec: str | Path,
        fingers: Sequence[str | FingerSpec] | None = None,
        *,
        root_link: str | None = None,
        locked: Mapping[str, float] | None = None,
        tips: Sequence[FingerSpec] | None = None,
    ) -> Hand:
        """Load a hand from a URDF path, a shipped hand or an example-robot-data name.

        Args:
            spec: a path to a ``.urdf`` file; the name of a hand shipped with pingrasp
                (``planar_two_finger``); an example-robot-data hand (``allegro_right_hand``,
                ``allegro_left_hand``, ``g1_with_hands:right``, ``alex_psyonic_hands:left``,
                ...: see :func:`available_hands`); or ``robot`` / ``robot:LINK`` /
                ``robot:right`` for any example-robot-data robot (``pingrasp hands`` lists
                them).
            fingers: fingertip frames (or :class:`FingerSpec`) to use instead of detection.
            root_link: cut the hand at this link (see :meth:`from_urdf`); overrides the
                root link a hand name implies.
            locked: joint name -> value [rad or m] for joints to lock (see
                :meth:`from_urdf`).
            tips: fingertip spheres to use instead of the detected ones (see
                :meth:`from_model`).

        Raises:
            ModelLoadError: the file cannot be read or parsed.
            UnknownNameError: ``spec`` is neither a file nor a known hand name, or the
                root link does not exist.
            FingerDetectionError: no finger chain was found, or the model is a whole robot
                and needs a root link (the message names candidates).
        """
        text = str(spec)
        path = Path(text).expanduser()
        if path.suffix.lower() == ".xml":  # an MJCF file (pingrasp.model.mjcf)
            return cls.from_mjcf(path, fingers=fingers)
        if path.suffix.lower() == ".urdf" or path.is_file() or (path.exists() and "/" in text):
            return cls.from_urdf(
                path, fingers=fingers, root_link=root_link, locked=locked, tips=tips
            )
        if text in EXAMPLE_ROBOT_DATA_HANDS:
            share = example_robot_data_share()
            urdf = share / "example-robot-data" / "robots" / EXAMPLE_ROBOT_DATA_HANDS[text]
            root = root_link or HAND_ROOT_LINKS.get(text)
            return cls.from_urdf(
                urdf,
                fingers=fingers,
                package_dirs=[share],
                name=hand_name(text, root),
                root_link=root,
                locked=locked,
                tips=tips,
            )
        if text in shipped_urdfs():
            return cls.from_urdf(
                shipped_urdf(text),
                fingers=fingers,
                name=text if root_link is None else f"{text}:{root_link}",
                root_link=root_link,
                locked=locked,
                tips=tips,
            )
        from . import catalogue as robots  # lazy: robots imports this module

        entry = robots.resolve_hand(text)
        if entry is None:
            raise UnknownNameError("hand", text, available_hands(), what="hand")
        root = root_link or entry.root_link
        return cls.from_urdf(
            entry.urdf,
            fingers=fingers,
            package_dirs=[example_robot_data_share()],
            name=hand_name(entry.name, root),
            root_link=root,
            locked=locked,
            tips=tips,
        )

    @classmethod
    def from_mjcf(
        cls,
        path: str | os.PathLike[str],
        fingers: Sequence[str | FingerSpec] | None = None,
        name: str | None = None,
        *,
        mimic: bool = True,
    ) -> Hand:
        """Read a hand from an MJCF file (:mod:`pingrasp.model.mjcf`).

        Args:
            path: the ``.xml`` file.
            fingers: fingertip frames (MJCF body names) or :class:`FingerSpec`; None
                detects them (leaf bodies, preferring those with a sphere or capsule geom).
            name: a label (default: the file stem).
            mimic: couple the joints of ``<equality><joint>`` (False: independent joints).

        Raises:
            ModelLoadError: the file is refused, Pinocchio cannot parse it, or a coupling
                is not supported.
            FingerDetectionError: no finger chain was found.
        """
        from .mjcf import read_mjcf

        file = Path(path).expanduser()
        model, visual, collision, notes = read_mjcf(file, mimic=mimic)
        return cls.from_model(
            model,
            fingers=fingers,
            name=name or file.stem,
            urdf_path=file,
            package_dirs=(str(file.parent),),
            visual_model=visual,
            collision_model=collision,
            notes=notes,
        )

    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        fingers: Sequence[str | FingerSpec] | None = None,
        package_dirs: Sequence[str | Path] | None = None,
        name: str | None = None,
        *,
        root_link: str | None = None,
        locked: Mapping[str, float] | None = None,
        mimic: bool = True,
        tips: Sequence[FingerSpec] | None = None,
        mesh_dirs: Sequence[str | Path] = (),
    ) -> Hand:
        """Read a hand from a URDF file.

        A hand inside a bigger robot is cut at ``root_link``: the joints below that link
        are kept, every other joint is locked (``pin.buildReducedModel``, geometry
        included) at the value ``locked`` gives it (default: neutral, 0), and the hand's
        world frame becomes the root link's frame. After the reduction the root link is
        fixed to the universe by a placement ``T``; re-rooting pre-multiplies by ``T⁻¹``
        the placement of every joint whose parent is the universe, of every frame and of
        every geometry attached to the universe, so the root link sits at the identity
        and all results are expressed in its frame. The locked values of joints above
        the root link therefore do not matter.

        URDF ``<mimic>`` joints become Pinocchio mimic joints (``q_full = S q + offset``).
        A ``<mimic joint="...">`` that names no joint is repaired when exactly one joint
        ends with that name on the mimicking joint's own chain (or, failing that, in the
        model; e.g. ``index_q1`` -> ``Right_index_q1``); the repair is recorded in
        :attr:`notes`.

        Args:
            path: the URDF file.
            fingers: fingertip frames (or :class:`FingerSpec`); None detects them.
            package_dirs: folders for ``package://`` URIs (default: the URDF's folder and
                the example-robot-data share folder when installed).
            name: a label for the hand (default: the file stem).
            root_link: the link to cut the hand at (its frame becomes the world), or None
                for the whole URDF.
            locked: joint name -> value [rad or m]: locks these joints too (a finger you
                do not want to model, a wrist), and sets the values of the joints outside
                the hand (irrelevant to the results, see above).
            mimic: couple the ``<mimic>`` joints (False: every joint is independent).
            tips: fingertip spheres that replace detected ones (see :meth:`from_model`).
            mesh_dirs: more folders meshes may come from; a mesh outside the URDF's
                folder, ``package_dirs`` and these is skipped with a warning
                (:mod:`pingrasp.model.meshes`).

        Raises:
            ModelLoadError: the file is missing or cannot be parsed, or a joint type or
                coupling is not supported.
            UnknownNameError: ``root_link`` is not a link, or ``locked`` names no joint.
            FingerDetectionError: no finger chain was found, or the model is a whole robot
                and needs a root link (the message names candidates).
        """
        path = Path(path).expanduser()
        if not path.is_file():
            what = "is not a regular file" if path.exists() else "not found"
            raise ModelLoadError(f"hand: URDF file '{path}' {what}")
        # a URDF may come from anywhere: size cap, no DOCTYPE/ENTITY, a valid tree, before
        # the C++ URDF parser reads it (pingrasp.safety)
        from ..safety import captured_fd2, check_urdf_file, cpp_reason

        check_urdf_file(path, field="hand")
        dirs = [str(p) for p in (package_dirs or [])]
        if not dirs:
            dirs = [str(path.parent)]
            try:
                dirs.append(str(example_robot_data_share()))
            except ModelLoadError:
                pass
        printed: list[str] = []
        try:
            # urdfdom prints "Error: ... at line N in /project/..." on fd 2: captured, and
            # its reason put into the one-line message (pingrasp.safety.captured_fd2)
            with captured_fd2() as printed:
                model = pin.buildModelFromUrdf(str(path))
        except Exception as exc:  # Pinocchio raises bare RuntimeError/ValueError
            msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            reason = cpp_reason(printed)
            raise ModelLoadError(f"hand: cannot parse URDF '{path}': {reason or msg}") from exc
        if printed:  # parsed, with remarks: one warning line
            warnings.warn(
                f"hand: URDF parser on '{path.name}': {cpp_reason(printed)}", stacklevel=2
            )
        try:
            xml_root: ET.Element | None = ET.parse(path).getroot()
        except ET.ParseError:  # Pinocchio read it; keep going without <mimic> tags
            xml_root = None
        notes: list[str] = []
        mimic_notes: list[tuple[str, str]] = []  # (joint, remark)
        mimics = (
            urdf_mimics(xml_root, model, mimic_notes) if (mimic and xml_root is not None) else []
        )
        keep_links: set[str] | None = None
        lock: dict[int, float] = {}
        if root_link is not None:
            root_fid = root_frame(model, root_link)
            below = joints_below(model, root_fid)
            keep_links = links_below(model, root_fid)
            lock.update(
                {j: neutral_value(model, j) for j in range(1, model.njoints) if j not in below}
            )
        for jname, value in (locked or {}).items():
            if not model.existJointName(jname):
                raise UnknownNameError("locked", jname, list(model.names)[1:], what="joint to lock")
            val = float(value)
            if not np.isfinite(val):
                raise InputError(f"locked.{jname}", f"expected a finite value, got {value}")
            lock[int(model.getJointId(jname))] = val
        # remarks about joints the hand keeps only (a robot's other hand is not news)
        notes.extend(t for j, t in mimic_notes if int(model.getJointId(j)) not in lock)
        mimics = couple_locked(model, mimics, lock, notes)
        if root_link is None and not fingers:  # fail before reading a robot's meshes
            detect_fingertips(model, None, name or path.stem, whole_urdf=True)
        extra = tuple(str(d) for d in mesh_dirs)
        visual, collision = load_geometry(model, path, xml_root, dirs, keep_links, extra)
        if lock:
            model, visual, collision = reduce_model(model, visual, collision, lock)
        if root_link is not None:
            reroot(model, [g for g in (visual, collision) if g is not None], root_link)
        model = apply_mimics(model, mimics, notes)
        hand = cls.from_model(
            model,
            fingers=fingers,
            name=name or path.stem,
            urdf_path=path,
            package_dirs=tuple(dirs),
            visual_model=visual,
            collision_model=collision,
            root_link=root_link,
            notes=tuple(notes),
            tips=tips,
        )
        return dataclasses.replace(hand, locked=dict(locked or {}), mesh_dirs=extra)

    @classmethod
    def from_model(
        cls,
        model: pin.Model,
        fingers: Sequence[str | FingerSpec] | None = None,
        name: str = "hand",
        urdf_path: Path | None = None,
        package_dirs: tuple[str, ...] = (),
        visual_model: pin.GeometryModel | None = None,
        collision_model: pin.GeometryModel | None = None,
        *,
        root_link: str | None = None,
        notes: tuple[str, ...] = (),
        tips: Sequence[FingerSpec] | None = None,
    ) -> Hand:
        """Wrap an existing Pinocchio model (see :meth:`from_urdf` for the arguments).

        The model may hold 1-DoF joints (revolute, prismatic, continuous) and mimic joints
        of them; the couplings are read from the model.

        Fingertip spheres come from the collision geometry (:mod:`pingrasp.model.tips`);
        a guessed or poorly fitted one gives a :class:`~pingrasp.model.tips.TipWarning`
        naming the finger. ``tips`` gives tips instead: each ``FingerSpec(frame=LINK,
        tip_radius=R, tip_center=(x, y, z))`` (centre in LINK's frame [m], radius [m])
        replaces the finger whose tip link is on the same joint as LINK (keeping its
        name), or adds a finger ending at LINK.

        Raises:
            ModelLoadError: a joint with another number of degrees of freedom.
            FingerDetectionError: no finger chain was found, or the model is a whole robot
                and needs a root link (the message names candidates).
        """
        for jid in range(1, model.njoints):
            joint = model.joints[jid]
            if is_mimic(joint):
                continue
            if joint.nv != 1:
                raise ModelLoadError(
                    f"hand: joint '{model.names[jid]}' has {joint.nv} degrees of freedom; "
                    "pingrasp supports 1-DoF joints (revolute, prismatic, continuous)"
                )
        specs = [FingerSpec(frame=f) if isinstance(f, str) else f for f in fingers or []]
        if not specs:
            specs = detect_fingertips(model, collision_model, name, root_link is None)
        specs = _override_tips(model, specs, tips or ())
        found = tuple(make_finger(model, collision_model, s) for s in specs)
        if not found:
            raise FingerDetectionError(
                f"hand: no finger chain found in '{name}' (no leaf link below a moving "
                "joint); give the fingertip frames (fingers=[...], TOML hand.fingers) or a "
                "root link above the fingers (root_link, --hand-root)"
            )
        names = [f.name for f in found]
        if len(set(names)) != len(names):
            raise InputError("fingers", f"finger names must be unique, got {names}")
        for f in found:
            text = tip_warning(
                f.name, TipEstimate(f.tip_radius, f.tip_center, f.tip_source, f.tip_fit)
            )
            if text is not None:
                warnings.warn(text, TipWarning, stacklevel=2)
        return cls(
            model=model,
            data=model.createData(),
            fingers=found,
            name=name,
            urdf_path=urdf_path,
            package_dirs=package_dirs,
            visual_model=visual_model,
            collision_model=collision_model,
            root_link=root_link,
            mimics=model_mimics(model),
            notes=tuple(notes),
        )

    # --------------------------------------------------------------- properties
    @property
    def nq(self) -> int:
        """Size of a configuration vector (actuated joints; 2 per continuous joint)."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Number of actuated degrees of freedom (the tangent space the solvers use)."""
        return int(self.model.nv)

    @property
    def joint_names(self) -> list[str]:
        """Names of the actuated joints, in tangent-space order (coupled joints excluded)."""
        return actuated_names(self.model)

    @property
    def all_joint_names(self) -> list[str]:
        """Names of every joint of the model, coupled ones included (model order)."""
        return [self.model.names[j] for j in range(1, self.model.njoints)]

    @property
    def finger_names(self) -> list[str]:
        """Names of the fingers."""
        return [f.name for f in self.fingers]

    @property
    def has_coupling(self) -> bool:
        """True when some joints are coupled (mimic joints): ``S`` is not the identity."""
        return bool(self.mimics)

    @property
    def lower_limits(self) -> Array:
        """Lower joint limits in tangent coordinates, shape (nv,) ([rad] or [m]; -inf if none)."""
        return self._limits()[0]

    @property
    def upper_limits(self) -> Array:
        """Upper joint limits in tangent coordinates, shape (nv,) ([rad] or [m]; +inf if none)."""
        return self._limits()[1]

    def _limits(self) -> tuple[Array, Array]:
        lo = np.full(self.nv, -np.inf)
        hi = np.full(self.nv, np.inf)
        for jid in range(1, self.model.njoints):
            joint = self.model.joints[jid]
            if joint.nq != 1 or is_mimic(joint):  # continuous joint: no limit
                continue
            lo[joint.idx_v] = self.model.lowerPositionLimit[joint.idx_q]
            hi[joint.idx_v] = self.model.upperPositionLimit[joint.idx_q]
        lo[~np.isfinite(lo) | (lo < -1e10)] = -np.inf
        hi[~np.isfinite(hi) | (hi > 1e10)] = np.inf
        bad = lo >= hi
        lo[bad], hi[bad] = -np.inf, np.inf  # URDFs without limits give 0, 0
        return lo, hi

    def finger(self, name: str) -> Finger:
        """The finger called ``name``, or the contact site on the link ``name``.

        A name that is not a finger but a link of the model (``"link_2.0"``, or
        ``"link_2.0#2"`` for a further contact on it) is a link site
        (:func:`pingrasp.model.links.link_finger`): its "tip frame" is that link.

        Raises:
            UnknownNameError: no such finger (the message lists the fingers).
        """
        for f in self.fingers:
            if f.name == name:
                return f
        site = self._sites.get(name)
        if site is None and body_frame_id(self.model, site_link(name)) is not None:
            # a contact on any link (issue 15): the link itself, or "link#k"
            site = link_finger(self.model, name, field="finger")
            self._sites[name] = site
        if site is not None:
            return site
        raise UnknownNameError("finger", name, self.finger_names, what="finger")

    def frame_id(self, name: str) -> int:
        """Id of frame ``name``; raises :class:`UnknownNameError` listing the frames."""
        if not self.model.existFrame(name):
            raise UnknownNameError("frame", name, [f.name for f in self.model.frames], "frame")
        return int(self.model.getFrameId(name))

    def neutral(self) -> Array:
        """Pinocchio's neutral configuration, shape (nq,)."""
        return np.asarray(pin.neutral(self.model), dtype=float)

    def from_tangent(self, v: ArrayLike) -> Array:
        """Configuration ``neutral ⊕ v`` for tangent coordinates v (joint angles), shape (nq,)."""
        return np.asarray(pin.integrate(self.model, pin.neutral(self.model), np.asarray(v, float)))

    def to_tangent(self, q: ArrayLike) -> Array:
        """Tangent coordinates (joint angles [rad] / positions [m]) of q, shape (nv,)."""
        return np.asarray(pin.difference(self.model, pin.neutral(self.model), np.asarray(q, float)))

    def integrate(self, q: ArrayLike, dv: ArrayLike) -> Array:
        """``q ⊕ dv``: the configuration moved by actuated tangent increments dv, (nq,)."""
        return np.asarray(pin.integrate(self.model, np.asarray(q, float), np.asarray(dv, float)))

    def difference(self, q0: ArrayLike, q1: ArrayLike) -> Array:
        """``q1 ⊖ q0`` in actuated tangent coordinates, shape (nv,)."""
        return np.asarray(pin.difference(self.model, np.asarray(q0, float), np.asarray(q1, float)))

    def check_configuration(self, q: ArrayLike, field: str = "q") -> Array:
        """Validate a configuration: shape (nq,), finite, unit (cos, sin) pairs.

        A continuous joint is two entries ``(cos θ, sin θ)``; Pinocchio uses them as they
        are, so a pair of length 2 scales the link instead of rotating it. A pair within
        :data:`UNIT_PAIR_TOL` of unit length (round-off, six printed digits) is
        normalised; any other is refused.

        Returns:
            The configuration as a new float array (pairs normalised).

        Raises:
            InputError: wrong shape, NaN/inf, or a (cos, sin) pair not of unit length
                (the message names the joint and the angle the pair points to).
        """
        arr = np.array(q, dtype=float)
        if arr.shape != (self.nq,):
            raise InputError(field, f"expected {self.nq} joint values, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InputError(field, "joint values must be finite (no NaN or inf)")
        self._check_pairs(arr, field)
        for i, j in self._unit_pairs:
            arr[[i, j]] /= math.hypot(arr[i], arr[j])
        return arr

    def _check_pairs(self, q: Array, field: str) -> None:
        """Refuse a continuous joint's (cos, sin) pair that is not of unit length."""
        for i, j in self._unit_pairs:
            length = math.hypot(q[i], q[j])
            if abs(length - 1.0) > UNIT_PAIR_TOL:
                name = next(
                    self.model.names[k]
                    for k in range(1, self.model.njoints)
                    if self.model.joints[k].nq == 2 and self.model.joints[k].idx_q == i
                )
                angle = math.atan2(q[j], q[i]) if length > 0 else 0.0
                raise InputError(
                    field,
                    f"entries {i}, {j}: continuous joint '{name}' is given as (cos, sin) = "
                    f"({q[i]:g}, {q[j]:g}) of length {length:g}; expected unit length "
                    f"(for {angle:.6g} rad: ({math.cos(angle):.6g}, {math.sin(angle):.6g}))",
                )

    # ----------------------------------------------------------------- coupling
    def coupling_matrix(self) -> Array:
        """``S``: full joint velocities from actuated ones, ``q̇_full = S q̇``, (n_full, nv).

        Rows follow :attr:`all_joint_names` (Pinocchio's extended tangent order: one row
        per 1-DoF joint), columns :attr:`joint_names`. An actuated joint has a 1 in its
        column; a coupled joint has its multiplier in the column of the joint it follows.
        The identity when no joint is coupled.
        """
        return self._coupling.copy()

    def full_configuration(self, q: ArrayLike) -> dict[str, float]:
        """Value of every joint [rad or m] (coupled ones included) for a configuration q.

        Continuous joints give their angle in (-π, π].
        """
        qa = self.check_configuration(q)
        v = self.to_tangent(qa)
        out: dict[str, float] = {}
        for jid in range(1, self.model.njoints):
            joint = self.model.joints[jid]
            name = self.model.names[jid]
            if is_mimic(joint):
                mim = next(m for m in self.mimics if m.joint == name)
                out[name] = mim.multiplier * out[mim.mimicked] + mim.offset
            elif joint.nq == 2:
                out[name] = float(np.arctan2(qa[joint.idx_q + 1], qa[joint.idx_q]))
            else:
                out[name] = float(v[joint.idx_v])
        return out

    # --------------------------------------------------------------- kinematics
    def _update(self, q: Array) -> None:
        if q.shape != (self.nq,):
            raise InputError("q", f"expected {self.nq} joint values, got shape {q.shape}")
        key = q.tobytes()
        if key != self._cache_q:
            if not np.all(np.isfinite(q)):
                raise InputError("q", "joint values must be finite (no NaN or inf)")
            self._check_pairs(q, "q")  # every configuration entering the kinematics
            pin.computeJointJacobians(self.model, self.data, q)  # includes the placements
            pin.updateFramePlacements(self.model, self.data)
            object.__setattr__(self, "_cache_q", key)

    def frame_placement(self, q: ArrayLike, frame: str | int) -> pin.SE3:
        """Placement of a frame in the world for configuration q."""
        q = np.asarray(q, dtype=float)
        self._update(q)
        fid = frame if isinstance(frame, int) else self.frame_id(frame)
        return self.data.oMf[fid].copy()

    def point_position(self, q: ArrayLike, finger: Finger, local_point: ArrayLike) -> Array:
        """World position [m] of a point fixed on the fingertip link, shape (3,).

        Args:
            q: configuration, shape (nq,).
            finger: the finger.
            local_point: the point in the tip frame [m], shape (3,).
        """
        q = np.asarray(q, dtype=float)
        self._update(q)
        oMf = self.data.oMf[finger.tip_frame_id]
        return np.asarray(oMf.act(np.asarray(local_point, dtype=float)))

    def tip_center(self, q: ArrayLike, finger: Finger) -> Array:
        """World position [m] of the fingertip sphere centre (tip point), shape (3,)."""
        return self.point_position(q, finger, finger.tip_center)

    def point_jacobians(
        self, q: ArrayLike, finger: Finger, local_point: ArrayLike
    ) -> PointJacobians:
        """Position and Jacobians of a point fixed on the fingertip link.

        Args:
            q: configuration, shape (nq,).
            finger: the finger.
            local_point: the point in the tip frame [m], shape (3,).

        Returns:
            ``PointJacobians(p, Jv, Jw)``: the point's world position [m] (3,); the Jacobian of its
            world-axis linear velocity with respect to the actuated joint velocities
            (``J_full S`` with coupled joints), shape (3, nv); and the angular-velocity
            Jacobian of the tip link in world axes, shape (3, nv) (Pinocchio
            ``LOCAL_WORLD_ALIGNED``).
        """
        p, jv, jw = self.points_jacobians(q, [finger], np.asarray(local_point, dtype=float)[None])
        return PointJacobians(p[0], jv[0], jw[0])

    def points_jacobians(
        self, q: ArrayLike, fingers: Sequence[Finger], local_points: ArrayLike
    ) -> PointJacobians:
        """:meth:`point_jacobians` of several points at one configuration, stacked.

        The kinematics are updated once for all points (Algorithm 1's per-step IK, issue
        12); :meth:`point_jacobians` is this for one point, and this is
        :meth:`points_jacobians_many` for one configuration.

        Args:
            q: configuration, shape (nq,).
            fingers: the finger of each point, n of them.
            local_points: the points in their tip frames [m], shape (n, 3).

        Returns:
            ``PointJacobians`` with shapes (n, 3), (n, 3, nv), (n, 3, nv).
        """
        q = np.asarray(q, dtype=float)
        if q.shape != (self.nq,):
            raise InputError("q", f"expected {self.nq} joint values, got shape {q.shape}")
        many = self.points_jacobians_many(q[None], fingers, local_points)
        return PointJacobians(many.position[0], many.linear[0], many.angular[0])

    def points_jacobians_many(
        self, qs: ArrayLike, fingers: Sequence[Finger], local_points: ArrayLike
    ) -> PointJacobians:
        """:meth:`points_jacobians` at each of several configurations, stacked.

        Pinocchio's kinematics configuration by configuration, the arithmetic after it once
        for all of them (Algorithm 1 run for many grasps at once, issue 12); each
        configuration's numbers do not depend on the others.

        Args:
            qs: configurations, shape (r, nq).
            fingers: the finger of each point, n of them.
            local_points: the points in their tip frames [m], shape (n, 3).

        Returns:
            ``PointJacobians`` with shapes (r, n, 3), (r, n, 3, nv), (r, n, 3, nv).
        """
        qs = np.asarray(qs, dtype=float)
        if qs.ndim != 2 or qs.shape[1] != self.nq:
            raise InputError("q", f"expected shape (r, {self.nq}), got {qs.shape}")
        if not np.all(np.isfinite(qs)):
            raise InputError("q", "joint values must be finite (no NaN or inf)")
        if len(self._unit_pairs):
            for q in qs:
                self._check_pairs(q, "q")
        local = np.asarray(local_points, dtype=float)
        r, n, nv = qs.shape[0], len(fingers), self.model.nv
        jac = np.empty((r, n, 6, nv))
        rot_t = np.empty((r, n, 3, 3))  # transposed: Pinocchio's rotations are column-major
        trans = np.empty((r, n, 3))
        model, data, oMfs = self.model, self.data, self.data.oMf
        world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        fids = [f.tip_frame_id for f in fingers]
        for i in range(r):  # (the kinematics of _update, its checks done above for all)
            pin.computeJointJacobians(model, data, qs[i])
            pin.updateFramePlacements(model, data)
            for k, fid in enumerate(fids):
                jac[i, k] = pin.getFrameJacobian(model, data, fid, world)
                oMf = oMfs[fid]
                rot_t[i, k] = oMf.rotation.T
                trans[i, k] = oMf.translation
        if r:
            object.__setattr__(self, "_cache_q", qs[-1].tobytes())  # data is at the last one
        # (the same memory layout as each rotation, so the same BLAS call and bits)
        arm = (rot_t.swapaxes(-1, -2) @ local[None, :, :, None])[..., 0]  # (r, n, 3)
        ang = jac[:, :, 3:, :]
        cross = np.zeros((r, n, 3, 3))  # [arm]×, entry by entry as skew() builds it
        cross[..., 0, 1], cross[..., 0, 2] = -arm[..., 2], arm[..., 1]
        cross[..., 1, 0], cross[..., 1, 2] = arm[..., 2], -arm[..., 0]
        cross[..., 2, 0], cross[..., 2, 1] = -arm[..., 1], arm[..., 0]
        # v_p = v_f + ω × arm = v_f − [arm]× ω
        return PointJacobians(trans + arm, jac[:, :, :3, :] - cross @ ang, ang.copy())

    def extended_point_jacobians(
        self, q: ArrayLike, finger: Finger, local_point: ArrayLike
    ) -> tuple[Array, Array, Array]:
        """Like :meth:`point_jacobians`, with respect to every joint's own velocity.

        Returns:
            ``(p, Jv_full, Jw_full)``: position [m] (3,) and the Jacobians with respect to
            the velocities of all joints (coupled ones included, rows of
            :meth:`coupling_matrix`), shape (3, n_full) each; ``Jv = Jv_full S``.
        """
        q = np.asarray(q, dtype=float)
        self._update(q)
        fid = finger.tip_frame_id
        cols = self._ext_cols.get(fid)
        if cols is None:
            jid = self.model.frames[fid].parentJoint
            cols = np.array(
                [
                    self.model.joints[j].idx_vExtended + k
                    for j in self.model.supports[jid]
                    if j > 0
                    for k in range(self.model.joints[j].nvExtended)
                ],
                dtype=int,
            )
            self._ext_cols[fid] = cols
        oMf = self.data.oMf[fid]
        p = oMf.translation + oMf.rotation @ np.asarray(local_point, dtype=float)
        full = np.asarray(self.data.J).reshape(6, -1)
        n_full = full.shape[1]
        jw = np.zeros((3, n_full))
        jv = np.zeros((3, n_full))
        scale = self._ext_scale[cols]
        # data.J: world-frame spatial columns (velocity of the point at the world origin),
        # coupled columns already multiplied by their multiplier: divide it back out
        jw[:, cols] = full[3:, cols] / scale
        jv[:, cols] = (full[:3, cols] - skew(p) @ full[3:, cols]) / scale
        return p, jv, jw

    def strict_ancestors(self) -> NDArray[np.bool_]:
        """``A[i, j]`` is True when dof i moves the joint of dof j (i before j in its chain).

        Shape (nv, nv), actuated dofs. Used for the second derivatives of the kinematics
        of a hand without coupled joints; with coupled joints a dof can be both before and
        after another one and the inline formula is not exact: use
        :meth:`contact_hessian_term` (see :attr:`has_coupling`).
        """
        s = self._coupling != 0.0
        anc_ext = self._anc_ext_t.T
        return np.asarray((s.T.astype(int) @ anc_ext.astype(int) @ s.astype(int)) > 0)

    def extended_strict_ancestors(self) -> NDArray[np.bool_]:
        """:meth:`strict_ancestors` over every joint (rows of :meth:`coupling_matrix`).

        Shape (nv_full, nv_full); used by the rolling torque Hessian of coupled joints
        (``pingrasp.stability.rolling``).
        """
        return np.asarray(self._anc_ext_t.T.copy())

    def contact_hessian_term(
        self, q: ArrayLike, finger: Finger, local_point: ArrayLike, lam: ArrayLike
    ) -> Array:
        """``∂(Jv(q)ᵀ λ)/∂q`` for a constant world force λ on a point of a fingertip.

        The Hessian of ``λ·p(q)`` in actuated coordinates: with ``q_full = S q + o``
        (linear), it is ``Sᵀ H_full S`` where, over the joints of the finger's chain,
        ``H_full[j, i] = Jv_j·(λ × Jw_i)`` when joint i is before joint j (or i = j) and
        ``Jv_i·(λ × Jw_j)`` otherwise (columns of :meth:`extended_point_jacobians`).
        Exact for revolute, prismatic and continuous joints, coupled or not.

        Args:
            q: configuration, shape (nq,).
            finger: the finger.
            local_point: the point in the tip frame [m], shape (3,).
            lam: world force on the point [N], shape (3,).

        Returns:
            The symmetric matrix, shape (nv, nv) [N·m/rad].
        """
        _, jv, jw = self.extended_point_jacobians(q, finger, local_point)
        m1 = jv.T @ skew(np.asarray(lam, dtype=float)) @ jw
        h = np.where(self._anc_ext_t, m1, m1.T)
        s = self._coupling
        return np.asarray(s.T @ h @ s)

    # ---------------------------------------------------------------------- IK
    def inverse_kinematics(
        self,
        targets: Mapping[str, ArrayLike],
        q_start: ArrayLike,
        local_points: Mapping[str, ArrayLike] | None = None,
        tol: float = 1e-9,
        max_iterations: int = 200,
        damping: float = 1e-6,
    ) -> IKResult:
        """Put chosen finger points on target points: :func:`pingrasp.model.ik.inverse_kinematics`.

        Args:
            targets: finger name -> target world position [m], shape (3,).
            q_start: start configuration, shape (nq,).
            local_points: finger name -> point in the tip frame [m] (default: tip centre).
            tol: required residual [m].
            max_iterations: iterations at most, per run.
            damping: smallest Levenberg-Marquardt damping [m²].
        """
        return ik.inverse_kinematics(
            self, targets, q_start, local_points, tol, max_iterations, damping
        )

    def solve_ik(
        self,
        targets: Mapping[str, ArrayLike],
        q_start: ArrayLike,
        local_points: Mapping[str, ArrayLike] | None = None,
        tol: float = 1e-9,
    ) -> Array:
        """Like :meth:`inverse_kinematics`, but raise :class:`IKError` on failure."""
        return ik.solve_ik(self, targets, q_start, local_points, tol)
