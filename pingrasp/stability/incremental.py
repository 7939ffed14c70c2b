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

import dataclasses
import math
from collections.abc import Sequence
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

_ZERO3 = np.zeros(3)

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
        _check_steps(grasp, options)
        self.grasp = grasp
        self.options = options
        self._settled: dict[float, _Base] = {}
        self._stiffness_error: DegenerateGraspError | None = None
        self._checked = False

    def solve(self, direction: Array) -> StabilityResult:
        """Largest disturbance along a unit world wrench direction ``(f, m)``, shape (6,).

        Raises:
            DegenerateGraspError: ``Kc`` does not exist (checked on the first call; the same
                error on every call).
        """
        return self.solve_many(np.asarray(direction, dtype=float)[None, :])[0]

    def solve_many(self, directions: Array) -> list[StabilityResult]:
        """:meth:`solve` for unit world wrench directions (k, 6), run together.

        The directions take their load steps in lock step (one stacked computation per
        step); each result is the one :meth:`solve` gives, bit for bit.

        Raises:
            DegenerateGraspError: as :meth:`solve`.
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
        bases = [self._settled.get(opts.step)]
        results = _algorithm_1(
            [self.grasp],
            np.asarray(directions, dtype=float).reshape(-1, 6),
            opts.step,
            opts.alpha_limit,
            opts.record_path,
            bases,
        )
        if bases[0] is not None:
            self._settled[opts.step] = bases[0]
        return results[0]


def _check_steps(grasp: Grasp, options: IncrementalOptions) -> None:
    """Refuse a step that would need more than :data:`MAX_STEPS` steps (InputError)."""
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
    grasps: Sequence[Grasp],
    directions: Array,
    step: float,
    alpha_limit: float,
    record_path: bool,
    bases: list[_Base | None],
) -> list[list[StabilityResult]]:
    """Algorithm 1 for grasps of one :func:`batch_key` along world directions, together.

    The directions are unit world wrench directions (k, 6); every (grasp, direction) run
    takes its load steps in lock step with the others.

    ``bases``: each grasp's state settled under the base load at this step, or None (then
    it is computed, and stored in the list). :meth:`Grasp.check_contact_stiffness` has
    passed for every grasp. Returns the results grasp by grasp, direction by direction.

    The runs take the same load steps, so each step is computed for all of them at once
    (:class:`_Batch`); each run's numbers are those of running it alone, bit for bit
    (issue 12, session 5). The step is computed with the operations of the library
    functions it stands for (:func:`~pingrasp.model.stiffness.saddle_solve`,
    :meth:`Grasp.cone_margins`), without their input checks; the pose is validated as a
    :class:`Pose` where one is returned or kept.
    """
    batch = _Batch(grasps)
    basis = batch.basis
    ds = [basis.T @ np.asarray(d6, dtype=float) for d6 in directions]
    missing = [i for i, b in enumerate(bases) if b is None]
    if missing:
        for i, b in zip(missing, batch.settle(missing, step), strict=True):
            bases[i] = b
    settled = [b for b in bases if b is not None]
    results: list[list[StabilityResult | None]] = [[None] * len(ds) for _ in grasps]
    runs: list[tuple[int, int]] = []  # (grasp, direction) of each run
    for gi, (grasp, base) in enumerate(zip(grasps, settled, strict=True)):
        phi_i = batch.phi_i[gi]
        if base.failure is None:
            runs += [(gi, j) for j in range(len(ds))]
            continue
        mode, contact = base.failure
        for j, d in enumerate(ds):
            results[gi][j] = _pack(
                grasp, d, 0.0, "base_load_not_held", contact, grasp.pose, base.pose, base.q,
                base.phi_r + phi_i, 0.0, 0.0, base.steps, {"base_load_failure": mode},
                [0.0], [grasp.q], [grasp.pose.matrix()], [phi_i], record_path,
            )  # fmt: skip
    k = len(runs)
    if not k:
        return [[res for res in row if res is not None] for row in results]
    of_grasp = np.array([gi for gi, _ in runs], dtype=np.intp)
    st = batch.states([settled[gi] for gi in of_grasp], of_grasp)
    alpha = 0.0
    steps = [settled[gi].steps for gi in of_grasp]
    energy, energy_paper = [0.0] * k, [0.0] * k
    paths = []
    for gi in of_grasp:
        base = settled[gi]
        paths.append(([0.0], [base.q], [base.pose.matrix()], [base.phi_r + batch.phi_i[gi]]))
    # line 16's rotation vector only matters where the step moves a rotational dof
    rotation_needed = [bool(np.any((basis[3:, :] != 0) & (d != 0)[None, :])) for d in ds]
    sd = np.array([step * ds[j] for _, j in runs]).reshape(k, basis.shape[1])
    ends: list[tuple[str, str | None, dict[str, Any]]] = [("", None, {})] * k
    last = [0.0] * k  # the last admissible α of each run
    final: list[tuple[Array, Array, Array, Array]] = [(_ZERO3, _ZERO3, _ZERO3, _ZERO3)] * k
    while st.runs.size:
        if alpha + step > alpha_limit:
            for row, r in enumerate(st.runs):
                ends[r], last[r] = ("search_limit", None, {}), alpha
                final[r] = (st.position[row], st.rotation[row], st.q[row], st.phi_r[row])
            break
        saved = (st.position, st.rotation, st.q, st.phi_r)  # (advance replaces them)
        for r in st.runs:
            steps[r] += 1
        outcome, dx = batch.advance(st, sd[st.runs])
        keep = []
        for row, r in enumerate(st.runs):
            if outcome[row] is not None:
                ends[r], last[r] = outcome[row], alpha  # type: ignore[assignment]
                final[r] = (saved[0][row], saved[1][row], saved[2][row], saved[3][row])
                continue
            keep.append(row)
            d, dxr = ds[runs[r][1]], dx[row]
            energy[r] += (alpha + 0.5 * step) * float(d @ dxr)
            position, rotation = st.position[row], st.rotation[row]
            if rotation_needed[runs[r][1]]:
                rotvec = Rotation.from_matrix(rotation).as_rotvec()
                xo = np.concatenate([position, rotvec])
            else:  # the rotation vector's terms are multiplied by zeros: left out, same sum
                xo = np.concatenate([position, _ZERO3])
            energy_paper[r] += float((basis.T @ xo) @ sd[r])  # Xoᵀ G Kc Gᵀ δXo = Xoᵀ δW
        alpha += step
        if len(keep) < st.runs.size:
            st = st.rows(np.array(keep, dtype=np.intp))
        if record_path:
            for row, r in enumerate(st.runs):
                path = paths[r]
                path[0].append(alpha)
                path[1].append(st.q[row].copy())
                path[2].append(homogeneous(st.position[row], st.rotation[row]))
                path[3].append(st.phi_r[row] + batch.phi_i[of_grasp[r]])
    for r, (gi, j) in enumerate(runs):
        mode, contact, limiting = ends[r]
        a = last[r]
        diag: dict[str, Any] = {"bracket": [a, a + step], "step": step}
        if mode == "torque_limit":
            diag["torque_limit"] = limiting["torque_limit"]
        position, rotation, q, phi_r = final[r]
        results[gi][j] = _pack(
            grasps[gi], ds[j], a, mode, contact, settled[gi].pose, Pose(position, rotation),
            q.copy(), phi_r + batch.phi_i[gi], energy[r], energy_paper[r], steps[r], diag,
            *paths[r], record_path,
            joint=limiting.get("joint") if mode == "torque_limit" else None,
        )  # fmt: skip
    return [[res for res in row if res is not None] for row in results]


def batch_key(grasp: Grasp) -> tuple[Any, ...]:
    """What grasps must share to run Algorithm 1 together (:func:`solve_grasps`).

    The hand, the configuration and pose at rest, the contacts' geometry (finger, points,
    frames, soft or not), the space, the cone model, the base load and the torque limits;
    the gains, fingertip compliances, preloads and friction coefficients may differ.
    """
    contacts = tuple(
        (c.finger, c.point.tobytes(), c.frame.tobytes(), np.asarray(c.local_point).tobytes())
        for c in grasp.contacts
    )
    soft = tuple(is_soft(grasp.contacts)) if grasp.has_soft_contacts else None
    return (
        id(grasp.hand),
        grasp.q.tobytes(),
        grasp.pose.matrix().tobytes(),
        contacts,
        soft,
        grasp.space,
        grasp.cone,
        np.asarray(grasp.base_load).tobytes(),
        torque_limits(grasp).tobytes(),
    )


def solve_grasps(
    grasps: Sequence[Grasp],
    directions: Array,
    options: IncrementalOptions,
    stiffness_checked: bool = False,
) -> list[list[StabilityResult]]:
    """Algorithm 1 for several grasps along unit world wrench directions (k, 6), together.

    Grasps of one :func:`batch_key` (e.g. one geometry under several gains, as a sweep's
    chunk) take their load steps in lock step: the same results as
    ``IncrementalSolver(grasp, options).solve(d)`` for each, bit for bit, computed faster.
    ``stiffness_checked``: the caller has run :meth:`Grasp.check_contact_stiffness` on
    every grasp (a sweep, which labels a degenerate grasp's rows itself).

    Raises:
        InputError: the step would need more than :data:`MAX_STEPS` steps for a grasp.
        DegenerateGraspError: ``Kc`` does not exist for a grasp (the first such grasp).
    """
    for grasp in grasps:
        _check_steps(grasp, options)
        if not stiffness_checked:
            grasp.check_contact_stiffness("incremental")
    groups: dict[tuple[Any, ...], list[int]] = {}
    for i, grasp in enumerate(grasps):
        groups.setdefault(batch_key(grasp), []).append(i)
    out: list[list[StabilityResult]] = [[] for _ in grasps]
    dirs = np.asarray(directions, dtype=float).reshape(-1, 6)
    for members in groups.values():
        bases: list[_Base | None] = [None] * len(members)
        results = _algorithm_1(
            [grasps[i] for i in members], dirs, options.step, options.alpha_limit,
            options.record_path, bases,
        )  # fmt: skip
        for i, res in zip(members, results, strict=True):
            out[i] = res
    return out


@dataclass(frozen=True)
class _Base:
    """The state settled under the base load (shared by every direction of one step).

    ``failure``: (mode, contact) of the step that could not hold it, else None; ``p, jv``:
    the contact points and their Jacobians at ``q``.
    """

    cmat: Array
    g: Array
    pose: Pose
    q: Array
    phi_r: Array
    steps: int
    failure: tuple[str, str | None] | None
    p: Array
    jv: Array


@dataclass
class _States:
    """The states of the runs still stepping, stacked (row ``i`` is run ``runs[i]``).

    Pose, configuration, forces, ``G``, ``C``, and the contact points (r, n, 3) and their
    Jacobians (r, n, 3, nv) at ``q``; ``grasp``: each row's grasp in the batch.
    """

    runs: NDArray[np.intp]
    grasp: NDArray[np.intp]
    position: Array
    rotation: Array
    q: Array
    phi_r: Array
    g: Array
    cmat: Array
    p: Array
    jv: Array

    def rows(self, keep: NDArray[np.intp]) -> _States:
        """The states of rows ``keep`` only."""
        return _States(*(getattr(self, f.name)[keep] for f in dataclasses.fields(self)))


class _Batch:
    """One step of NEW_STATE for many runs at once (issue 12, session 5).

    A run is one grasp along one direction; the grasps share a :func:`batch_key`. The
    operations are those of one run, stacked: elementwise arithmetic, and LAPACK's and
    BLAS's calls once per run (NumPy's stacked ``solve``, ``lstsq`` and ``matmul``), so
    each run's numbers do not depend on the others (tests/test_s5incremental_batch.py).
    Pinocchio's kinematics are evaluated run by run.
    """

    def __init__(self, grasps: Sequence[Grasp]) -> None:
        grasp = grasps[0]
        hand = grasp.hand
        space = grasp.space
        self.grasps, self.hand, self.space = list(grasps), hand, space
        self.basis = space.object_basis
        self.n, self.m = grasp.n_contacts, space.n_components
        self.fingers = [hand.finger(f) for f in grasp.fingers]
        self.ik = _Tracker(hand, self.fingers, np.array([c.local_point for c in grasp.contacts]))
        self.points_o = np.array([c.point for c in grasp.contacts])
        self.frames_o = np.array([c.frame for c in grasp.contacts])
        self.sel_t = space.component_basis.T
        g = grasp.grasp_map()
        self.kkt = _Saddle(g.shape[0], g.shape[1])
        # what the grasps may differ in, one entry per grasp
        self.phi_i = np.array([gr.preload_vector() for gr in grasps])
        self.cs = np.array([gr.fingertip_compliance() for gr in grasps])
        self.cq = np.array([gr.joint_compliance() for gr in grasps])
        self.mu = np.array([[c.mu for c in gr.contacts] for gr in grasps], dtype=float)
        # issue 15: servo torques τ = Kq (q_ref ⊖ q) within the torque limits of moving joints
        self.t_limits = torque_limits(grasp)
        moving = np.array(sorted({i for f in self.fingers for i in f.v_indices}), dtype=np.intp)
        self.t_idx = limited_joints(self.t_limits, moving)
        self._t_lim = self.t_limits[self.t_idx]
        self.q_ref = np.array(
            [reference_configuration(gr) if self.t_idx.size else gr.q for gr in grasps]
        )
        self.gains = np.array([gr.gains for gr in grasps], dtype=float)
        self.soft = is_soft(grasp.contacts) if grasp.has_soft_contacts else None
        # the exact cone of point contacts (Grasp.cone_margins → friction_margin), inlined
        self.exact_cone = self.soft is None and (grasp.cone == "exact" or self.m == 2)

    def _of(self, values: Array, grasp: NDArray[np.intp]) -> Array:
        """Per-grasp ``values`` for rows of grasps ``grasp`` (one grasp: its entry, broadcast)."""
        return values[0] if len(self.grasps) == 1 else values[grasp]

    def states(self, bases: Sequence[_Base], grasp: NDArray[np.intp]) -> _States:
        """Stacked states starting at ``bases`` (one per row; rows of grasps ``grasp``)."""
        return _States(
            runs=np.arange(len(bases), dtype=np.intp),
            grasp=np.asarray(grasp, dtype=np.intp),
            position=np.array([b.pose.position for b in bases]).reshape(-1, 3),
            rotation=np.array([b.pose.rotation for b in bases]).reshape(-1, 3, 3),
            q=np.array([b.q for b in bases]).reshape(len(bases), -1),
            phi_r=np.array([b.phi_r for b in bases]).reshape(len(bases), -1),
            g=np.array([b.g for b in bases]).reshape(len(bases), *self.kkt.shape),
            cmat=np.array([b.cmat for b in bases]).reshape(len(bases), *self.kkt.c_shape),
            p=np.array([b.p for b in bases]).reshape(len(bases), self.n, 3),
            jv=np.array([b.jv for b in bases]).reshape(len(bases), self.n, 3, self.hand.nv),
        )

    def settle(self, which: Sequence[int], step: float) -> list[_Base]:
        """Apply the base load to grasps ``which`` in steps of at most ``step``, from rest."""
        grasps = [self.grasps[i] for i in which]
        first = grasps[0]
        w0 = self.basis.T @ first.base_load
        rest = []
        for grasp in grasps:
            p, jv = self.ik.points(grasp.q)
            rest.append(
                _Base(
                    grasp.contact_compliance(), grasp.grasp_map(), grasp.pose, grasp.q,
                    np.zeros_like(self.phi_i[0]), 0, None, p, jv,
                )
            )  # fmt: skip
        w0_norm = float(np.linalg.norm(w0))
        if w0_norm == 0:
            return rest
        out: list[_Base | None] = [None] * len(grasps)
        st = self.states(rest, np.asarray(which, dtype=np.intp))
        k_base = max(1, int(np.ceil(w0_norm / step)))
        dw = w0 / k_base
        for steps in range(1, k_base + 1):
            if not st.runs.size:
                break
            outcome, _ = self.advance(st, np.broadcast_to(dw, (st.runs.size, dw.size)))
            keep = []
            for row, r in enumerate(st.runs):
                end = outcome[row]
                if end is None and steps < k_base:
                    keep.append(row)
                    continue
                failure = None if end is None else (end[0], end[1])
                out[r] = _Base(
                    st.cmat[row], st.g[row], Pose(st.position[row], st.rotation[row]),
                    st.q[row].copy(), st.phi_r[row].copy(), steps, failure,
                    st.p[row].copy(), st.jv[row].copy(),
                )  # fmt: skip
            if len(keep) < st.runs.size:
                st = st.rows(np.array(keep, dtype=np.intp))
        return [b for b in out if b is not None]

    def advance(
        self, st: _States, dw: Array
    ) -> tuple[list[tuple[str, str | None, dict[str, Any]] | None], Array]:
        """One step of NEW_STATE for every row of ``st`` under wrench steps ``dw`` (r, mo).

        Updates ``st`` in place (a failed step leaves its row as Algorithm 1 does: the
        caller restores what it needs). Returns each row's outcome (None: the step holds;
        else (failure mode, contact, torque-limit details)) and the steps ``δX`` (r, mo).
        """
        space = self.space
        n, m = self.n, self.m
        dx, dphi = self.kkt.solve_many(st.g, st.cmat, dw)
        twist = np.matmul(self.basis, dx[:, :, None])[:, :, 0]
        position = st.position + twist[:, :3]
        if len(twist) == 1:
            rotation = (pin.exp3(twist[0, 3:]) @ st.rotation[0])[None]
        else:
            rotation = np.stack([pin.exp3(t) for t in twist[:, 3:]]) @ st.rotation
        if not (math.isfinite(float(position.sum())) and math.isfinite(float(rotation.sum()))):
            bad = int(np.flatnonzero(~np.isfinite(position.sum(1) + rotation.sum((1, 2))))[0])
            Pose(position[bad], rotation[bad])  # NaN or inf: the pose's own error, as before
        points = position[:, None, :] + self.points_o @ rotation.transpose(0, 2, 1)
        st.position, st.rotation = position, rotation
        st.phi_r = st.phi_r + dphi
        q, ok, p, jv = self.ik.track(st.q, points, st.p, st.jv)
        outcome: list[tuple[str, str | None, dict[str, Any]] | None] = [None] * st.runs.size
        # (the rows' arrays are replaced, never changed in place: the caller keeps the
        # previous ones to restore a failed run)
        if ok.all():
            sel: slice | NDArray[np.intp] = slice(None)
            rows = np.arange(st.runs.size)
            st.q, st.p, st.jv = q, p, jv
        else:
            for row in np.flatnonzero(~ok):
                outcome[row] = ("joint_limit", None, {})
            if not ok.any():
                return outcome, dx
            sel = rows = np.flatnonzero(ok)
            st.q, st.p, st.jv = st.q.copy(), st.p.copy(), st.jv.copy()
            st.q[sel], st.p[sel], st.jv[sel] = q[sel], p[sel], jv[sel]
        rot, pts, pos, jvs = rotation[sel], points[sel], position[sel], jv[sel]
        grasp = st.grasp[sel]
        cq, cs = self._of(self.cq, grasp), self._of(self.cs, grasp)
        frames = rot[:, None, :, :] @ self.frames_o[None]  # (r, n, 3, 3)
        g, cmat = st.g.copy(), st.cmat.copy()
        if self.soft is not None:  # soft pads: the 6 × 4 blocks and the tips' spin rows
            for j, row in enumerate(rows):
                jws = self.hand.points_jacobians(st.q[row], self.fingers, self.ik.local).angular
                jc = mixed_hand_jacobian(frames[j], jvs[j], jws, self.soft)
                g[row] = mixed_grasp_map(pts[j], frames[j], pos[j], space, self.soft)
                cq_j = cq if cq.ndim == 2 else cq[j]
                cs_j = cs if cs.ndim == 2 else cs[j]
                cmat[row] = contact_compliance(jc, cq_j, cs_j)
        else:
            jcs = (self.sel_t @ frames.transpose(0, 1, 3, 2)) @ jvs  # (r, n, m, nv)
            jcs = jcs.reshape(jcs.shape[0], n * m, jvs.shape[-1])
            g[sel] = grasp_map(pts, frames, pos, space)
            cmat[sel] = contact_compliance(jcs, cq, cs)
        st.g, st.cmat = g, cmat
        phi = st.phi_r[sel] + self._of(self.phi_i, grasp)
        if self.exact_cone:
            f = phi.reshape(phi.shape[0], n, m)
            ft = f[..., :-1]  # (np.linalg.norm's own operations along the last axis)
            margins = self._of(self.mu, grasp) * f[..., -1] - np.sqrt(np.add.reduce(ft * ft, -1))
        else:
            margins = np.stack(
                [self.grasps[gi].cone_margins(x) for gi, x in zip(grasp, phi, strict=True)]
            )
        worst = margins.min(axis=1)
        slipped = worst < 0
        if slipped.any():
            for j in map(int, np.flatnonzero(slipped)):
                c = int(np.argmin(margins[j]))
                if self.soft is not None:
                    forces = split_components(phi[j], self.soft)[0]
                else:
                    forces = phi[j].reshape(n, m)
                mode = "separation" if forces[c, -1] <= 0 else "slip"
                outcome[rows[j]] = (mode, self.grasps[0].contacts[c].finger, {})
        if self.t_idx.size:
            taus, overs = self._torques(st.q[sel], grasp)
            over = (overs < 0).any(axis=1) & ~slipped
            if over.any():
                for j in map(int, np.flatnonzero(over)):
                    outcome[rows[j]] = self._torque_limit(int(grasp[j]), taus[j], overs[j])
        return outcome, dx

    def _torques(self, q: Array, grasp: NDArray[np.intp]) -> tuple[Array, Array]:
        """Servo torques (r, nv) at configurations ``q`` (r, nq) and their margins (r, l).

        :func:`~pingrasp.model.torque.servo_torques` and ``torque_margins`` row by row
        (elementwise for all rows at once on 1-DoF joints: the same numbers).
        """
        if self.ik.vector:
            tau = self._of(self.gains, grasp) * (self._of(self.q_ref, grasp) - q)
            return tau, 1.0 - np.abs(tau[:, self.t_idx]) / self._t_lim
        pairs = zip(grasp, q, strict=True)
        taus = [servo_torques(self.grasps[g], qi, self.q_ref[g]) for g, qi in pairs]
        overs = [torque_margins(t, self.t_limits, self.t_idx) for t in taus]
        return np.array(taus).reshape(len(q), -1), np.array(overs).reshape(len(q), -1)

    def _torque_limit(
        self, gi: int, tau: Array, over: Array
    ) -> tuple[str, str | None, dict[str, Any]]:
        """The torque-limit outcome of grasp ``gi`` with torques ``tau`` and margins ``over``."""
        grasp = self.grasps[gi]
        dof = int(self.t_idx[int(np.argmin(over))])
        name = self.hand.joint_names[dof]
        limiting = {
            "joint": name,
            "torque_limit": {
                "joint": name,
                "torque": float(tau[dof]),
                "limit": float(self.t_limits[dof]),
                "deflection": float(tau[dof] / grasp.gains[dof]),
                "note": "the first step past the limit (the limit lies in the bracket)",
            },
        }
        return "torque_limit", None, limiting


class _Saddle:
    """:func:`~pingrasp.model.stiffness.saddle_solve` for one wrench, on kept arrays.

    The saddle-point matrix ``[[0, G], [Gᵀ, C]]`` and the right-hand side are filled in
    place; the solve is NumPy's (the same LAPACK call, so the same bits); a singular
    system goes to :func:`saddle_solve` itself (its least-squares answer or its error).
    """

    def __init__(self, mo: int, nf: int) -> None:
        self.mo = mo
        self.shape, self.c_shape = (mo, nf), (nf, nf)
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

    def solve_many(self, g: Array, c: Array, w: Array) -> tuple[Array, Array]:
        """:meth:`solve` for k systems at once: ``g`` (k, mo, nf), ``c`` (k, nf, nf), ``w`` (k, mo).

        One stacked LAPACK solve (the same call per system); when a system is singular,
        each system goes through :meth:`solve`.
        """
        mo = self.mo
        k, size = w.shape[0], self.kkt.shape[0]
        if k == 1:  # (the same LAPACK call on the kept 2-D arrays)
            dx, dphi = self.solve(g[0], c[0], w[0])
            return dx[None], dphi[None]
        kkt = np.zeros((k, size, size))
        kkt[:, :mo, mo:] = g
        kkt[:, mo:, :mo] = g.transpose(0, 2, 1)
        kkt[:, mo:, mo:] = c
        rhs = np.zeros((k, size, 1))
        rhs[:, :mo, 0] = -w
        try:
            sol = _solve(kkt, rhs)
        except np.linalg.LinAlgError:
            pairs = [self.solve(g[i], c[i], w[i]) for i in range(k)]
            return np.array([a for a, _ in pairs]), np.array([b for _, b in pairs])
        return np.ascontiguousarray(sol[:, :mo, 0]), np.ascontiguousarray(sol[:, mo:, 0])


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


def _lstsq_many(a: Array, b: Array, rcond: float) -> Array:
    """:func:`_lstsq` of k systems, ``a`` (k, m, n) and ``b`` (k, m): one stacked call, (k, n)."""
    if _umath_linalg is None:  # pragma: no cover - NumPy without the gufunc module
        return np.array([_lstsq(ai, bi, rcond) for ai, bi in zip(a, b, strict=True)])
    with np.errstate(
        call=_raise_lstsq, invalid="call", over="ignore", divide="ignore", under="ignore"
    ):
        x = _umath_linalg.lstsq(a, b[:, :, None], rcond, signature="ddd->ddid")[0]
    return np.asarray(x[:, :, 0])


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
    """IK of line 11: the finger contact points onto targets, warm-started, for many runs.

    Args:
        hand: the hand.
        fingers: the contact fingers.
        local: the contact points in their tip frames [m], shape (n, 3).
    """

    def __init__(self, hand: Hand, fingers: list[Finger], local: Array) -> None:
        self.hand, self.fingers, self.local = hand, fingers, local
        self.lo, self.hi = hand.lower_limits, hand.upper_limits
        model = hand.model
        #: every joint 1-DoF (revolute, prismatic) and none coupled: Pinocchio's integrate
        #: and difference are then q + v and q₁ − q₀, computed for all runs at once
        self.vector = not hand.has_coupling and all(
            j.nq == 1 and j.nv == 1 for j in model.joints[1:]
        )
        self._neutral = np.asarray(pin.neutral(model))
        self._lo, self._hi = self.lo - 1e-12, self.hi + 1e-12

    def points(self, q: Array) -> tuple[Array, Array]:
        """Contact points (n, 3) and their Jacobians (n, 3, nv) at ``q``."""
        p, jv, _ = self.hand.points_jacobians(q, self.fingers, self.local)
        return p, jv

    def track(
        self, q: Array, targets: Array, p: Array, jv: Array
    ) -> tuple[Array, NDArray[np.bool_], Array, Array]:
        """The configurations with the contact points on ``targets`` (r, n, 3).

        Gauss-Newton with minimum-norm steps (the minimum joint change, to first order) from
        the previous configurations ``q`` (r, nq), whose contact points and Jacobians are
        ``p, jv``; a run that does not converge falls back to
        :meth:`Hand.inverse_kinematics`. Returns (configurations (r, nq); whether each was
        found within the joint limits and the workspace; the contact points (r, n, 3) and
        their Jacobians (r, n, 3, nv) there).
        """
        model = self.hand.model
        ok = np.zeros(len(q), dtype=bool)
        live = np.arange(len(q))  # the runs still iterating; their q, p, jv and targets:
        lq, lp, ljv, lt = q, p, jv, targets
        out: tuple[Array, Array, Array] | None = None  # (rows filled as they finish)
        nv = jv.shape[-1]
        for _ in range(20):
            err = (lp - lt).reshape(live.size, -1)
            # converged, or stalled: a finger with fewer than 3 joints cannot follow its
            # target beyond first order; the residual (orthogonal to its motions) is left
            # to the contact
            going = np.abs(err).max(axis=1) >= 1e-12
            count = int(np.count_nonzero(going))
            if count:
                if count < live.size:
                    dq = _lstsq_many(ljv[going].reshape(count, -1, nv), -err[going], 1e-12)
                else:
                    dq = _lstsq_many(ljv.reshape(count, -1, nv), -err, 1e-12)
                moving = np.abs(dq).max(axis=1) >= 1e-13
                if not moving.all():
                    going[np.flatnonzero(going)[~moving]] = False
                    dq = dq[moving]
                    count = dq.shape[0]
            if not count and out is None:  # every run done at once (the usual case)
                ok[:] = self._within_limits(lq)
                return lq, ok, lp, ljv
            if count < live.size:
                if out is None:
                    out = (q.copy(), p.copy(), jv.copy())
                done = ~going
                rows = live[done]
                out[0][rows], out[1][rows], out[2][rows] = lq[done], lp[done], ljv[done]
                ok[rows] = self._within_limits(lq[done])
                if not count:
                    return out[0], ok, out[1], out[2]
                live, lq, lt = live[going], lq[going], lt[going]
            if self.vector:
                lq = lq + dq
            else:
                pairs = zip(lq, dq, strict=True)
                lq = np.array([pin.integrate(model, qi, dqi) for qi, dqi in pairs])
            moved = self.hand.points_jacobians_many(lq, self.fingers, self.local)
            lp, ljv = moved.position, moved.linear
        if out is None:
            out = (q.copy(), p.copy(), jv.copy())
        out[0][live] = lq
        return self._fallback(out[0], targets, ok, out[1], out[2], live)

    def _fallback(
        self,
        q: Array,
        targets: Array,
        ok: NDArray[np.bool_],
        p: Array,
        jv: Array,
        live: NDArray[np.intp],
    ) -> tuple[Array, NDArray[np.bool_], Array, Array]:
        """:meth:`Hand.inverse_kinematics` for the runs ``live`` Gauss-Newton did not converge."""
        fingers, local = self.fingers, self.local
        for i in live:
            res = self.hand.inverse_kinematics(
                {f.name: t for f, t in zip(fingers, targets[i], strict=True)},
                q[i],
                local_points={f.name: lp for f, lp in zip(fingers, local, strict=True)},
                tol=1e-10,
            )
            if res.success:
                q[i], ok[i] = res.q, True
                p[i], jv[i] = self.points(res.q)
        return q, ok, p, jv

    def _within_limits(self, q: Array) -> NDArray[np.bool_]:
        """Whether each configuration of ``q`` (r, nq) is within the joint limits."""
        if self.vector:
            v = q - self._neutral
        else:
            v = np.array([self.hand.to_tangent(qi) for qi in q]).reshape(len(q), -1)
        # (no NaN here: the kinematics refused non-finite configurations)
        return np.asarray(((v >= self._lo) & (v <= self._hi)).all(axis=1))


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
