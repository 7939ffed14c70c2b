"""Sweepable grasp parameters: a named vector of numbers → a :class:`~pingrasp.Grasp`.

A :class:`Parameterisation` takes a base grasp and a list of parameter names and builds
the grasp for any values of those parameters (:meth:`Parameterisation.apply`). It works
for any hand and object; a sweep (:func:`pingrasp.design.sweep.sweep`) or the optimiser
(:func:`pingrasp.design.optimise.optimise`) calls it in worker processes, so it is picklable (no
lambdas, no closures) and keeps a per-process cache of the inverse kinematics.

Names (``<finger>`` is a finger in contact, e.g. ``finger1_tip`` or ``link_15.0_tip``;
``<joint>`` a joint of the hand, e.g. ``finger1_joint2`` or ``joint_0.0``; names may
contain dots, the scheme matches them against the grasp's own names):

================================  =========================================  ==========
name                              what it sets                               unit
================================  =========================================  ==========
``gain``                          the servo gain kp of every joint           N·m/rad
``gain.<finger>``                 kp of every joint of that finger           N·m/rad
``gain.<joint>``                  kp of that joint                           N·m/rad
``contact.<finger>.<param>``      a surface parameter of that contact        see shape
                                  (name from the shape's ``param_names``,
                                  e.g. ``angle`` on a disc, ``azimuth`` /
                                  ``elevation`` on a sphere, or its index)
``compliance``                    fingertip compliance, every contact,       m/N
                                  isotropic (all components)
``compliance.<finger>``           the same, one contact                      m/N
``squeeze``                       the internal force φ₀ scaled to this mean  N
                                  normal force (as :class:`~pingrasp.Grasp`
                                  and authoring mean it)
``rms_force``                     the internal force φ₀ scaled to this RMS   N
                                  contact force ``‖φ₀‖ / √n``
``mu``                            friction coefficient of every contact      1
``mu.<finger>``                   the same, one contact                      1
``torsional_friction``            soft-finger pads: γ of every soft contact  m
``torsional_friction.<finger>``   the same, one soft contact                 m
``torsional_compliance``          soft-finger pads: c_τ of every soft        rad/(N·m)
                                  contact
``torsional_compliance.<finger>`` the same, one soft contact                 rad/(N·m)
================================  =========================================  ==========

(The torsional parameters exist for grasps with soft-finger contacts, docs/model.md
"Soft-finger contacts"; a pad's internal moment is scaled with its force by ``squeeze``
and ``rms_force``, and chosen with it by the correction of step 4.)

(prismatic joints take their gain in N/m.) A general and a specific name may be combined:
``gain`` applies first, then ``gain.<finger>``, then ``gain.<joint>`` (likewise
``compliance`` and ``mu``). Giving the same quantity twice (e.g. ``contact.f.0`` and
``contact.f.angle``) is an error; so is an unknown name, whose message lists the valid
ones (:func:`valid_names`).

How a grasp is built from values:

1. **Contacts** (``contact.*``): the moved contacts' points come from the shape's
   :meth:`~pingrasp.Shape.surface_point`, the other contacts keep their points on the
   object; the fingertips are placed by IK from the base grasp's configuration
   (minimum joint change, :meth:`~pingrasp.Hand.solve_ik`, as in
   :meth:`~pingrasp.Grasp.from_contact_points` with ``q_start = base.q``). The base
   internal force, as world forces, is re-expressed in the new contact frames,
   projected onto the new null(G) and scaled back to the base size ``‖φ₀‖/√n``
   (for two contacts of a planar grasp null(G) is the line between the contacts, so
   the force is re-aimed along it, as the paper's Fig. 4 does). An unreachable point
   raises :class:`~pingrasp.IKError`.
2. **Gains, compliance, μ** replace the base values.
3. **Squeeze** scales the internal force to a mean normal force ``squeeze``;
   **rms_force** scales it to ``‖φ₀‖/√n = rms_force`` (a base grasp without internal force
   takes the direction of equal normal pushes projected onto null(G)). Only one of the two
   may be given.
4. If the internal force has left a friction cone (a moved contact, a smaller μ) it is
   corrected toward the internal force with the largest cone margin
   (:func:`pingrasp.model.authoring.internal_forces`), keeping its size; when no internal
   force fits in the cones, :class:`~pingrasp.InternalForceError`.

The base load (weight), the object pose, the cone model and the name come from the base
grasp. The IK and step 1 only depend on the ``contact.*`` values, so they are cached per
process (a grid over gains re-uses them).

:func:`load_task` reads a task file (TOML: waypoints, mass, gravity) into a
:class:`~pingrasp.design.task.Task`; :func:`task_base_load` is its weight as a base load.
"""

from __future__ import annotations

import dataclasses
import math
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import (
    DegenerateGraspError,
    IKError,
    InputError,
    InternalForceError,
    UnknownNameError,
)
from ..model.contact import friction_margin, grasp_map, internal_force_basis
from ..model.grasp import Contact, Grasp
from ..model.links import is_link_site
from .soft_parameters import SOFT_KINDS, SOFT_UNITS, soft_names, soft_place_kwargs
from .task import Task

Array = NDArray[np.float64]

#: Parameter kinds, in the order they are applied.
KINDS: tuple[str, ...] = (
    "contact",
    "gain",
    "compliance",
    "mu",
    "squeeze",
    "rms_force",
    *SOFT_KINDS,
)
#: Largest number of contact placements cached per process.
GEOMETRY_CACHE_SIZE = 4096
#: IK tolerance used to place moved contacts [m] (as :meth:`Grasp.from_contact_points`).
IK_TOL = 1e-10
#: A moved contact point closer than this to the base one keeps the base grasp [m].
SAME_POINT_TOL = 1e-12

_UNITS = {"gain": "N·m/rad", "compliance": "m/N", "squeeze": "N", "rms_force": "N", "mu": "1"}
_UNITS.update(SOFT_UNITS)
#: Parameter kinds that set the size of the internal force (one measure each).
_SIZES = ("squeeze", "rms_force")


@dataclass(frozen=True)
class Parameter:
    """One parsed parameter name.

    Attributes:
        name: the name as given (used as the column name in results).
        kind: ``"gain"``, ``"contact"``, ``"compliance"``, ``"mu"``, ``"squeeze"`` or
            ``"rms_force"``.
        scope: ``"all"``, ``"finger"`` or ``"joint"`` (``"finger"`` for contacts).
        target: the finger or joint name (None for ``"all"``).
        index: the surface-parameter index (contacts only).
        unit: unit of the value.
    """

    name: str
    kind: str
    scope: str
    target: str | None = None
    index: int | None = None
    unit: str = ""

    @property
    def key(self) -> tuple[str, str, str | None, int | None]:
        """What the parameter sets (two names with the same key are duplicates)."""
        kind = "size" if self.kind in _SIZES else self.kind  # two measures, one quantity
        return (kind, self.scope, self.target, self.index)


def valid_names(grasp: Grasp) -> list[str]:
    """Every parameter name the grasp accepts (contact parameters by name).

    Args:
        grasp: the base grasp.

    Returns:
        Names in the scheme of the module docstring.
    """
    out = ["gain"]
    out += [f"gain.{f}" for f in grasp.fingers]
    out += [f"gain.{j}" for j in grasp.hand.joint_names]
    for f in grasp.fingers:
        if is_link_site(grasp.hand.finger(f)):  # a link contact stays on its link
            continue
        out += [f"contact.{f}.{p}" for p in _continuous_params(grasp)]
    out += ["compliance", *(f"compliance.{f}" for f in grasp.fingers)]
    out += ["squeeze", "rms_force", "mu", *(f"mu.{f}" for f in grasp.fingers)]
    return out + soft_names(grasp)


def _continuous_params(grasp: Grasp) -> tuple[str, ...]:
    names = grasp.shape.param_names
    return tuple(p for p in names if p != "face")  # a box face is discrete


def parse_parameter(grasp: Grasp, name: str) -> Parameter:
    """Parse a parameter name for a grasp.

    Args:
        grasp: the base grasp.
        name: a name in the scheme of the module docstring.

    Raises:
        UnknownNameError: the name does not exist for this grasp (the message lists the
            valid names).
        InputError: a name that is not a string, or a discrete surface parameter (a box
            face).
    """
    if not isinstance(name, str) or not name:
        raise InputError("params", f"expected a parameter name, got {name!r}")
    fingers = list(grasp.fingers)
    joints = list(grasp.hand.joint_names)
    head, _, rest = name.partition(".")
    if head in _SIZES and not rest:
        return Parameter(name, head, "all", unit=_UNITS[head])
    if head in SOFT_KINDS and name in soft_names(grasp):  # soft-finger pads
        return Parameter(name, head, "finger" if rest else "all", rest or None, unit=_UNITS[head])
    if head in ("gain", "compliance", "mu"):
        unit = _UNITS[head]
        if not rest:
            return Parameter(name, head, "all", unit=unit)
        if rest in fingers:
            return Parameter(name, head, "finger", rest, unit=unit)
        if head == "gain" and rest in joints:
            return Parameter(name, head, "joint", rest, unit=unit)
    if head == "contact" and rest:
        for finger in sorted(fingers, key=len, reverse=True):  # longest match first
            if rest.startswith(finger + ".") and is_link_site(grasp.hand.finger(finger)):
                raise InputError(
                    "params",
                    f"{name}: a contact on a link (issue 15) keeps its point on the link; "
                    "sweep the fingertip contacts, gains, compliance, mu or squeeze",
                )
            if rest.startswith(finger + "."):
                return _contact_parameter(grasp, name, finger, rest[len(finger) + 1 :])
    raise UnknownNameError("params", name, valid_names(grasp), what="parameter")


def _contact_parameter(grasp: Grasp, name: str, finger: str, param: str) -> Parameter:
    shape = grasp.shape
    names = shape.param_names
    if param in names:
        index = names.index(param)
    elif param.isdigit() and int(param) < len(names):
        index = int(param)
    else:
        valid = [f"contact.{finger}.{p}" for p in _continuous_params(grasp)]
        raise UnknownNameError("params", name, valid, what="contact parameter")
    if names[index] == "face":
        raise InputError(
            "params",
            f"{name}: a box face is discrete and cannot be swept; sweep u and v on a face",
        )
    unit = "rad" if names[index] in ("angle", "azimuth", "elevation") else "m"
    return Parameter(name, "contact", "finger", finger, index, unit)


# --------------------------------------------------------------------------- building
def _rms(phi: Array) -> float:
    """Size of stacked contact forces ``‖φ‖/√n`` [N], phi shape (n, 3)."""
    return float(np.linalg.norm(phi) / math.sqrt(phi.shape[0]))


def _mean_normal(phi: Array) -> float:
    """Mean normal force of contact forces ``phi`` [N], shape (n, 3) (contact components)."""
    return float(np.mean(phi[:, 2]))


#: The two measures of an internal force's size, by parameter kind.
_MEASURES = {"squeeze": _mean_normal, "rms_force": _rms}


def _preloads(grasp: Grasp) -> Array:
    """Preloads of the contacts, shape (n, 3) [N] (contact components)."""
    return np.array([c.preload for c in grasp.contacts])


def _embed(grasp: Grasp, flat: Array) -> Array:
    """Stacked analysed components (n m,) → full (n, 3) contact components."""
    comp = list(grasp.space.contact_components)
    m = len(comp)
    out = np.zeros((grasp.n_contacts, 3))
    out[:, comp] = np.asarray(flat, dtype=float).reshape(grasp.n_contacts, m)
    return out


def _stacked(grasp: Grasp, phi: Array) -> Array:
    """(n, 3) contact components → stacked analysed components (n m,)."""
    comp = list(grasp.space.contact_components)
    return np.asarray(phi[:, comp].ravel())


def _normal_push(grasp: Grasp) -> Array:
    """Equal normal pushes projected onto null(G), stacked (n m,) (zero if none)."""
    m = grasp.space.n_components
    push = np.zeros((grasp.n_contacts, m))
    push[:, -1] = 1.0
    basis = _force_basis(grasp)
    return np.asarray(basis @ (basis.T @ push.ravel()))


def _force_basis(grasp: Grasp) -> Array:
    """null(G) of the contact forces, shape (n m, k).

    With soft-finger pads: the null space of the force columns (the point contacts'
    map), internal forces without pad moments (the moments are set by :meth:`_finish`).
    """
    if not grasp.has_soft_contacts:
        return grasp.internal_force_basis()
    g = grasp_map(grasp.contact_points(), grasp.contact_frames(), grasp.pose.position, grasp.space)
    return internal_force_basis(g)


def reaim_internal_force(base: Grasp, moved: Grasp) -> Array:
    """The base internal force re-aimed into the moved grasp's null(G), same size.

    Args:
        base: the grasp whose internal force is kept (as world forces per contact).
        moved: the same contacts at new points (its own preload is ignored).

    Returns:
        Preloads in the moved grasp's contact components, shape (n, 3) [N]: the base
        world forces expressed in the new contact frames, projected onto null(G) and
        scaled to the base ``‖φ₀‖/√n``. Zero when the base has no internal force.

    Raises:
        InternalForceError: the projection vanishes or pulls on the contacts (no
            internal force like the base one exists there).
    """
    phi_base = _preloads(base)
    size = _rms(phi_base)
    if size == 0.0:
        return np.zeros((moved.n_contacts, 3))
    world = np.einsum("kij,kj->ki", base.contact_frames(), phi_base)
    local = np.einsum("kji,kj->ki", moved.contact_frames(), world)  # Rᵀ f
    basis = _force_basis(moved)
    flat = basis @ (basis.T @ _stacked(moved, local))
    phi = _embed(moved, flat)
    m = moved.space.n_components
    mean_normal = float(np.mean(flat.reshape(moved.n_contacts, m)[:, -1]))
    if _rms(phi) <= 1e-9 * size or mean_normal <= 0.0:
        raise InternalForceError(
            "squeeze",
            "the base internal force has no squeezing counterpart at the moved contacts "
            "(its projection onto null(G) vanishes or pulls); move the contacts less",
        )
    return phi * (size / _rms(phi))


@dataclass(frozen=True)
class _Geometry:
    """A cached contact placement: the grasp, or the error building it raised."""

    grasp: Grasp | None
    error: Exception | None


class Parameterisation:
    """Builds grasps from the values of named parameters (see the module docstring).

    Picklable (the cache is not pickled); call :meth:`apply` with a vector or the
    instance itself with a dict (the build function of :func:`pingrasp.design.sweep.sweep`).

    Args:
        base: the base grasp (values not given keep its values).
        names: parameter names, e.g. ``["gain", "contact.finger1_tip.angle"]``.

    Attributes:
        base: the base grasp.
        names: the names, in order.
        parameters: the parsed names, in order.

    Raises:
        UnknownNameError: an unknown name (the message lists the valid ones).
        InputError: no name, or two names setting the same quantity.
    """

    def __init__(self, base: Grasp, names: Sequence[str]) -> None:
        if isinstance(names, str):
            names = [names]
        names = list(names)
        if not names:
            raise InputError("params", "expected at least one parameter name")
        params = [parse_parameter(base, n) for n in names]
        seen: dict[tuple[Any, ...], str] = {}
        for p in params:
            if p.key in seen:
                raise InputError(
                    "params", f"'{p.name}' and '{seen[p.key]}' set the same quantity; give one"
                )
            seen[p.key] = p.name
        self.base = base
        self.names: tuple[str, ...] = tuple(names)
        self.parameters: tuple[Parameter, ...] = tuple(params)
        self._cache: OrderedDict[tuple[float, ...], _Geometry] = OrderedDict()

    # pickling: the cache stays in its process (the hand pickles without its meshes)
    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["_cache"] = OrderedDict()
        return state

    def __repr__(self) -> str:
        return f"Parameterisation({self.base.name!r}, {list(self.names)!r})"

    @property
    def size(self) -> int:
        """Number of parameters."""
        return len(self.names)

    def base_values(self) -> Array:
        """The base grasp's value of each parameter, shape (p,).

        NaN where the base grasp has no single value (e.g. ``gain`` when its joints have
        different gains).
        """
        base = self.base
        out = np.full(self.size, np.nan)
        fingers = list(base.fingers)
        for i, p in enumerate(self.parameters):
            if p.kind == "contact":
                c = base.contacts[fingers.index(str(p.target))]
                out[i] = float(base.shape.surface_params(c.point)[int(p.index or 0)])
            elif p.kind == "squeeze":
                out[i] = _mean_normal(_preloads(base))
            elif p.kind == "rms_force":
                out[i] = _rms(_preloads(base))
            elif p.kind == "gain":
                idx = self._gain_indices(p)
                out[i] = _single(base.gains[idx])
            elif p.kind == "compliance":
                comp = list(base.space.contact_components)
                cs = [base.contacts[k].compliance[comp] for k in self._contact_indices(p)]
                out[i] = _single(np.concatenate(cs))
            elif p.kind in SOFT_KINDS:
                cons = [base.contacts[k] for k in self._contact_indices(p)]
                out[i] = _single(np.array([getattr(c, p.kind) for c in cons if c.model == "soft"]))
            else:  # mu
                out[i] = _single(np.array([base.contacts[k].mu for k in self._contact_indices(p)]))
        return out

    def __call__(self, params: Mapping[str, Any]) -> Grasp:
        """The grasp for a dict of values (every name, and only those).

        Raises:
            UnknownNameError: a key that is not one of :attr:`names`.
            InputError: a missing name, or see :meth:`apply`.
        """
        for key in params:
            if key not in self.names:
                raise UnknownNameError("params", str(key), self.names, what="parameter")
        missing = [n for n in self.names if n not in params]
        if missing:
            raise InputError("params", f"no value for {missing}")
        return self.apply([params[n] for n in self.names])

    def apply(self, values: ArrayLike) -> Grasp:
        """The grasp for the given parameter values (in :attr:`names` order).

        Args:
            values: one value per parameter, shape (p,), in the units of each.

        Raises:
            IKError: a moved contact cannot be reached.
            InternalForceError: no internal force of the requested size stays in the
                cones.
            InputError: a value out of range (a gain <= 0, a compliance < 0, ...; the
                message names the field), wrong number of values.
            ContactError: the placed fingertips do not touch the object.
        """
        try:
            v = np.asarray(values, dtype=float)
        except (TypeError, ValueError):
            raise InputError("values", f"expected {self.size} numbers, got {values!r}") from None
        if v.shape != (self.size,):
            raise InputError("values", f"expected {self.size} values {self.names}, got {v.shape}")
        if not np.all(np.isfinite(v)):
            bad = [n for n, x in zip(self.names, v, strict=True) if not math.isfinite(x)]
            raise InputError("values", f"values must be finite, got NaN or inf for {bad}")
        grasp = self._geometry(v)
        return self._finish(grasp, v)

    # ---------------------------------------------------------------- steps
    def _gain_indices(self, p: Parameter) -> list[int]:
        hand = self.base.hand
        if p.scope == "all":
            return list(range(hand.nv))
        if p.scope == "finger":
            return list(hand.finger(str(p.target)).v_indices)
        return [hand.joint_names.index(str(p.target))]

    def _contact_indices(self, p: Parameter) -> list[int]:
        if p.scope == "all":
            return list(range(self.base.n_contacts))
        return [list(self.base.fingers).index(str(p.target))]

    def _geometry(self, v: Array) -> Grasp:
        """The grasp with the contacts moved (cached by the contact values)."""
        idx = [i for i, p in enumerate(self.parameters) if p.kind == "contact"]
        if not idx:
            return self.base
        key = tuple(float(v[i]) for i in idx)
        hit = self._cache.get(key)
        if hit is None:
            try:
                hit = _Geometry(self._place(v), None)
            except (InputError, IKError, DegenerateGraspError) as exc:
                hit = _Geometry(None, exc)
            self._cache[key] = hit
            if len(self._cache) > GEOMETRY_CACHE_SIZE:
                self._cache.popitem(last=False)
        else:
            self._cache.move_to_end(key)
        if hit.error is not None:
            raise hit.error.with_traceback(None)  # cached: no growing traceback
        if hit.grasp is None:  # pragma: no cover - one of the two is set
            raise InputError("values", "internal error: empty geometry cache entry")
        return hit.grasp

    def _place(self, v: Array) -> Grasp:
        base = self.base
        hand, shape, pose = base.hand, base.shape, base.pose
        params = {c.finger: shape.surface_params(c.point) for c in base.contacts}
        moved: set[str] = set()
        for p, x in zip(self.parameters, v, strict=True):
            if p.kind == "contact":
                name = str(p.target)
                params[name] = params[name].copy()
                params[name][int(p.index or 0)] = float(x)
                moved.add(name)
        targets: dict[str, Array] = {}
        changed = False
        for c in base.contacts:
            finger = hand.finger(c.finger)
            if c.finger in moved:
                p_o, n_o = shape.surface_point(params[c.finger])
                if np.linalg.norm(p_o - c.point) > SAME_POINT_TOL:
                    changed = True
                centre = pose.transform_point(p_o - finger.tip_radius * np.asarray(n_o))
            else:
                centre = hand.tip_center(base.q, finger)  # keeps its point
            targets[c.finger] = centre
        if not changed:
            return base
        q = hand.solve_ik(targets, base.q, tol=IK_TOL)
        comp = list(base.space.contact_components)
        kwargs: dict[str, Any] = dict(
            gains=np.asarray(base.gains),
            mu=[c.mu for c in base.contacts],
            compliance=np.array([c.compliance[comp] for c in base.contacts]),
            planar=base.space.is_planar,
            mass=base.mass,
            base_load=np.asarray(base.base_load),
            cone=base.cone,
            name=base.name,
            effort=base.effort,  # issue 15: the torque-limit overrides travel along
        )
        if not base.space.is_planar:
            kwargs["object_dofs"] = base.space.object_dofs
        links = base.link_points()  # contacts on links keep their points (issue 15)
        if links:
            kwargs["link_points"] = links
        kwargs.update(soft_place_kwargs(base))  # soft pads keep their model (none: {})
        grasp = Grasp.from_configuration(hand, q, shape, pose, list(base.fingers), **kwargs)
        phi = reaim_internal_force(base, grasp)
        return _with_contacts(grasp, phi=phi)

    def _finish(self, grasp: Grasp, v: Array) -> Grasp:
        """Gains, compliance, μ and squeeze on top of the placed grasp."""
        if grasp.has_soft_contacts:  # with the pads' moments and torsional parameters
            return self._finish_soft(grasp, v)
        n = grasp.n_contacts
        comp = list(grasp.space.contact_components)
        gains = np.array(grasp.gains, dtype=float)
        cs = np.array([c.compliance for c in grasp.contacts])
        mu = np.array([c.mu for c in grasp.contacts])
        phi = _preloads(grasp)
        size: tuple[str, float] | None = None  # (measure, value)
        order = {"all": 0, "finger": 1, "joint": 2}
        ranked = sorted(zip(self.parameters, v, strict=True), key=lambda pv: order[pv[0].scope])
        for p, x in ranked:
            if p.kind == "gain":
                gains[self._gain_indices(p)] = x
            elif p.kind == "compliance":
                for k in self._contact_indices(p):
                    cs[k, comp] = x
            elif p.kind == "mu":
                mu[self._contact_indices(p)] = x
            elif p.kind in _SIZES:
                if not (x >= 0):
                    raise InputError(p.kind, f"expected a size >= 0 N, got {x:g}")
                size = (p.kind, float(x))
        if size is not None:
            phi = self._sized(grasp, phi, *size)
        if not any(p.kind in ("gain", "compliance", "mu", *_SIZES) for p in self.parameters):
            return grasp
        m = grasp.space.n_components
        margins = friction_margin(_stacked(grasp, phi).reshape(n, m), mu, grasp.cone)
        if np.any(margins < 0.0) and _rms(phi) > 0.0:
            draft = _with_contacts(grasp, phi=np.zeros((n, 3)), compliance=cs, mu=mu)
            phi = _corrected(draft, phi, keep=size[0] if size is not None else "rms_force")
        return _with_contacts(grasp, phi=phi, compliance=cs, mu=mu, gains=gains)

    def _finish_soft(self, grasp: Grasp, v: Array) -> Grasp:
        """:meth:`_finish` for a grasp with soft-finger pads (docs/model.md).

        The pads' moments scale with their forces (``squeeze``, ``rms_force``); the
        correction into the cones chooses forces and moments together (the elliptic cones).
        """
        comp = list(grasp.space.contact_components)
        gains = np.array(grasp.gains, dtype=float)
        cs = np.array([c.compliance for c in grasp.contacts])
        mu = np.array([c.mu for c in grasp.contacts])
        soft = {kind: np.array([getattr(c, kind) for c in grasp.contacts]) for kind in SOFT_KINDS}
        phi = _preloads(grasp)
        moments = np.array([c.preload_moment for c in grasp.contacts])
        size: tuple[str, float] | None = None
        order = {"all": 0, "finger": 1, "joint": 2}
        ranked = sorted(zip(self.parameters, v, strict=True), key=lambda pv: order[pv[0].scope])
        for p, x in ranked:
            if p.kind == "gain":
                gains[self._gain_indices(p)] = x
            elif p.kind == "compliance":
                for k in self._contact_indices(p):
                    cs[k, comp] = x
            elif p.kind == "mu":
                mu[self._contact_indices(p)] = x
            elif p.kind in SOFT_KINDS:
                for k in self._contact_indices(p):
                    if grasp.contacts[k].model == "soft":
                        soft[p.kind][k] = x
            elif p.kind in _SIZES:
                if not (x >= 0):
                    raise InputError(p.kind, f"expected a size >= 0 N, got {x:g}")
                size = (p.kind, float(x))
        if size is not None:
            of = _MEASURES[size[0]]
            before = of(phi)
            phi = self._sized(grasp, phi, *size)
            moments = moments * (of(phi) / before) if before > 0.0 else np.zeros_like(moments)
        contacts = []
        for k, c in enumerate(grasp.contacts):
            changes: dict[str, Any] = {"preload": np.zeros(3), "preload_moment": 0.0}
            changes.update(compliance=cs[k], mu=float(mu[k]))
            if c.model == "soft":
                changes.update({kind: float(soft[kind][k]) for kind in SOFT_KINDS})
            contacts.append(dataclasses.replace(c, **changes))
        draft = grasp.replace(contacts=contacts, gains=gains)
        stacked = np.concatenate(
            [np.append(phi[k], moments[k]) if c.model == "soft" else phi[k]
             for k, c in enumerate(draft.contacts)]
        )  # fmt: skip
        if np.any(draft.cone_margins(stacked) < 0.0) and _rms(phi) > 0.0:
            from ..model.authoring import internal_forces

            keep = size[0] if size is not None else "rms_force"
            force = internal_forces(draft, _mean_normal(phi))
            scale = 1.0 if keep == "squeeze" else _rms(phi) / _rms(force.phi)
            phi = force.phi * scale
            moments = (np.zeros_like(moments) if force.moments is None else force.moments) * scale
        final = [
            dataclasses.replace(c, preload=phi[k], preload_moment=float(moments[k]))
            if c.model == "soft"
            else dataclasses.replace(c, preload=phi[k])
            for k, c in enumerate(draft.contacts)
        ]
        return draft.replace(contacts=final)

    @staticmethod
    def _sized(grasp: Grasp, phi: Array, measure: str, size: float) -> Array:
        """``phi`` scaled to ``size`` [N] in ``measure`` (``squeeze`` or ``rms_force``)."""
        of = _MEASURES[measure]
        if size == 0.0:
            return np.zeros_like(phi)
        current = of(phi)
        if current > 0.0:
            return phi * (size / current)
        flat = _normal_push(grasp)
        out = _embed(grasp, flat)
        if _rms(out) <= 1e-12 or of(out) <= 0.0:
            raise InternalForceError(
                measure, "no internal force pushes on every contact for this contact set"
            )
        return out * (size / of(out))


def _corrected(grasp: Grasp, phi: Array, keep: str = "rms_force") -> Array:
    """``phi`` moved into the cones (authoring's correction), shape (n, 3).

    The corrected force keeps the size of ``phi`` in the measure ``keep``: its RMS contact
    force (``"rms_force"``) or its mean normal force (``"squeeze"``, which the correction
    keeps by construction).
    """
    from ..model.authoring import internal_forces

    m = grasp.space.n_components
    mean_normal = float(np.mean(_stacked(grasp, phi).reshape(grasp.n_contacts, m)[:, -1]))
    if mean_normal <= 0.0:
        raise InternalForceError("preload", "the internal force pulls on the contacts")
    force = internal_forces(grasp, mean_normal)
    out = _embed(grasp, force.phi.ravel())
    if keep == "squeeze":
        return out
    return out * (_rms(phi) / _rms(out))


def _with_contacts(
    grasp: Grasp,
    *,
    phi: Array | None = None,
    compliance: Array | None = None,
    mu: Array | None = None,
    gains: Array | None = None,
) -> Grasp:
    contacts: list[Contact] = []
    for k, c in enumerate(grasp.contacts):
        changes: dict[str, Any] = {}
        if phi is not None:
            changes["preload"] = phi[k]
        if compliance is not None:
            changes["compliance"] = compliance[k]
        if mu is not None:
            changes["mu"] = float(mu[k])
        # a contact with the same values is the same contact (a gain sweep keeps them all,
        # and Grasp.replace then only checks the gains, issue 12)
        same = all(_same_bits(getattr(c, name), v) for name, v in changes.items())
        contacts.append(c if same else dataclasses.replace(c, **changes))
    if gains is not None:
        return grasp.replace(contacts=contacts, gains=gains)
    return grasp.replace(contacts=contacts)


def _same_bits(a: ArrayLike, b: ArrayLike) -> bool:
    """Same shape and the same float64 bits (0.0 and -0.0 differ)."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return x.shape == y.shape and x.tobytes() == y.tobytes()


def _single(values: Array) -> float:
    vals = np.asarray(values, dtype=float)
    return float(vals[0]) if vals.size and np.all(vals == vals[0]) else float("nan")


def task_base_load(task: Task) -> Array:
    """The task's weight ``m g`` as a base load: a world wrench (f, m), shape (6,) [N]."""
    w = np.zeros(6)
    weight = task.weight()
    w[: weight.shape[0]] = weight
    return w


@dataclass(frozen=True)
class WithBaseLoad:
    """A build function whose grasps carry a given base load (a task's weight).

    Picklable when ``build`` is.

    Attributes:
        build: parameters (dict) → grasp.
        base_load: world wrench (f, m) [N, N·m], shape (6,).
        mass: object mass [kg].
    """

    build: Any
    base_load: tuple[float, ...]
    mass: float

    def __call__(self, params: Mapping[str, Any]) -> Grasp:
        """The built grasp with :attr:`base_load` and :attr:`mass`."""
        grasp: Grasp = self.build(params)
        return grasp.replace(base_load=np.asarray(self.base_load, dtype=float), mass=self.mass)
