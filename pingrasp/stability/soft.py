"""The exact model with soft-finger contacts (docs/model.md, "Soft-finger contacts").

A soft contact adds a torsional spring between its pad and the object to the Lagrangian of
:mod:`pingrasp.stability.model`:

    L ← L + Σ_soft [ m_k θ_k(X, q) − ½ c_τ,k (m_k − m_0,k)² ]

with the twist ``θ = ½ (a₁·b₂ − a₂·b₁)``: ``b_i = R_o t_i`` are the contact's tangent axes
carried by the object, ``a_i = R_f(q) R_f0ᵀ R_o0 t_i`` the same axes carried by the tip
(``θ = sin φ`` for a pure twist φ about the normal). With ``g = ½ (a₁ × b₂ − a₂ × b₁)``
(``= n`` at rest), ``δθ = gᵀ (ω_f − δθ_o)``. The moment ``m_k`` is an unknown of the
model beside the contact forces; it is carried scaled, ``ν = m / ℓ`` with ℓ the grasp's
lever arm, so that it has the units of a force in the continuation (the model is the
same). Every tangent term is checked by finite differences (tests/test_soft_fingers.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..model.grasp import Grasp
from ..model.soft_contact import is_soft
from ..model.spatial import skew
from .model import EquilibriumModel, Evaluation, State

Array = NDArray[np.float64]


@dataclass(frozen=True)
class SoftState(State):
    """A :class:`State` with the pads' moments about the contact normals.

    Attributes:
        moments: moment of each soft contact about its normal, on the object [N·m],
            shape (n_soft,) (soft contacts in grasp order).
    """

    moments: Array = field(default_factory=lambda: np.zeros(0))


def uses_soft(grasp: Grasp) -> bool:
    """True when some contact of ``grasp`` is a soft finger."""
    return grasp.has_soft_contacts


def _cross(u: Array, v: Array) -> Array:
    """Row-wise cross products of (k, 3) arrays (np.cross costs more on small arrays)."""
    return np.column_stack(
        [
            u[:, 1] * v[:, 2] - u[:, 2] * v[:, 1],
            u[:, 2] * v[:, 0] - u[:, 0] * v[:, 2],
            u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0],
        ]
    )


def _skews(v: Array) -> Array:
    """Cross-product matrices of stacked 3-vectors, shape (k, 3, 3)."""
    out = np.zeros((v.shape[0], 3, 3))
    out[:, 0, 1], out[:, 0, 2] = -v[:, 2], v[:, 1]
    out[:, 1, 0], out[:, 1, 2] = v[:, 2], -v[:, 0]
    out[:, 2, 0], out[:, 2, 1] = -v[:, 1], v[:, 0]
    return out


class SoftModel(EquilibriumModel):
    """Residual, tangent, stability and energy of a grasp with soft-finger contacts.

    The unknowns are those of :class:`EquilibriumModel` followed by one scaled moment
    ``ν_k = m_k / ℓ`` [N] per soft contact (``size = n_object + nv + n m + n_soft``); the
    three :attr:`slices` are the base model's (object, joints, forces), the moments come
    after them (:attr:`moment_slice`).

    Args:
        grasp: the grasp at rest (spatial; soft contacts at fixed material points).
    """

    def __init__(self, grasp: Grasp) -> None:
        self._ready = False
        soft = is_soft(grasp.contacts)
        self.soft_idx = np.flatnonzero(soft)
        self.ns = int(self.soft_idx.size)
        cons = [grasp.contacts[k] for k in self.soft_idx]
        self.gamma = np.array([c.torsional_friction for c in cons], dtype=float)
        self.ctau = np.array([c.torsional_compliance for c in cons], dtype=float)
        self.m0 = np.array([c.preload_moment for c in cons], dtype=float)
        self.ell = max(grasp.lever_arm(), 1e-3)  # [m]; only a scale of the unknowns
        super().__init__(grasp)
        hand = grasp.hand
        self.base_size = self.size
        self.size = self.base_size + self.ns
        self.moment_slice = slice(self.base_size, self.size)
        # the tangent axes carried by each soft tip, in its tip frame: R_f0ᵀ R_o0 t_i
        self._obj_axes = np.ascontiguousarray(self.frames_o[self.soft_idx][:, :, :2])
        self._tip_axes = np.empty((self.ns, 3, 2))
        for j, k in enumerate(map(int, self.soft_idx)):
            rot_f0 = hand.frame_placement(self.q0, self.fingers[k].tip_frame_id).rotation
            self._tip_axes[j] = rot_f0.T @ grasp.pose.rotation @ self.frames_o[k][:, :2]
        # q_ref also holds the preload moments: Kq (q_ref − q0) = Jᵀ λ0 + Σ J_wᵀ m0 n
        jt = np.zeros(self.nv)
        frames_w = grasp.contact_frames()
        for k in range(self.n):
            _, jv, jw = hand.point_jacobians(self.q0, self.fingers[k], self.local_points[k])
            jt += jv.T @ (frames_w[k] @ self.S @ self.phi0[k])
            if soft[k]:
                j = int(np.searchsorted(self.soft_idx, k))
                jt += jw.T @ (self.m0[j] * frames_w[k][:, 2])
        self.q_ref = pin.integrate(hand.model, self.q0, jt / self.kq)
        self._ready = True
        # inactive and rigid rows over forces and moments (see EquilibriumModel.__init__)
        rest = self.evaluate(self.initial_state(), np.zeros(6))
        rows = rest.T[self.moment_slice, : self.mo + self.nv]
        scale = max(float(np.max(np.abs(rest.T[self.mo + self.nv :, : self.mo + self.nv]))), 1e-300)
        rigid_m = self.ctau <= 0.0
        inactive_m = np.all(np.abs(rows) <= 1e-12 * scale, axis=1) & rigid_m
        self.rigid = np.concatenate([self.rigid, rigid_m])
        self.inactive = np.concatenate([self.inactive, inactive_m])
        self.inactive_idx = self.mo + self.nv + np.flatnonzero(self.inactive)
        cs_all = np.concatenate([self.cs.ravel(), self.ctau * self.ell**2])
        self._compliant_rows = np.flatnonzero(~self.rigid)
        self._cs_compliant = cs_all[self._compliant_rows]
        self._rigid_rows = np.flatnonzero(self.rigid & ~self.inactive)
        # the rest evaluation the solver reuses (EquilibriumModel.rest_evaluation): the
        # soft model's own, with its moment rows pinned as above
        self._rest = self.evaluate(self.initial_state(), np.zeros(6))

    # ------------------------------------------------------------ states
    def initial_state(self) -> SoftState:
        """The grasp at rest with the preload moments."""
        base = super().initial_state()
        return SoftState(base.q, base.position, base.rotation, base.phi, self.m0.copy())

    def _moments(self, state: State) -> Array:
        moments = getattr(state, "moments", None)
        return self.m0.copy() if moments is None or moments.size != self.ns else moments

    def retract(self, state: State, dz: Array) -> SoftState:
        """The state moved by ``dz = (ξ, dq, dφ, dν)``."""
        base = super().retract(state, dz)
        moments = self._moments(state) + self.ell * dz[self.moment_slice]
        return SoftState(base.q, base.position, base.rotation, base.phi, moments)

    def contact_moments(self, state: State) -> Array:
        """Moment of every contact about its normal [N·m], shape (n,) (0: point contacts)."""
        out = np.zeros(self.n)
        out[self.soft_idx] = self._moments(state)
        return out

    # ------------------------------------------------------------ residual
    def kinematics(self, q: Array) -> tuple[Array, Array, Array]:
        """:meth:`EquilibriumModel.kinematics`, keeping the tip Jacobians for the pads."""
        out = super().kinematics(q)
        self._last_jw = (q.tobytes(), out[2])
        return out

    def _tip_jw(self, q: Array) -> Array:
        """Tip angular-velocity Jacobians at ``q``, (n, 3, nv) (from the last kinematics)."""
        last = getattr(self, "_last_jw", None)
        if last is None or last[0] != q.tobytes():
            return self.kinematics(q)[2]
        return np.asarray(last[1])

    def twist(self, state: State) -> tuple[Array, Array, Array, Array]:
        """The pads' twists and their derivatives at ``state``.

        Returns:
            ``θ`` (n_soft,), ``g`` (n_soft, 3), ``G_o = ∂g/∂θ_o`` and ``G_f = ∂g/∂ω_f``
            (n_soft, 3, 3), world axes (docs/model.md, "Soft-finger contacts").
        """
        self.hand._update(state.q)  # the forward kinematics (cached by q), as kinematics()
        placements = self.hand.data.oMf
        rot_f = np.array(
            [placements[self.fingers[k].tip_frame_id].rotation for k in self.soft_idx]
        ).reshape(self.ns, 3, 3)
        a = rot_f @ self._tip_axes  # (ns, 3, 2): tangent axes carried by the tips
        b = state.rotation @ self._obj_axes  # carried by the object
        a1, a2, b1, b2 = a[:, :, 0], a[:, :, 1], b[:, :, 0], b[:, :, 1]
        c = np.sum(a1 * b2, axis=1) - np.sum(a2 * b1, axis=1)
        g = 0.5 * (_cross(a1, b2) - _cross(a2, b1))
        eye = np.eye(3)[None, :, :] * c[:, None, None]
        go = 0.5 * (eye - b2[:, :, None] * a1[:, None, :] + b1[:, :, None] * a2[:, None, :])
        gf = 0.5 * (a1[:, :, None] * b2[:, None, :] - a2[:, :, None] * b1[:, None, :] - eye)
        return 0.5 * c, g, go, gf

    def evaluate(self, state: State, wrench: Array) -> Evaluation:
        """Residual and tangent: the base model's plus the torsional springs' terms."""
        base = super().evaluate(state, wrench)
        if not self._ready:  # during the base constructor (its inactive rows)
            return base
        r, t = base.r, base.T  # full size; the moment rows and columns are added here
        sx, sq, _ = self.slices
        sm = self.moment_slice
        b_rot = self.B[3:]
        ell = self.ell
        moments = self._moments(state)
        theta, g, go, gf = self.twist(state)
        jw = self._tip_jw(state.q)[self.soft_idx]  # (ns, 3, nv)
        tau = moments[:, None] * g  # the couples on the object (ns, 3)
        mgo = moments[:, None, None] * go
        mgf = moments[:, None, None] * gf
        r[sm] = ell * theta - self.ctau * ell * (moments - self.m0)
        r[sx] -= b_rot.T @ tau.sum(axis=0)
        jwt = np.transpose(jw, (0, 2, 1))  # (ns, nv, 3)
        r[sq] += jw.reshape(-1, self.nv).T @ tau.ravel()
        t[sx, sx] -= b_rot.T @ mgo.sum(axis=0) @ b_rot
        t[sx, sq] -= b_rot.T @ (mgf @ jw).sum(axis=0)
        t[sq, sx] += (jwt @ mgo).sum(axis=0) @ b_rot
        t[sq, sq] += (jwt @ (mgf @ jw)).sum(axis=0) + self._couple_hessian(state.q, jw, tau)
        t[sx, sm] = -ell * (b_rot.T @ g.T)
        t[sm, sx] = t[sx, sm].T
        t[sq, sm] = ell * (jwt @ g[:, :, None])[:, :, 0].T
        t[sm, sq] = t[sq, sm].T
        t[sm, sm] = -np.diag(self.ctau) * ell**2
        self._pin_inactive(r, t)
        return Evaluation(r=r, T=t, points=base.points)

    def _couple_hessian(self, q: Array, jw: Array, tau: Array) -> Array:
        """``Σ ∂(J_wᵀ τ)/∂q`` for constant world couples τ on the soft tips, (nv, nv).

        Each joint axis turns with the joints before it: entry (i, j) is ``τ·(w_j × w_i)``
        when joint j is before joint i (as for the couples of rolling tips); coupled
        joints over every joint, then ``Sᵀ H S``.

        Args:
            q: configuration, shape (nq,).
            jw: the soft tips' angular Jacobians, shape (n_soft, 3, nv).
            tau: the couples [N·m], world axes, shape (n_soft, 3).
        """
        if not self.coupled:
            m1 = (np.transpose(jw, (0, 2, 1)) @ _skews(tau) @ jw).sum(axis=0)
            return np.asarray(np.where(self.anc_t, m1, 0.0))
        s = self.hand.coupling_matrix()
        anc = self.hand.extended_strict_ancestors().T
        h = np.zeros((self.nv, self.nv))
        for j, k in enumerate(self.soft_idx):
            _, _, jw_full = self.hand.extended_point_jacobians(q, self.fingers[k], np.zeros(3))
            m1 = jw_full.T @ skew(tau[j]) @ jw_full
            h += s.T @ np.where(anc, m1, 0.0) @ s
        return h

    # ------------------------------------------------------------ energy
    def elastic_energy(self, state: State) -> float:
        """Servo, fingertip and torsional-spring energy [J] (springs from their preload)."""
        e = super().elastic_energy(state)
        dm = self._moments(state) - self.m0
        return e + float(np.sum(self.ctau * (self.m0 * dm + 0.5 * dm * dm)))
