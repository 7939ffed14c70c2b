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

import functools
import importlib.metadata
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .contact import skew
from .exceptions import (
    FingerDetectionError,
    IKError,
    InputError,
    ModelLoadError,
    UnknownNameError,
)

Array = NDArray[np.float64]

#: Hands of example-robot-data that :meth:`Hand.load` knows by name: name -> URDF path
#: relative to the ``example-robot-data/robots`` folder. Hands inside a bigger robot are
#: named ``robot:side``; their root link is in :data:`HAND_ROOT_LINKS`.
EXAMPLE_ROBOT_DATA_HANDS: dict[str, str] = {
    "allegro_right_hand": "allegro_hand_description/urdf/allegro_right_hand.urdf",
    "allegro_left_hand": "allegro_hand_description/urdf/allegro_left_hand.urdf",
    "g1_with_hands:right": "g1_description/urdf/g1_29dof_with_hand_rev_1_0.urdf",
    "g1_with_hands:left": "g1_description/urdf/g1_29dof_with_hand_rev_1_0.urdf",
    "alex_psyonic_hands:right": "alex_description/urdf/alex_psyonic_hands.urdf",
    "alex_psyonic_hands:left": "alex_description/urdf/alex_psyonic_hands.urdf",
}

#: Root link (the hand's world frame) of the named hands that sit inside a bigger robot.
HAND_ROOT_LINKS: dict[str, str] = {
    "g1_with_hands:right": "right_hand_palm_link",
    "g1_with_hands:left": "left_hand_palm_link",
    "alex_psyonic_hands:right": "Right_thumb_base",
    "alex_psyonic_hands:left": "Left_thumb_base",
}

#: A chain of more joints than this is not a finger: a model without ``root_link`` whose
#: chains are longer is a whole robot, and loading it asks for a root link.
MAX_FINGER_JOINTS = 6


def example_robot_data_share() -> Path:
    """Folder that holds ``example-robot-data/robots`` (the ``package://`` root).

    Raises:
        ModelLoadError: example-robot-data is not installed.
    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:
        raise ModelLoadError(
            "example-robot-data is not installed; install it with `pip install example-robot-data`"
        ) from exc
    return Path(str(dist.locate_file("cmeel.prefix/share")))


def shipped_urdf(name: str) -> Path:
    """Path of a URDF shipped with pingrasp (package data), e.g. ``planar_two_finger``."""
    from importlib.resources import files

    stem = name.removesuffix(".urdf")
    path = Path(str(files("pingrasp.urdf").joinpath(f"{stem}.urdf")))
    if not path.is_file():
        raise UnknownNameError("hand", name, available_hands(), what="hand")
    return path


def shipped_urdfs() -> list[str]:
    """Names of the URDF hands shipped with pingrasp."""
    from importlib.resources import files

    folder = files("pingrasp.urdf")
    return sorted(
        p.name.removesuffix(".urdf") for p in folder.iterdir() if p.name.endswith(".urdf")
    )


def _hand_name(name: str, root_link: str | None) -> str:
    """The name of hand ``name`` cut at ``root_link``: a known name when there is one."""
    robot = name.partition(":")[0]
    if HAND_ROOT_LINKS.get(name) == root_link or (":" not in name and root_link is None):
        return name
    for known, link in HAND_ROOT_LINKS.items():
        if known.partition(":")[0] == robot and link == root_link:
            return known
    return robot if root_link is None else f"{robot}:{root_link}"


def available_hands() -> list[str]:
    """Names :meth:`Hand.load` accepts: shipped URDFs and example-robot-data hands.

    :meth:`Hand.load` also accepts ``robot:LINK`` for any example-robot-data robot (see
    :func:`pingrasp.robots.discover_hands` and ``pingrasp hands``).
    """
    return shipped_urdfs() + sorted(EXAMPLE_ROBOT_DATA_HANDS)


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
class IKResult:
    """Outcome of :meth:`Hand.inverse_kinematics`.

    Attributes:
        q: configuration found, shape (nq,).
        residual: largest distance between a contact point and its target [m].
        iterations: Newton iterations used.
        success: residual below the requested tolerance.
    """

    q: Array
    residual: float
    iterations: int
    success: bool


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


@dataclass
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
            m]); the joints outside the hand are locked too but are not listed.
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
    locked: dict[str, float] = field(default_factory=dict)
    _cache_q: bytes = field(default=b"", repr=False)
    _coupling: Array = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    _anc_ext_t: NDArray[np.bool_] = field(
        default_factory=lambda: np.zeros((0, 0), dtype=bool), repr=False
    )
    _ext_cols: dict[int, NDArray[np.int_]] = field(default_factory=dict, repr=False)
    _ext_scale: Array = field(default_factory=lambda: np.zeros(0), repr=False)

    def __post_init__(self) -> None:
        self._coupling, self._ext_scale = _coupling_matrix(self.model)
        self._anc_ext_t = _extended_ancestors(self.model).T
        self._ext_cols = {}

    # ------------------------------------------------------------------ loading
    @classmethod
    def load(
        cls,
        spec: str | Path,
        fingers: Sequence[str | FingerSpec] | None = None,
        *,
        root_link: str | None = None,
        locked: Mapping[str, float] | None = None,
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

        Raises:
            ModelLoadError: the file cannot be read or parsed.
            UnknownNameError: ``spec`` is neither a file nor a known hand name, or the
                root link does not exist.
            FingerDetectionError: no finger chain was found, or the model is a whole robot
                and needs a root link (the message names candidates).
        """
        text = str(spec)
        path = Path(text).expanduser()
        if path.suffix.lower() == ".xml":  # an MJCF file (pingrasp.mjcf)
            from .mjcf import hand_from_mjcf

            return hand_from_mjcf(path, fingers=fingers)
        if path.suffix.lower() == ".urdf" or path.is_file():
            return cls.from_urdf(path, fingers=fingers, root_link=root_link, locked=locked)
        if text in EXAMPLE_ROBOT_DATA_HANDS:
            share = example_robot_data_share()
            urdf = share / "example-robot-data" / "robots" / EXAMPLE_ROBOT_DATA_HANDS[text]
            root = root_link or HAND_ROOT_LINKS.get(text)
            return cls.from_urdf(
                urdf,
                fingers=fingers,
                package_dirs=[share],
                name=_hand_name(text, root),
                root_link=root,
                locked=locked,
            )
        if text in shipped_urdfs():
            return cls.from_urdf(
                shipped_urdf(text),
                fingers=fingers,
                name=text if root_link is None else f"{text}:{root_link}",
                root_link=root_link,
                locked=locked,
            )
        from . import robots  # lazy: robots imports this module

        entry = robots.resolve_hand(text)
        if entry is None:
            raise UnknownNameError("hand", text, available_hands(), what="hand")
        root = root_link or entry.root_link
        return cls.from_urdf(
            entry.urdf,
            fingers=fingers,
            package_dirs=[example_robot_data_share()],
            name=_hand_name(entry.name, root),
            root_link=root,
            locked=locked,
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

        Raises:
            ModelLoadError: the file is missing or cannot be parsed, or a joint type or
                coupling is not supported.
            UnknownNameError: ``root_link`` is not a link, or ``locked`` names no joint.
            FingerDetectionError: no finger chain was found, or the model is a whole robot
                and needs a root link (the message names candidates).
        """
        path = Path(path).expanduser()
        if not path.is_file():
            raise ModelLoadError(f"hand: URDF file '{path}' not found")
        # a URDF may come from anywhere: size cap, no DOCTYPE/ENTITY, a valid tree, before
        # the C++ URDF parser reads it (pingrasp.safety)
        from .safety import check_urdf_file

        check_urdf_file(path, field="hand")
        dirs = [str(p) for p in (package_dirs or [])]
        if not dirs:
            dirs = [str(path.parent)]
            try:
                dirs.append(str(example_robot_data_share()))
            except ModelLoadError:
                pass
        try:
            model = pin.buildModelFromUrdf(str(path))
        except Exception as exc:  # Pinocchio raises bare RuntimeError/ValueError
            msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise ModelLoadError(f"hand: cannot parse URDF '{path}': {msg}") from exc
        try:
            xml_root: ET.Element | None = ET.parse(path).getroot()
        except ET.ParseError:  # Pinocchio read it; keep going without <mimic> tags
            xml_root = None
        notes: list[str] = []
        mimic_notes: list[tuple[str, str]] = []  # (joint, remark)
        mimics = (
            _urdf_mimics(xml_root, model, mimic_notes) if (mimic and xml_root is not None) else []
        )
        keep_links: set[str] | None = None
        lock: dict[int, float] = {}
        if root_link is not None:
            root_fid = _root_frame(model, root_link)
            below = _joints_below(model, root_fid)
            keep_links = _links_below(model, root_fid)
            lock.update(
                {j: _neutral_value(model, j) for j in range(1, model.njoints) if j not in below}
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
        mimics = _couple_locked(model, mimics, lock, notes)
        if root_link is None and not fingers:  # fail before reading a robot's meshes
            _detect_fingertips(model, None, name or path.stem, whole_urdf=True)
        visual, collision = _load_geometry(model, path, xml_root, dirs, keep_links)
        if lock:
            model, visual, collision = _reduce(model, visual, collision, lock)
        if root_link is not None:
            _reroot(model, [g for g in (visual, collision) if g is not None], root_link)
        model = _apply_mimics(model, mimics, notes)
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
        )
        hand.locked = {str(k): float(v) for k, v in (locked or {}).items()}
        return hand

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
    ) -> Hand:
        """Wrap an existing Pinocchio model (see :meth:`from_urdf` for the arguments).

        The model may hold 1-DoF joints (revolute, prismatic, continuous) and mimic joints
        of them; the couplings are read from the model.

        Raises:
            ModelLoadError: a joint with another number of degrees of freedom.
            FingerDetectionError: no finger chain was found, or the model is a whole robot
                and needs a root link (the message names candidates).
        """
        for jid in range(1, model.njoints):
            joint = model.joints[jid]
            if _is_mimic(joint):
                continue
            if joint.nv != 1:
                raise ModelLoadError(
                    f"hand: joint '{model.names[jid]}' has {joint.nv} degrees of freedom; "
                    "pingrasp supports 1-DoF joints (revolute, prismatic, continuous)"
                )
        specs = [FingerSpec(frame=f) if isinstance(f, str) else f for f in fingers or []]
        if not specs:
            specs = _detect_fingertips(model, collision_model, name, root_link is None)
        found = tuple(_make_finger(model, collision_model, s) for s in specs)
        if not found:
            raise FingerDetectionError(
                f"hand: no finger chain found in '{name}' (no leaf link below a moving "
                "joint); give the fingertip frames (fingers=[...], TOML hand.fingers) or a "
                "root link above the fingers (root_link, --hand-root)"
            )
        names = [f.name for f in found]
        if len(set(names)) != len(names):
            raise InputError("fingers", f"finger names must be unique, got {names}")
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
            mimics=_model_mimics(model),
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
        return _actuated_names(self.model)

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
            if joint.nq != 1 or _is_mimic(joint):  # continuous joint: no limit
                continue
            lo[joint.idx_v] = self.model.lowerPositionLimit[joint.idx_q]
            hi[joint.idx_v] = self.model.upperPositionLimit[joint.idx_q]
        lo[~np.isfinite(lo) | (lo < -1e10)] = -np.inf
        hi[~np.isfinite(hi) | (hi > 1e10)] = np.inf
        bad = lo >= hi
        lo[bad], hi[bad] = -np.inf, np.inf  # URDFs without limits give 0, 0
        return lo, hi

    def finger(self, name: str) -> Finger:
        """The finger called ``name``.

        Raises:
            UnknownNameError: no such finger (the message lists the fingers).
        """
        for f in self.fingers:
            if f.name == name:
                return f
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
        """Validate a configuration: shape (nq,), finite; returns it as a float array."""
        arr = np.asarray(q, dtype=float)
        if arr.shape != (self.nq,):
            raise InputError(field, f"expected {self.nq} joint values, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InputError(field, "joint values must be finite (no NaN or inf)")
        return arr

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
            if _is_mimic(joint):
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
            pin.computeJointJacobians(self.model, self.data, q)  # includes the placements
            pin.updateFramePlacements(self.model, self.data)
            self._cache_q = key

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
    ) -> tuple[Array, Array, Array]:
        """Position and Jacobians of a point fixed on the fingertip link.

        Args:
            q: configuration, shape (nq,).
            finger: the finger.
            local_point: the point in the tip frame [m], shape (3,).

        Returns:
            ``(p, Jv, Jw)``: the point's world position [m] (3,); the Jacobian of its
            world-axis linear velocity with respect to the actuated joint velocities
            (``J_full S`` with coupled joints), shape (3, nv); and the angular-velocity
            Jacobian of the tip link in world axes, shape (3, nv) (Pinocchio
            ``LOCAL_WORLD_ALIGNED``).
        """
        q = np.asarray(q, dtype=float)
        self._update(q)
        oMf = self.data.oMf[finger.tip_frame_id]
        jac = pin.getFrameJacobian(
            self.model, self.data, finger.tip_frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        ).reshape(6, self.nv)
        rot = oMf.rotation
        arm = rot @ np.asarray(local_point, dtype=float)
        p = oMf.translation + arm
        jw = jac[3:, :]
        # v_p = v_f + w x arm = v_f - [arm]x w
        jv = jac[:3, :] - skew(arm) @ jw
        return p, jv, jw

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
        """:meth:`strict_ancestors` over every joint (rows of :meth:`coupling_matrix`)."""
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
        """Put chosen finger points on target points, moving the joints as little as possible.

        Each iteration first takes a null-space step toward ``q_start`` (the projection of
        ``q_start - q`` on the null space of the stacked point Jacobian, so the points do
        not move to first order), then a Levenberg-Marquardt step on the stacked point
        errors with an adaptive damping (a step is kept only if it lowers the error). The
        fixed point is a first-order solution of ``min |q - q_start|`` subject to the
        targets, i.e. the smallest joint change near ``q_start``. Joint limits are enforced
        by freezing joints that a step would push past a limit (active set) and clamping.
        Only the joints of the target fingers move; the others keep their ``q_start``
        values. If the run from ``q_start`` stalls above ``tol`` (a limit or a local
        minimum), it is restarted from mid-range and a few seeded random configurations,
        still pulled toward ``q_start``; the best run is returned. The result reports the
        residual; it never raises for an unreachable target (see :meth:`solve_ik`).

        Args:
            targets: finger name -> target world position [m], shape (3,).
            q_start: start configuration, shape (nq,).
            local_points: finger name -> point in the tip frame [m] (default: tip centre).
            tol: required residual [m].
            max_iterations: iterations at most, per run.
            damping: smallest Levenberg-Marquardt damping [m²].

        Returns:
            An :class:`IKResult` (``iterations`` counts the iterations of all runs).

        Raises:
            InputError: bad ``q_start``, targets, local points or tolerances.
            UnknownNameError: a target names no finger.
        """
        q0 = self.check_configuration(q_start, "q_start")
        if not (np.isfinite(tol) and tol > 0):
            raise InputError("tol", f"expected a positive tolerance [m], got {tol}")
        if not (np.isfinite(damping) and damping >= 0):
            raise InputError("damping", f"expected >= 0 [m²], got {damping}")
        if int(max_iterations) < 1:
            raise InputError("max_iterations", f"expected >= 1, got {max_iterations}")
        fingers = [self.finger(n) for n in targets]
        unknown = set(local_points or {}) - set(targets)
        if unknown:
            raise InputError(
                "local_points", f"points given for fingers without a target: {sorted(unknown)}"
            )
        pts = []
        for f in fingers:
            p = np.asarray((local_points or {}).get(f.name, f.tip_center), dtype=float)
            if p.shape != (3,) or not np.all(np.isfinite(p)):
                raise InputError(
                    f"local_points.{f.name}", f"expected 3 finite coordinates [m], got {p}"
                )
            pts.append(p)
        goal_list = []
        for f in fingers:
            g = np.asarray(targets[f.name], dtype=float)
            if g.shape != (3,) or not np.all(np.isfinite(g)):
                raise InputError(f"targets.{f.name}", f"expected 3 finite coordinates [m], got {g}")
            goal_list.append(g)
        goal = np.concatenate(goal_list) if goal_list else np.zeros(0)
        used = np.array(sorted({i for f in fingers for i in f.v_indices}), dtype=int)
        lo, hi = self._limits()
        v0 = self.to_tangent(q0)
        if used.size == 0:
            return IKResult(q=q0.copy(), residual=0.0, iterations=0, success=True)
        v_pull = v0.copy()
        v_pull[used] = np.clip(v0[used], lo[used], hi[used])

        def run(v_init: Array) -> tuple[Array, float, int]:
            return self._ik_run(
                v_init,
                v_pull,
                fingers,
                pts,
                goal,
                used,
                lo,
                hi,
                tol,
                int(max_iterations),
                damping,
            )

        best_v, best_res, total = run(v_pull.copy())
        if best_res >= tol:
            bounded = np.isfinite(lo) & np.isfinite(hi)
            starts = [
                np.where(
                    bounded, 0.5 * (np.where(bounded, lo, 0) + np.where(bounded, hi, 0)), v_pull
                )
            ]
            rng = np.random.default_rng(0)
            span_lo = np.where(np.isfinite(lo), lo, v_pull - np.pi)
            span_hi = np.where(np.isfinite(hi), hi, v_pull + np.pi)
            starts += [rng.uniform(span_lo, span_hi) for _ in range(_IK_RESTARTS - 1)]
            for s in starts:
                v_init = v_pull.copy()
                v_init[used] = s[used]
                v, res, its = run(v_init)
                total += its
                if res < best_res:
                    best_v, best_res = v, res
                if best_res < tol:
                    break
        if tol <= best_res < _IK_POLISH_BELOW:
            # near a stretched finger the damped steps crawl: finish with Gauss-Newton
            best_v, best_res, its = self._ik_polish(best_v, fingers, pts, goal, used, lo, hi, tol)
            total += its
        q = self.from_tangent(best_v)
        return IKResult(q=q, residual=best_res, iterations=total, success=best_res < tol)

    def _ik_polish(
        self,
        v: Array,
        fingers: list[Finger],
        pts: list[Array],
        goal: Array,
        used: NDArray[np.int_],
        lo: Array,
        hi: Array,
        tol: float,
    ) -> tuple[Array, float, int]:
        """Undamped minimum-norm Gauss-Newton steps from v, kept while they help."""
        err, jac = self._stacked(self.from_tangent(v), fingers, pts, goal)
        res = _max_point_error(err)
        it = 0
        for it in range(1, 31):  # noqa: B007
            step = np.zeros(self.nv)
            step[used] = np.linalg.lstsq(jac[:, used], -err, rcond=1e-14)[0]
            v_try = _clip_used(v + step, used, lo, hi)
            e_try, j_try = self._stacked(self.from_tangent(v_try), fingers, pts, goal)
            r_try = _max_point_error(e_try)
            if r_try >= res:
                break
            v, err, jac, res = v_try, e_try, j_try, r_try
            if res < tol:
                break
        return v, res, it

    def _ik_run(
        self,
        v: Array,
        v_pull: Array,
        fingers: list[Finger],
        pts: list[Array],
        goal: Array,
        used: NDArray[np.int_],
        lo: Array,
        hi: Array,
        tol: float,
        max_iterations: int,
        damping: float,
    ) -> tuple[Array, float, int]:
        """One IK run from tangent coordinates v; returns (v, residual, iterations)."""
        v = v.copy()
        v[used] = np.clip(v[used], lo[used], hi[used])
        err, jac = self._stacked(self.from_tangent(v), fingers, pts, goal)
        cost = float(err @ err)
        lam = max(damping, 1e-6 * _mean_sq(jac[:, used]))
        it = 0
        stalled = 0
        history: list[float] = []
        for it in range(1, max_iterations + 1):  # noqa: B007
            # 1. null-space step toward q_start (minimum joint change)
            pull = np.zeros(self.nv)
            pull[used] = v_pull[used] - v[used]
            dn = _bounded_step(_NullStep(jac, pull), v, used, lo, hi)
            norm_n = float(np.linalg.norm(dn))
            if norm_n > _IK_MAX_STEP:
                dn *= _IK_MAX_STEP / norm_n
            if norm_n > 0.0:
                # J dn = 0: the points move only to second order; step 2 restores them
                v = _clip_used(v + dn, used, lo, hi)
                err, jac = self._stacked(self.from_tangent(v), fingers, pts, goal)
                cost = float(err @ err)
            # 2. Levenberg-Marquardt step on the point errors
            moved = False
            for _ in range(12 if _max_point_error(err) > 1e-3 * tol else 0):
                de = _bounded_step(_LMStep(jac, err, lam), v, used, lo, hi)
                if not np.any(de):
                    break
                v_try = _clip_used(v + de, used, lo, hi)
                e_try, j_try = self._stacked(self.from_tangent(v_try), fingers, pts, goal)
                c_try = float(e_try @ e_try)
                if c_try < cost:
                    moved = cost - c_try > 1e-14 * cost
                    v, err, jac, cost = v_try, e_try, j_try, c_try
                    lam = max(lam / 3.0, damping)
                    break
                lam = min(lam * 4.0, 1e3)
            residual = _max_point_error(err)
            if residual < tol and norm_n < _IK_PULL_TOL:
                break
            stalled = 0 if (moved or residual < tol) else stalled + 1
            history.append(cost)
            slow = (
                len(history) > _IK_WINDOW
                and residual >= tol
                and history[-_IK_WINDOW - 1] - cost < 1e-6 * history[-_IK_WINDOW - 1]
            )
            if stalled >= 3 or slow:
                break
        return v, _max_point_error(err), it

    def solve_ik(
        self,
        targets: Mapping[str, ArrayLike],
        q_start: ArrayLike,
        local_points: Mapping[str, ArrayLike] | None = None,
        tol: float = 1e-9,
    ) -> Array:
        """Like :meth:`inverse_kinematics`, but raise :class:`IKError` on failure."""
        res = self.inverse_kinematics(targets, q_start, local_points, tol=tol)
        if not res.success:
            raise IKError(
                f"ik: fingers {sorted(targets)} cannot reach their targets; residual "
                f"{res.residual:.3g} m (targets out of reach or beyond joint limits)",
                res.residual,
                res.q,
            )
        return res.q

    def _stacked(
        self, q: Array, fingers: list[Finger], pts: list[Array], goal: Array
    ) -> tuple[Array, Array]:
        errs, jacs = [], []
        for f, p_local in zip(fingers, pts, strict=True):
            p, jv, _ = self.point_jacobians(q, f, p_local)
            errs.append(p)
            jacs.append(jv)
        return np.concatenate(errs) - goal, np.vstack(jacs)


#: IK: largest step norm [rad] of the null-space pull in one iteration.
_IK_MAX_STEP = 0.3
#: IK: the pull counts as converged below this step norm [rad].
_IK_PULL_TOL = 1e-9
#: IK: a run stops when its squared error fell by < 1e-6 (relative) in this many iterations.
_IK_WINDOW = 10
#: IK: a residual below this [m] is finished by Gauss-Newton polishing.
_IK_POLISH_BELOW = 1e-4
#: IK: runs at most (the first from q_start, then mid-range and seeded random starts).
_IK_RESTARTS = 5


def _mean_sq(a: Array) -> float:
    return float(np.mean(a * a)) if a.size else 0.0


def _max_point_error(err: Array) -> float:
    return float(np.max(np.linalg.norm(err.reshape(-1, 3), axis=1))) if err.size else 0.0


def _clip_used(v: Array, used: NDArray[np.int_], lo: Array, hi: Array) -> Array:
    out = v.copy()
    out[used] = np.clip(v[used], lo[used], hi[used])
    return out


@dataclass(frozen=True)
class _LMStep:
    """Damped least-squares step ``-Jᵀ (J Jᵀ + λ I)⁻¹ e`` on the free columns of J."""

    jac: Array
    err: Array
    lam: float

    def __call__(self, free: NDArray[np.int_]) -> Array:
        jf = self.jac[:, free]
        jjt = jf @ jf.T + self.lam * np.eye(jf.shape[0])
        return np.asarray(-(jf.T @ np.linalg.solve(jjt, self.err)))


@dataclass(frozen=True)
class _NullStep:
    """Projection of ``pull`` on the null space of the free columns of J (rank by SVD)."""

    jac: Array
    pull: Array

    def __call__(self, free: NDArray[np.int_]) -> Array:
        jf = self.jac[:, free]
        x = self.pull[free]
        _, s, vt = np.linalg.svd(jf, full_matrices=False)
        rank = int(np.sum(s > 1e-9 * max(float(s[0]), 1e-300))) if s.size else 0
        vr = vt[:rank]
        return np.asarray(x - vr.T @ (vr @ x))


def _bounded_step(
    solve: Callable[[NDArray[np.int_]], Array],
    v: Array,
    used: NDArray[np.int_],
    lo: Array,
    hi: Array,
) -> Array:
    """A step on the used dofs that freezes dofs a step would push past their limits.

    ``solve(free)`` returns the step of the free dofs; a dof sitting on a limit whose step
    points outward is frozen and the step recomputed (at most once per dof).
    """
    free = used.copy()
    dv = np.zeros_like(v)
    for _ in range(used.size + 1):
        dv = np.zeros_like(v)
        if free.size == 0:
            return dv
        dv[free] = solve(free)
        at_lo = (v[free] <= lo[free] + 1e-12) & (dv[free] < 0)
        at_hi = (v[free] >= hi[free] - 1e-12) & (dv[free] > 0)
        out = at_lo | at_hi
        if not np.any(out):
            return dv
        free = free[~out]
    return dv


# ============================================================================ model helpers
def _is_mimic(joint: pin.JointModel) -> bool:
    return bool(joint.shortname() == "JointModelMimic")


def _actuated_names(model: pin.Model) -> list[str]:
    pairs = [
        (int(model.joints[j].idx_v), model.names[j])
        for j in range(1, model.njoints)
        if not _is_mimic(model.joints[j])
    ]
    return [name for _, name in sorted(pairs)]


def _coupling_matrix(model: pin.Model) -> tuple[Array, Array]:
    """``S`` (n_full, nv) and each extended column's multiplier (n_full,)."""
    n_full = int(model.nvExtended)
    s = np.zeros((n_full, int(model.nv)))
    scale = np.ones(n_full)
    for jid in range(1, model.njoints):
        joint = model.joints[jid]
        e, v = int(joint.idx_vExtended), int(joint.idx_v)
        width = int(joint.nvExtended)
        a = float(joint.extract().scaling) if _is_mimic(joint) else 1.0
        s[e : e + width, v : v + width] = a * np.eye(width)
        scale[e : e + width] = a
    return s, scale


def _extended_ancestors(model: pin.Model) -> NDArray[np.bool_]:
    """``A[a, b]``: joint of extended dof a is a strict ancestor of that of dof b."""
    n_full = int(model.nvExtended)
    anc = np.zeros((n_full, n_full), dtype=bool)
    for jid in range(1, model.njoints):
        b = int(model.joints[jid].idx_vExtended)
        for sid in model.supports[jid]:
            if 0 < sid < jid:
                anc[int(model.joints[sid].idx_vExtended), b] = True
    return anc


def _model_mimics(model: pin.Model) -> tuple[Mimic, ...]:
    out = []
    for mimicking, mimicked in zip(model.mimicking_joints, model.mimicked_joints, strict=True):
        joint = model.joints[int(mimicking)].extract()
        out.append(
            Mimic(
                joint=model.names[int(mimicking)],
                mimicked=model.names[int(mimicked)],
                multiplier=float(joint.scaling),
                offset=float(joint.offset),
            )
        )
    return tuple(out)


def _neutral_value(model: pin.Model, jid: int) -> float:
    """Lock value of a joint by default: 0 (its neutral position)."""
    del model, jid
    return 0.0


def _body_names(model: pin.Model) -> list[str]:
    return [f.name for f in model.frames if f.type == pin.FrameType.BODY]


def _root_frame(model: pin.Model, root_link: str) -> int:
    for i, f in enumerate(model.frames):
        if f.name == root_link and f.type == pin.FrameType.BODY:
            return i
    raise UnknownNameError("root_link", root_link, _body_names(model), what="link")


def _frame_ancestors(model: pin.Model, fid: int) -> list[int]:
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


def _joints_below(model: pin.Model, root_fid: int) -> set[int]:
    frames = _joint_frames(model)
    return {
        j
        for j in range(1, model.njoints)
        if j in frames and root_fid in _frame_ancestors(model, frames[j])
    }


def _links_below(model: pin.Model, root_fid: int) -> set[str]:
    return {
        f.name
        for i, f in enumerate(model.frames)
        if f.type == pin.FrameType.BODY and root_fid in _frame_ancestors(model, i)
    }


# ---------------------------------------------------------------------------- mimic joints
def _urdf_mimics(root: ET.Element, model: pin.Model, notes: list[tuple[str, str]]) -> list[Mimic]:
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


def _couple_locked(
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


def couple_joints(model: pin.Model, mimics: Sequence[Mimic], notes: list[str]) -> pin.Model:
    """Turn coupled joints into Pinocchio mimic joints (for the URDF and MJCF readers).

    Args:
        model: the model with independent joints.
        mimics: the couplings ``q[joint] = multiplier q[mimicked] + offset``.
        notes: remarks are appended here.

    Returns:
        The model with mimic joints, limits intersected (see :func:`_apply_mimics`).
    """
    return _apply_mimics(model, list(mimics), notes)


def _apply_mimics(model: pin.Model, mimics: list[Mimic], notes: list[str]) -> pin.Model:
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
            if joint.nq != 1 or joint.nv != 1 or _is_mimic(joint):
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
def _reduce(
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


def _reroot(model: pin.Model, geoms: list[pin.GeometryModel], root_link: str) -> None:
    """Make the root link's frame the world: pre-multiply universe placements by T⁻¹."""
    fid = _root_frame(model, root_link)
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


def _load_geometry(
    model: pin.Model,
    path: Path,
    xml_root: ET.Element | None,
    dirs: list[str],
    keep_links: set[str] | None = None,
) -> tuple[pin.GeometryModel | None, pin.GeometryModel | None]:
    """Visual and collision models; meshes that cannot be found give a warning, not a failure.

    With ``keep_links`` only those links' geometry is read (a hand cut from a robot does
    not load the robot's meshes).
    """
    import copy
    import warnings

    text: str | None = None
    if keep_links is not None and xml_root is not None:
        trimmed = copy.deepcopy(xml_root)
        for link in trimmed.iter("link"):
            if link.get("name") not in keep_links:
                for tag in ("visual", "collision"):
                    for el in link.findall(tag):
                        link.remove(el)
        text = ET.tostring(trimmed, encoding="unicode")
    out: list[pin.GeometryModel | None] = []
    for kind in (pin.GeometryType.VISUAL, pin.GeometryType.COLLISION):
        try:
            loader = _mesh_loader()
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
                f"{str(exc).strip().splitlines()[0] if str(exc).strip() else exc}",
                stacklevel=3,
            )
            out.append(None)
    return out[0], out[1]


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
            for a in _frame_ancestors(model, i)[1:]:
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


def _detect_fingertips(
    model: pin.Model, collision: pin.GeometryModel | None, name: str, whole_urdf: bool
) -> list[FingerSpec]:
    tips = tip_frames(model, collision)
    if whole_urdf and tips:
        longest = max(tips, key=lambda i: len(chain_joints(model, i)))
        n_long = len(chain_joints(model, longest))
        if n_long > MAX_FINGER_JOINTS:
            from .robots import hand_roots  # lazy: robots imports this module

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


def _make_finger(model: pin.Model, collision: pin.GeometryModel | None, spec: FingerSpec) -> Finger:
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
    names = _actuated_names(model)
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
