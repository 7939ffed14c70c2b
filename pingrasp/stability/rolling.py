"""The exact model with rolling fingertips (docs/model.md, "Rolling fingertips").

A contact whose fingertip is a sphere of radius ``r > 0`` (``Contact.tip_radius``, with
``Contact.rolling``) rolls without slipping on the object: the contact point is where the
sphere touches the surface (the surface point nearest to the sphere centre ``p(q)``), the
contact frame follows it and the contact force acts there. The no-slip condition is a
constraint on velocities (non-holonomic in 3D), so the quasi-static path carries the
contact coordinates as state: every state holds an *anchor*, the pair of material points
(one on the tip, one on the object) in contact at the state it was reached from, with the
contact frame there and the tangential deflection of the tip spring there. Between the
anchor and the state the mixed Lagrangian of :mod:`pingrasp.stability.model` becomes

    L = ½ Δqᵀ Kq Δq − W·X
        + Σ_k [ φ_tᵀ (s_a + T_aᵀ (P_a(q) − C_a(X))) + φ_n (r − d(y(X, q)))
                − ½ (φ − φ₀)ᵀ Cs (φ − φ₀) ]

with ``T_a`` the anchor's tangent axes (rotating with the object), ``P_a`` and ``C_a`` the
anchored material points, ``y = Rᵀ (p − o)`` the sphere centre in the object frame and
``d`` its distance from the surface (:func:`pingrasp.contact_kinematics.sphere_contact`).
The normal part is exact (holonomic); the tangential part integrates the no-slip condition
step by step (the anchored points part by ``O(h³)`` per step of length h, so the path
converges as ``O(h²)``). :meth:`RollingModel.retract` moves the anchor to the state a
step starts from, keeping the world contact force. Contacts that do not roll (a point tip
or ``rolling = False``) keep one anchor, the grasp's: the fixed-point model exactly.

The tangent is exact: besides the fixed-point terms it carries the curvature term
``φ_n uᵀ (∂n/∂p) u``, ``u = δp − δo − δθ × (p − o)`` (the motion of the tip centre relative
to the object), from the second derivative of the distance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..contact import contact_frame, skew
from ..contact_kinematics import sphere_contact
from ..grasp import Grasp
from ..objects import Cylinder, Disc, Sphere
from .model import EquilibriumModel, Evaluation, State

Array = NDArray[np.float64]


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


def uses_rolling(grasp: Grasp) -> bool:
    """True when some contact of ``grasp`` has a rolling tip sphere (``r > 0``)."""
    return any(c.rolling and c.tip_radius > 0 for c in grasp.contacts)


def make_model(grasp: Grasp) -> EquilibriumModel:
    """The exact model of ``grasp``: :class:`RollingModel` when a tip rolls, else the base."""
    return RollingModel(grasp) if uses_rolling(grasp) else EquilibriumModel(grasp)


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
        self.rolls = np.array(
            [roll_all or (c.rolling and c.tip_radius > 0) for c in grasp.contacts], dtype=bool
        )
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
        return anchor if anchor is not None else self._grasp_anchor()

    def _current(self, state: State) -> tuple[Array, Array, Array, Array]:
        """Current contact points (object frame), frames (object axes), world forces, (n, 3)."""
        anchor = self._anchor_of(state)
        rot = state.rotation
        points = anchor.object_points.copy()
        frames = anchor.frames.copy()
        lam = np.empty((self.n, 3))
        for k in range(self.n):
            fa = rot @ anchor.frames[k][:, self.comp]
            if self.rolls[k]:
                p = self.hand.point_position(state.q, self.fingers[k], self.centres[k])
                sc = sphere_contact(self.shape, rot.T @ (p - state.position))
                n_w = rot @ sc.normal
                points[k] = sc.point
                frames[k] = self._frame_o(n_w, rot)
                if self.planar_exact:  # φ_t along κ t, κ = (R + r) / ρ (1 when touching)
                    y = rot.T @ (p - state.position)
                    kappa = (self._circle_radius + self.radius[k]) / float(np.hypot(y[0], y[1]))
                    tang = kappa * np.cross([0.0, 0.0, 1.0], n_w)
                    lam[k] = tang * state.phi[k, 0] + n_w * state.phi[k, -1]
                else:
                    lam[k] = fa[:, :-1] @ state.phi[k, :-1] + n_w * state.phi[k, -1]
            else:
                lam[k] = fa @ state.phi[k]
        return points, frames, lam, np.zeros(0)

    def _frame_o(self, normal_w: Array, rotation: Array) -> Array:
        """Contact frame (object axes) for a world normal, with the grasp's convention."""
        if self.space.is_planar:  # t = Rz(+90°) n in the world plane, t2 = +z world
            return np.asarray(rotation.T @ contact_frame(normal_w))
        return contact_frame(rotation.T @ normal_w)

    def contact_forces(self, state: State) -> Array:
        """Contact forces in the current contact frames [N], shape (n, m)."""
        _, frames, lam, _ = self._current(state)
        out = np.empty((self.n, self.m))
        for k in range(self.n):
            out[k] = (state.rotation @ frames[k][:, self.comp]).T @ lam[k]
        return out

    def reanchor(self, state: State) -> RollingState:
        """The same physical state, anchored at its own contact points.

        The world contact force is kept: its components are taken in the new frames, and
        the tangential spring deflection is the one that force implies.
        """
        anchor = self._anchor_of(state)
        points, frames, _, _ = self._current(state)
        phi = self.contact_forces(state)
        tips = anchor.tip_points.copy()
        slip = anchor.slip.copy()
        for k in np.flatnonzero(self.rolls):
            finger = self.fingers[k]
            oMf = self.hand.frame_placement(state.q, finger.tip_frame_id)
            centre = oMf.act(self.centres[k])
            n_w = state.rotation @ frames[k][:, 2]
            tips[k] = oMf.actInv(centre + self.radius[k] * n_w)
            if self.planar_exact:  # the exact (holonomic) slip, the same multipliers
                y = state.rotation.T @ (centre - state.position)
                slip[k, 0] = self._planar_slip(state, anchor, k, y, oMf.rotation)
                phi[k] = state.phi[k]
            else:
                slip[k] = self.cs[k, :-1] * (phi[k, :-1] - self.phi0[k, :-1])
        keep = ~self.rolls
        phi[keep] = state.phi[keep]
        frames[keep] = anchor.frames[keep]
        points[keep] = anchor.object_points[keep]
        new = RollingAnchor(
            tips, points, frames, slip, state.rotation.copy(), self._tip_rotations(state.q)
        )
        return RollingState(state.q, state.position, state.rotation, phi, new)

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
    def _joint_hessian(self, q: Array, k: int, jv: Array, jw: Array, local: Array, lam: Array) -> Array:
        """``∂(Jvᵀ λ)/∂q`` for a constant world force λ on a point of finger k's tip."""
        if self.coupled:
            return self.hand.contact_hessian_term(q, self.fingers[k], local, lam)
        m1 = jv.T @ skew(lam) @ jw
        return np.asarray(np.where(self.anc_t, m1, m1.T))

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

    def evaluate(self, state: State, wrench: Array) -> Evaluation:
        """Residual and tangent at ``state`` (anchor fixed) under the world wrench (6,)."""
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
                acc.force(self, state, k, big_p, jp_a, jw, anchor.tip_points[k], fa, state.phi[k], tcols + [ncol])
                gap = fa.T @ (big_p - big_c)
                rows = [sf.start + c for c in tcols + [ncol]]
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
            # normal: φ_n along n(y) through the centre; row r − d − cs_n (φ_n − φ₀n)
            acc.force(self, state, k, pn, jn, jw, self.centres[k], normal[:, None], np.array([phi_n]), [ncol], phi_n * dn)
            row = sf.start + ncol
            r[row] = self.radius[k] - sc.distance - self.cs[k, -1] * dphi[-1]
            t[row, sq] = normal @ jn
            t[row, sx] = normal @ (arm_n @ b_rot - b_lin)
            rows = [sf.start + c for c in tcols]
            if self.planar_exact:
                # tangential: φ_t along v = κ t through the centre, plus the couple r φ_t e_z
                rc = self._circle_radius
                rho = float(np.hypot(y[0], y[1]))
                tang = np.cross([0.0, 0.0, 1.0], normal)
                v = (rc + self.radius[k]) / rho * tang
                hess_a = np.zeros((3, 3))
                hess_a[:2, :2] = np.array(
                    [[2 * y[0] * y[1], y[1] ** 2 - y[0] ** 2], [y[1] ** 2 - y[0] ** 2, -2 * y[0] * y[1]]]
                ) / rho**4
                ha = (rc + self.radius[k]) * rot @ hess_a @ rot.T
                acc.force(self, state, k, pn, jn, jw, self.centres[k], v[:, None], phi_t, tcols, -float(phi_t[0]) * ha)
                ez = np.array([0.0, 0.0, 1.0])
                acc.couple(self, state.q, jw, self.radius[k] * ez, float(phi_t[0]), tcols[0])
                tip_rot = self.hand.frame_placement(state.q, finger.tip_frame_id).rotation
                r[rows[0]] = self._planar_slip(state, anchor, k, y, tip_rot) - self.cs[k, 0] * dphi[0]
                t[rows[0], sq] = v @ jn + self.radius[k] * ez @ jw
                t[rows[0], sx] = v @ (arm_n @ b_rot - b_lin) - self.radius[k] * ez @ b_rot
            else:
                # tangential: anchored material points, anchored axes (rotating with o)
                ta = fa[:, :-1]
                big_c = o + rot @ anchor.object_points[k]
                acc.force(self, state, k, big_p, jp_a, jw, anchor.tip_points[k], ta, phi_t, tcols)
                r[rows] = anchor.slip[k] + ta.T @ (big_p - big_c) - self.cs[k, :-1] * dphi[:-1]
                t[rows, sq] = ta.T @ jp_a
                t[rows, sx] = ta.T @ (skew(big_p - o) @ b_rot - b_lin)
        t[sq, sq] = self._kq_diag + acc.hq
        r[sq] += acc.rq
        t[sq, sx] = acc.tqx @ self.B
        t[sq, sf] = acc.tqf
        r[sx] = -self.B.T @ np.concatenate([acc.f, acc.m])
        t[sx, sx] = -self.B.T @ acc.txx @ self.B
        t[sx, sq] = -self.B.T @ acc.txq
        t[sx, sf] = -self.B.T @ acc.txf
        t[sf, sf] = self._neg_cs_diag
        if self.inactive_idx.size:
            idx = self.inactive_idx
            r[idx] = 0.0
            t[idx, :] = 0.0
            t[:, idx] = 0.0
            t[idx, idx] = 1.0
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

    def couple(self, model: RollingModel, q: Array, jw: Array, arm: Array, phi: float, col: int) -> None:
        """Add a world-fixed couple ``φ · arm`` on the tip (reaction on the object)."""
        tau = phi * arm
        self.rq += jw.T @ tau
        # ∂(J_wᵀ τ)/∂q: each joint axis is turned by the joints before it (0 in the plane,
        # where every axis is +z)
        m1 = jw.T @ skew(tau) @ jw  # m1[i, j] = τ·(w_j × w_i)
        self.hq += np.where(model.anc_t, m1, 0.0)
        self.tqf[:, col] += jw.T @ arm
        self.m += tau
        self.txf[3:, col] += arm
