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
    """

    tip_points: Array
    object_points: Array
    frames: Array
    slip: Array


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
        super().__init__(grasp)

    # ------------------------------------------------------------ states
    def _grasp_anchor(self) -> RollingAnchor:
        return RollingAnchor(
            tip_points=np.array(self.local_points, dtype=float),
            object_points=np.asarray(self.points_o, dtype=float).copy(),
            frames=np.asarray(self.frames_o, dtype=float).copy(),
            slip=np.zeros((self.n, self.m - 1)),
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
            slip[k] = self.cs[k, :-1] * (phi[k, :-1] - self.phi0[k, :-1])
        keep = ~self.rolls
        phi[keep] = state.phi[keep]
        frames[keep] = anchor.frames[keep]
        points[keep] = anchor.object_points[keep]
        new = RollingAnchor(tips, points, frames, slip)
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

    def evaluate(self, state: State, wrench: Array) -> Evaluation:
        """Residual and tangent at ``state`` (anchor fixed) under the world wrench (6,)."""
        anchor = self._anchor_of(state)
        m, n, nv, mo = self.m, self.n, self.nv, self.mo
        sx, sq, sf = self.slices
        b_lin, b_rot = self.B[:3], self.B[3:]
        rot, o = state.rotation, state.position
        r = np.zeros(self.size)
        t = np.zeros((self.size, self.size))
        r[sq] = self.kq * self.joint_deflection(state)
        hq = np.zeros((nv, nv))
        force = np.asarray(wrench, dtype=float)[:3].copy()
        moment = np.asarray(wrench, dtype=float)[3:].copy()
        txx = np.zeros((6, 6))  # ∂(f; m)/∂(δo, δθ)
        txq = np.zeros((6, nv))  # ∂(f; m)/∂q
        txf = np.zeros((6, n * m))
        points = np.empty((n, 3))
        for k in range(n):
            finger = self.fingers[k]
            f0 = sf.start + k * m
            tcols = slice(f0, f0 + m - 1)
            ncol = f0 + m - 1
            fa = rot @ anchor.frames[k][:, self.comp]  # anchored contact axes, world (3, m)
            ta = fa[:, :-1]
            big_p, jp_a, jw = self.hand.point_jacobians(state.q, finger, anchor.tip_points[k])
            big_c = o + rot @ anchor.object_points[k]
            phi_t, phi_n = state.phi[k, :-1], float(state.phi[k, -1])
            lam_t = ta @ phi_t
            if self.rolls[k]:
                pn, jn, _ = self.hand.point_jacobians(state.q, finger, self.centres[k])
                sc = sphere_contact(self.shape, rot.T @ (pn - o))
                normal = rot @ sc.normal
                hmat = phi_n * (rot @ sc.normal_derivative @ rot.T)  # φ_n ∂n/∂p
                gap_n = self.radius[k] - sc.distance
            else:
                pn, jn = big_p, jp_a
                normal = fa[:, -1]
                hmat = np.zeros((3, 3))
                gap_n = float(normal @ (big_p - big_c))
            points[k] = pn if self.rolls[k] else big_p
            lam_n = normal * phi_n
            arm_t, arm_n = big_p - o, pn - o
            sk_t, sk_n = skew(arm_t), skew(arm_n)
            lx_t, lx_n = skew(lam_t), skew(lam_n)
            # joint equations: Kq Δq + J_Pᵀ λ_t + J_pᵀ λ_n
            r[sq] += jp_a.T @ lam_t + jn.T @ lam_n
            hq += self._joint_hessian(state.q, k, jp_a, jw, anchor.tip_points[k], lam_t)
            local_n = self.centres[k] if self.rolls[k] else anchor.tip_points[k]
            hq += self._joint_hessian(state.q, k, jn, jw, local_n, lam_n)
            hq += jn.T @ hmat @ jn
            t[sq, sx] += (
                -jp_a.T @ lx_t @ b_rot - jn.T @ lx_n @ b_rot + jn.T @ hmat @ (sk_n @ b_rot - b_lin)
            )
            t[sq, tcols] = jp_a.T @ ta
            t[sq, ncol] = jn.T @ normal
            # object equations: −Bᵀ (W + Σ (f; m))
            force += lam_t + lam_n
            moment += np.cross(arm_t, lam_t) + np.cross(arm_n, lam_n)
            txq[:3] += hmat @ jn
            txq[3:] += -lx_t @ jp_a - lx_n @ jn + sk_n @ hmat @ jn
            txx[:3, :3] += -hmat
            txx[:3, 3:] += -lx_t - lx_n + hmat @ sk_n
            txx[3:, :3] += lx_t + lx_n - sk_n @ hmat
            txx[3:, 3:] += -sk_t @ lx_t - sk_n @ lx_n + sk_n @ hmat @ sk_n
            txf[:3, tcols.start - sf.start : tcols.stop - sf.start] = ta
            txf[3:, tcols.start - sf.start : tcols.stop - sf.start] = sk_t @ ta
            txf[:3, ncol - sf.start] = normal
            txf[3:, ncol - sf.start] = sk_n @ normal
            # constraint equations
            dphi = state.phi[k] - self.phi0[k]
            r[tcols] = anchor.slip[k] + ta.T @ (big_p - big_c) - self.cs[k, :-1] * dphi[:-1]
            r[ncol] = gap_n - self.cs[k, -1] * dphi[-1]
            t[tcols, sq] = ta.T @ jp_a
            t[tcols, sx] = ta.T @ (sk_t @ b_rot - b_lin)
            t[ncol, sq] = normal @ jn
            t[ncol, sx] = normal @ (sk_n @ b_rot - b_lin)
        t[sq, sq] = self._kq_diag + hq
        r[sx] = -self.B.T @ np.concatenate([force, moment])
        t[sx, sx] = -self.B.T @ txx @ self.B
        t[sx, sq] = -self.B.T @ txq
        t[sx, sf] = -self.B.T @ txf
        t[sf, sf] = self._neg_cs_diag
        if self.inactive_idx.size:
            idx = self.inactive_idx
            r[idx] = 0.0
            t[idx, :] = 0.0
            t[:, idx] = 0.0
            t[idx, idx] = 1.0
        del mo
        return Evaluation(r=r, T=t, points=points)
