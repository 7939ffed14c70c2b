"""The exact large-displacement quasi-static model of a compliant grasp (docs/model.md).

Sticking point contacts: contact ``k`` joins a material point ``c_k`` of the object to a
point ``p_k`` fixed on its fingertip link. Joints are position servos ``τ = Kq (q_ref − q)``
with ``q_ref = q₀ + Kq⁻¹ J(q₀)ᵀ λ₀``, so the initial grasp holds its internal force at rest.
A fingertip is a spring of compliance ``Cs_k`` (contact axes, rotating with the object)
between ``p_k`` and ``c_k``, preloaded by ``φ₀_k``. Everything derives from the mixed
Lagrangian (rigid and compliant tips alike, ``Cs_k`` may be 0):

    L(X, q, φ) = ½ Δqᵀ Kq Δq − W·X
                 + Σ_k [ (S φ_k)ᵀ R_kᵀ (p_k(q) − c_k(X)) − ½ (φ_k − φ₀_k)ᵀ Cs_k (φ_k − φ₀_k) ]

with ``φ_k`` the contact force in contact components (``S`` keeps the analysed
components), ``λ_k = R_k S φ_k`` the same force in world axes and ``R_k`` the contact frame,
which rotates with the object. Stationarity gives the residual ``r = (r_X, r_q, r_φ)``:

    r_X = −Bᵀ (W + Σ_k (λ_k ; s_k × λ_k)),   s_k = p_k − o
    r_q = Kq Δq + Σ_k J_kᵀ λ_k
    r_φ = Sᵀ R_kᵀ (p_k − c_k) − Cs_k (φ_k − φ₀_k)

where ``B`` selects the free object motions (planar: x, y, θz). The object pose is updated
by a world-axis twist ``(dp, dθ)`` on the left (``R ← exp(dθ) R``); joints by Pinocchio's
``integrate``. :meth:`EquilibriumModel.evaluate` returns ``r`` and its exact derivative
``T`` (the tangent matrix) in these coordinates; the joint part uses the second derivative
of the contact-point kinematics, ``∂(J_kᵀ λ)/∂q``, built from Pinocchio's Jacobians.

Stability: the equilibrium is stable when the Hessian of ``L`` reduced to the tangent space
of the rigid constraints (compliant constraints eliminated) is positive definite.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray
from scipy.linalg import lapack, null_space

from ..model.grasp import Grasp
from ..model.objects import Pose

Array = NDArray[np.float64]


@dataclass(frozen=True)
class State:
    """A point of the model: configuration, object pose and contact forces.

    Attributes:
        q: joint configuration, shape (nq,).
        position: object origin in the world [m], shape (3,).
        rotation: object rotation in the world, shape (3, 3).
        phi: contact forces in contact components [N], shape (n, m).
    """

    q: Array
    position: Array
    rotation: Array
    phi: Array

    @property
    def pose(self) -> Pose:
        """The object pose."""
        return Pose(self.position, self.rotation)


@dataclass(frozen=True)
class Evaluation:
    """Residual and tangent of the model at a state and load.

    Attributes:
        r: residual, shape (N,) with ``N = n_object + nv + n m``.
        T: tangent matrix ``∂r/∂(ξ, q, φ)``, shape (N, N).
        points: finger contact points in the world [m], shape (n, 3).
    """

    r: Array
    T: Array
    points: Array


def _project(h: Array, a: Array) -> Array:
    """``Zᵀ H Z`` with Z an orthonormal basis of null(A) (QR when A has full row rank).

    The QR goes straight to LAPACK (``dgeqrf``/``dorgqr``: the matrices are ~10 × 10 and
    NumPy's wrapper costs more than the factorisation); the SVD null space is the fallback
    for a rank-deficient A.
    """
    k, npr = a.shape
    if k < npr:
        qr, tau, _, info = lapack.dgeqrf(a.T)
        if info == 0:
            diag = np.abs(qr.diagonal()[:k])
            if float(diag.min()) > 1e-10 * max(float(diag.max()), 1e-300):
                full = np.zeros((npr, npr))
                full[:, :k] = qr
                q, _, info = lapack.dorgqr(full, tau)
                if info == 0:
                    z = q[:, k:]
                    return np.asarray(z.T @ h @ z)
    z = null_space(a, rcond=1e-10)
    return np.asarray(z.T @ h @ z)


def _skew_batch(v: Array) -> Array:
    """Cross-product matrices of stacked 3-vectors, shape (n, 3, 3)."""
    out = np.zeros((v.shape[0], 3, 3))
    out[:, 0, 1], out[:, 0, 2] = -v[:, 2], v[:, 1]
    out[:, 1, 0], out[:, 1, 2] = v[:, 2], -v[:, 0]
    out[:, 2, 0], out[:, 2, 1] = -v[:, 1], v[:, 0]
    return out


#: :func:`_assembly_maps` of each (contacts, components, object basis) seen (read-only).
_ASSEMBLY_MAPS: dict[tuple[int, int, bytes], tuple[object, ...]] = {}


def _assembly_maps(n: int, m: int, basis: Array) -> tuple[Any, ...]:
    """The constant index maps and matrices of the stacked assembly (:class:`_Constants`).

    They depend on the number of contacts ``n``, of components ``m`` and on the object
    basis alone: built once per process for each such triple and shared, read-only, by
    every model (issue 12, session 5: a Fig. 4 grid builds a model per grasp).
    """
    key = (n, m, np.ascontiguousarray(basis).tobytes())
    cached = _ASSEMBLY_MAPS.get(key)
    if cached is not None:
        return cached
    k, i, j = np.meshgrid(np.arange(n), np.arange(3), np.arange(m), indexing="ij")
    rc_idx = ((3 * k + i).ravel(), (m * k + j).ravel())
    # (flat indices of the same entries: one 1-D scatter instead of a 2-D one)
    rc_flat = np.ravel_multi_index(rc_idx, (3 * n, n * m))
    k, i, j = np.meshgrid(np.arange(n), np.arange(3), np.arange(3), indexing="ij")
    lx_idx = ((3 * k + i).ravel(), (3 * k + j).ravel())
    lx_flat = np.ravel_multi_index(lx_idx, (3 * n, 3 * n))
    bt = np.ascontiguousarray(basis.T)
    b_rot_t = np.ascontiguousarray(basis[3:].T)
    # an object basis that selects coordinates (planar: x, y, θz; spatial: all six):
    # Bᵀ M B is then M[sel][:, sel] (the same numbers: products by 1 and sums of 0)
    cols = np.argmax(basis, axis=0).astype(np.intp)
    unit = np.zeros_like(basis)
    unit[cols, np.arange(basis.shape[1])] = 1.0
    b_sel: NDArray[np.intp] | None = cols if np.array_equal(unit, basis) else None
    s3 = np.tile(np.eye(3), (1, n))  # (3, 3n)
    b_lin, b_rot = basis[:3], basis[3:]
    bl_s3 = b_lin.T @ s3  # (mo, 3n)
    br_s3 = b_rot.T @ s3
    # [v]× as a linear map of v: skew(v).ravel() = v @ skew_map
    skew_map = np.zeros((3, 9))
    for comp, row, col, sign in (
        (2, 0, 1, -1.0),
        (1, 0, 2, 1.0),
        (2, 1, 0, 1.0),
        (0, 1, 2, -1.0),
        (1, 2, 0, -1.0),
        (0, 2, 1, 1.0),
    ):
        skew_map[comp, 3 * row + col] = sign
    out = (rc_idx, rc_flat, lx_idx, lx_flat, bt, b_rot_t, b_sel, bl_s3, br_s3, skew_map)
    for a in (*rc_idx, *lx_idx, *out[1:]):
        if isinstance(a, np.ndarray):
            a.setflags(write=False)
    _ASSEMBLY_MAPS[key] = out
    return out


class _Constants:
    """What :class:`EquilibriumModel` needs of a grasp that no gain enters (read-only).

    Built once per grasp geometry (:meth:`Grasp.geometry_memo`) and shared by the models
    of grasps that differ only in their gains. Stacked notation of the fast assembly (see
    :meth:`EquilibriumModel.evaluate`): ``JV, JW`` (3n, nv) the point Jacobians one contact
    above the other; ``Rc`` (3n, n m) the block diagonal of the contact axes; ``Lx`` (3n,
    3n) the block diagonal of the ``[λ_k]×``; ``S3`` (3, 3n) the sum over contacts; ``SX``
    (3, 3n) the row of the ``[s_k]×`` (the index maps: :func:`_assembly_maps`).
    """

    def __init__(self, grasp: Grasp) -> None:
        hand, space = grasp.hand, grasp.space
        self.B = _readonly(space.object_basis)
        self.S = _readonly(space.component_basis)
        self.mo, self.m = space.n_object, space.n_components
        self.n, self.nv = grasp.n_contacts, hand.nv
        self.size = self.mo + self.nv + self.n * self.m
        self.anc_t = _readonly(hand.strict_ancestors().T)
        self.coupled = hand.has_coupling
        self.fingers = [hand.finger(c.finger) for c in grasp.contacts]
        self.local_points = [
            _readonly(np.array(c.local_point, dtype=float)) for c in grasp.contacts
        ]
        self.points_o = _readonly(np.array([c.point for c in grasp.contacts]))
        self.frames_o = _readonly(np.array([c.frame for c in grasp.contacts]))
        comp = list(space.contact_components)
        self.comp = comp
        self.cs = _readonly(np.array([c.compliance[comp] for c in grasp.contacts]))
        self.phi0 = _readonly(np.array([c.preload[comp] for c in grasp.contacts]))
        self.rigid = _readonly(self.cs.ravel() <= 0.0)
        # J(q0)ᵀ λ0 (the grasp's point Jacobians at q₀, computed once per geometry: the
        # same numbers as hand.point_jacobians(q₀, finger, local point) per contact)
        jt_lambda = np.zeros(self.nv)
        frames_w = grasp.contact_frames()
        jv_rest = grasp.point_jacobians().linear
        for k in range(self.n):
            jt_lambda += jv_rest[k].T @ (frames_w[k] @ self.S @ self.phi0[k])
        self.jt_lambda = _readonly(jt_lambda)
        self.slices = (
            slice(0, self.mo),
            slice(self.mo, self.mo + self.nv),
            slice(self.mo + self.nv, self.size),
        )
        self.neg_cs_diag = _readonly(-np.diag(self.cs.ravel()))
        self.fids = [f.tip_frame_id for f in self.fingers]
        self.local = _readonly(np.array(self.local_points, dtype=float).reshape(self.n, 3))
        # every joint a vector space (revolute with limits, prismatic): q ⊕ v = q + v
        self.vector_q = (
            (not self.coupled)
            and all(j.nq == j.nv for j in hand.model.joints[1:])
            and hand.model.nq == hand.model.nv == self.nv
        )
        self.frames_comp = _readonly(np.ascontiguousarray(self.frames_o[:, :, comp]))
        self.maps = _assembly_maps(self.n, self.m, self.B)
        # np.where(anc_t, M, Mᵀ) and Bᵀ M B (coordinate bases) as one gather each
        nv = self.nv
        i, j = np.indices((nv, nv))
        self.hq_take = _readonly(np.where(self.anc_t, i * nv + j, j * nv + i))
        sel = self.maps[6]
        self.sel_take = None if sel is None else _readonly(6 * sel[:, None] + sel[None, :])
        self.compliant_rows = _readonly(np.flatnonzero(~self.rigid))
        self.cs_compliant = _readonly(self.cs.ravel()[self.compliant_rows])


_T = TypeVar("_T", bound=np.generic)


def _readonly(a: NDArray[_T]) -> NDArray[_T]:
    """``a`` made read-only (shared between the models of one geometry)."""
    a.setflags(write=False)
    return a


class EquilibriumModel:
    """Residual, tangent, stability and energy of a grasp's exact model.

    Args:
        grasp: the grasp at rest (defines ``q₀``, the pose, ``φ₀``, gains, compliance).
    """

    def __init__(self, grasp: Grasp) -> None:
        self.grasp = grasp
        hand = grasp.hand
        self.hand = hand
        self.space = grasp.space
        # (what no gain enters is built once per geometry: a kp sweep builds a model per
        # grasp; issue 12, session 6)
        geo: _Constants = grasp.geometry_memo(
            "equilibrium_model_constants", lambda: _Constants(grasp)
        )
        self.B, self.S = geo.B, geo.S  # (6, mo), (3, m)
        self.mo, self.m, self.n, self.nv, self.size = geo.mo, geo.m, geo.n, geo.nv, geo.size
        self.kq = np.asarray(grasp.gains, dtype=float)
        self.anc_t = geo.anc_t
        self.coupled = geo.coupled  # mimic joints: the inline formula is not exact
        self.fingers = geo.fingers
        self.local_points = geo.local_points
        self.points_o, self.frames_o = geo.points_o, geo.frames_o
        self.comp = geo.comp
        self.cs, self.phi0, self.rigid = geo.cs, geo.phi0, geo.rigid  # (n, m), (n, m), (n m,)
        self.q0 = np.asarray(grasp.q, dtype=float)
        # q_ref = q0 + Kq⁻¹ J(q0)ᵀ λ0
        self.q_ref = pin.integrate(hand.model, self.q0, geo.jt_lambda / self.kq)
        self.slices = geo.slices
        # Contact components that no free motion can load (e.g. the out-of-plane force of
        # a planar hand whose object is held in the plane) are statically indeterminate:
        # their force is kept at its preload (equation dφ = 0) instead of a singular solve.
        self._kq_diag = np.diag(self.kq)
        self._neg_cs_diag = geo.neg_cs_diag
        self._fids, self._local, self._vector_q = geo.fids, geo.local, geo.vector_q
        self._frames_comp = geo.frames_comp
        self._hq_take, self._sel_take = geo.hq_take, geo.sel_take
        (
            self._rc_idx,
            self._rc_flat,
            self._lx_idx,
            self._lx_flat,
            self._bt,
            self._b_rot_t,
            _,  # (the coordinate selection: _sel_take)
            self._bl_s3,
            self._br_s3,
            self._skew_map,
        ) = geo.maps
        self._limit_data: tuple[Array, Array, NDArray[np.intp], Array] | None = None
        #: what a solver derives from the model once (e.g. the equilibrium solver's limits
        #: and scales of its paths, pingrasp.stability.equilibrium._path_constants)
        self.solver_cache: dict[str, object] = {}
        self.inactive = np.zeros(self.n * self.m, dtype=bool)
        self.inactive_idx = np.zeros(0, dtype=int)
        rest = self.evaluate(self.initial_state(), np.zeros(6))
        rows = rest.T[self.slices[2], : self.mo + self.nv]
        scale = max(float(np.max(np.abs(rows))), 1e-300)
        self.inactive = np.all(np.abs(rows) <= 1e-12 * scale, axis=1) & self.rigid
        self.inactive_idx = self.slices[2].start + np.flatnonzero(self.inactive)
        self._pin_inactive(rest.r, rest.T)  # (then it is what evaluate returns at rest)
        self._rest = rest
        # constraint rows of the reduced Hessian: compliant ones eliminated, rigid projected
        self._compliant_rows = geo.compliant_rows
        self._cs_compliant = geo.cs_compliant
        self._rigid_rows = np.flatnonzero(self.rigid & ~self.inactive)

    def rest_evaluation(self) -> Evaluation:
        """:meth:`evaluate` at :meth:`initial_state` without load (computed once, a copy)."""
        rest = self._rest
        return Evaluation(r=rest.r.copy(), T=rest.T.copy(), points=rest.points.copy())

    def joint_limit_data(self) -> tuple[Array, Array, NDArray[np.intp], Array]:
        """(lower, upper) limits (nv,), the limited moving dofs, the neutral q (cached).

        The moving dofs are those of the fingers in contact (the others do not move).
        """
        if self._limit_data is None:
            hand = self.hand
            lo, hi = hand.lower_limits, hand.upper_limits
            moving = sorted({i for f in self.fingers for i in f.v_indices})
            limited = np.array(
                [i for i in moving if np.isfinite(lo[i]) or np.isfinite(hi[i])], dtype=int
            )
            self._limit_data = (lo, hi, limited, np.asarray(pin.neutral(hand.model)))
        return self._limit_data

    # ------------------------------------------------------------ states
    def initial_state(self) -> State:
        """The grasp at rest: ``q₀``, the given pose and ``φ₀``."""
        return State(
            q=self.q0.copy(),
            position=np.asarray(self.grasp.pose.position, dtype=float).copy(),
            rotation=np.asarray(self.grasp.pose.rotation, dtype=float).copy(),
            phi=self.phi0.copy(),
        )

    def retract(self, state: State, dz: Array) -> State:
        """The state moved by increments ``dz = (ξ, dq, dφ)`` (object twist on the left)."""
        xi = self.B @ dz[self.slices[0]]
        rot = pin.exp3(xi[3:]) @ state.rotation
        dq = dz[self.slices[1]]
        return State(
            q=state.q + dq if self._vector_q else pin.integrate(self.hand.model, state.q, dq),
            position=state.position + xi[:3],
            rotation=rot,
            phi=state.phi + dz[self.slices[2]].reshape(self.n, self.m),
        )

    def contact_forces(self, state: State) -> Array:
        """Contact forces in the contact frames at ``state`` [N], shape (n, m)."""
        return state.phi

    def displacement(self, state: State, reference: State) -> Array:
        """Object displacement from ``reference``: ``(dp, rotation vector)`` reduced, (mo,)."""
        dth = pin.log3(state.rotation @ reference.rotation.T)
        return np.asarray(self.B.T @ np.concatenate([state.position - reference.position, dth]))

    def joint_deflection(self, state: State) -> Array:
        """``q ⊖ q_ref`` in tangent coordinates, shape (nv,)."""
        if self._vector_q:
            return np.asarray(state.q - self.q_ref)
        return np.asarray(pin.difference(self.hand.model, self.q_ref, state.q))

    # ------------------------------------------------------------ residual
    def kinematics(self, q: Array) -> tuple[Array, Array, Array]:
        """Finger contact points (n, 3) and their Jacobians Jv, Jw (n, 3, nv), world axes.

        One forward pass for all fingers (Pinocchio's joint Jacobians), then each tip
        frame's Jacobian; the same numbers as :meth:`Hand.point_jacobians` per finger.
        """
        n, nv = self.n, self.nv
        if self.coupled:
            return self._kinematics_per_finger(q)
        hand = self.hand
        hand._update(q)
        model, data = hand.model, hand.data
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        jac = np.empty((n, 6, nv))
        rot = np.empty((n, 3, 3))
        trans = np.empty((n, 3))
        for k, fid in enumerate(self._fids):
            jac[k] = pin.getFrameJacobian(model, data, fid, lwa)
            placement = data.oMf[fid]
            rot[k] = placement.rotation
            trans[k] = placement.translation
        arm = (rot @ self._local[:, :, None])[:, :, 0]  # (n, 3)
        jw = jac[:, 3:, :]
        # v_p = v_f + ω × arm = v_f − [arm]× ω
        jv = jac[:, :3, :] - (arm @ self._skew_map).reshape(n, 3, 3) @ jw
        return trans + arm, jv, np.ascontiguousarray(jw)

    def _kinematics_per_finger(self, q: Array) -> tuple[Array, Array, Array]:
        """:meth:`kinematics` through :meth:`Hand.point_jacobians` (coupled joints)."""
        n, nv = self.n, self.nv
        p = np.empty((n, 3))
        jv = np.empty((n, 3, nv))
        jw = np.empty((n, 3, nv))
        for k in range(n):
            p[k], jv[k], jw[k] = self.hand.point_jacobians(q, self.fingers[k], self.local_points[k])
        return p, jv, jw

    def evaluate(self, state: State, wrench: Array) -> Evaluation:
        """Residual and tangent at ``state`` under the world wrench ``wrench`` (6,).

        The stacked assembly (all contacts in a few matrix products, see
        :class:`_Constants`); :meth:`evaluate_reference` is the same model written
        contact by contact, kept as its check. With ``λ`` (3n) the stacked world forces:
        ``r_q = Kq Δq + JVᵀ λ``, ``T_qφ = JVᵀ Rc = T_φqᵀ``, ``T_qq = Kq + Σ Jv_kᵀ [λ_k]× Jw_k``
        (ancestor-ordered), ``T_xq = B_rotᵀ Σ [λ_k]× Jv_k = T_qxᵀ``, ``r_x = −Bᵀ(W + Gw λ)``
        with ``Gw = [I …; [s_k]× …]``, ``T_xφ = −Bᵀ Gw Rc = T_φxᵀ``, ``r_φ = Rcᵀ (p − c) −
        Cs (φ − φ₀)``.
        """
        m, n, nv = self.m, self.n, self.nv
        sx, sq, sf = self.slices
        p, jv, jw = self.kinematics(state.q)
        rotation, position = state.rotation, state.position
        rs = rotation @ self._frames_comp  # (n, 3, m) world contact axes
        lam = (rs @ state.phi[:, :, None])[:, :, 0]  # (n, 3)
        s = p - position
        c = position + self.points_o @ rotation.T
        lx = (lam @ self._skew_map).reshape(n, 3, 3)
        sxm = (s @ self._skew_map).reshape(n, 3, 3)
        big_jv = jv.reshape(3 * n, nv)
        rc_flat = np.zeros(3 * n * n * m)
        rc_flat[self._rc_flat] = rs.ravel()
        rc = rc_flat.reshape(3 * n, n * m)
        lxd_flat = np.zeros(9 * n * n)
        lxd_flat[self._lx_flat] = lx.ravel()
        lxd = lxd_flat.reshape(3 * n, 3 * n)
        lamv = lam.ravel()
        sx_row = sxm.transpose(1, 0, 2).reshape(3, 3 * n)
        bg = self._bl_s3 + self._b_rot_t @ sx_row  # Bᵀ Gw, (mo, 3n)

        r = np.empty(self.size)
        t = np.zeros((self.size, self.size))  # (subclasses add rows: soft-finger moments)
        r[sq] = self.kq * self.joint_deflection(state) + lamv @ big_jv
        if self.coupled:  # Sᵀ H_full S, see Hand.contact_hessian_term
            hq = np.zeros((nv, nv))
            for k in range(n):
                hq += self.hand.contact_hessian_term(
                    state.q, self.fingers[k], self.local_points[k], lam[k]
                )
        else:
            m1 = big_jv.T @ (lxd @ jw.reshape(3 * n, nv))
            hq = m1.take(self._hq_take)  # np.where(self.anc_t, m1, m1.T)
        t[sq, sq] = self._kq_diag + hq
        t_qf = big_jv.T @ rc
        t[sq, sf] = t_qf
        t[sf, sq] = t_qf.T
        t_xq = self._br_s3 @ (lxd @ big_jv)
        t[sx, sq] = t_xq
        t[sq, sx] = t_xq.T
        total = np.asarray(wrench, dtype=float)
        r[sx] = -(self._bt @ total + bg @ lamv)
        lsum = np.add.reduce(lx, axis=0)  # (lx.sum(axis=0))
        txx = np.empty((6, 6))
        txx[:3, :3] = 0.0
        txx[:3, 3:] = -lsum
        txx[3:, :3] = lsum
        txx[3:, 3:] = -sx_row @ lx.reshape(3 * n, 3)
        if self._sel_take is not None:
            t[sx, sx] = -txx.take(self._sel_take)  # (-txx[sel][:, sel])
        else:
            t[sx, sx] = -self.B.T @ txx @ self.B
        t_xf = -bg @ rc
        t[sx, sf] = t_xf
        t[sf, sx] = t_xf.T
        r[sf] = rc.T @ (p - c).ravel() - (self.cs * (state.phi - self.phi0)).ravel()
        t[sf, sf] = self._neg_cs_diag
        self._pin_inactive(r, t)
        return Evaluation(r=r, T=t, points=p)

    def contact_moments(self, state: State) -> Array | None:
        """Moments of the contacts about their normals [N·m], (n,); None: point contacts only.

        (Soft-finger contacts: :class:`pingrasp.stability.soft.SoftModel`.)
        """
        return None

    def _pin_inactive(self, r: Array, t: Array) -> None:
        """Pin the unknowns of inactive contact components (``r = 0``, unit rows/columns)."""
        if self.inactive_idx.size:
            idx = self.inactive_idx
            r[idx] = 0.0
            t[idx, :] = 0.0
            t[:, idx] = 0.0
            t[idx, idx] = 1.0

    def evaluate_reference(self, state: State, wrench: Array) -> Evaluation:
        """:meth:`evaluate` written contact by contact (the check of the fast assembly).

        Vectorised over the contacts (shapes: n contacts, m components, nv joints).
        """
        m, n, nv, mo = self.m, self.n, self.nv, self.mo
        sx, sq, sf = self.slices
        b_lin, b_rot = self.B[:3], self.B[3:]  # (3, mo) each
        p, jv, jw = self.kinematics(state.q)
        rs = (state.rotation @ self.frames_o)[:, :, self.comp]  # (n, 3, m) world contact axes
        lam = (rs @ state.phi[:, :, None])[:, :, 0]  # world contact forces (n, 3)
        s = p - state.position  # arms to the finger points (n, 3)
        c = state.position + self.points_o @ state.rotation.T  # object material points
        lx = _skew_batch(lam)  # (n, 3, 3)
        sxm = _skew_batch(s)
        jvt = np.transpose(jv, (0, 2, 1))  # (n, nv, 3)
        rst = np.transpose(rs, (0, 2, 1))  # (n, m, 3)

        r = np.empty(self.size)
        t = np.zeros((self.size, self.size))
        # joint equations: Kq Δq + Σ Jᵀ λ
        r[sq] = self.kq * self.joint_deflection(state) + lam.ravel() @ jv.reshape(3 * n, nv)
        jvt_lx = jvt @ lx
        if self.coupled:  # Sᵀ H_full S, see Hand.contact_hessian_term
            hq = np.zeros((nv, nv))
            for k in range(n):
                hq += self.hand.contact_hessian_term(
                    state.q, self.fingers[k], self.local_points[k], lam[k]
                )
        else:
            m1 = (jvt_lx @ jw).sum(axis=0)
            hq = np.where(self.anc_t, m1, m1.T)
        t[sq, sq] = self._kq_diag + hq
        t[sq, sx] = -jvt_lx.sum(axis=0) @ b_rot
        t[sq, sf] = np.transpose(jvt @ rs, (1, 0, 2)).reshape(nv, n * m)
        # object equations: −Bᵀ (W + Σ (λ ; s × λ))
        total = np.asarray(wrench, dtype=float).copy()
        total[:3] += lam.sum(axis=0)
        total[3:] += (sxm @ lam[:, :, None]).sum(axis=0)[:, 0]
        r[sx] = -self.B.T @ total
        lsum = lx.sum(axis=0)
        txx = np.zeros((6, 6))
        txx[:3, 3:] = -lsum
        txx[3:, :3] = lsum
        txx[3:, 3:] = -(sxm @ lx).sum(axis=0)
        t[sx, sx] = -self.B.T @ txx @ self.B
        t[sx, sq] = b_rot.T @ (lx @ jv).sum(axis=0)
        t_xf = -(b_lin.T @ rs + b_rot.T @ (sxm @ rs))  # (n, mo, m)
        t[sx, sf] = np.transpose(t_xf, (1, 0, 2)).reshape(mo, n * m)
        # constraint equations: Sᵀ Rᵀ (p − c) − Cs (φ − φ₀)
        gap = (rst @ (p - c)[:, :, None])[:, :, 0]
        r[sf] = (gap - self.cs * (state.phi - self.phi0)).ravel()
        t[sf, sq] = (rst @ jv).reshape(n * m, nv)
        t[sf, sx] = (rst @ (sxm @ b_rot - b_lin)).reshape(n * m, mo)
        t[sf, sf] = self._neg_cs_diag
        self._pin_inactive(r, t)
        return Evaluation(r=r, T=t, points=p)

    def load_derivative(self, direction: Array) -> Array:
        """``∂r/∂α`` for a load ``W₀ + α d`` with world wrench direction ``d`` (6,)."""
        out = np.zeros(self.size)
        out[self.slices[0]] = -self.B.T @ np.asarray(direction, dtype=float)
        return out

    # ------------------------------------------------------------ stability
    def reduced_hessian(self, tangent: Array) -> Array:
        """Reduced Hessian of L, symmetrised, shape (k, k).

        The Hessian on the primal unknowns (ξ, q) with the compliant constraints eliminated
        (``H + A_cᵀ Cs⁻¹ A_c``), restricted to the null space of the rigid constraints.
        """
        npr = self.mo + self.nv
        h = tangent[:npr, :npr]
        a = tangent[npr:, :npr]
        h = 0.5 * (h + h.T)
        comp, rigid = self._compliant_rows, self._rigid_rows
        if comp.size:
            ac = a[comp]
            h = h + ac.T @ (ac / self._cs_compliant[:, None])
        if rigid.size:
            h = _project(h, a[rigid])
        return np.asarray(0.5 * (h + h.T))

    def stability_margin(self, tangent: Array) -> float:
        """Smallest eigenvalue of the reduced Hessian (> 0: stable), unit-scaled."""
        return self.stability_spectrum(tangent)[0]

    def stability_spectrum(self, tangent: Array) -> tuple[float, int]:
        """Smallest eigenvalue of the reduced Hessian and its number of negative eigenvalues.

        The count (the Morse index of the equilibrium) tells a continuation step that
        crossed one eigenvalue (a fold or a simple bifurcation) from one that crossed
        several at once (a step too long to be trusted).
        """
        hr = self.reduced_hessian(tangent)
        if hr.size == 0:
            return np.inf, 0
        eig, _, info = lapack.dsyevd(hr, compute_v=0)  # (LAPACK directly: small matrix)
        if info != 0 or not math.isfinite(eig.sum()):
            eig = np.linalg.eigvalsh(hr)
        return float(eig[0]), int(np.count_nonzero(eig < 0))

    # ------------------------------------------------------------ energy
    def elastic_energy(self, state: State) -> float:
        """Servo plus fingertip-spring energy [J] (springs measured from their preload)."""
        dq = self.joint_deflection(state)
        e = 0.5 * float(dq @ (self.kq * dq))
        dphi = state.phi - self.phi0
        e += float(np.sum(self.cs * (self.phi0 * dphi + 0.5 * dphi * dphi)))
        return e

    def load_potential(self, state: State, reference: State, wrench: Array) -> float:
        """Potential of a constant world wrench relative to ``reference`` [J]: ``−W·ΔX``."""
        d = self.displacement(state, reference)
        return -float((self.B.T @ np.asarray(wrench, dtype=float)) @ d)
