"""A MuJoCo model of a :class:`~pingrasp.model.grasp.Grasp`, written as MJCF from Pinocchio.

The MJCF is generated from the hand's Pinocchio model (joint placements, axes, inertias,
frames) rather than read by MuJoCo's URDF importer: the importer fuses fixed links (the
fingertip frames disappear), needs ``meshdir`` fix-ups and ignores ``<mimic>``; the
Pinocchio model is the one every pingrasp analysis uses, so the engine sees the same
kinematics by construction (MJCF hands loaded by :mod:`pingrasp.model.mjcf` take the same path).

What is built (docs/simulate.md gives the reasons for every setting):

- one MuJoCo body per Pinocchio joint, at the joint placement, with the joint's inertia
  (links without inertia, as in the paper's hand, get :attr:`SimSettings.link_mass`);
  every hand body has ``gravcomp="1"``: the quasi-static model has massless fingers;
- a ``position`` actuator per actuated joint with ``kp`` = the grasp's gain and
  ``kv = kp · servo_damping_time``, its control held at ``q_ref = q₀ + Kq⁻¹ J(q₀)ᵀ λ₀``
  (:class:`pingrasp.stability.model.EquilibriumModel`), so the servos produce the grasp's
  internal forces;
- coupled (mimic) joints as ``<equality><joint polycoef="offset multiplier 0 0 0">``;
- the object as a body with the grasp's mass and the inertia of its shape; planar grasps:
  ``slide x``, ``slide y``, ``hinge z`` joints (the object is held in the hand's plane, the
  motions the planar model analyses); spatial grasps: a free joint (or slide/hinge joints
  for a restricted set of object motions);
- at each contact a sphere of radius ``tip_radius`` on the fingertip link, tangent to the
  object at the grasp's contact point (centre ``r`` outside it along the outward normal),
  friction μ, ``condim=3`` (point contact with friction); only tip-object pairs collide;
  with :attr:`SimSettings.grasp_tips` each sphere has its contact's own tip radius
  (the grasp's fingertip spheres, in either tip geometry: the centre is
  ``local_point − r n`` as in :class:`~pingrasp.model.grasp.Contact`), so the engine's
  tips roll on the object as pingrasp's rolling model assumes (issue 19);
- the weight as MuJoCo gravity ``g = W₀_f / m`` when the base load is a pure force
  through the object origin (else the base load is applied as a constant external wrench).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..exceptions import InputError
from ..model.grasp import Grasp
from ..model.links import is_link_site
from ..model.objects import Box, Cylinder, Disc, Shape, Sphere

Array = NDArray[np.float64]

#: Object mass used when the grasp has none [kg] (MuJoCo needs a positive mass).
DEFAULT_OBJECT_MASS = 0.1
#: Thickness of a disc's cylinder geometry [m] (the planar model does not see it).
DISC_THICKNESS = 0.02


@dataclass(frozen=True)
class SimSettings:
    """The engine settings of a simulation; docs/simulate.md says why each.

    Attributes:
        timestep: integration step [s]; ≤ 0.25 ms with the weight.
        tip_radius: radius of the contact spheres [m] (None: :data:`POINT_TIP`, 0.1 mm).
        noslip_iterations: MuJoCo's no-slip solver passes (≥ 3: without them soft friction
            creeps, the disc slides down under its own weight).
        contact_timeconst: ``solref[0]`` of the fingertip contacts [s] (stiff contact;
            MuJoCo needs ≥ 2 timesteps).
        contact_dampratio: ``solref[1]``.
        solimp: ``solimp`` of the fingertip contacts (d0, dwidth, width [m], midpoint,
            power).
        impratio: ratio of frictional to normal constraint impedance (elliptic cones).
        cone: ``"elliptic"`` (the exact cone pingrasp analyses) or ``"pyramidal"``.
        integrator: MuJoCo integrator (``implicitfast`` integrates the servo damping
            implicitly).
        iterations: main solver iterations.
        tolerance: main solver tolerance.
        servo_damping_time: servo damping ``kv = kp · servo_damping_time`` [s].
        link_mass: mass given to hand links without inertia [kg].
        link_inertia: rotational inertia given to such links [kg·m²].
        armature: smallest joint armature [kg·m²]; a servoed joint gets at least
            ``armature_factor · kv · timestep``: the servo damping is integrated implicitly
            but the contact solver sees the bare mass matrix, and a light link with a
            strong damper then rings against its contacts (the grasp creeps apart).
        armature_factor: see ``armature``.
        equality_timeconst: ``solref[0]`` of the mimic equality constraints [s].
        grasp_tips: each contact sphere gets its contact's own ``tip_radius`` (the
            grasp's fingertip spheres, either tip geometry; a contact with a point tip
            keeps ``tip_radius`` / :data:`POINT_TIP`). False (default): every contact
            sphere has radius ``tip_radius``, tangent at the contact point.
    """

    timestep: float = 2.5e-4
    tip_radius: float | None = None
    noslip_iterations: int = 5
    contact_timeconst: float = 1e-3
    contact_dampratio: float = 1.0
    solimp: tuple[float, float, float, float, float] = (0.99, 0.999, 1e-4, 0.5, 2.0)
    impratio: float = 10.0
    cone: str = "elliptic"
    integrator: str = "implicitfast"
    iterations: int = 100
    tolerance: float = 1e-10
    servo_damping_time: float = 0.1
    link_mass: float = 0.01
    link_inertia: float = 1e-5
    armature: float = 1e-5
    armature_factor: float = 10.0
    equality_timeconst: float = 1e-3
    grasp_tips: bool = False

    def __post_init__(self) -> None:
        positive = (
            "timestep",
            "contact_timeconst",
            "contact_dampratio",
            "impratio",
            "tolerance",
            "servo_damping_time",
            "link_mass",
            "link_inertia",
            "armature",
            "armature_factor",
            "equality_timeconst",
        )
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise InputError(f"settings.{name}", f"expected a number > 0, got {value!r}")
        if self.tip_radius is not None and not (
            math.isfinite(self.tip_radius) and self.tip_radius > 0
        ):
            raise InputError(
                "settings.tip_radius", f"expected a radius > 0 m, got {self.tip_radius!r}"
            )
        if self.noslip_iterations < 0 or self.iterations < 1:
            raise InputError("settings.iterations", "expected iterations >= 1, noslip >= 0")
        if self.cone not in ("elliptic", "pyramidal"):
            raise InputError("settings.cone", f"expected elliptic or pyramidal, got {self.cone!r}")
        if self.contact_timeconst < 2 * self.timestep:
            raise InputError(
                "settings.contact_timeconst",
                f"expected >= 2 timesteps ({2 * self.timestep:g} s), got "
                f"{self.contact_timeconst:g} s (MuJoCo would soften it silently)",
            )

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict."""
        out = asdict(self)
        out["solimp"] = list(self.solimp)
        return out


#: Contact sphere radius when none is given [m] (see :func:`contact_tip_radius`).
POINT_TIP = 1e-4


@dataclass(frozen=True)
class SimModel:
    """A compiled MuJoCo model of a grasp and what it was built from.

    Attributes:
        grasp: the grasp.
        settings: the settings.
        xml: the MJCF text.
        model: the compiled ``mujoco.MjModel``.
        q_ref: servo references of the actuated joints (pingrasp order), shape (nv,).
        tip_radius: radius of the contact spheres [m].
        object_body: MuJoCo id of the object body.
        tip_geoms: MuJoCo ids of the contact spheres, one per contact (grasp order).
        tip_bodies: MuJoCo ids of the bodies carrying them.
        actuated_qpos: qpos addresses of the actuated joints (pingrasp order), shape (nv,).
        object_qpos: qpos addresses of the object's joints.
        gravity: MuJoCo gravity [m/s²], shape (3,).
        constant_wrench: base load applied as an external wrench (when not gravity) [N,
            N·m], shape (6,).
    """

    grasp: Grasp
    settings: SimSettings
    xml: str
    model: Any
    q_ref: Array
    tip_radius: float
    object_body: int
    tip_geoms: tuple[int, ...]
    tip_bodies: tuple[int, ...]
    actuated_qpos: tuple[int, ...]
    object_qpos: tuple[int, ...]
    gravity: Array
    constant_wrench: Array


def import_mujoco() -> Any:
    """Import MuJoCo, or raise :class:`InputError` naming the install command."""
    try:
        import mujoco
    except ImportError:
        raise InputError(
            "engine", 'MuJoCo is not installed; install it with pip install "pingrasp[sim]"'
        ) from None
    return mujoco


def _fmt(values: Any) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.atleast_1d(np.asarray(values, dtype=float)))


def _quat(rotation: Array) -> str:
    q = pin.Quaternion(np.asarray(rotation, dtype=float))
    return _fmt([q.w, q.x, q.y, q.z])


def _joint_axis(joint: Any, nq: int) -> tuple[str, Array]:
    """MuJoCo joint type and axis (joint frame) of a 1-DoF Pinocchio joint.

    Read from the joint's motion subspace ``S`` (6,), which also covers mimic joints
    (whose ``S`` is the followed joint's times the multiplier: divided out here).
    """
    data = joint.createData()
    joint.calc(data, np.zeros(nq))
    s = np.asarray(data.S, dtype=float).reshape(6)
    if joint.shortname() == "JointModelMimic":
        scale = float(joint.extract().scaling)
        s = s / scale if scale != 0 else s
    lin, ang = s[:3], s[3:]
    if np.linalg.norm(ang) > 1e-12:
        return "hinge", ang / np.linalg.norm(ang)
    return "slide", lin / np.linalg.norm(lin)


def object_inertia(shape: Shape, mass: float) -> Array:
    """Principal inertia of a solid shape about its centre [kg·m²], shape (3,)."""
    if isinstance(shape, Sphere):
        return np.full(3, 0.4 * mass * shape.radius**2)
    if isinstance(shape, Disc):
        r, h = shape.radius, DISC_THICKNESS
        ixx = mass * (3 * r**2 + h**2) / 12
        return np.array([ixx, ixx, 0.5 * mass * r**2])
    if isinstance(shape, Cylinder):
        r, h = shape.radius, shape.length
        ixx = mass * (3 * r**2 + h**2) / 12
        return np.array([ixx, ixx, 0.5 * mass * r**2])
    if isinstance(shape, Box):
        a, b, c = 2 * np.asarray(shape.half_sizes)
        return mass / 12 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    raise InputError(
        "object.shape", f"the simulation supports sphere, disc, cylinder, box; got {shape}"
    )


def _object_geom(shape: Shape) -> dict[str, str]:
    if isinstance(shape, Sphere):
        return {"type": "sphere", "size": _fmt(shape.radius)}
    if isinstance(shape, Disc):
        # a sphere of the disc's radius: the object moves in the plane (slide x, slide y,
        # hinge z) and the tips touch it at its equator, so its section is the disc; MuJoCo
        # collides spheres analytically, cylinders through a general convex test whose
        # contact normal jitters (a creeping, vibrating grasp)
        return {"type": "sphere", "size": _fmt(shape.radius)}
    if isinstance(shape, Cylinder):
        return {"type": "cylinder", "size": _fmt([shape.radius, shape.length / 2])}
    if isinstance(shape, Box):
        return {"type": "box", "size": _fmt(shape.half_sizes)}
    raise InputError(
        "object.shape", f"the simulation supports sphere, disc, cylinder, box; got {shape}"
    )


def contact_tip_radius(grasp: Grasp, settings: SimSettings) -> float:
    """Radius of the contact spheres [m]: the setting, else :data:`POINT_TIP`.

    Not the fingertips' own radius: pingrasp's contact is a point fixed on the fingertip
    (it sticks, it does not roll), which a small sphere tangent at the contact point
    approaches; pass the fingertip radius to see what a rolling tip does.
    """
    del grasp
    return float(settings.tip_radius) if settings.tip_radius is not None else POINT_TIP


def contact_tip_radii(grasp: Grasp, settings: SimSettings) -> tuple[float, ...]:
    """Radius of each contact's sphere [m], one per contact (grasp order).

    :func:`contact_tip_radius` for every contact, except with
    :attr:`SimSettings.grasp_tips`: a contact with a tip sphere (``tip_radius > 0``) gets
    that radius, so the engine's tip is the grasp's fingertip sphere.
    """
    default = contact_tip_radius(grasp, settings)
    if not settings.grasp_tips:
        return tuple(default for _ in grasp.contacts)
    return tuple(float(c.tip_radius) if c.tip_radius > 0 else default for c in grasp.contacts)


def build_xml(grasp: Grasp, settings: SimSettings, q_ref: Array) -> tuple[str, float, Array, Array]:
    """The MJCF text of a grasp (see the module docstring).

    Args:
        grasp: the grasp.
        settings: the settings.
        q_ref: servo references of the actuated joints, shape (nv,).

    Returns:
        ``(xml, tip_radius, gravity, constant_wrench)``: the MJCF; the contact sphere
        radius [m] (the largest one with :attr:`SimSettings.grasp_tips`); the MuJoCo
        gravity [m/s²] (3,); the base load applied as an external wrench instead of
        gravity [N, N·m] (6,).
    """
    hand = grasp.hand
    links = [c.finger for c in grasp.contacts if is_link_site(hand.finger(c.finger))]
    if links:  # issue 15: the engine model has fingertip spheres only (not checked on links)
        raise InputError(
            "contacts",
            f"the simulation models fingertip contacts only; this grasp has contacts on "
            f"links ({', '.join(links)}); analyse it with pingrasp's solvers",
        )
    model = hand.model
    full_q0 = hand.full_configuration(grasp.q)
    act = hand.joint_names
    ref_all = hand.full_configuration(np.asarray(q_ref, dtype=float))
    radii = contact_tip_radii(grasp, settings)
    radius = max(radii)

    root = ET.Element("mujoco", model=f"pingrasp_{grasp.name}")
    ET.SubElement(root, "compiler", angle="radian", autolimits="true", inertiafromgeom="false")
    mass = grasp.mass if grasp.mass > 0 else DEFAULT_OBJECT_MASS
    base = np.asarray(grasp.base_load, dtype=float)
    gravity = np.zeros(3)
    constant = base.copy()
    if grasp.mass > 0 and np.all(base[3:] == 0) and np.any(base[:3] != 0):
        gravity = base[:3] / grasp.mass
        constant = np.zeros(6)
    ET.SubElement(
        root,
        "option",
        timestep=_fmt(settings.timestep),
        gravity=_fmt(gravity),
        cone=settings.cone,
        impratio=_fmt(settings.impratio),
        noslip_iterations=str(settings.noslip_iterations),
        integrator=settings.integrator,
        iterations=str(settings.iterations),
        tolerance=_fmt(settings.tolerance),
    )
    world = ET.SubElement(root, "worldbody")
    bodies: dict[int, ET.Element] = {0: world}
    tips: dict[int, list[tuple[int, Array]]] = {}
    frames_w = grasp.contact_frames()
    for k, c in enumerate(grasp.contacts):
        finger = hand.finger(c.finger)
        frame = model.frames[finger.tip_frame_id]
        jid = int(frame.parentJoint)
        # the sphere centre: tangent at the contact point, r outside along the outward normal
        oMf = hand.frame_placement(grasp.q, finger.tip_frame_id)
        n_tip = oMf.rotation.T @ frames_w[k][:, 2]  # inward normal in the tip frame
        centre_f = np.asarray(c.local_point) - radii[k] * n_tip
        centre_j = frame.placement.act(centre_f)
        tips.setdefault(jid, []).append((k, centre_j))
    for jid in range(1, model.njoints):
        parent = bodies[int(model.parents[jid])]
        name = model.names[jid]
        placement = model.jointPlacements[jid]
        body = ET.SubElement(
            parent,
            "body",
            name=f"hand_{name}",
            pos=_fmt(placement.translation),
            quat=_quat(placement.rotation),
            gravcomp="1",
        )
        bodies[jid] = body
        inertia = model.inertias[jid]
        m_link = float(inertia.mass)
        if m_link > 1e-9:
            w, v = np.linalg.eigh(np.asarray(inertia.inertia))
            if np.linalg.det(v) < 0:
                v[:, 0] = -v[:, 0]
            ET.SubElement(
                body,
                "inertial",
                pos=_fmt(inertia.lever),
                quat=_quat(v),
                mass=_fmt(m_link),
                diaginertia=_fmt(np.maximum(w, 1e-9)),
            )
        else:
            ET.SubElement(
                body,
                "inertial",
                pos="0 0 0",
                mass=_fmt(settings.link_mass),
                diaginertia=_fmt(np.full(3, settings.link_inertia)),
            )
        kind, axis = _joint_axis(model.joints[jid], model.nq)
        armature = settings.armature
        if name in act:
            kv = float(grasp.gains[act.index(name)]) * settings.servo_damping_time
            armature = max(armature, settings.armature_factor * kv * settings.timestep)
        lo, hi = _joint_range(hand, name)
        attrs = {
            "name": name,
            "type": kind,
            "axis": _fmt(axis),
            "armature": _fmt(armature),
            "ref": "0",
        }
        if lo is not None and hi is not None:
            attrs["range"] = _fmt([lo, hi])
            attrs["limited"] = "true"
        ET.SubElement(body, "joint", **attrs)
        for k, centre in tips.get(jid, []):
            ET.SubElement(
                body,
                "geom",
                name=f"tip{k}",
                type="sphere",
                size=_fmt(radii[k]),
                pos=_fmt(centre),
                friction=_fmt([grasp.contacts[k].mu, 0.0, 0.0]),
                condim="3",
                contype="1",
                conaffinity="2",
                priority="1",
                solref=_fmt([settings.contact_timeconst, settings.contact_dampratio]),
                solimp=_fmt(settings.solimp),
                margin="0",
            )
    # the object
    pose = grasp.pose
    obj = ET.SubElement(
        world, "body", name="object", pos=_fmt(pose.position), quat=_quat(pose.rotation)
    )
    ET.SubElement(
        obj,
        "inertial",
        pos="0 0 0",
        mass=_fmt(mass),
        diaginertia=_fmt(object_inertia(grasp.shape, mass)),
    )
    dofs = tuple(grasp.space.object_dofs)
    if dofs == tuple(range(6)):
        ET.SubElement(obj, "freejoint", name="object_free")
    else:
        for i in dofs:
            axis_w = np.eye(3)[i % 3]
            axis_o = np.asarray(pose.rotation).T @ axis_w  # joint axes are in the body frame
            ET.SubElement(
                obj,
                "joint",
                name=f"object_{'xyz'[i % 3]}" if i < 3 else f"object_r{'xyz'[i % 3]}",
                type="slide" if i < 3 else "hinge",
                axis=_fmt(axis_o),
                pos="0 0 0",
            )
    geom_attrs = {
        "name": "object",
        "contype": "2",
        "conaffinity": "1",
        "friction": _fmt([grasp.contacts[0].mu, 0.0, 0.0]),  # the tips' μ wins (priority)
        "condim": "3",
        "solref": _fmt([settings.contact_timeconst, settings.contact_dampratio]),
        "solimp": _fmt(settings.solimp),
        **_object_geom(grasp.shape),
    }
    ET.SubElement(obj, "geom", attrib=geom_attrs)
    # servos on the actuated joints, couplings as equalities
    actuators = ET.SubElement(root, "actuator")
    for name, kp in zip(act, np.asarray(grasp.gains), strict=True):
        ET.SubElement(
            actuators,
            "position",
            name=f"servo_{name}",
            joint=name,
            kp=_fmt(kp),
            kv=_fmt(kp * settings.servo_damping_time),
        )
    if hand.mimics:
        eq = ET.SubElement(root, "equality")
        for mim in hand.mimics:
            ET.SubElement(
                eq,
                "joint",
                joint1=mim.joint,
                joint2=mim.mimicked,
                polycoef=_fmt([mim.offset, mim.multiplier, 0, 0, 0]),
                solref=_fmt([settings.equality_timeconst, 1.0]),
            )
    # keyframe: the grasp at rest, servos at q_ref
    qpos = [full_q0[model.names[j]] for j in range(1, model.njoints)]
    if dofs != tuple(range(6)):
        qpos += [0.0] * len(dofs)
    else:
        qpos += [float(v) for v in pose.position]
        qpos += [float(v) for v in _quat(pose.rotation).split()]
    key = ET.SubElement(root, "keyframe")
    ET.SubElement(
        key,
        "key",
        name="grasp",
        qpos=_fmt([float(v) for v in qpos]),
        ctrl=_fmt([ref_all[n] for n in act]),
    )
    ET.indent(root)
    return ET.tostring(root, encoding="unicode"), radius, gravity, constant


def _joint_range(hand: Any, name: str) -> tuple[float | None, float | None]:
    model = hand.model
    jid = int(model.getJointId(name))
    joint = model.joints[jid]
    if joint.nq != 1 or joint.shortname() == "JointModelMimic":
        return None, None
    lo = float(model.lowerPositionLimit[joint.idx_q])
    hi = float(model.upperPositionLimit[joint.idx_q])
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo or hi - lo > 1e3:
        return None, None
    return lo, hi


def build_model(grasp: Grasp, settings: SimSettings | None = None) -> SimModel:
    """Build and compile the MuJoCo model of a grasp.

    Args:
        grasp: the grasp (hand, q, object, contacts, gains, preload, base load).
        settings: engine settings (default :class:`SimSettings`).

    Raises:
        InputError: MuJoCo is missing (the message names the install command), an
            unsupported object shape, or MuJoCo refuses the model.
    """
    mujoco = import_mujoco()
    from ..stability.model import EquilibriumModel

    if grasp.has_soft_contacts:  # issue 19: not bridged (no torsional compliance there)
        raise InputError(
            "contacts.model",
            "soft-finger contacts are not simulated: the MuJoCo bridge writes point "
            "contacts (condim = 3) and MuJoCo's torsional friction (condim = 4) has no pad "
            "compliance; simulate the grasp with model = 'point'",
        )
    settings = settings or SimSettings()
    q_ref = np.asarray(EquilibriumModel(grasp).q_ref, dtype=float)
    if grasp.hand.nq != grasp.hand.nv:
        raise InputError("hand", "the simulation supports revolute and prismatic joints only")
    xml, radius, gravity, constant = build_xml(grasp, settings, q_ref)
    try:
        mj = mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:
        raise InputError("engine", f"MuJoCo refused the model: {exc}") from exc
    obj = int(mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, "object"))
    geoms = tuple(
        int(mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_GEOM, f"tip{k}"))
        for k in range(grasp.n_contacts)
    )
    act_qpos = tuple(
        int(mj.jnt_qposadr[mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, n)])
        for n in grasp.hand.joint_names
    )
    start = int(mj.body_jntadr[obj])
    obj_qpos = tuple(int(mj.jnt_qposadr[j]) for j in range(start, start + int(mj.body_jntnum[obj])))
    return SimModel(
        grasp=grasp,
        settings=settings,
        xml=xml,
        model=mj,
        q_ref=q_ref,
        tip_radius=radius,
        object_body=obj,
        tip_geoms=geoms,
        tip_bodies=tuple(int(mj.geom_bodyid[g]) for g in geoms),
        actuated_qpos=act_qpos,
        object_qpos=obj_qpos,
        gravity=gravity,
        constant_wrench=constant,
    )
