"""The paper's Algorithm 1, as written: fixed load steps, IK each step, Kc updated.

Each step ``δα``: ``δX = (G Kc Gᵀ)⁻¹ δW`` (world axes, moment about the object origin),
pose update (``p += δp``, ``R ← exp(δθ) R``), the fingertips follow the contact points by IK
(minimum joint change from the previous configuration), ``φ_r ← φ_r − Kc Gᵀ δX`` with the
previous step's ``Kc`` and ``G``, then ``Kc`` is recomputed at the new configuration. The
pair ``(δX, −Kc Gᵀ δX)`` is computed by :func:`pingrasp.model.stiffness.saddle_solve`, which gives
exactly that when ``Kc`` exists and also works with rigid directions where it does not. The
first step whose forces leave a cone stops the search: ``alpha_max`` is the last admissible
α, and the bracket ``[alpha_max, alpha_max + δα]`` is in the diagnostics. The error shrinks
with ``δα``; the method ignores the preload's geometric softening, so it cannot see folds.

The base load (weight) is applied first with the same steps. Two energies are returned:
``energy`` is the work of the disturbance ``Σ ᾱ d·δX`` (midpoint rule); ``energy_paper``
is line 16 of Algorithm 1, ``Σ Xoᵀ G Kc Gᵀ δXo`` with ``Xo`` the pose (position and
rotation vector in the world) rather than the displacement; since ``G Kc Gᵀ δXo = δW`` this
is ``Σ Xoᵀ δW``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from ..constants import ALPHA_LIMIT
from ..exceptions import DegenerateGraspError, InputError
from ..model.contact import grasp_map
from ..model.fingers import Finger
from ..model.grasp import Grasp
from ..model.hand import Hand
from ..model.objects import Pose, homogeneous
from ..model.soft_contact import is_soft, mixed_grasp_map, mixed_hand_jacobian, split_components
from ..model.stiffness import contact_compliance, saddle_solve
from ..model.torque import (
    limited_joints,
    reference_configuration,
    servo_torques,
    torque_limits,
    torque_margins,
)
from .options import SolverOptions, option
from .result import StabilityResult

_umath_linalg: Any
try:  # the gufuncs behind np.linalg.solve and lstsq (issue 12: the step without their checks)
    from numpy.linalg import _umath_linalg
except ImportError:  # pragma: no cover - depends on the NumPy version
    _umath_linalg = None

Array = NDArray[np.float64]

#: Most load steps one run may take (base load plus disturbance up to ``alpha_limit``).
MAX_STEPS = 1e8


@dataclass(frozen=True)
class IncrementalOptions(SolverOptions):
    """Options of Algorithm 1 (validated by :meth:`SolverOptions.parse`).

    Attributes:
        step: load step ``δα`` [N]; at most ``alpha_limit``.
        alpha_limit: largest α searched [N]; beyond it the mode is ``search_limit``.
        record_path: keep the path in the result.
    """

    method: ClassVar[str] = "incremental"

    step: float = option(0.01, "load step [N]", above=0)
    alpha_limit: float = option(ALPHA_LIMIT, "largest alpha searched [N]", above=0)
    record_path: bool = option(True, "keep the path in the result", kind=bool)

    def check(self) -> None:
        """The step is at most ``alpha_limit``."""
        if self.step > self.alpha_limit:
            raise InputError(
                self.where("step"),
                f"expected a load step <= alpha_limit ({self.alpha_limit:g} N), "
                f"got {self.step:g} N",
            )


class IncrementalSolver:
    """Algorithm 1 for one grasp, reusable across directions.

    The state settled under the base load (which does not depend on the direction) is
    computed on the first :meth:`solve` and reused by the next ones.

    Args:
        grasp: the grasp.
        options: validated options.

    Raises:
        InputError: the step would need more than :data:`MAX_STEPS` steps.
    """

    def __init__(self, grasp: Grasp, options: IncrementalOptions) -> None:
        w0_total = float(np.linalg.norm(grasp.space.object_basis.T @ grasp.base_load))
        worst = (w0_total + options.alpha_limit) / options.step
        if worst > MAX_STEPS:
            raise InputError(
                options.where("step"),
                f"a load step of {options.step:g} N would take up to {worst:.3g} steps to "
                f"apply the base load ({w0_total:.3g} N) and reach alpha_limit = "
                f"{options.alpha_limit:g} N (at most {MAX_STEPS:g}); give a larger step or "
                "a smaller alpha_limit",
            )
        self.grasp = grasp
        self.options = options
        self._settled: dict[float, Any] = {}
        self._stiffness_error: DegenerateGraspError | None = None
        self._checked = False

    def solve(self, direction: Array) -> StabilityResult:
        """Largest disturbance along a unit world wrench direction ``(f, m)``, shape (6,).

        Raises:
            DegenerateGraspError: ``Kc`` does not exist (checked on the first call; the same
                error on every call).
        """
        if not self._checked:  # it does not depend on the direction: once per grasp
            try:
                self.grasp.check_contact_stiffness("incremental")
            except DegenerateGraspError as exc:
                self._stiffness_error = exc
            self._checked = True
        if self._stiffness_error is not None:
            raise self._stiffness_error.with_traceback(None)
        opts = self.options
        return _algorithm_1(
            self.grasp,
            direction,
            opts.step,
            opts.alpha_limit,
            opts.record_path,
            self._settled,
            checked=True,
        )


def solve_incremental(grasp: Grasp, direction: Array, **options: Any) -> StabilityResult:
    """Algorithm 1 along one direction (6D world wrench direction).

    Args:
        grasp: the grasp.
        direction: unit world wrench direction ``(f, m)``, shape (6,).
        **options: fields of :class:`IncrementalOptions` (``step`` [N], ``alpha_limit``
            [N], ``record_path``).
    """
    return IncrementalSolver(grasp, IncrementalOptions.parse(options)).solve(direction)


def _algorithm_1(
    grasp: Grasp,
    direction: Array,
    step: float,
    alpha_limit: float,
    record_path: bool,
    settled: dict[float, Any] | None,
    checked: bool = False,
) -> StabilityResult:
    """Algorithm 1 with validated options; ``settled`` caches the base-load state by step.

    ``checked``: :meth:`Grasp.check_contact_stiffness` has passed (the solver's first call).

    The step is computed with the operations of the library functions it stands for
    (:func:`~pingrasp.model.stiffness.saddle_solve`, :meth:`Grasp.cone_margins`), on
    preallocated arrays and without their input checks, so the numbers are theirs bit for
    bit (issue 12); the pose is kept as arrays and validated as a :class:`Pose` where one
    is returned or kept.
    """
    if not checked:
        grasp.check_contact_stiffness("incremental")
    hand = grasp.hand
    space = grasp.space
    basis = space.object_basis
    d = basis.T @ np.asarray(direction, dtype=float)
    w0 = basis.T @ grasp.base_load
    phi_i = grasp.preload_vector()
    phi_r = np.zeros_like(phi_i)
    fingers = list(grasp.fingers)
    cs = grasp.fingertip_compliance()
    cq = grasp.joint_compliance()

    cmat = grasp.contact_compliance()
    g = grasp.grasp_map()
    pose = grasp.pose
    position, rotation = pose.position, pose.rotation
    q = grasp.q
    reference_pose = pose
    energy = 0.0
    energy_paper = 0.0
    alpha = 0.0
    steps = 0
    path_alpha, path_q, path_pose, path_forces = [0.0], [q], [pose.matrix()], [phi_i]
    n, m = grasp.n_contacts, space.n_components

    finger_objs = [hand.finger(f) for f in fingers]
    ik = _Tracker(hand, finger_objs, np.array([c.local_point for c in grasp.contacts]))
    points_o = np.array([c.point for c in grasp.contacts])
    frames_o = np.array([c.frame for c in grasp.contacts])
    sel = space.component_basis
    sel_t = sel.T
    kkt = _Saddle(g.shape[0], g.shape[1])
    # issue 15: servo torques τ = Kq (q_ref ⊖ q) within the torque limits of moving joints
    t_limits = torque_limits(grasp)
    t_moving = np.array(sorted({i for f in finger_objs for i in f.v_indices}), dtype=np.intp)
    t_idx = limited_joints(t_limits, t_moving)
    q_ref = reference_configuration(grasp) if t_idx.size else grasp.q
    limiting: dict[str, Any] = {}
    soft = is_soft(grasp.contacts) if grasp.has_soft_contacts else None
    # the exact cone of point contacts (Grasp.cone_margins → friction_margin), inlined
    mu = np.array([c.mu for c in grasp.contacts], dtype=float)
    exact_cone = soft is None and (grasp.cone == "exact" or m == 2)
    # line 16's rotation vector only matters where the step moves a rotational dof
    rotation_needed = bool(np.any((basis[3:, :] != 0) & (d != 0)[None, :]))

    def advance(dw: Array) -> tuple[str | None, str | None, NDArray[np.floating[Any]]]:
        """One step of NEW_STATE; returns (failure mode, contact, δX)."""
        nonlocal cmat, g, position, rotation, q, phi_r
        dx, dphi = kkt.solve(g, cmat, dw)
        twist = basis @ dx
        position = position + twist[:3]
        rotation = pin.exp3(twist[3:]) @ rotation
        if not (math.isfinite(float(position.sum())) and math.isfinite(float(rotation.sum()))):
            Pose(position, rotation)  # NaN or inf: the pose's own error, as before
        points = position + points_o @ rotation.T
        phi_r = phi_r + dphi
        q_new, jv = ik.track(q, points)
        if q_new is None:
            return "joint_limit", None, dx
        q = q_new
        frames = rotation @ frames_o
        if soft is not None:  # soft pads: the 6 × 4 blocks and the tips' spin rows
            jws = hand.points_jacobians(q, finger_objs, ik.local).angular
            jc = mixed_hand_jacobian(frames, jv, jws, soft)
            g = mixed_grasp_map(points, frames, position, space, soft)
        else:
            jc = np.vstack([sel_t @ r.T @ j for r, j in zip(frames, jv, strict=True)])
            g = grasp_map(points, frames, position, space)
        cmat = contact_compliance(jc, cq, cs)
        phi = phi_r + phi_i
        if exact_cone:
            f = phi.reshape(n, m)
            margins = mu * f[:, -1] - np.linalg.norm(f[:, :-1], axis=1)
        else:
            margins = grasp.cone_margins(phi)
        if margins.min() < 0:
            k = int(np.argmin(margins))
            if soft is not None:
                phi = split_components(phi, soft)[0]
            else:
                phi = phi.reshape(n, m)
            mode = "separation" if phi[k, -1] <= 0 else "slip"
            return mode, grasp.contacts[k].finger, dx
        if t_idx.size:
            tau = servo_torques(grasp, q, q_ref)
            over = torque_margins(tau, t_limits, t_idx)
            if np.any(over < 0):
                dof = int(t_idx[int(np.argmin(over))])
                limiting["joint"] = hand.joint_names[dof]
                limiting["torque_limit"] = {
                    "joint": hand.joint_names[dof],
                    "torque": float(tau[dof]),
                    "limit": float(t_limits[dof]),
                    "deflection": float(tau[dof] / grasp.gains[dof]),
                    "note": "the first step past the limit (the limit lies in the bracket)",
                }
                return "torque_limit", None, dx
        return None, None, dx

    # the base load, in steps of the same size (once per grasp and step when cached)
    w0_norm = float(np.linalg.norm(w0))
    cached = settled.get(step) if settled is not None else None
    if cached is not None:
        cmat, g, pose, q, phi_r, steps, failure = cached
        position, rotation = pose.position, pose.rotation
        phi_r = phi_r.copy()
        if failure is not None:
            return _pack(
                grasp, d, 0.0, "base_load_not_held", failure[1], grasp.pose, pose, q,
                phi_r + phi_i, 0.0, 0.0, steps, {"base_load_failure": failure[0]},
                path_alpha, path_q, path_pose, path_forces, record_path,
            )  # fmt: skip
        reference_pose = pose
        path_q[0], path_pose[0], path_forces[0] = q, pose.matrix(), phi_r + phi_i
    elif w0_norm > 0:
        k_base = max(1, int(np.ceil(w0_norm / step)))
        for _ in range(k_base):
            steps += 1
            mode, contact, _ = advance(w0 / k_base)
            if mode is not None:
                pose = Pose(position, rotation)
                if settled is not None:
                    settled[step] = (cmat, g, pose, q, phi_r.copy(), steps, (mode, contact))
                return _pack(
                    grasp,
                    d,
                    0.0,
                    "base_load_not_held",
                    contact,
                    reference_pose,
                    pose,
                    q,
                    phi_r + phi_i,
                    0.0,
                    0.0,
                    steps,
                    {"base_load_failure": mode},
                    path_alpha,
                    path_q,
                    path_pose,
                    path_forces,
                    record_path,
                )
        pose = Pose(position, rotation)
        reference_pose = pose
        # the path starts at the settled reference state, like the equilibrium solver's
        path_q[0], path_pose[0], path_forces[0] = q, pose.matrix(), phi_r + phi_i
    if settled is not None and cached is None:
        settled[step] = (cmat, g, pose, q, phi_r.copy(), steps, None)
    mode = None
    contact = None
    sd = step * d
    while mode is None:
        if alpha + step > alpha_limit:
            mode = "search_limit"
            break
        saved = (position, rotation, q, phi_r.copy())
        steps += 1
        mode, contact, dx = advance(sd)
        if mode is not None:
            position, rotation, q, phi_r = saved
            break
        energy += (alpha + 0.5 * step) * float(d @ dx)
        if rotation_needed:
            rotvec = Rotation.from_matrix(rotation).as_rotvec()
            xo = np.concatenate([position, rotvec])
        else:  # the rotation vector's terms are multiplied by zeros: left out, same sum
            xo = np.concatenate([position, _ZERO3])
        energy_paper += float((basis.T @ xo) @ sd)  # Xoᵀ G Kc Gᵀ δXo = Xoᵀ δW
        alpha += step
        if record_path:
            path_alpha.append(alpha)
            path_q.append(q)
            path_pose.append(homogeneous(position, rotation))
            path_forces.append(phi_r + phi_i)
    pose = Pose(position, rotation)
    diag = {"bracket": [alpha, alpha + step], "step": step}
    if mode == "torque_limit":
        diag["torque_limit"] = limiting["torque_limit"]
    return _pack(
        grasp,
        d,
        alpha,
        mode,
        contact,
        reference_pose,
        pose,
        q,
        phi_r + phi_i,
        energy,
        energy_paper,
        steps,
        diag,
        path_alpha,
        path_q,
        path_pose,
        path_forces,
        record_path,
        joint=limiting.get("joint") if mode == "torque_limit" else None,
    )


_ZERO3 = np.zeros(3)


class _Saddle:
    """:func:`~pingrasp.model.stiffness.saddle_solve` for one wrench, on kept arrays.

    The saddle-point matrix ``[[0, G], [Gᵀ, C]]`` and the right-hand side are filled in
    place; the solve is NumPy's (the same LAPACK call, so the same bits); a singular
    system goes to :func:`saddle_solve` itself (its least-squares answer or its error).
    """

    def __init__(self, mo: int, nf: int) -> None:
        self.mo = mo
        self.kkt = np.zeros((mo + nf, mo + nf))
        self.rhs = np.zeros((mo + nf, 1))

    def solve(self, g: Array, c: Array, w: Array) -> tuple[Array, Array]:
        """``(dX, Δφ)`` for the wrench ``w`` (mo,): shapes (mo,) and (nf,)."""
        mo, kkt, rhs = self.mo, self.kkt, self.rhs
        kkt[:mo, mo:] = g
        kkt[mo:, :mo] = g.T
        kkt[mo:, mo:] = c
        rhs[:mo, 0] = -w
        try:
            sol = _solve(kkt, rhs)
        except np.linalg.LinAlgError:
            dxs, dphis = saddle_solve(g, c, w[None, :])
            return dxs[0], dphis[0]
        return sol[:mo, 0], sol[mo:, 0]


def _raise_singular(err: Any, flag: Any) -> None:
    raise np.linalg.LinAlgError("Singular matrix")


def _raise_lstsq(err: Any, flag: Any) -> None:
    raise np.linalg.LinAlgError("SVD did not converge in Linear Least Squares")


def _solve(a: Array, b: Array) -> Array:
    """``np.linalg.solve(a, b)`` for float (n, n) and (n, k), without its argument checks."""
    if _umath_linalg is None:  # pragma: no cover - NumPy without the gufunc module
        return np.asarray(np.linalg.solve(a, b))
    with np.errstate(
        call=_raise_singular, invalid="call", over="ignore", divide="ignore", under="ignore"
    ):
        return np.asarray(_umath_linalg.solve(a, b, signature="dd->d"))


def _lstsq(a: Array, b: Array, rcond: float) -> Array:
    """``np.linalg.lstsq(a, b, rcond)[0]`` for float (m, n) and (m,), without its checks."""
    if _umath_linalg is None:  # pragma: no cover - NumPy without the gufunc module
        return np.asarray(np.linalg.lstsq(a, b, rcond=rcond)[0])
    with np.errstate(
        call=_raise_lstsq, invalid="call", over="ignore", divide="ignore", under="ignore"
    ):
        x = _umath_linalg.lstsq(a, b[:, None], rcond, signature="ddd->ddid")[0]
    return np.asarray(x[:, 0])


def _private_gufuncs_agree() -> bool:
    """Whether this NumPy's private gufuncs behave as :func:`_solve` and :func:`_lstsq` expect.

    ``numpy.linalg._umath_linalg`` is not public API: its call signature may change
    between NumPy versions. Checked once at import on small systems against the public
    functions (bit for bit); on any difference or error the public functions are used.
    """
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(4, 4)), rng.normal(size=(4, 2))
    j, e = rng.normal(size=(3, 4)), rng.normal(size=3)
    try:
        return bool(
            np.array_equal(_solve(a, b), np.linalg.solve(a, b))
            and np.array_equal(_lstsq(j, e, 1e-12), np.linalg.lstsq(j, e, rcond=1e-12)[0])
        )
    except Exception:  # pragma: no cover - depends on the NumPy version
        return False


if _umath_linalg is not None and not _private_gufuncs_agree():  # pragma: no cover
    _umath_linalg = None


class _Tracker:
    """IK of line 11: the finger contact points onto targets, warm-started.

    Args:
        hand: the hand.
        fingers: the contact fingers.
        local: the contact points in their tip frames [m], shape (n, 3).
    """

    def __init__(self, hand: Hand, fingers: list[Finger], local: Array) -> None:
        self.hand, self.fingers, self.local = hand, fingers, local
        self.lo, self.hi = hand.lower_limits, hand.upper_limits
        # the last kinematics evaluated: the next step's IK starts at that configuration
        self._last: tuple[bytes, Array, Array] = (b"", np.zeros((0, 3)), np.zeros((0, 3, 0)))

    def _points(self, q: Array) -> tuple[Array, Array]:
        """Contact points (n, 3) and their Jacobians (n, 3, nv) at ``q`` (kept for the next)."""
        key = q.tobytes()
        if key == self._last[0]:
            return self._last[1], self._last[2]
        p, jv, _ = self.hand.points_jacobians(q, self.fingers, self.local)
        p.setflags(write=False)
        jv.setflags(write=False)
        self._last = (key, p, jv)
        return p, jv

    def track(self, q: Array, targets: Array) -> tuple[Array | None, Array]:
        """The configuration with the contact points on ``targets`` (n, 3).

        Gauss-Newton with minimum-norm steps (the minimum joint change, to first order) from
        the previous configuration ``q``; falls back to :meth:`Hand.inverse_kinematics` when
        it does not converge. Returns (configuration or None when a joint limit or the
        workspace stops the fingers, the contact-point Jacobians at the solution (n, 3, nv)).
        """
        hand, model = self.hand, self.hand.model
        for _ in range(20):
            p, jv = self._points(q)
            err = (p - targets).ravel()
            # converged, or stalled: a finger with fewer than 3 joints cannot follow its
            # target beyond first order; the residual (orthogonal to its motions) is left
            # to the contact
            if float(np.abs(err).max()) < 1e-12:
                return self._within_limits(q), jv
            dq = _lstsq(jv.reshape(-1, jv.shape[-1]), -err, 1e-12)
            if float(np.abs(dq).max()) < 1e-13:
                return self._within_limits(q), jv
            q = pin.integrate(model, q, dq)
        fingers, local = self.fingers, self.local
        res = hand.inverse_kinematics(
            {f.name: t for f, t in zip(fingers, targets, strict=True)},
            q,
            local_points={f.name: lp for f, lp in zip(fingers, local, strict=True)},
            tol=1e-10,
        )
        if not res.success:
            return None, np.zeros((0, 3, hand.nv))
        return res.q, hand.points_jacobians(res.q, fingers, local).linear

    def _within_limits(self, q: Array) -> Array | None:
        v = self.hand.to_tangent(q)
        if np.any(v < self.lo - 1e-12) or np.any(v > self.hi + 1e-12):
            return None
        return q


def _pack(
    grasp: Grasp,
    d: Array,
    alpha: float,
    mode: str,
    contact: str | None,
    reference: Pose,
    pose: Pose,
    q: Array,
    phi: Array,
    energy: float,
    energy_paper: float,
    steps: int,
    diag: dict[str, Any],
    path_alpha: list[float],
    path_q: list[Array],
    path_pose: list[Array],
    path_forces: list[Array],
    record: bool,
    joint: str | None = None,
) -> StabilityResult:
    basis = grasp.space.object_basis
    n, m = grasp.n_contacts, grasp.space.n_components
    dth = Rotation.from_matrix(pose.rotation @ reference.rotation.T).as_rotvec()
    disp = basis.T @ np.concatenate([pose.position - reference.position, dth])
    diag = {"steps": steps, "newton_iterations": 0, **diag}
    k = len(path_alpha) if record else 0
    if grasp.has_soft_contacts:  # forces (n, 3); the pads' moments in the diagnostics
        soft = is_soft(grasp.contacts)
        phi, moments = split_components(phi, soft)
        diag["contact_moments"] = moments.tolist()
        path_forces = [split_components(f, soft)[0] for f in path_forces]
    return StabilityResult(
        alpha_max=alpha,
        direction=d,
        wrench=alpha * d,
        base_load=basis.T @ grasp.base_load,
        displacement=disp,
        pose=pose.matrix(),
        q=q,
        contact_forces=np.asarray(phi).reshape(n, m),
        energy=energy,
        limiting_contact=contact,
        limiting_joint=joint,
        mode=mode,  # type: ignore[arg-type]
        method="incremental",
        diagnostics=diag,
        energy_paper=energy_paper,
        path_alpha=np.array(path_alpha[:k]),
        path_q=np.array(path_q[:k]).reshape(k, grasp.q.size),
        path_pose=np.array(path_pose[:k]).reshape(k, 4, 4),
        path_forces=np.array(path_forces[:k]).reshape(k, n, m),
    )
