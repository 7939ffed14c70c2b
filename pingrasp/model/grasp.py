"""The grasp state: hand, configuration, object, contacts, gains, compliance, preload.

A :class:`Grasp` is built once and validated once; every analysis reads it and none
modifies it (use :meth:`Grasp.replace` to derive a variant). Frames and signs follow
docs/model.md: world = hand base frame; contact normals point into the object; contact forces
are applied by the fingers to the object, in contact-frame components.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..constants import DEFAULT_GAINS
from ..exceptions import ContactError, DegenerateGraspError, InputError, InternalForceError
from . import contact as ct
from . import soft_contact as sc
from . import stiffness as st
from .contact import ConeModel, Space
from .hand import Hand, PointJacobians
from .link_geometry import link_touch
from .links import LinkPoint, check_link_point, is_link_site
from .objects import Pose, Shape
from .torque import check_preload_torques, effort_overrides

Array = NDArray[np.float64]

#: What a finger's tip radius r means when a grasp is built (docs/model.md, "Rolling
#: fingertips"): "centre": the finger's tip point is the sphere centre, r from the surface;
#: "surface": the tip point is on the surface and the centre r outward along the normal.
TipGeometry = Literal["centre", "surface"]
TIP_GEOMETRIES: tuple[str, ...] = ("centre", "surface")
#: Tolerance on the fingertip-to-surface distance when a grasp is given by its configuration [m].
CONTACT_TOL = 1e-6
#: Largest force accepted as a base load, weight, preload or squeeze [N]. Beyond it the
#: solvers' squares and products of forces leave double precision, and no hand grasps it.
MAX_FORCE = 1e12
#: Accepted range of joint gains [N·m/rad, N/m] and fingertip compliances [m/N] (the
#: extremes of a stiff industrial servo and of a sponge are many decades inside).
GAIN_RANGE = (1e-9, 1e12)
MAX_COMPLIANCE = 1e6
#: Smallest non-zero fingertip compliance [m/N]: a stiffer tip (above 1e12 N/m) is 0, rigid.
#: A tip compliance some 1e10 times below the servos' makes the stability test lose every
#: digit (a 1e-16 m/N tip made the paper's grasp "unstable at rest").
MIN_COMPLIANCE = 1e-12
#: Largest distance accepted for the object and its contact points from the origin [m].
MAX_LENGTH = 1e6
#: Largest friction coefficient accepted.
MAX_MU = 1e6
#: Relative size under which an eigenvalue of the contact compliance counts as zero (a
#: rigid contact direction), as in :func:`pingrasp.model.stiffness.contact_stiffness`.
RIGID_RTOL = 1e-12


def _readonly(a: ArrayLike) -> Array:
    arr = np.array(a, dtype=float)
    arr.setflags(write=False)
    return arr


def _finite(field_name: str, a: ArrayLike, shape: tuple[int, ...] | None = None) -> Array:
    try:
        arr = np.asarray(a, dtype=float)
    except (TypeError, ValueError):
        raise InputError(field_name, f"expected numbers, got {a!r}") from None
    if shape is not None and arr.shape != shape:
        raise InputError(field_name, f"expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(field_name, "values must be finite (no NaN or inf)")
    return arr


#: Where a grasp keeps what it computed of its geometry (:meth:`Grasp._memo`).
_MEMO = "_geometry_memo"

#: The array fields of a :class:`Contact`.
_ARRAYS = ("point", "frame", "local_point", "compliance", "preload")


@dataclass(frozen=True, eq=False)
class Contact:
    """One point contact with friction between a fingertip and the object.

    Attributes:
        finger: name of the finger (see :attr:`Hand.fingers`).
        point: contact point in the object frame [m], shape (3,).
        frame: contact frame ``(t1, t2, n)`` in the object frame, shape (3, 3); ``n``
            points into the object.
        local_point: the same point in the fingertip frame [m], shape (3,): the finger's
            contact point is this point fixed on the fingertip link.
        mu: friction coefficient (> 0).
        compliance: fingertip compliance ``(cs_t1, cs_t2, cs_n)`` in the contact frame
            [m/N], shape (3,); zeros = rigid fingertip.
        preload: internal contact force at rest ``φ₀ = (t1, t2, n)`` [N], shape (3,).
        tip_radius: radius of the fingertip sphere [m] (0: a point tip). Its centre is
            ``local_point − tip_radius · n`` (in the world at the grasp's configuration).
        rolling: a tip sphere (``tip_radius > 0``) rolls without slipping on the object
            in the equilibrium solver (docs/model.md, "Rolling fingertips"); False keeps
            the contact at the fixed material point ``local_point`` of the tip.
        model: ``"point"`` (force only) or ``"soft"`` (a pad that also transmits the
            moment about the normal; docs/model.md, "Soft-finger contacts"; 3D only).
        torsional_friction: soft contacts: γ [m], the largest normal moment per unit
            normal force (the elliptic cone ``‖f_t‖²/μ² + m_n²/γ² ≤ f_n²``); 0 for point.
        torsional_compliance: soft contacts: c_τ [rad/(N·m)], 0 = rigid in torsion.
        preload_moment: soft contacts: the internal moment about the normal at rest
            [N·m] (part of the internal force ``φ₀``).

    A contact is an immutable value: two contacts are equal when every field is (arrays
    element by element), and equal contacts hash alike.
    """

    finger: str
    point: Array
    frame: Array
    local_point: Array
    mu: float
    compliance: Array
    preload: Array
    tip_radius: float = 0.0
    rolling: bool = True
    model: sc.ContactModel = "point"
    torsional_friction: float = 0.0
    torsional_compliance: float = 0.0
    preload_moment: float = 0.0

    def __post_init__(self) -> None:
        for name in _ARRAYS:
            object.__setattr__(self, name, _readonly(getattr(self, name)))
        if self.model != "point" or self._soft_values() != (0.0, 0.0, 0.0):
            sc.check_contact_model(
                f"contacts[{self.finger}]",
                self.model,
                self.torsional_friction,
                self.torsional_compliance,
                self.preload_moment,
                self.tip_radius,
                self.rolling,
            )
        if not (np.isfinite(self.mu) and self.mu > 0):
            raise InputError(f"contacts[{self.finger}].mu", f"expected μ > 0, got {self.mu}")
        if not (np.isfinite(self.tip_radius) and 0.0 <= self.tip_radius <= MAX_LENGTH):
            raise InputError(
                f"contacts[{self.finger}].tip_radius",
                f"expected a tip radius >= 0 m, got {self.tip_radius}",
            )
        if self.mu > MAX_MU:
            raise InputError(
                f"contacts[{self.finger}].mu", f"expected μ <= {MAX_MU:g}, got {self.mu:g}"
            )
        if (
            np.any(self.compliance < 0)
            or not np.all(np.isfinite(self.compliance))
            or np.any(self.compliance > MAX_COMPLIANCE)
            or np.any((self.compliance > 0) & (self.compliance < MIN_COMPLIANCE))
        ):
            raise InputError(
                f"contacts[{self.finger}].compliance",
                f"expected finite compliances: 0 (rigid) or in [{MIN_COMPLIANCE:g}, "
                f"{MAX_COMPLIANCE:g}] m/N, got {self.compliance.tolist()}",
            )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Contact):
            return NotImplemented
        return (
            self.finger == other.finger
            and self.mu == other.mu
            and self.tip_radius == other.tip_radius
            and self.rolling == other.rolling
            and self.model == other.model
            and self._soft_values() == other._soft_values()
            and all(np.array_equal(getattr(self, n), getattr(other, n)) for n in _ARRAYS)
        )

    def __hash__(self) -> int:
        arrays = (getattr(self, n).tobytes() for n in _ARRAYS)
        soft = (self.model, *self._soft_values())
        return hash((self.finger, self.mu, self.tip_radius, self.rolling, *soft, *arrays))

    def _soft_values(self) -> tuple[float, float, float]:
        """(γ, c_τ, m_n0) of a soft contact (zeros for a point contact)."""
        return (self.torsional_friction, self.torsional_compliance, self.preload_moment)

    @property
    def normal(self) -> Array:
        """Inward normal in the object frame, shape (3,)."""
        return np.asarray(self.frame[:, 2])


@dataclass(frozen=True, eq=False)
class Grasp:
    """A compliant grasp at rest, validated.

    Build it with :meth:`from_configuration` (joint angles given; the fingertips must touch
    the object) or :meth:`from_contact_points` (surface points given; IK places the tips),
    or read it from a TOML grasp file with :func:`pingrasp.load_grasp`. Validation runs on
    every construction (also :meth:`replace`): among others, each contact's point on the
    finger (``local_point`` on the tip link at ``q``) must coincide with its point on the
    object (``point`` at ``pose``) to ``CONTACT_TOL``, so changing ``q`` or ``pose`` alone
    raises :class:`ContactError`.

    A grasp is immutable (read-only arrays) and compares by identity, like its
    :class:`Hand`: ``grasp.replace()`` is another grasp (``!=``), and grasps can be dict
    keys and set members.

    Attributes:
        hand: the hand.
        q: joint configuration at rest, shape (nq,).
        shape: the object's shape.
        pose: the object's pose in the world at rest.
        contacts: the contacts, one per finger in contact.
        gains: joint servo gains kp, shape (nv,) [N·m/rad, N/m for prismatic joints].
        space: the object motions and contact components analysed (planar or spatial).
        base_load: constant world wrench ``(f, m)`` on the object, moment about its origin
            (the weight ``m g``), shape (6,) [N, N·m].
        mass: object mass [kg] (for tasks; the weight is in ``base_load``).
        cone: friction cone model, ``"exact"`` (default) or ``"pyramid"``.
        name: a label.
        effort: per-joint torque limits overriding the URDF's ``effort`` (issue 15), shape
            (nv,) [N·m or N]: NaN keeps the URDF's value, ``inf`` lifts it; None: the
            URDF's limits (:mod:`pingrasp.model.torque`).
    """

    hand: Hand
    q: Array
    shape: Shape
    pose: Pose
    contacts: tuple[Contact, ...]
    gains: Array
    space: Space
    base_load: Array = field(default_factory=lambda: _readonly(np.zeros(6)))
    mass: float = 0.0
    cone: ConeModel = "exact"
    name: str = "grasp"
    effort: Array | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "q", _readonly(self.hand.check_configuration(self.q)))
        object.__setattr__(self, "gains", _readonly(self._checked_gains(self.gains)))
        base_load = _finite("base_load", self.base_load, (6,))
        _check_force("base_load", base_load, "the base load")
        object.__setattr__(self, "base_load", _readonly(base_load))
        object.__setattr__(self, "contacts", tuple(self.contacts))
        if self.cone not in ("exact", "pyramid"):
            raise InputError("cone", f"expected 'exact' or 'pyramid', got {self.cone!r}")
        if not self.contacts:
            raise ContactError("contacts", "a grasp needs at least one contact")
        names = [c.finger for c in self.contacts]
        if len(set(names)) != len(names):
            raise ContactError("contacts", f"one contact per finger, got fingers {names}")
        for c in self.contacts:
            finger = self.hand.finger(c.finger)  # raises UnknownNameError listing the fingers
            # the finger's contact point (fixed on the tip link) must be the object's one
            gap = float(
                np.linalg.norm(
                    self.hand.point_position(self.q, finger, c.local_point)
                    - self.pose.transform_point(c.point)
                )
            )
            if not gap <= CONTACT_TOL:
                raise ContactError(
                    f"contacts[{c.finger}]",
                    f"the finger's contact point is {gap:.3g} m away from the object's "
                    f"(tolerance {CONTACT_TOL:g} m): q or the pose changed without the "
                    "contacts; rebuild with from_configuration or from_contact_points",
                )
        if not (np.isfinite(self.mass) and self.mass >= 0):
            raise InputError("object.mass", f"expected a mass >= 0 kg, got {self.mass}")
        if self.cone == "pyramid" and self.has_soft_contacts:
            raise InputError(
                "cone",
                "soft-finger contacts use the elliptic coupled cone; cone = 'pyramid' is "
                "for point contacts only (use cone = 'exact')",
            )
        if self.space.is_planar:
            soft = [c.finger for c in self.contacts if c.model == "soft"]
            if soft:
                raise InputError(
                    f"contacts[{soft[0]}].model",
                    "a soft-finger contact needs a spatial grasp: in the plane the moment "
                    "about the contact normal is out of the plane (use model = 'point')",
                )
            self._check_planar()
        self._check_preload()
        self._check_effort()

    def _check_effort(self) -> None:
        """Torque-limit overrides valid, and the preload within the limits (issue 15)."""
        if self.effort is not None:
            effort = np.array(self.effort, dtype=float)
            if effort.shape != (self.hand.nv,):
                raise InputError("effort", f"expected shape ({self.hand.nv},), got {effort.shape}")
            if np.any(effort <= 0):
                bad = [self.hand.joint_names[i] for i in np.flatnonzero(effort <= 0)]
                raise InputError(
                    "effort", f"expected torque limits > 0 (or inf), got <= 0 for {bad}"
                )
            object.__setattr__(self, "effort", _readonly(effort))
        check_preload_torques(self)

    # ----------------------------------------------------------- construction
    @classmethod
    def from_configuration(
        cls,
        hand: Hand,
        q: ArrayLike,
        shape: Shape,
        pose: Pose,
        fingers: Sequence[str],
        *,
        gains: float | ArrayLike | Mapping[str, float] = DEFAULT_GAINS,
        mu: float | Sequence[float] = 1.0,
        preload: ArrayLike | None = None,
        squeeze: float | None = None,
        compliance: float | ArrayLike = 0.0,
        planar: bool | None = None,
        object_dofs: Sequence[int] | None = None,
        mass: float = 0.0,
        gravity: ArrayLike | None = None,
        base_load: ArrayLike | None = None,
        cone: ConeModel = "exact",
        contact_tol: float = CONTACT_TOL,
        name: str = "grasp",
        tip_geometry: TipGeometry = "centre",
        rolling: bool = True,
        link_points: Mapping[str, LinkPoint] | None = None,
        effort: Mapping[str, float] | ArrayLike | None = None,
        contact_model: str | Sequence[str] = "point",
        torsional_friction: float | ArrayLike = 0.0,
        torsional_compliance: float | ArrayLike = 0.0,
        preload_moments: ArrayLike | None = None,
    ) -> Grasp:
        """Build a grasp from a joint configuration whose fingertips touch the object.

        Args:
            hand: the hand.
            q: joint configuration, shape (nq,).
            shape: object shape.
            pose: object pose in the world.
            fingers: the fingers in contact (names).
            gains: joint gains kp [N·m/rad]: one value for all joints, shape (nv,), or a
                mapping joint name -> kp that names every joint or gives ``"default"``.
            mu: friction coefficient, one or one per contact.
            preload: internal forces φ₀ per contact in contact components [N], shape
                (n, 2) planar ``(t, n)`` or (n, 3) ``(t1, t2, n)``; must be in null(G) and
                inside the cones.
            squeeze: instead of ``preload``: an internal force of this size [N], the
                projection into null(G) of equal pushes along the contact normals.
            compliance: fingertip compliance [m/N]: a scalar (isotropic), per-component
                (2 planar / 3 spatial), or per contact (n, 2 or 3).
            planar: analyse in the world x-y plane (default: the shape is a disc).
            object_dofs: spatial only: object motions left free (indices in x,y,z,rx,ry,rz).
            mass: object mass [kg].
            gravity: gravity vector [m/s²], shape (3,); with ``mass`` gives the weight.
            base_load: a constant world wrench (f, m) [N, N·m] added to the weight.
            cone: friction cone model.
            contact_tol: allowed gap/penetration between a tip and the surface [m].
            name: a label.
            tip_geometry: what a finger's tip radius r means (docs/model.md, "Rolling
                fingertips"): ``"centre"`` (default): the finger's tip point is the
                sphere's centre, which must be r from the surface; ``"surface"``: the tip
                point touches the surface and the sphere's centre is r outward along the
                normal there (same joints and object as a point tip).
            rolling: tip spheres roll on the object (the default); False keeps each
                contact at a fixed material point of the tip.
            link_points: where each contact on a link (a name in ``fingers`` that is a
                link, ``"link"`` or ``"link#k"``, :mod:`pingrasp.model.links`) lies on it:
                a point in the link frame or, for a name not given here, the closest point
                of the link's collision geometry to the object (docs/model.md, "Contacts
                on any link").
            effort: torque limits overriding the URDF's ``effort`` [N·m or N]: a mapping
                joint name -> limit (``inf`` lifts one) or an (nv,) array (NaN keeps the
                URDF's); None: the URDF's (:mod:`pingrasp.model.torque`).
            contact_model: ``"point"`` (default) or ``"soft"``, one or one per contact
                (docs/model.md, "Soft-finger contacts"; a soft contact needs a spatial
                grasp and ``rolling=False`` on a tip sphere).
            torsional_friction: soft contacts: γ [m], one or one per contact (0 for the
                point contacts of a mixed grasp).
            torsional_compliance: soft contacts: c_τ [rad/(N·m)], one or one per contact.
            preload_moments: soft contacts: internal moments about the normals at rest
                [N·m], shape (n,) (default 0; a squeeze gives none).

        Raises:
            ContactError: a fingertip misses the surface by more than ``contact_tol``.
            InternalForceError: the preload is not internal or leaves a cone.
            InputError: any other invalid value (the message names the field).
        """
        qa = hand.check_configuration(q)
        _check_length("object.position", pose.position, "the object's position")
        is_planar = shape.planar if planar is None else bool(planar)
        if is_planar and object_dofs is not None:
            raise InputError("object_dofs", "planar grasps always use (x, y, rz)")
        space = Space.planar() if is_planar else Space.spatial(tuple(object_dofs or range(6)))
        fingers = list(fingers)
        n = len(fingers)
        mu_arr = _finite("mu", mu)
        if mu_arr.shape not in ((), (n,)):
            raise InputError("mu", f"expected one μ or {n} (one per contact), got {mu_arr.shape}")
        mus = np.broadcast_to(mu_arr, (n,))
        cs = _compliance_per_contact(compliance, n, space)
        if tip_geometry not in TIP_GEOMETRIES:
            raise InputError(
                "tip_geometry", f"expected one of {', '.join(TIP_GEOMETRIES)}, got {tip_geometry!r}"
            )
        models, gammas, ctaus, moments0 = _soft_per_contact(
            n, contact_model, torsional_friction, torsional_compliance, preload_moments
        )
        contacts = []
        for k, fname in enumerate(fingers):
            finger = hand.finger(fname)
            radius = float(finger.tip_radius)
            if is_link_site(finger):  # a contact on any link (issue 15)
                spec = check_link_point(
                    (link_points or {}).get(fname) or LinkPoint(), f"contacts[{fname}]"
                )
                point_o, normal_o, gap, radius = link_touch(
                    hand, qa, finger, shape, pose, spec, f"contacts[{fname}]"
                )
            else:
                centre_w = hand.tip_center(qa, finger)
                centre_o = pose.inverse_point(centre_w)
                point_o, normal_o, dist = shape.closest_point(centre_o)
                # "surface": the tip point itself touches; the sphere lies outside it
                gap = dist - (finger.tip_radius if tip_geometry == "centre" else 0.0)
            if abs(gap) > contact_tol:
                what = "misses the object by" if gap > 0 else "penetrates the object by"
                body = "link" if is_link_site(finger) else "fingertip"
                raise ContactError(
                    f"contacts[{fname}]",
                    f"{body} {what} {abs(gap):.3g} m (tolerance {contact_tol:g} m); "
                    "move the object or the joints, or place the contact by IK",
                )
            point_w = pose.transform_point(point_o)
            local = hand.frame_placement(qa, finger.tip_frame_id).actInv(point_w)
            contacts.append(
                Contact(
                    finger=fname,
                    point=point_o,
                    frame=ct.contact_frame(normal_o)
                    if not is_planar
                    else _planar_frame(normal_o, pose),
                    local_point=np.asarray(local),
                    mu=float(mus[k]),
                    compliance=cs[k],
                    preload=np.zeros(3),
                    tip_radius=radius,
                    rolling=bool(rolling),
                    **_soft_fields(models[k], gammas[k], ctaus[k]),
                )
            )
        grasp_base = _base_wrench(mass, gravity, base_load)
        draft = cls(
            hand=hand,
            q=qa,
            shape=shape,
            pose=pose,
            contacts=tuple(contacts),
            gains=_gains_vector(hand, gains),
            space=space,
            base_load=grasp_base,
            mass=float(mass),
            cone=cone,
            name=name,
            effort=(
                effort_overrides(hand, effort)
                if isinstance(effort, Mapping)
                else None
                if effort is None
                else np.asarray(effort, dtype=float)
            ),
        )
        phi0 = draft._preload_from(preload, squeeze)
        if moments0 is not None:
            contacts = [
                dataclasses.replace(c, preload_moment=float(m)) if c.model == "soft" else c
                for c, m in zip(contacts, moments0, strict=True)
            ]
        return draft.replace(
            contacts=[
                dataclasses.replace(c, preload=p) for c, p in zip(contacts, phi0, strict=True)
            ]
        )

    @classmethod
    def from_contact_points(
        cls,
        hand: Hand,
        shape: Shape,
        pose: Pose,
        contacts: Mapping[str, ArrayLike],
        q_start: ArrayLike | None = None,
        ik_tol: float = 1e-10,
        **kwargs: Any,
    ) -> Grasp:
        """Build a grasp from contact points on the object; IK puts the fingertips there.

        Each fingertip sphere is placed tangent to the surface at the point (its centre on
        the outward normal, one tip radius away); the joints move as little as possible
        from ``q_start``.

        Args:
            hand: the hand.
            shape: object shape.
            pose: object pose in the world.
            contacts: finger name -> surface parameters of its contact point (see the
                shape's ``param_names``, e.g. the angle on a disc [rad]).
            q_start: IK start configuration, shape (nq,) (default: neutral).
            ik_tol: IK tolerance [m].
            **kwargs: as :meth:`from_configuration` (gains, mu, preload, ...).

        Raises:
            IKError: a point cannot be reached (the message gives the residual).
        """
        q0 = hand.neutral() if q_start is None else hand.check_configuration(q_start, "q_start")
        _check_length("object.position", pose.position, "the object's position")
        targets = {}
        for fname, params in contacts.items():
            finger = hand.finger(fname)
            p_o, n_o = shape.surface_point(params)
            _check_length("object", p_o, f"the contact point of {fname} (object frame)")
            radius = finger.tip_radius if kwargs.get("tip_geometry", "centre") == "centre" else 0.0
            centre_o = p_o - radius * np.asarray(n_o)
            targets[fname] = pose.transform_point(centre_o)
        q = hand.solve_ik(targets, q0, tol=ik_tol)
        return cls.from_configuration(hand, q, shape, pose, list(contacts), **kwargs)

    def replace(self, **changes: Any) -> Grasp:
        """A copy with some fields changed, validated again.

        Only the gains changed (a sweep over kp, issue 12): only the gains are validated
        again, since no other check depends on them, and the geometry computed so far
        (grasp map, hand Jacobian) is kept; the grasp is the one ``dataclasses.replace``
        gives, field for field.
        """
        contacts = changes.get("contacts", self.contacts)
        same_contacts = len(contacts) == len(self.contacts) and all(
            a is b for a, b in zip(contacts, self.contacts, strict=True)
        )
        if "gains" in changes and set(changes) <= {"gains", "contacts"} and same_contacts:
            q = self.hand.check_configuration(self.q)  # as __post_init__ (unit pairs)
            if np.array_equal(q, self.q):
                return self._with_gains(changes["gains"])
        return dataclasses.replace(self, **changes)

    def _with_gains(self, gains: ArrayLike) -> Grasp:
        """This grasp with other gains (validated as in ``__post_init__``)."""
        out = copy.copy(self)
        object.__setattr__(out, "gains", _readonly(self._checked_gains(gains)))
        memo = self.__dict__.get(_MEMO)
        if memo is None:
            memo = {}
            object.__setattr__(self, _MEMO, memo)
        # the same geometry: one memo for both (what either computes serves the other,
        # e.g. the checks of every kp of a Fig. 4 column; issue 12, session 5)
        object.__setattr__(out, _MEMO, memo)
        return out

    def _checked_gains(self, value: ArrayLike) -> Array:
        gains = _finite("gains", value, (self.hand.nv,))
        if np.any(gains <= 0):
            bad = [self.hand.joint_names[i] for i in np.flatnonzero(gains <= 0)]
            raise InputError("gains", f"expected positive joint gains, got <= 0 for {bad}")
        lo, hi = GAIN_RANGE
        out = (gains < lo) | (gains > hi)
        if np.any(out):
            bad = [self.hand.joint_names[i] for i in np.flatnonzero(out)]
            shown = ", ".join(f"{g:g}" for g in dict.fromkeys(gains[out].tolist()))
            raise InputError(
                "gains", f"expected gains in [{lo:g}, {hi:g}] N·m/rad, got {shown} for {bad}"
            )
        return gains

    def geometry_memo(self, key: str, make: Callable[[], Any]) -> Any:
        """``make()``, computed once for this grasp and every grasp sharing its geometry.

        For quantities no gain enters (``replace(gains=...)`` shares the memo, issue 12):
        e.g. the equilibrium solver's path constants. The value itself is handed out (the
        caller must not change it); ``key`` must name what it is.
        """
        return self._memo(key, make)

    def _memo(self, key: str, make: Callable[[], Any]) -> Any:
        """A geometric quantity (no gain enters it), computed once per grasp (issue 12)."""
        memo = self.__dict__.get(_MEMO)
        if memo is None:
            memo = {}
            object.__setattr__(self, _MEMO, memo)
        if key not in memo:
            memo[key] = make()
        return memo[key]

    # ------------------------------------------------------------ geometry
    @property
    def n_contacts(self) -> int:
        """Number of contacts."""
        return len(self.contacts)

    @property
    def fingers(self) -> tuple[str, ...]:
        """Finger of each contact."""
        return tuple(c.finger for c in self.contacts)

    def link_points(self) -> dict[str, LinkPoint]:
        """The contacts on links (issue 15) as ``from_configuration``'s ``link_points``.

        Returns:
            Site name -> its point on the link (``local_point``) and radius, for each
            contact whose site is a link (:mod:`pingrasp.model.links`); empty for a
            fingertip grasp.
        """
        return {
            c.finger: LinkPoint(
                tuple(float(x) for x in c.local_point),  # type: ignore[arg-type]
                float(c.tip_radius),
            )
            for c in self.contacts
            if is_link_site(self.hand.finger(c.finger))
        }

    def contact_points(self) -> Array:
        """Contact points in the world [m], shape (n, 3)."""
        return np.array([self.pose.transform_point(c.point) for c in self.contacts])

    def contact_frames(self) -> Array:
        """Contact frames ``(t1, t2, n)`` in world axes, shape (n, 3, 3)."""
        return np.array([self.pose.rotation @ c.frame for c in self.contacts])

    @property
    def has_soft_contacts(self) -> bool:
        """True when some contact is a soft finger (stacked components then include m_n)."""
        return any(c.model == "soft" for c in self.contacts)

    def grasp_map(self) -> Array:
        """Grasp map G, shape (3, 2n) planar or (6, 3n) spatial (docs/model.md ordering).

        With soft-finger contacts (docs/model.md, "Soft-finger contacts") each soft contact
        has a 6 × 4 block ``(t1, t2, n, m_n)``: shape (n_object, 3n + n_soft).
        """
        return np.array(self._memo("grasp_map", self._grasp_map))

    def _grasp_map(self) -> Array:
        if self.has_soft_contacts:
            return sc.mixed_grasp_map(
                self.contact_points(),
                self.contact_frames(),
                self.pose.position,
                self.space,
                sc.is_soft(self.contacts),
            )
        return ct.grasp_map(
            self.contact_points(), self.contact_frames(), self.pose.position, self.space
        )

    def point_jacobians(self) -> PointJacobians:
        """:meth:`Hand.point_jacobians` of every finger contact point, stacked.

        Returns:
            World positions (n, 3) [m], linear-velocity Jacobians (n, 3, nv) and tip
            angular-velocity Jacobians (n, 3, nv), world axes, at the rest configuration.
        """
        p, jv, jw = self._memo("point_jacobians", self._point_jacobians)
        return PointJacobians(p.copy(), jv.copy(), jw.copy())

    def _point_jacobians(self) -> PointJacobians:
        n, nv = self.n_contacts, self.hand.nv
        p, jv, jw = np.zeros((n, 3)), np.zeros((n, 3, nv)), np.zeros((n, 3, nv))
        for k, c in enumerate(self.contacts):
            p[k], jv[k], jw[k] = self.hand.point_jacobians(
                self.q, self.hand.finger(c.finger), c.local_point
            )
        return PointJacobians(p, jv, jw)

    def hand_jacobian(self) -> Array:
        """Hand Jacobian in contact components ``J_c = blockdiag(Sᵀ R_kᵀ) J``, (n m, nv).

        A soft contact adds the row ``n_kᵀ J_w,k`` (the tip's spin about the normal).
        """
        return np.array(self._memo("hand_jacobian", self._hand_jacobian))

    def _hand_jacobian(self) -> Array:
        if self.has_soft_contacts:
            jac = self.point_jacobians()
            return sc.mixed_hand_jacobian(
                self.contact_frames(), jac.linear, jac.angular, sc.is_soft(self.contacts)
            )
        sel = self.space.component_basis
        rows = [
            sel.T @ r.T @ j
            for r, j in zip(self.contact_frames(), self.point_jacobians().linear, strict=True)
        ]
        return np.vstack(rows)

    # ------------------------------------------------------------ stiffness
    def joint_compliance(self) -> Array:
        """Servo compliance ``Cq = diag(1/kp)``, shape (nv, nv)."""
        return st.joint_compliance(self.gains)

    def fingertip_compliance(self) -> Array:
        """``Cs`` in contact components, shape (n m, n m) [m/N]."""
        if self.has_soft_contacts:  # (cs_t1, cs_t2, cs_n, c_τ) per soft contact
            return np.diag(sc.mixed_compliance(self.contacts))
        comp = list(self.space.contact_components)
        return st.contact_compliance_matrix(np.array([c.compliance[comp] for c in self.contacts]))

    def contact_compliance(self) -> Array:
        """``C = Cs + J_c Cq J_cᵀ``, shape (n m, n m) [m/N]."""
        return st.contact_compliance(
            self.hand_jacobian(), self.joint_compliance(), self.fingertip_compliance()
        )

    def contact_stiffness(self) -> Array:
        """``Kc = (Cs + J_c Cq J_cᵀ)⁻¹``, shape (n m, n m) [N/m]."""
        return st.contact_stiffness(
            self.hand_jacobian(), self.joint_compliance(), self.fingertip_compliance()
        )

    def object_stiffness(self) -> Array:
        """Object stiffness ``Ko = G Kc Gᵀ`` in the world, about the object origin.

        Returns:
            Shape (3, 3) planar, ordering ``(x, y, θz)`` [N/m, N, N·m/rad]; (6, 6)
            spatial, ordering ``(x, y, z, rx, ry, rz)``.

        Raises:
            DegenerateGraspError: some object motion is unresisted (the message describes
                it) or the contact compliance is singular.
        """
        self.check_resisted()
        return st.object_stiffness(self.grasp_map(), self.contact_stiffness())

    def object_compliance(self) -> Array:
        """Object compliance ``Co`` (``dX = Co W``), works for rigid singular directions."""
        self.check_resisted()
        return st.object_compliance(self.grasp_map(), self.contact_compliance())

    def unresisted_motions(self) -> Array:
        """Object motions no contact resists, as 6D twists (rows), shape (k, 6)."""
        return np.array(self._memo("unresisted_motions", self._unresisted_motions))

    def _unresisted_motions(self) -> Array:
        basis = st.unresisted_motions(self.grasp_map())
        return np.asarray(basis @ self.space.object_basis.T)

    def check_resisted(self) -> None:
        """Raise :class:`DegenerateGraspError` naming the motions the contacts cannot resist."""
        motions = self.unresisted_motions()
        if motions.shape[0]:
            words = "; ".join(ct.describe_twist(m, self.pose.position) for m in motions)
            raise DegenerateGraspError(
                f"grasp: {motions.shape[0]} object motion(s) unresisted by the "
                f"{self.n_contacts} contacts: {words}; add contacts or hold those motions "
                "fixed (object_dofs)",
                motions=motions,
            )

    def rigid_contact_directions(self) -> Array:
        """Contact-force directions the grasp cannot comply with: ``null(C)``.

        ``C = Cs + J_c Cq J_cᵀ`` is singular where a fingertip is rigid (``Cs = 0``) and its
        finger cannot move (a stretched finger, a kinematic singularity, fewer joints than
        force components). Components that no free object motion loads and no joint moves
        (the out-of-plane force of a planar hand held in the plane) are left out.

        Returns:
            Orthonormal directions in stacked contact components, one per row, shape
            (k, n m); k = 0 when ``Kc = C⁻¹`` exists.
        """
        c, active = self.contact_compliance(), self._coupled_components()
        if self.has_soft_contacts:  # compliances in m/N and rad/(N·m): scaled per component
            return sc.scaled_null_rows(c[np.ix_(active, active)], active, c.shape[0], RIGID_RTOL)
        return _null_rows(c[np.ix_(active, active)], active, c.shape[0])

    def indeterminate_forces(self) -> Array:
        """Internal forces the model cannot determine: ``null(G) ∩ null(C)``.

        Such a force (e.g. the squeeze between two stretched fingers pushing along their
        axes with rigid tips) changes neither the object's equilibrium nor any finger's
        deflection, so no method can tell how large it is.

        Returns:
            Orthonormal directions in stacked contact components, one per row, shape
            (k, n m); k = 0 for a well-posed grasp.
        """
        c, active = self.contact_compliance(), self._coupled_components()
        basis = np.array(
            self._memo(
                "coupled_internal_force_basis",
                lambda: ct.internal_force_basis(self.grasp_map()[:, active]),
            )
        )
        if basis.shape[1] == 0:
            return np.zeros((0, c.shape[0]))
        sub = c[np.ix_(active, active)]
        if self.has_soft_contacts:  # compliances in m/N and rad/(N·m): scaled per component
            null = sc.scaled_null_space(basis, sub, RIGID_RTOL)
            out = np.zeros((null.shape[1], c.shape[0]))
            out[:, active] = null.T
            return out
        scale = max(float(np.max(np.abs(np.diag(sub)))), 1e-300)
        reduced = basis.T @ sub @ basis
        w, v = np.linalg.eigh(0.5 * (reduced + reduced.T))
        null = basis @ v[:, w <= RIGID_RTOL * scale]
        out = np.zeros((null.shape[1], c.shape[0]))
        out[:, active] = null.T
        return out

    def check_determinate(self, what: str = "grasp") -> None:
        """Raise :class:`DegenerateGraspError` when some internal force is indeterminate.

        Args:
            what: the prefix of the message (the method asking).
        """
        self.check_resisted()
        forces = self.indeterminate_forces()
        if forces.shape[0]:
            raise DegenerateGraspError(
                f"{what}: the contact forces are statically indeterminate: the internal "
                f"force {self._describe_forces(forces[0])} moves no finger joint and no "
                "object motion (rigid fingertips, Cs = 0, on fingers that cannot move that "
                "way: stretched fingers?); give the fingertips a compliance",
                motions=forces,
            )

    def check_contact_stiffness(self, what: str) -> None:
        """Raise :class:`DegenerateGraspError` unless ``Kc = C⁻¹`` exists.

        The first-order models (linear, incremental) need it; it also runs
        :meth:`check_determinate`.

        Args:
            what: the method asking (``"linear"``, ``"incremental"``), for the message.
        """
        self.check_determinate(what)
        rigid = self.rigid_contact_directions()
        if rigid.shape[0]:
            where = "; ".join(self._describe_forces(v) for v in rigid[:3])
            raise DegenerateGraspError(
                f"{what}: the contact compliance Cs + J Cq Jᵀ is singular along {where}: "
                "the fingertips are rigid there (Cs = 0) and the fingers cannot move that "
                "way (a stretched finger or a kinematic singularity), so Kc = C⁻¹ does not "
                "exist and the first-order model does not hold; give the fingertips a "
                "compliance or use method='equilibrium'",
                motions=rigid,
            )

    def _coupled_components(self) -> list[int]:
        """Stacked contact components that some object motion or some joint moves."""
        return list(self._memo("coupled_components", self._find_coupled_components))

    def _find_coupled_components(self) -> list[int]:
        g = self.grasp_map()
        jc = self.hand_jacobian()
        cs = np.diag(self.fingertip_compliance())
        scale_g = max(float(np.max(np.abs(g))), 1e-300)
        scale_j = max(float(np.max(np.abs(jc))), 1e-300)
        return [
            i
            for i in range(g.shape[1])
            if np.max(np.abs(g[:, i])) > 1e-12 * scale_g
            or np.max(np.abs(jc[i])) > 1e-12 * scale_j
            or cs[i] > 0
        ]

    def _describe_forces(self, v: Array) -> str:
        """``"(finger1_tip n = 0.71, finger2_tip n = -0.71)"`` for a stacked force direction."""
        m = self.space.n_components
        names = ("t", "n") if m == 2 else ("t1", "t2", "n")
        big = float(np.max(np.abs(v)))
        if self.has_soft_contacts:
            off = sc.component_offsets(sc.is_soft(self.contacts))
            labels = [
                (c.finger, ("t1", "t2", "n", "m_n")[i])
                for k, c in enumerate(self.contacts)
                for i in range(off[k + 1] - off[k])
            ]
            return (
                "("
                + ", ".join(
                    f"{f} {lab} = {v[i]:.2f}"
                    for i, (f, lab) in enumerate(labels)
                    if abs(v[i]) >= 0.05 * big
                )
                + ")"
            )
        parts = [
            f"{self.contacts[i // m].finger} {names[i % m]} = {v[i]:.2f}"
            for i in range(v.size)
            if abs(v[i]) >= 0.05 * big
        ]
        return "(" + ", ".join(parts) + ")"

    # ------------------------------------------------------------ forces
    def preload_vector(self) -> Array:
        """Internal forces at rest, stacked contact components, shape (n m,) [N].

        With soft contacts the pads' preload moments follow their forces [N·m].
        """
        if self.has_soft_contacts:
            return sc.mixed_preload(self.contacts)
        comp = list(self.space.contact_components)
        return np.concatenate([c.preload[comp] for c in self.contacts])

    def internal_force_basis(self) -> Array:
        """Orthonormal basis of null(G), shape (n m, k)."""
        return ct.internal_force_basis(self.grasp_map())

    def lever_arm(self) -> float:
        """Largest distance from the object origin to a contact [m]."""
        return float(np.max(np.linalg.norm(self.contact_points() - self.pose.position, axis=1)))

    def cone_margins(self, phi: ArrayLike) -> Array:
        """Friction-cone margins [N] of stacked contact forces ``phi`` (n m,), shape (n,).

        Soft contacts: the elliptic coupled cone ``μ f_n − ‖(f_t, (μ/γ) m_n)‖``.
        """
        if self.has_soft_contacts:
            return sc.mixed_margins(phi, self.contacts, self.cone)
        f = np.asarray(phi, dtype=float).reshape(self.n_contacts, self.space.n_components)
        return ct.friction_margin(f, [c.mu for c in self.contacts], self.cone)

    def _preload_from(self, preload: ArrayLike | None, squeeze: float | None) -> list[Array]:
        m = self.space.n_components
        comp = list(self.space.contact_components)
        if preload is not None and squeeze is not None:
            raise InputError("preload", "give either preload or squeeze, not both")
        if squeeze is not None:
            if not (np.isfinite(squeeze) and 0 < squeeze <= MAX_FORCE):
                raise InputError(
                    "squeeze", f"expected a squeeze in (0, {MAX_FORCE:g}] N, got {squeeze}"
                )
            push = np.zeros((self.n_contacts, m))
            push[:, -1] = 1.0
            # soft contacts: the point contacts' squeeze, no pad moments (docs/model.md)
            basis = (
                ct.internal_force_basis(
                    ct.grasp_map(
                        self.contact_points(),
                        self.contact_frames(),
                        self.pose.position,
                        self.space,
                    )
                )
                if self.has_soft_contacts
                else self.internal_force_basis()
            )
            phi = basis @ (basis.T @ push.ravel())
            norm_n = np.mean(phi.reshape(self.n_contacts, m)[:, -1])
            if norm_n <= 1e-12:
                raise InternalForceError(
                    "squeeze", "no internal force pushes on every contact for this contact set"
                )
            flat = phi * squeeze / norm_n
        elif preload is None:
            flat = np.zeros(self.n_contacts * m)
        else:
            arr = _finite("preload", preload)
            if arr.shape == (self.n_contacts * m,):
                arr = arr.reshape(self.n_contacts, m)
            if arr.shape != (self.n_contacts, m):
                names = "(t, n)" if self.space.is_planar else "(t1, t2, n)"
                raise InputError(
                    "preload",
                    f"expected shape ({self.n_contacts}, {m}): {names} per contact "
                    f"[N], got {arr.shape}",
                )
            flat = arr.ravel()
        out = []
        for k in range(self.n_contacts):
            full = np.zeros(3)
            full[comp] = flat[k * m : (k + 1) * m]
            out.append(full)
        return out

    def _check_preload(self) -> None:
        phi = self.preload_vector()
        _check_force("preload", phi, "the internal forces")
        res = ct.internal_force_residual(self.grasp_map(), phi, self.lever_arm())
        if res > 1e-9:
            raise InternalForceError(
                "preload",
                f"the internal forces are not in null(G): net wrench ‖Gφ₀‖ is {res:.3g} of "
                "‖φ₀‖; choose forces that balance (e.g. use squeeze)",
            )
        margins = self.cone_margins(phi)
        bad = [self.contacts[k].finger for k in np.flatnonzero(margins < -1e-12)]
        if bad:
            raise InternalForceError(
                "preload", f"the internal forces leave the friction cone at {bad}"
            )

    def _check_planar(self) -> None:
        pts = self.contact_points()
        frames = self.contact_frames()
        if np.any(np.abs(pts[:, 2]) > 1e-9) or np.any(np.abs(frames[:, 2, 2]) > 1e-9):
            raise InputError(
                "space", "a planar grasp needs its contacts and normals in the world x-y plane"
            )
        if np.any(np.abs(self.base_load[[2, 3, 4]]) > 0):
            raise InputError(
                "base_load", "a planar grasp takes loads in the x-y plane (Fx, Fy, Mz) only"
            )


def _null_rows(sub: Array, active: list[int], size: int) -> Array:
    """Eigenvectors of the symmetric ``sub`` with (relatively) zero eigenvalues.

    They are embedded into ``size`` stacked components at ``active``, one per row.
    """
    if not active:
        return np.zeros((0, size))
    scale = max(float(np.max(np.abs(np.diag(sub)))), 1e-300)
    w, v = np.linalg.eigh(0.5 * (sub + sub.T))
    null = v[:, w <= RIGID_RTOL * scale]
    out = np.zeros((null.shape[1], size))
    out[:, active] = null.T
    return out


def _planar_frame(normal_o: Array, pose: Pose) -> Array:
    """Contact frame (in o) with t = Rz(+90°) n in the world plane, t2 = +z world."""
    n_w = pose.transform_vector(normal_o)
    return np.asarray(pose.rotation.T @ ct.contact_frame(n_w))


def _compliance_per_contact(value: float | ArrayLike, n: int, space: Space) -> list[Array]:
    arr = _finite("compliance", value)
    m = space.n_components
    comp = list(space.contact_components)
    if arr.ndim == 0:
        rows = np.full((n, m), float(arr))
    elif arr.shape == (m,):
        rows = np.tile(arr, (n, 1))
    elif arr.shape == (n, m):
        rows = arr
    else:
        raise InputError(
            "compliance",
            f"expected a scalar, {m} components or shape ({n}, {m}) [m/N], got shape {arr.shape}",
        )
    if np.any(rows < 0):
        raise InputError("compliance", "fingertip compliances must be >= 0 m/N")
    if np.any(rows > MAX_COMPLIANCE):
        raise InputError("compliance", f"fingertip compliances must be <= {MAX_COMPLIANCE:g} m/N")
    if np.any((rows > 0) & (rows < MIN_COMPLIANCE)):
        raise InputError(
            "compliance",
            f"fingertip compliances must be 0 (rigid) or >= {MIN_COMPLIANCE:g} m/N "
            f"(got {float(np.min(rows[rows > 0])):g})",
        )
    out = []
    for r in rows:
        full = np.zeros(3)
        full[comp] = r
        out.append(full)
    return out


def _gains_vector(hand: Hand, gains: float | ArrayLike | Mapping[str, float]) -> Array:
    if isinstance(gains, Mapping):
        names = hand.joint_names
        default = gains.get("default")
        out = np.full(hand.nv, np.nan if default is None else float(default))
        for key, val in gains.items():
            if key == "default":
                continue
            if key not in names:
                from ..exceptions import UnknownNameError

                raise UnknownNameError("gains", key, names, what="joint")
            out[names.index(key)] = float(val)
        missing = [names[i] for i in np.flatnonzero(np.isnan(out))]
        if missing:
            raise InputError("gains", f"no gain for joints {missing}; give 'default' or each")
        return out
    arr = _finite("gains", gains)
    if arr.ndim == 0:
        return np.full(hand.nv, float(arr))
    if arr.shape != (hand.nv,):
        raise InputError("gains", f"expected one gain or {hand.nv} gains, got shape {arr.shape}")
    return arr


def _base_wrench(mass: float, gravity: ArrayLike | None, base_load: ArrayLike | None) -> Array:
    w = np.zeros(6)
    if gravity is not None:
        g = _finite("gravity", gravity, (3,))
        if not (np.isfinite(mass) and mass >= 0):
            raise InputError("object.mass", f"expected a mass >= 0 kg, got {mass}")
        _check_force("gravity", g, "the gravity vector [m/s²]")
        weight = mass * g
        _check_force("object.mass", weight, "the weight m·g")
        w[:3] += weight
    if base_load is not None:
        extra = _finite("base_load", base_load, (6,))
        _check_force("base_load", extra, "the base load")
        w += extra
    return w


def _check_length(field_name: str, point: ArrayLike, what: str) -> None:
    """Refuse positions farther than :data:`MAX_LENGTH` from the origin (IK would overflow)."""
    dist = float(np.max(np.abs(np.asarray(point, dtype=float))))  # no square: no overflow
    if not dist <= MAX_LENGTH:
        raise InputError(
            field_name,
            f"{what} has a coordinate of {dist:.3g} m; the largest accepted is {MAX_LENGTH:g} m",
        )


def _check_force(field_name: str, values: Array, what: str) -> None:
    """Refuse forces (or moments, gravity) larger than :data:`MAX_FORCE` in magnitude."""
    big = float(np.max(np.abs(values))) if np.size(values) else 0.0
    if big > MAX_FORCE:
        raise InputError(
            field_name,
            f"{what} has a component of {big:.3g}; the largest accepted is {MAX_FORCE:g} "
            "(N, N·m): beyond it the analysis leaves double precision",
        )


def _soft_per_contact(
    n: int,
    model: str | Sequence[str],
    gamma: float | ArrayLike,
    ctau: float | ArrayLike,
    moments: ArrayLike | None,
) -> tuple[list[str], Array, Array, Array | None]:
    """The contact-model arguments of :meth:`Grasp.from_configuration`, one per contact."""
    models = [model] * n if isinstance(model, str) else list(model)
    if len(models) != n:
        raise InputError("contact_model", f"expected one model or {n}, got {len(models)}")
    out = []
    for name, value in (("torsional_friction", gamma), ("torsional_compliance", ctau)):
        arr = _finite(name, value)
        if arr.shape not in ((), (n,)):
            raise InputError(name, f"expected one value or {n} (one per contact), got {arr.shape}")
        values = np.broadcast_to(arr, (n,)).astype(float)
        if arr.ndim == 0:  # one value: for the soft contacts of a mixed grasp
            values[[m != "soft" for m in models]] = 0.0
        out.append(values)
    mom = None if moments is None else _finite("preload_moments", moments, (n,))
    return [str(m) for m in models], out[0], out[1], mom


def _soft_fields(model: str, gamma: float, ctau: float) -> dict[str, Any]:
    """The soft-finger keyword arguments of a :class:`Contact` (none for a point one)."""
    if model == "point" and gamma == 0 and ctau == 0:
        return {}
    return {
        "model": model,
        "torsional_friction": float(gamma),
        "torsional_compliance": float(ctau),
    }
