"""The exact model with rolling fingertips (docs/model.md, "Rolling fingertips").

A contact whose fingertip is a sphere of radius ``r > 0`` (``Contact.tip_radius``, with
``Contact.rolling``, rigid in shear) rolls without slipping on the object: the contact
point is where the sphere touches the surface (the surface point nearest to the sphere
centre ``p(q)``, :func:`pingrasp.model.contact_kinematics.sphere_contact`), the contact frame
follows it and the contact force acts there. With ``y = Rᵀ (p − o)`` the centre in the
object frame and ``d(y)`` its distance from the surface, the normal equation is
``r − d(y) = cs_n (φ_n − φ₀n)`` (holonomic) and the tangential one
``s = cs_t (φ_t − φ₀t)`` with ``s`` the slip:

- in the plane, on a circle of radius R (disc, sphere, cylinder), exactly
  ``s = s_a − (R + r) Δa − r (Δθ_o − Δθ_f)`` (the arc lengths on both bodies), a
  Lagrangian model whose tangential force is ``φ_t κ t`` through the centre plus the
  couple ``r φ_t e_z`` (the force at the touching point);
- otherwise (3D: non-holonomic) every state holds an *anchor*, the material points in
  contact at the state its step started from:
  ``s = s_a + T_aᵀ (P_a(q) − C_a(X) − G)``, ``G = ½ (Δθ_f × u_f − Δθ_o × u_o)`` the
  trapezoidal rule of the rate at which rolling parts the anchored pair
  (:func:`rolling_drift`; without it a tip spinning about the normal made the anchored
  slip err by ``O(h²)`` per step, ``O(h)`` over a path), exact to ``O(h³)`` per step, and
  the contact force is ``λ = F(n) φ`` at the current touching
  point in the current frame (the reaction of the no-slip condition there); the residual
  is then not a gradient and its exact tangent not symmetric.

:meth:`RollingModel.retract` moves the anchor to the state a step starts from. Contacts
that do not roll keep the grasp's anchor for ever: the fixed-point model exactly. The
tangent carries, besides the fixed-point terms, the curvature term
``φ_n uᵀ (∂n/∂p) u``, ``u = δp − δo − δθ × (p − o)``, the turning of the frame with the
normal and the joint derivatives of the couples; all are checked by finite differences
(tests/test_rolling.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..exceptions import InputError
from ..model.contact import contact_frame
from ..model.contact_kinematics import (
    SphereContacts,
    _cross,
    contact_frames,
    contact_frames_and_derivatives,
    frame_derivative,
    frame_derivatives,
    skew_stack,
    sphere_contact,
    sphere_contacts,
)
from ..model.grasp import Grasp
from ..model.objects import Cylinder, Disc, Sphere
from ..model.spatial import skew
from .model import EquilibriumModel, Evaluation, State

Array = NDArray[np.float64]

_EZ = np.array([0.0, 0.0, 1.0])


def _log3_stack(rot: Array) -> Array:
    """Rotation vectors ``log(R_k)`` of stacked rotations (k, 3, 3), shape (k, 3).

    (Pinocchio's ``log3`` row by row: on a few rotations cheaper than stacked NumPy.)
    """
    out = np.empty((rot.shape[0], 3))
    for i, r in enumerate(rot):
        out[i] = pin.log3(r)
    return out


def _jlog3_left_stack(rot: Array) -> Array:
    """Inverse left Jacobians ``J_l⁻¹(log R_k)`` of SO(3), shape (k, 3, 3).

    ``log(exp(δ) R) = log R + J_l⁻¹ δ + O(δ²)``; ``J_l⁻¹(a) = J_r⁻¹(a)ᵀ``, the transpose
    of Pinocchio's ``Jlog3``.
    """
    out = np.empty((rot.shape[0], 3, 3))
    for i, r in enumerate(rot):
        out[i] = pin.Jlog3(r).T
    return out


def rolling_drift(rel_tip: Array, rel_object: Array, u_tip: Array, u_object: Array) -> Array:
    """Second-order estimate of how far rolling parts the anchored material points [m].

    Rolling without slipping from the anchor (docs/model.md, "Rolling fingertips"), the
    anchored tip point ``P_a`` and object point ``C_a`` part at the rate
    ``ω_f × (P_a − c) − ω_o × (C_a − c)`` (c the current touching point); the trapezoidal
    rule over the step (the rate is 0 at its start) gives
    ``G = ½ (Δθ_f × u_f − Δθ_o × u_o)``, ``u_f = P_a − c``, ``u_o = C_a − c``, ``Δθ`` the
    rotation vectors of the tip and the object from the anchor (world axes), exact to
    ``O(h³)`` in a step of length h.

    Args:
        rel_tip: ``Δθ_f`` of each contact, shape (r, 3).
        rel_object: ``Δθ_o``, shape (3,) or (r, 3).
        u_tip: ``P_a − c``, world [m], shape (r, 3).
        u_object: ``C_a − c``, world [m], shape (r, 3).

    Returns:
        ``G``, shape (r, 3) [m].
    """
    d_tip = skew_stack(rel_tip) @ u_tip[:, :, None]
    d_obj = skew_stack(rel_object) @ u_object[:, :, None]
    return np.asarray(0.5 * (d_tip - d_obj)[:, :, 0])


@dataclass(frozen=True)
class RollingAnchor:
    """The material points in contact where a continuation step starts.

    Attributes:
        tip_points: the tip's material contact points in the tip frames [m], shape (n, 3).
        object_points: the object's material contact points in the object frame [m], (n, 3).
        frames: contact frames ``(t1, t2, n)`` there, object axes, shape (n, 3, 3).
        slip: tangential deflection of the tip springs there [m], shape (n, m − 1).
        rotation: the object's rotation there, shape (3, 3).
        tip_rotations: the tip frames' rotations there, shape (n, 3, 3).
    """

    tip_points: Array
    object_points: Array
    frames: Array
    slip: Array
    rotation: Array
    tip_rotations: Array


@dataclass(frozen=True)
class RollingState(State):
    """A :class:`State` with the anchor its rolling constraints refer to.

    Attributes:
        anchor: the anchor (see :class:`RollingAnchor`).
    """

    anchor: RollingAnchor | None = None


def rolls(grasp: Grasp) -> list[bool]:
    """Which contacts roll: a tip sphere (``r > 0``), ``rolling`` set, rigid in shear.

    A tip compliant in shear (``cs_t > 0``) keeps the fixed-point model: its contact patch
    sticks to the object while the tip shears, which this model does not describe
    (docs/model.md, "Rolling fingertips").
    """
    tang = list(grasp.space.contact_components)[:-1]
    return [
        bool(c.rolling and c.tip_radius > 0 and not np.any(np.asarray(c.compliance)[tang] > 0))
        for c in grasp.contacts
    ]


def uses_rolling(grasp: Grasp) -> bool:
    """True when some contact of ``grasp`` rolls (see :func:`rolls`)."""
    return any(rolls(grasp))


def rolling_notes(grasp: Grasp) -> dict[str, list[str]]:
    """Solver diagnostics for a grasp with tip spheres (empty without any).

    Returns:
        ``rolling_contacts``: the fingers whose tips roll; ``kept_fixed_compliant_in_shear``:
        those whose tip sphere is kept at a fixed point because it is compliant in shear.
    """
    spheres = [c for c in grasp.contacts if c.rolling and c.tip_radius > 0]
    if not spheres:
        return {}
    flags = rolls(grasp)
    return {
        "rolling_contacts": [c.finger for c, f in zip(grasp.contacts, flags, strict=True) if f],
        "kept_fixed_compliant_in_shear": [
            c.finger
            for c, f in zip(grasp.contacts, flags, strict=True)
            if c.rolling and c.tip_radius > 0 and not f
        ],
    }


def make_model(grasp: Grasp) -> EquilibriumModel:
    """The exact model of ``grasp``: :class:`RollingModel` when a tip rolls, else the base.

    Soft-finger contacts (never on rolling tips): :class:`pingrasp.stability.soft.SoftModel`.
    """
    if grasp.has_soft_contacts:
        from .soft import SoftModel  # (soft.py does not import this module)

        if uses_rolling(grasp):
            rolling = [c.finger for c, f in zip(grasp.contacts, rolls(grasp), strict=True) if f]
            raise InputError(
                f"contacts[{rolling[0]}].rolling",
                "a grasp with soft-finger contacts keeps every contact at a fixed point "
                "(the soft model has no rolling tips); set rolling = false",
            )
        return SoftModel(grasp)
    return RollingModel(grasp) if uses_rolling(grasp) else EquilibriumModel(grasp)


#: Entries of each cache of :class:`RollingModel` (the last results, newest first).
_CACHE_SIZE = 4


def _remember(cache: list, key: object, value: object) -> None:
    """Put ``(key, value)`` first in ``cache``, keeping the newest ``_CACHE_SIZE``."""
    cache.insert(0, (key, value))
    del cache[_CACHE_SIZE:]


class _Geometry(NamedTuple):
    """Where the rolling tips touch the object at one state (r rolling contacts).

    Attributes:
        rotf: tip-frame rotations of every contact, shape (n, 3, 3).
        trans: tip-frame origins [m], shape (n, 3).
        jac: tip-frame Jacobians (linear; angular), world axes, shape (n, 6, nv).
        pn: sphere centres of the rolling tips, world [m], shape (r, 3).
        jn: their linear-velocity Jacobians, shape (r, 3, nv).
        y: the centres in the object frame [m], shape (r, 3).
        sc: the touching points (object frame), see :func:`sphere_contacts`.
        normal: the normals there, world, shape (r, 3).
        frames: the contact frames there, object axes, shape (r, 3, 3).
        frame_grad: their derivatives by the normal (object axes; 3D only, else None),
            see :func:`frame_derivatives`, shape (r, 3, 3, 3).
    """

    rotf: Array
    trans: Array
    jac: Array
    pn: Array
    jn: Array
    y: Array
    sc: SphereContacts
    normal: Array
    frames: Array
    frame_grad: Array | None


class RollingModel(EquilibriumModel):
    """Residual, tangent, stability and energy of a grasp with rolling fingertips.

    Args:
        grasp: the grasp at rest.
        roll_all: treat every contact as rolling, point tips included (``r = 0``: the
            contact point then follows the finger point; used to check the limit r → 0).
    """

    def __init__(self, grasp: Grasp, roll_all: bool = False) -> None:
        self.shape = grasp.shape
        self.radius = np.array([c.tip_radius for c in grasp.contacts], dtype=float)
        self.rolls = np.array(rolls(grasp), dtype=bool) | roll_all
        hand = grasp.hand
        frames_w = grasp.contact_frames()
        centres = []
        for k, c in enumerate(grasp.contacts):
            finger = hand.finger(c.finger)
            oMf = hand.frame_placement(grasp.q, finger.tip_frame_id)
            point_w = oMf.act(np.asarray(c.local_point, dtype=float))
            centres.append(oMf.actInv(point_w - c.tip_radius * frames_w[k][:, 2]))
        self.centres = np.array(centres)  # sphere centres in the tip frames (n, 3)
        # in the plane, rolling on a circle is holonomic: the exact slip function is used
        self.planar_exact = (
            grasp.space.is_planar
            and isinstance(grasp.shape, Disc | Sphere | Cylinder)
            and not hand.has_coupling
        )
        self._circle_radius = float(getattr(grasp.shape, "radius", 0.0))
        #: the states carry history (the anchors) unless every rolling contact is planar
        #: exact: the continuation then corrects every point to the final tolerance
        self.path_dependent = bool(np.any(self.rolls)) and not self.planar_exact
        self._roll_idx = np.flatnonzero(self.rolls)
        self._n_roll = int(self._roll_idx.size)
        #: selects the rolling contacts: a slice when every contact rolls (views, no
        #: copies; the same numbers), else their indices
        self._roll_sel: slice | NDArray[np.intp] = (
            slice(None) if self._n_roll == len(self.rolls) else self._roll_idx
        )
        # the last few results (a path alternates between a few states: the anchor of the
        # corrector, the point it found, the points of an event location)
        self._kin_cache: list[tuple[bytes, tuple[Array, Array, Array]]] = []
        self._geo_cache: list[tuple[bytes, _Geometry]] = []
        self._reanchor_cache: list[tuple[State, RollingState]] = []
        self._anchor_cache: RollingAnchor | None = None
        super().__init__(grasp)

    # ------------------------------------------------------------ states
    def _tip_rotations(self, q: Array) -> Array:
        return np.array(
            [self.hand.frame_placement(q, f.tip_frame_id).rotation for f in self.fingers]
        )

    def _grasp_anchor(self) -> RollingAnchor:
        return RollingAnchor(
            tip_points=np.array(self.local_points, dtype=float),
            object_points=np.asarray(self.points_o, dtype=float).copy(),
            frames=np.asarray(self.frames_o, dtype=float).copy(),
            slip=np.zeros((self.n, self.m - 1)),
            rotation=np.asarray(self.grasp.pose.rotation, dtype=float).copy(),
            tip_rotations=self._tip_rotations(self.q0),
        )

    def initial_state(self) -> RollingState:
        """The grasp at rest, anchored at its contacts."""
        base = super().initial_state()
        return RollingState(base.q, base.position, base.rotation, base.phi, self._grasp_anchor())

    def _anchor_of(self, state: State) -> RollingAnchor:
        anchor = getattr(state, "anchor", None)
        if anchor is not None:
            return anchor
        if self._anchor_cache is None:  # (never mutated: every user copies what it changes)
            self._anchor_cache = self._grasp_anchor()
        return self._anchor_cache

    def _current_reference(self, state: State) -> tuple[Array, Array, Array]:
        """Contact points, frames and world contact forces at ``state`` (contact by contact).

        The check of :meth:`_current` (tests/test_fast_assembly.py).

        Returns:
            The contact points in the object frame (n, 3) [m] (the touching points for
            rolling contacts), the frames in object axes (n, 3, 3) and the world contact
            forces (n, 3) [N].
        """
        anchor = self._anchor_of(state)
        rot = state.rotation
        points = anchor.object_points.copy()
        frames = anchor.frames.copy()
        lam = np.empty((self.n, 3))
        for k in range(self.n):
            if not self.rolls[k]:
                lam[k] = (rot @ anchor.frames[k])[:, self.comp] @ state.phi[k]
                continue
            p = self.hand.point_position(state.q, self.fingers[k], self.centres[k])
            y = rot.T @ (p - state.position)
            sc = sphere_contact(self.shape, y)
            n_w = rot @ sc.normal
            points[k] = sc.point
            frames[k] = self._frame_o(n_w, rot)
            if self.planar_exact:  # φ_t along κ t, κ = (R + r) / ρ (1 when touching)
                kappa = (self._circle_radius + self.radius[k]) / float(np.hypot(y[0], y[1]))
                tang = kappa * np.cross([0.0, 0.0, 1.0], n_w)
                lam[k] = tang * state.phi[k, 0] + n_w * state.phi[k, -1]
            else:
                lam[k] = (rot @ frames[k])[:, self.comp] @ state.phi[k]
        return points, frames, lam

    def _frame_o(self, normal_w: Array, rotation: Array) -> Array:
        """Contact frame (object axes) for a world normal, with the grasp's convention."""
        if self.space.is_planar:  # t = Rz(+90°) n in the world plane, t2 = +z world
            return np.asarray(rotation.T @ contact_frame(normal_w))
        return contact_frame(rotation.T @ normal_w)

    def contact_forces_reference(self, state: State) -> Array:
        """:meth:`contact_forces` contact by contact (its check)."""
        _, frames, lam = self._current_reference(state)
        out = np.empty((self.n, self.m))
        for k in range(self.n):
            out[k] = (state.rotation @ frames[k][:, self.comp]).T @ lam[k]
        return out

    def reanchor_reference(self, state: State) -> RollingState:
        """:meth:`reanchor` contact by contact (its check): the state at its touching points.

        The multipliers are kept (they are components in the current contact frame); the
        slip there is carried over (the exact one in the plane, the anchored increment
        added in 3D).
        """
        anchor = self._anchor_of(state)
        points, frames, _ = self._current_reference(state)
        tips = anchor.tip_points.copy()
        slip = anchor.slip.copy()
        rot, o = state.rotation, state.position
        for k in map(int, np.flatnonzero(self.rolls)):
            finger = self.fingers[k]
            oMf = self.hand.frame_placement(state.q, finger.tip_frame_id)
            centre = oMf.act(self.centres[k])
            n_w = rot @ frames[k][:, 2]
            tips[k] = oMf.actInv(centre + self.radius[k] * n_w)
            if self.planar_exact:
                y = rot.T @ (centre - o)
                slip[k, 0] = self._planar_slip(state, anchor, k, y, oMf.rotation)
            else:
                ta = (rot @ anchor.frames[k][:, self.comp])[:, :-1]
                big_p = oMf.act(anchor.tip_points[k])
                big_c = o + rot @ anchor.object_points[k]
                c = centre + self.radius[k] * n_w
                d_f = pin.log3(oMf.rotation @ anchor.tip_rotations[k].T)
                d_o = pin.log3(rot @ anchor.rotation.T)
                drift = 0.5 * (np.cross(d_f, big_p - c) - np.cross(d_o, big_c - c))
                slip[k] = anchor.slip[k] + ta.T @ (big_p - big_c - drift)
        keep = ~self.rolls
        frames[keep] = anchor.frames[keep]
        points[keep] = anchor.object_points[keep]
        new = RollingAnchor(tips, points, frames, slip, rot.copy(), self._tip_rotations(state.q))
        return RollingState(state.q, state.position, state.rotation, state.phi.copy(), new)

    def anchored_at(self, state: State) -> RollingState:
        """``state`` (e.g. rebuilt from a result) anchored at its own touching points.

        The slip there is the one its forces imply, ``Cs_t (φ_t − φ₀_t)`` (0 for rigid
        tips): the residual then checks the equilibrium without the path's history.
        """
        anchored = self.reanchor(RollingState(state.q, state.position, state.rotation, state.phi))
        anchor = anchored.anchor
        if anchor is None:  # pragma: no cover - reanchor always sets one
            return anchored
        slip = self.cs[:, :-1] * (state.phi[:, :-1] - self.phi0[:, :-1])
        slip[~self.rolls] = anchor.slip[~self.rolls]
        fixed = RollingAnchor(
            anchor.tip_points,
            anchor.object_points,
            anchor.frames,
            slip,
            anchor.rotation,
            anchor.tip_rotations,
        )
        return RollingState(state.q, state.position, state.rotation, state.phi.copy(), fixed)

    def retract(self, state: State, dz: Array) -> RollingState:
        """The state moved by ``dz = (ξ, dq, dφ)`` from ``state``, anchored at ``state``."""
        start = self.reanchor(state)
        xi = self.B @ dz[self.slices[0]]
        return RollingState(
            q=pin.integrate(self.hand.model, start.q, dz[self.slices[1]]),
            position=start.position + xi[:3],
            rotation=pin.exp3(xi[3:]) @ start.rotation,
            phi=start.phi + dz[self.slices[2]].reshape(self.n, self.m),
            anchor=start.anchor,
        )

    # ------------------------------------------------------------ residual
    def _joint_hessian(
        self, q: Array, k: int, jv: Array, jw: Array, local: Array, lam: Array
    ) -> Array:
        """``∂(Jvᵀ λ)/∂q`` for a constant world force λ on a point of finger k's tip."""
        if self.coupled:
            return self.hand.contact_hessian_term(q, self.fingers[k], local, lam)
        m1 = jv.T @ skew(lam) @ jw
        return np.asarray(np.where(self.anc_t, m1, m1.T))

    def torque_hessian(self, q: Array, k: int, jw: Array, tau: Array) -> Array:
        """``∂(J_wᵀ τ)/∂q`` for a constant world couple τ on finger k's tip, (nv, nv).

        Each joint axis is turned by the joints before it: the entry (i, j) is
        ``τ·(w_j × w_i)`` when joint j is before joint i, else 0 (0 in the plane, where
        every axis is +z); with coupled joints over every joint, then ``Sᵀ H S``.
        """
        if not self.coupled:
            m1 = jw.T @ skew(tau) @ jw  # m1[i, j] = τ·(w_j × w_i)
            return np.asarray(np.where(self.anc_t, m1, 0.0))
        _, _, jw_full = self.hand.extended_point_jacobians(q, self.fingers[k], np.zeros(3))
        m1 = jw_full.T @ skew(tau) @ jw_full
        h = np.where(self.hand.extended_strict_ancestors().T, m1, 0.0)
        s = self.hand.coupling_matrix()
        return np.asarray(s.T @ h @ s)

    def _planar_slip(
        self, state: State, anchor: RollingAnchor, k: int, y: Array, tip_rot: Array
    ) -> float:
        """Exact planar slip ``s_a + S(z) − S(z_a)`` of contact k [m] (see the module doc)."""
        rc = self._circle_radius
        a = float(np.arctan2(y[1], y[0]))
        c_a = anchor.object_points[k]
        da = float(np.angle(np.exp(1j * (a - np.arctan2(c_a[1], c_a[0])))))
        rel_o = state.rotation @ anchor.rotation.T
        rel_f = tip_rot @ anchor.tip_rotations[k].T
        d_o = float(np.arctan2(rel_o[1, 0], rel_o[0, 0]))
        d_f = float(np.arctan2(rel_f[1, 0], rel_f[0, 0]))
        return float(anchor.slip[k, 0] - (rc + self.radius[k]) * da - self.radius[k] * (d_o - d_f))

    def evaluate_reference(self, state: State, wrench: Array) -> Evaluation:
        """:meth:`evaluate` written contact by contact (the check of the stacked assembly)."""
        anchor = self._anchor_of(state)
        m, n, nv = self.m, self.n, self.nv
        sx, sq, sf = self.slices
        b_lin, b_rot = self.B[:3], self.B[3:]
        rot, o = state.rotation, state.position
        r = np.zeros(self.size)
        t = np.zeros((self.size, self.size))
        r[sq] = self.kq * self.joint_deflection(state)
        acc = _Accumulator(nv, n * m, np.asarray(wrench, dtype=float))
        points = np.empty((n, 3))
        for k in range(n):
            finger = self.fingers[k]
            f0 = k * m  # first force column of contact k (relative to the φ block)
            tcols = list(range(f0, f0 + m - 1))
            ncol = f0 + m - 1
            fa = rot @ anchor.frames[k][:, self.comp]  # anchored contact axes, world (3, m)
            phi_t, phi_n = state.phi[k, :-1], float(state.phi[k, -1])
            dphi = state.phi[k] - self.phi0[k]
            big_p, jp_a, jw = self.hand.point_jacobians(state.q, finger, anchor.tip_points[k])
            if not self.rolls[k]:  # the fixed-point model
                big_c = o + rot @ anchor.object_points[k]
                acc.force(
                    self,
                    state,
                    k,
                    big_p,
                    jp_a,
                    jw,
                    anchor.tip_points[k],
                    fa,
                    state.phi[k],
                    [*tcols, ncol],
                )
                gap = fa.T @ (big_p - big_c)
                rows = [sf.start + c for c in [*tcols, ncol]]
                r[rows] = gap - self.cs[k] * dphi
                t[rows, sq] = fa.T @ jp_a
                t[rows, sx] = fa.T @ (skew(big_p - o) @ b_rot - b_lin)
                points[k] = big_p
                continue
            pn, jn, _ = self.hand.point_jacobians(state.q, finger, self.centres[k])
            y = rot.T @ (pn - o)
            sc = sphere_contact(self.shape, y)
            normal = rot @ sc.normal
            dn = rot @ sc.normal_derivative @ rot.T  # ∂n/∂p, world
            points[k] = pn + self.radius[k] * normal
            arm_n = skew(pn - o)
            # normal row: r − d − cs_n (φ_n − φ₀n)
            row = sf.start + ncol
            r[row] = self.radius[k] - sc.distance - self.cs[k, -1] * dphi[-1]
            t[row, sq] = normal @ jn
            t[row, sx] = normal @ (arm_n @ b_rot - b_lin)
            rows = [sf.start + c for c in tcols]
            if self.planar_exact:
                # normal force φ_n along n(y) through the centre (the gradient of the row)
                acc.force(
                    self,
                    state,
                    k,
                    pn,
                    jn,
                    jw,
                    self.centres[k],
                    normal[:, None],
                    np.array([phi_n]),
                    [ncol],
                    phi_n * dn,
                )
                # tangential: φ_t along v = κ t through the centre, plus the couple r φ_t e_z
                rc = self._circle_radius
                rho = float(np.hypot(y[0], y[1]))
                tang = np.cross([0.0, 0.0, 1.0], normal)
                v = (rc + self.radius[k]) / rho * tang
                hess_a = np.zeros((3, 3))
                hess_a[:2, :2] = (
                    np.array(
                        [
                            [2 * y[0] * y[1], y[1] ** 2 - y[0] ** 2],
                            [y[1] ** 2 - y[0] ** 2, -2 * y[0] * y[1]],
                        ]
                    )
                    / rho**4
                )
                ha = (rc + self.radius[k]) * rot @ hess_a @ rot.T
                acc.force(
                    self,
                    state,
                    k,
                    pn,
                    jn,
                    jw,
                    self.centres[k],
                    v[:, None],
                    phi_t,
                    tcols,
                    -float(phi_t[0]) * ha,
                )
                ez = np.array([0.0, 0.0, 1.0])
                acc.couple(self, state.q, k, jw, self.radius[k] * ez, float(phi_t[0]), tcols[0])
                tip_rot = self.hand.frame_placement(state.q, finger.tip_frame_id).rotation
                r[rows[0]] = (
                    self._planar_slip(state, anchor, k, y, tip_rot) - self.cs[k, 0] * dphi[0]
                )
                t[rows[0], sq] = v @ jn + self.radius[k] * ez @ jw
                t[rows[0], sx] = v @ (arm_n @ b_rot - b_lin) - self.radius[k] * ez @ b_rot
                continue
            # 3D (non-holonomic): the force λ = F φ at the touching point c = p + r n, in
            # the current frame F(n) (d'Alembert: the reaction of the no-slip condition at
            # the current contact), i.e. λ through the centre plus the couple r n × λ; the
            # slip rows integrate the condition from the anchor
            frame_o = self._frame_o(normal, rot)
            fw = (rot @ frame_o)[:, self.comp]  # current contact axes, world (3, m)
            lam = fw @ state.phi[k]
            grad = (
                frame_derivative(rot.T @ normal)
                if not self.space.is_planar
                else frame_derivative(normal)
            )
            sphi = np.zeros(3)
            sphi[self.comp] = state.phi[k]
            g_o = np.einsum("acj,c->aj", grad, sphi)
            if self.space.is_planar:  # the frame is built in world axes
                h_lam = g_o @ dn
            else:
                h_lam = rot @ g_o @ rot.T @ dn
            acc.force(
                self, state, k, pn, jn, jw, self.centres[k], fw, state.phi[k], [*tcols, ncol], h_lam
            )
            acc.torque(
                self,
                state,
                k,
                pn,
                jn,
                jw,
                self.radius[k],
                normal,
                dn,
                lam,
                h_lam,
                fw,
                [*tcols, ncol],
            )
            ta = (rot @ anchor.frames[k][:, self.comp])[:, :-1]  # anchored tangent axes
            big_c = o + rot @ anchor.object_points[k]
            # the rolling drift G = ½ (Δθ_f × u_f − Δθ_o × u_o) (see rolling_drift)
            c = points[k]
            u_f, u_o = big_p - c, big_c - c
            rot_f = self.hand.frame_placement(state.q, finger.tip_frame_id).rotation
            d_f = pin.log3(rot_f @ anchor.tip_rotations[k].T)
            d_o = pin.log3(rot @ anchor.rotation.T)
            drift = 0.5 * (np.cross(d_f, u_f) - np.cross(d_o, u_o))
            jl_f = pin.Jlog3(rot_f @ anchor.tip_rotations[k].T).T  # J_l⁻¹(Δθ_f)
            jl_o = pin.Jlog3(rot @ anchor.rotation.T).T
            rdn = self.radius[k] * dn
            dc_dq = (np.eye(3) + rdn) @ jn  # the touching point c = p + r n
            dc_do = -rdn
            dc_dth = rdn @ arm_n - self.radius[k] * skew(normal)
            dg_dq = 0.5 * (-skew(u_f) @ jl_f @ jw + skew(d_f) @ (jp_a - dc_dq) + skew(d_o) @ dc_dq)
            dg_do = 0.5 * (-skew(d_f) @ dc_do - skew(d_o) @ (np.eye(3) - dc_do))
            dg_dth = 0.5 * (
                -skew(d_f) @ dc_dth + skew(u_o) @ jl_o - skew(d_o) @ (-skew(big_c - o) - dc_dth)
            )
            r[rows] = anchor.slip[k] + ta.T @ (big_p - big_c - drift) - self.cs[k, :-1] * dphi[:-1]
            t[rows, sq] = ta.T @ (jp_a - dg_dq)
            t[rows, sx] = ta.T @ (
                (skew(big_p - o) - dg_dth - skew(drift)) @ b_rot - (b_lin + dg_do @ b_lin)
            )
        t[sq, sq] = self._kq_diag + acc.hq
        r[sq] += acc.rq
        t[sq, sx] = acc.tqx @ self.B
        t[sq, sf] = acc.tqf
        r[sx] = -self.B.T @ np.concatenate([acc.f, acc.m])
        t[sx, sx] = -self.B.T @ acc.txx @ self.B
        t[sx, sq] = -self.B.T @ acc.txq
        t[sx, sf] = -self.B.T @ acc.txf
        t[sf, sf] = self._neg_cs_diag
        self._pin_inactive(r, t)
        return Evaluation(r=r, T=t, points=points)

    # ------------------------------------------------------------ stacked (fast) variants
    def _tip_kinematics(self, q: Array) -> tuple[Array, Array, Array]:
        """Tip-frame rotations (n, 3, 3), origins (n, 3) [m] and Jacobians (n, 6, nv) at q.

        One forward pass (Pinocchio's joint Jacobians), then each tip frame's
        ``LOCAL_WORLD_ALIGNED`` Jacobian, as :meth:`Hand.point_jacobians` does; cached for
        the last few configurations (a Newton iterate is evaluated, then its events).
        """
        key = q.tobytes()
        for cached_key, cached in self._kin_cache:
            if cached_key == key:
                return cached
        hand = self.hand
        hand._update(q)
        model, data = hand.model, hand.data
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        jac = np.empty((self.n, 6, self.nv))
        rot = np.empty((self.n, 3, 3))
        trans = np.empty((self.n, 3))
        for k, fid in enumerate(self._fids):
            jac[k] = pin.getFrameJacobian(model, data, fid, lwa)
            placement = data.oMf[fid]
            rot[k] = placement.rotation
            trans[k] = placement.translation
        out = (rot, trans, jac)
        _remember(self._kin_cache, key, out)
        return out

    @staticmethod
    def _points(rot: Array, trans: Array, jac: Array, local: Array) -> tuple[Array, Array]:
        """World points (k, 3) fixed on tip frames at ``local`` (k, 3), their Jv (k, 3, nv).

        ``v_p = v_f + ω × arm = v_f − [arm]× ω`` with ``arm = R local`` (as
        :meth:`Hand.point_jacobians`).
        """
        arm = (rot @ local[:, :, None])[:, :, 0]
        jv = jac[:, :3, :] - skew_stack(arm) @ jac[:, 3:, :]
        return trans + arm, jv

    def _geometry(self, state: State) -> _Geometry:
        """Where the rolling tips touch the object at ``state`` (cached by value)."""
        q, o, rot = state.q, state.position, state.rotation
        # (the shape's identity too: a test swaps the shape of a built model)
        key = q.tobytes() + o.tobytes() + rot.tobytes() + id(self.shape).to_bytes(8, "little")
        for cached_key, cached_geo in self._geo_cache:
            if cached_key == key:
                return cached_geo
        rotf, trans, jac = self._tip_kinematics(q)
        ridx = self._roll_sel
        pn, jn = self._points(rotf[ridx], trans[ridx], jac[ridx], self.centres[ridx])
        y = (pn - o) @ rot  # centres in the object frame, Rᵀ (p − o)
        sc = sphere_contacts(self.shape, y)
        normal = sc.normal @ rot.T  # world
        grad = None
        if self.space.is_planar:  # t = Rz(+90°) n in the world plane, t2 = +z world
            frames = rot.T[None] @ contact_frames(normal)
        else:  # (the frame derivatives too: every 3D evaluation needs them)
            frames, grad = contact_frames_and_derivatives(normal @ rot)
        geo = _Geometry(rotf, trans, jac, pn, jn, y, sc, normal, frames, grad)
        _remember(self._geo_cache, key, geo)
        return geo

    def _current(self, state: State, forces: bool = True) -> tuple[Array, Array, Array | None]:
        """Contact points, frames and world contact forces at ``state``.

        Returns:
            The contact points in the object frame (n, 3) [m] (the touching points for
            rolling contacts), the frames in object axes (n, 3, 3) and the world contact
            forces (n, 3) [N] (None unless ``forces``). Stacked over the contacts;
            :meth:`_current_reference` is the contact-by-contact original.
        """
        anchor = self._anchor_of(state)
        rot = state.rotation
        points = anchor.object_points.copy()
        frames = anchor.frames.copy()
        lam = None
        if forces:
            lam = ((rot @ anchor.frames)[:, :, self.comp] @ state.phi[:, :, None])[:, :, 0]
        ridx = self._roll_sel
        if self._n_roll:
            geo = self._geometry(state)
            points[ridx] = geo.sc.point
            frames[ridx] = geo.frames
            phi = state.phi[ridx]
            if (
                lam is not None and self.planar_exact
            ):  # φ_t along κ t, κ = (R + r) / ρ (1 when touching)
                kappa = (self._circle_radius + self.radius[ridx]) / np.hypot(
                    geo.y[:, 0], geo.y[:, 1]
                )
                tang = kappa[:, None] * _cross(_EZ[None], geo.normal)
                lam[ridx] = tang * phi[:, :1] + geo.normal * phi[:, -1:]
            elif lam is not None:
                lam[ridx] = ((rot @ geo.frames)[:, :, self.comp] @ phi[:, :, None])[:, :, 0]
        return points, frames, lam

    def contact_forces(self, state: State) -> Array:
        """Contact forces in the current contact frames [N], shape (n, m).

        The force of a contact is ``λ = F φ`` with ``F`` the orthonormal axes of its frame
        (anchored or current), so its components are ``φ`` itself, except on the exact
        planar rolling model, whose tangential force is ``κ φ_t`` (see :meth:`_current`);
        :meth:`contact_forces_reference` computes ``Fᵀ λ`` contact by contact.
        """
        if not (self.planar_exact and self._roll_idx.size):
            return state.phi
        _, frames, lam = self._current(state)
        assert lam is not None
        fw = (state.rotation @ frames)[:, :, self.comp]  # (n, 3, m)
        return np.asarray((lam[:, None, :] @ fw)[:, 0, :])

    def _planar_slips(
        self,
        state: State,
        anchor: RollingAnchor,
        ridx: slice | NDArray[np.intp],
        y: Array,
        rotf: Array,
    ) -> Array:
        """:meth:`_planar_slip` of the rolling contacts ``ridx`` [m], shape (r,)."""
        rc = self._circle_radius
        r = self.radius[ridx]
        a = np.arctan2(y[:, 1], y[:, 0])
        c_a = anchor.object_points[ridx]
        da = np.angle(np.exp(1j * (a - np.arctan2(c_a[:, 1], c_a[:, 0]))))
        rel_o = state.rotation @ anchor.rotation.T
        rel_f = rotf @ anchor.tip_rotations[ridx].transpose(0, 2, 1)
        d_o = float(np.arctan2(rel_o[1, 0], rel_o[0, 0]))
        d_f = np.arctan2(rel_f[:, 1, 0], rel_f[:, 0, 0])
        return np.asarray(anchor.slip[ridx, 0] - (rc + r) * da - r * (d_o - d_f))

    def reanchor(self, state: State) -> RollingState:
        """The same physical state, anchored at its own touching points.

        The multipliers are kept (they are components in the current contact frame); the
        slip there is carried over (the exact one in the plane, the anchored increment
        added in 3D). Stacked over the contacts (:meth:`reanchor_reference`: contact by
        contact); the last results are cached for the same state objects (a corrector
        retracts from one anchor many times).
        """
        for cached_state, anchored in self._reanchor_cache:
            if cached_state is state:
                return anchored
        anchor = self._anchor_of(state)
        points, frames, _ = self._current(state, forces=False)
        tips = anchor.tip_points.copy()
        slip = anchor.slip.copy()
        rot, o = state.rotation, state.position
        rotf, trans, jac = self._tip_kinematics(state.q)
        ridx = self._roll_sel
        if self._n_roll:
            geo = self._geometry(state)
            n_w = frames[ridx][:, :, 2] @ rot.T
            rf = rotf[ridx]
            world = geo.pn + self.radius[ridx, None] * n_w - trans[ridx]
            tips[ridx] = (rf.transpose(0, 2, 1) @ world[:, :, None])[:, :, 0]
            if self.planar_exact:
                slip[ridx, 0] = self._planar_slips(state, anchor, ridx, geo.y, rf)
            else:
                ta = (rot @ anchor.frames[ridx])[:, :, self.comp][:, :, :-1]
                big_p, _ = self._points(rf, trans[ridx], jac[ridx], anchor.tip_points[ridx])
                big_c = o + anchor.object_points[ridx] @ rot.T
                c = geo.pn + self.radius[ridx, None] * n_w
                af = _log3_stack(rf @ anchor.tip_rotations[ridx].transpose(0, 2, 1))
                ao = _log3_stack((rot @ anchor.rotation.T)[None])[0]
                gap = big_p - big_c - rolling_drift(af, ao, big_p - c, big_c - c)
                slip[ridx] = anchor.slip[ridx] + (gap[:, None, :] @ ta)[:, 0, :]
        keep = ~self.rolls
        frames[keep] = anchor.frames[keep]
        points[keep] = anchor.object_points[keep]
        new = RollingAnchor(tips, points, frames, slip, rot.copy(), rotf.copy())
        out = RollingState(state.q, state.position, state.rotation, state.phi.copy(), new)
        _remember(self._reanchor_cache, state, out)
        return out

    def evaluate(self, state: State, wrench: Array) -> Evaluation:
        """Residual and tangent at ``state`` (anchor fixed) under the world wrench (6,).

        Stacked over the contacts (:meth:`evaluate_reference` is the contact-by-contact
        original, its check). Every contact applies one force ``λ_k = D_k φ_k`` at a tip
        point ``x_k`` (the anchored material point of a fixed contact, the sphere centre
        of a rolling one) with direction derivative ``Hλ_k`` (0 for a fixed contact), see
        :class:`_Accumulator`; rolling contacts add a couple on the tip (``r φ_t e_z`` in
        the plane, ``r n × λ`` in 3D). Two forces at one point with the same Jacobian add
        exactly, so the planar normal and tangential forces are one.
        """
        anchor = self._anchor_of(state)
        m, n, nv = self.m, self.n, self.nv
        sx, sq, sf = self.slices
        b_lin, b_rot = self.B[:3], self.B[3:]
        rot, o = state.rotation, state.position
        phi = state.phi
        rotf, trans, jac = self._tip_kinematics(state.q)
        jw = jac[:, 3:, :]
        big_p, jp_a = self._points(rotf, trans, jac, anchor.tip_points)
        fa = (rot @ anchor.frames)[:, :, self.comp]  # anchored contact axes, world (n, 3, m)
        fat = fa.transpose(0, 2, 1)
        big_c = o + anchor.object_points @ rot.T
        dphi = phi - self.phi0
        # constraint rows, fixed-point form (the rolling rows are replaced below)
        rows = (fat @ (big_p - big_c)[:, :, None])[:, :, 0] - self.cs * dphi
        tq_rows = fat @ jp_a  # (n, m, nv)
        tx_rows = fat @ (skew_stack(big_p - o) @ b_rot - b_lin)  # (n, m, mo)
        # the force of each contact: at x (Jacobian jx), directions D, derivative Hλ
        x, jx, dirs = big_p.copy(), jp_a.copy(), fa.copy()
        h = np.zeros((n, 3, 3))
        local = anchor.tip_points.copy()  # x in the tip frame (coupled joint Hessians)
        points = big_p.copy()
        ridx = self._roll_sel
        couple: tuple[Array, Array | None, Array | None, Array | None, Array] | None = None
        if self._n_roll:
            geo = self._geometry(state)
            pn, jn, normal = geo.pn, geo.jn, geo.normal
            radius = self.radius[ridx]
            dn = rot @ geo.sc.normal_derivative @ rot.T  # ∂n/∂p, world
            points[ridx] = pn + radius[:, None] * normal
            s_po = skew_stack(pn - o)  # [p − o]×
            arm_x = s_po @ b_rot - b_lin  # (r, 3, mo)
            # normal row: r − d − cs_n (φ_n − φ₀n)
            rows[ridx, -1] = radius - geo.sc.distance - self.cs[ridx, -1] * dphi[ridx, -1]
            tq_rows[ridx, -1] = (normal[:, None, :] @ jn)[:, 0, :]
            tx_rows[ridx, -1] = (normal[:, None, :] @ arm_x)[:, 0, :]
            x[ridx], jx[ridx], local[ridx] = pn, jn, self.centres[ridx]
            phi_r = phi[ridx]
            if self.planar_exact:
                # φ_n along n(y) and φ_t along v = κ t through the centre, plus r φ_t e_z
                rc = self._circle_radius
                yy = geo.y
                rho = np.hypot(yy[:, 0], yy[:, 1])
                v = ((rc + radius) / rho)[:, None] * _cross(_EZ[None], normal)
                hess_a = np.zeros((self._n_roll, 3, 3))
                xy, d2 = 2 * yy[:, 0] * yy[:, 1], yy[:, 1] ** 2 - yy[:, 0] ** 2
                rho4 = rho**4
                hess_a[:, 0, 0], hess_a[:, 0, 1] = xy / rho4, d2 / rho4
                hess_a[:, 1, 0], hess_a[:, 1, 1] = d2 / rho4, -xy / rho4
                ha = (rc + radius)[:, None, None] * (rot @ hess_a @ rot.T)
                dirs[ridx] = np.stack([v, normal], axis=2)
                h[ridx] = phi_r[:, -1, None, None] * dn - phi_r[:, 0, None, None] * ha
                arm = np.zeros((self._n_roll, 3, m))
                arm[:, 2, 0] = radius
                couple = (radius[:, None] * _EZ[None] * phi_r[:, :1], None, None, None, arm)
                slip = self._planar_slips(state, anchor, ridx, yy, rotf[ridx])
                rows[ridx, 0] = slip - self.cs[ridx, 0] * dphi[ridx, 0]
                tq_rows[ridx, 0] = (v[:, None, :] @ jn)[:, 0, :] + radius[:, None] * jw[ridx, 2]
                tx_rows[ridx, 0] = (v[:, None, :] @ arm_x)[:, 0, :] - radius[:, None] * b_rot[2]
            else:
                # 3D (non-holonomic): λ = F(n) φ at the touching point c = p + r n, i.e.
                # λ through the centre plus the couple r n × λ; the slip rows integrate the
                # no-slip condition from the anchor (the fixed-point rows plus the slip)
                fw = (rot @ geo.frames)[:, :, self.comp]  # current contact axes, world
                lam_r = (fw @ phi_r[:, :, None])[:, :, 0]
                grad = geo.frame_grad
                if grad is None:  # planar: the frame is built in world axes
                    grad = frame_derivatives(normal)
                sphi = np.zeros((self._n_roll, 3))
                sphi[:, self.comp] = phi_r
                g_o = np.einsum("kacj,kc->kaj", grad, sphi)
                h_lam = g_o @ dn if self.space.is_planar else rot @ g_o @ rot.T @ dn
                dirs[ridx], h[ridx] = fw, h_lam
                # the couple τ = r n × λ and its derivatives (see _Accumulator.torque)
                lxn = _cross(lam_r, normal)  # λ × n = −(n × λ) exactly
                tau = radius[:, None] * -lxn
                s_n = skew_stack(normal)
                rad3 = radius[:, None, None]
                mw = rad3 * (-skew_stack(lam_r) @ dn + s_n @ h_lam)
                dth = mw @ s_po + rad3 * skew_stack(lxn)
                dfc = rad3 * s_n @ fw
                couple = (tau, mw @ jn, -mw, dth, dfc)
                rows[ridx, :-1] += anchor.slip[ridx]
                # minus the rolling drift G of the anchored pair (second order, see
                # rolling_drift) and its derivatives: δΔθ = J_l⁻¹(Δθ) δθ, δc = δp + r δn
                c = points[ridx]
                big_cr = big_c[ridx]
                uf, uo = big_p[ridx] - c, big_cr - c
                rel_f = rotf[ridx] @ anchor.tip_rotations[ridx].transpose(0, 2, 1)
                rel_o = (rot @ anchor.rotation.T)[None]
                af, ao = _log3_stack(rel_f), _log3_stack(rel_o)
                saf, sao, sd = skew_stack(af), skew_stack(ao), skew_stack(af - ao)
                g = 0.5 * ((saf @ uf[:, :, None]) - (sao @ uo[:, :, None]))[:, :, 0]
                tat = fat[ridx][:, :-1, :]  # anchored tangent axes (rows), (r, m − 1, 3)
                rows[ridx, :-1] -= (tat @ g[:, :, None])[:, :, 0]
                # ∂G/∂q = ½ (−[u_f]× J_l⁻¹ J_w + [Δθ_f]× J_Pa − [Δθ_f − Δθ_o]× ∂c/∂q),
                # ∂c/∂q = (I + r ∂n/∂p) J_p; ∂G/∂o = ½ ([Δθ_f − Δθ_o]× r ∂n/∂p − [Δθ_o]×);
                # ∂G/∂θ = ½ (−[Δθ_f − Δθ_o]× ∂c/∂θ + [u_o]× J_l⁻¹ + [Δθ_o]× [C_a − o]×)
                # (rows premultiplied by the anchored tangent axes, then −[G]× δθ of them)
                th = 0.5 * tat
                rdn = radius[:, None, None] * dn
                a3 = (th @ sd) @ (np.eye(3) + rdn)
                a1 = th @ (-skew_stack(uf) @ _jlog3_left_stack(rel_f))
                tq_rows[ridx, :-1] -= a1 @ jw[ridx] + (th @ saf) @ jp_a[ridx] - a3 @ jn
                dc_dth = rdn @ s_po - rad3 * s_n
                b1 = th @ (sd @ rdn - sao)
                b2 = th @ (
                    -sd @ dc_dth
                    + skew_stack(uo) @ _jlog3_left_stack(rel_o)
                    + sao @ skew_stack(big_cr - o)
                ) + tat @ skew_stack(g)
                tx_rows[ridx, :-1] -= b1 @ b_lin + b2 @ b_rot
        lam = (dirs @ phi[:, :, None])[:, :, 0]  # (n, 3) world contact forces
        d = x - o
        sk = skew_stack(d)
        lx = skew_stack(lam)
        big_jx = jx.reshape(3 * n, nv)
        jxt = jx.transpose(0, 2, 1)
        rq = lam.ravel() @ big_jx
        if self.coupled:
            hq = np.zeros((nv, nv))
            for k in range(n):
                hq += self.hand.contact_hessian_term(state.q, self.fingers[k], local[k], lam[k])
        else:
            m1 = (jxt @ lx @ jw).sum(axis=0)
            hq = np.where(self.anc_t, m1, m1.T)
        hq = hq + (jxt @ h @ jx).sum(axis=0)
        a_th = -lx + h @ sk  # ∂λ/∂δθ (with the moving point), (n, 3, 3)
        b_th = -lx + sk @ h
        tqx = np.empty((nv, 6))
        tqx[:, :3] = -big_jx.T @ h.reshape(3 * n, 3)
        tqx[:, 3:] = big_jx.T @ a_th.reshape(3 * n, 3)
        tqf = (jxt @ dirs).transpose(1, 0, 2).reshape(nv, n * m)
        w = np.asarray(wrench, dtype=float)
        fm = np.concatenate([w[:3] + lam.sum(axis=0), w[3:] + _cross(d, lam).sum(axis=0)])
        txq = np.empty((6, nv))
        txq[:3] = h.transpose(1, 0, 2).reshape(3, 3 * n) @ big_jx
        txq[3:] = b_th.transpose(1, 0, 2).reshape(3, 3 * n) @ big_jx
        txx = np.empty((6, 6))
        txx[:3, :3] = -h.sum(axis=0)
        txx[:3, 3:] = a_th.sum(axis=0)
        txx[3:, :3] = -b_th.sum(axis=0)
        txx[3:, 3:] = (sk @ a_th).sum(axis=0)
        txf = np.empty((6, n * m))
        txf[:3] = dirs.transpose(1, 0, 2).reshape(3, n * m)
        txf[3:] = (sk @ dirs).transpose(1, 0, 2).reshape(3, n * m)
        if couple is not None:
            tau, dq, do, dth, dfc = couple
            nr = self._n_roll
            jw_r = jw[ridx]
            big_jw = jw_r.reshape(3 * nr, nv)
            rq = rq + tau.ravel() @ big_jw
            fm[3:] += tau.sum(axis=0)
            if self.coupled:
                for i, k in enumerate(map(int, self._roll_idx)):
                    hq += self.torque_hessian(state.q, k, jw[k], tau[i])
            else:  # entry (i, j): τ·(w_j × w_i) when joint j is before joint i
                m1 = (jw_r.transpose(0, 2, 1) @ skew_stack(tau) @ jw_r).sum(axis=0)
                hq += np.where(self.anc_t, m1, 0.0)
            if dq is not None and do is not None and dth is not None:
                hq += big_jw.T @ dq.reshape(3 * nr, nv)
                tqx[:, :3] += big_jw.T @ do.reshape(3 * nr, 3)
                tqx[:, 3:] += big_jw.T @ dth.reshape(3 * nr, 3)
                txq[3:] += dq.sum(axis=0)
                txx[3:, :3] += do.sum(axis=0)
                txx[3:, 3:] += dth.sum(axis=0)
            tqf.reshape(nv, n, m)[:, ridx, :] += (jw_r.transpose(0, 2, 1) @ dfc).transpose(1, 0, 2)
            txf[3:].reshape(3, n, m)[:, ridx, :] += dfc.transpose(1, 0, 2)
        r = np.empty(self.size)
        t = np.zeros((self.size, self.size))
        r[sq] = self.kq * self.joint_deflection(state) + rq
        t[sq, sq] = self._kq_diag + hq
        t[sq, sx] = tqx @ self.B
        t[sq, sf] = tqf
        r[sx] = -self.B.T @ fm
        t[sx, sx] = -self.B.T @ txx @ self.B
        t[sx, sq] = -self.B.T @ txq
        t[sx, sf] = -self.B.T @ txf
        r[sf] = rows.ravel()
        t[sf, sq] = tq_rows.reshape(n * m, nv)
        t[sf, sx] = tx_rows.reshape(n * m, self.mo)
        t[sf, sf] = self._neg_cs_diag
        self._pin_inactive(r, t)
        return Evaluation(r=r, T=t, points=points)


class _Accumulator:
    """Sums the joint and object equations of contact forces and their derivatives.

    A force ``λ = D φ`` (``D`` the world directions of some force columns) acts at a point
    ``x`` of a fingertip (Jacobian ``J``) and on the object at the same place. Its
    direction may depend on the tip centre relative to the object: ``δλ = −[λ]× δθ +
    Hλ u + D δφ`` with ``u = J_p δq − δo + [p − o]× δθ`` and ``Hλ`` given (0 for axes
    rotating with the object); then ``x`` is the centre p.
    """

    def __init__(self, nv: int, nf: int, wrench: Array) -> None:
        self.rq = np.zeros(nv)
        self.hq = np.zeros((nv, nv))
        self.tqx = np.zeros((nv, 6))  # ∂r_q/∂(δo, δθ)
        self.tqf = np.zeros((nv, nf))
        self.f = wrench[:3].copy()
        self.m = wrench[3:].copy()
        self.txx = np.zeros((6, 6))  # ∂(f; m)/∂(δo, δθ)
        self.txq = np.zeros((6, nv))
        self.txf = np.zeros((6, nf))

    def force(
        self,
        model: RollingModel,
        state: State,
        k: int,
        x: Array,
        jx: Array,
        jw: Array,
        local: Array,
        dirs: Array,
        phis: Array,
        cols: list[int],
        h_lam: Array | None = None,
    ) -> None:
        """Add the force ``dirs @ phis`` (force columns ``cols``) acting at ``x``.

        Args:
            model: the model (joint Hessians).
            state: the state.
            k: the contact.
            x: the point of the tip where the force acts, world [m], shape (3,).
            jx: its linear-velocity Jacobian, shape (3, nv).
            jw: the tip's angular-velocity Jacobian, shape (3, nv).
            local: ``x`` in the tip frame [m], shape (3,).
            dirs: world directions of the force columns, shape (3, c).
            phis: the force components, shape (c,) [N].
            cols: the force columns (in the φ block), length c.
            h_lam: ``Hλ`` (see the class doc), shape (3, 3); None: 0.
        """
        h_lam = np.zeros((3, 3)) if h_lam is None else h_lam
        lam = dirs @ phis
        o = state.position
        sk = skew(x - o)
        lx = skew(lam)
        self.rq += jx.T @ lam
        self.hq += model._joint_hessian(state.q, k, jx, jw, local, lam) + jx.T @ h_lam @ jx
        self.tqx[:, 3:] += -jx.T @ lx
        self.tqx[:, :3] += -jx.T @ h_lam
        self.tqx[:, 3:] += jx.T @ h_lam @ sk
        self.tqf[:, cols] += jx.T @ dirs
        self.f += lam
        self.m += np.cross(x - o, lam)
        self.txq[:3] += h_lam @ jx
        self.txq[3:] += -lx @ jx + sk @ h_lam @ jx
        self.txx[:3, :3] += -h_lam
        self.txx[:3, 3:] += -lx + h_lam @ sk
        self.txx[3:, :3] += lx - sk @ h_lam
        self.txx[3:, 3:] += -sk @ lx + sk @ h_lam @ sk
        self.txf[:3, cols] += dirs
        self.txf[3:, cols] += sk @ dirs

    def couple(
        self, model: RollingModel, q: Array, k: int, jw: Array, arm: Array, phi: float, col: int
    ) -> None:
        """Add a world-fixed couple ``φ · arm`` on the tip (reaction on the object)."""
        tau = phi * arm
        self.rq += jw.T @ tau
        # ∂(J_wᵀ τ)/∂q: each joint axis is turned by the joints before it (0 in the plane,
        # where every axis is +z)
        self.hq += model.torque_hessian(q, k, jw, tau)
        self.tqf[:, col] += jw.T @ arm
        self.m += tau
        self.txf[3:, col] += arm

    def torque(
        self,
        model: RollingModel,
        state: State,
        k: int,
        centre: Array,
        jp: Array,
        jw: Array,
        radius: float,
        normal: Array,
        dn: Array,
        lam: Array,
        h_lam: Array,
        dirs: Array,
        cols: list[int],
    ) -> None:
        """Add the couple ``τ = r n × λ`` of a force λ at ``p + r n`` moved to the centre p.

        ``δn = −[n]× δθ + (∂n/∂p) u`` and ``δλ = −[λ]× δθ + Hλ u + D δφ`` (class doc).
        """
        o = state.position
        tau = radius * np.cross(normal, lam)
        self.rq += jw.T @ tau
        self.m += tau
        self.hq += model.torque_hessian(state.q, k, jw, tau)
        mw = radius * (-skew(lam) @ dn + skew(normal) @ h_lam)  # ∂τ/∂u
        arm = skew(centre - o)
        dtau_dq = mw @ jp
        dtau_do = -mw
        dtau_dth = mw @ arm + radius * skew(np.cross(lam, normal))
        dtau_df = radius * skew(normal) @ dirs
        self.hq += jw.T @ dtau_dq
        self.tqx[:, :3] += jw.T @ dtau_do
        self.tqx[:, 3:] += jw.T @ dtau_dth
        self.tqf[:, cols] += jw.T @ dtau_df
        self.txq[3:] += dtau_dq
        self.txx[3:, :3] += dtau_do
        self.txx[3:, 3:] += dtau_dth
        self.txf[3:, cols] += dtau_df


def rolling_stiffness(grasp: Grasp) -> Array:
    """The first-order rolling stiffness at rest, ``ΔH = ∇²L_rolling − ∇²L_fixed``.

    The Hessian of the Lagrangian on the primal unknowns ``(X, q)`` (reduced object
    motions, then joints) at the grasp at rest with ``φ = φ₀``, rolling contacts minus the
    same contacts fixed on the tips: the part of the paper's ``Kj`` that the motion of the
    contact points over the surfaces adds (docs/model.md, "What each solver includes").

    Returns:
        Symmetric matrix, shape (mo + nv, mo + nv) [N/m, N, N·m/rad]; 0 without rolling.
    """
    fixed = EquilibriumModel(grasp)
    npr = fixed.mo + fixed.nv
    if not uses_rolling(grasp):
        return np.zeros((npr, npr))
    rolling = RollingModel(grasp)
    zero = np.zeros(6)
    t_roll = rolling.evaluate(rolling.initial_state(), zero).T[:npr, :npr]
    t_fix = fixed.evaluate(fixed.initial_state(), zero).T[:npr, :npr]
    diff = t_roll - t_fix
    return np.asarray(0.5 * (diff + diff.T))


def rolling_linear_solve(grasp: Grasp, wrenches: Array) -> tuple[Array, Array, Array]:
    """First-order response to reduced wrenches with the rolling stiffness (linear model).

    Solves ``[[ΔH + diag(0, Kq), Aᵀ], [A, −Cs]] (dX, dq, dφ) = (W, 0, 0)`` at rest, A the
    contact constraints (``−Gᵀ``, ``J_c``); with ``ΔH = 0`` this is the saddle-point system
    of the point model (:func:`pingrasp.model.stiffness.saddle_solve`).

    Args:
        grasp: the grasp.
        wrenches: reduced world wrenches, shape (k, mo).

    Returns:
        ``(dX, dq, dφ)``: shapes (k, mo), (k, nv), (k, n m).
    """
    model = EquilibriumModel(grasp)
    sx, sq, sf = model.slices
    npr = model.mo + model.nv
    tangent = model.evaluate(model.initial_state(), np.zeros(6)).T.copy()
    primal = np.zeros((npr, npr))
    primal[sq, sq] = np.diag(model.kq)
    tangent[:npr, :npr] = primal + rolling_stiffness(grasp)
    w = np.atleast_2d(np.asarray(wrenches, dtype=float))
    rhs = np.zeros((model.size, w.shape[0]))
    rhs[sx] = w.T
    sol = np.linalg.solve(tangent, rhs).T
    return np.asarray(sol[:, sx]), np.asarray(sol[:, sq]), np.asarray(sol[:, sf])
