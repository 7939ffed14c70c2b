"""Energies of the disturbance: the work along a solution path, and Tsuji's ΔEmin.

:func:`work_along_path` integrates the work ``∫ α d·dX`` of the disturbance along the path
a solver recorded (docs/model.md, "Energy"); for the exact model it equals the rise of the total
potential that :func:`~pingrasp.stability.max_disturbance` reports as ``energy``.

:func:`min_destabilising_energy` is the paper's Eq. 1 (after Tsuji et al.): the smallest
energy at the limit over all disturbance directions, ``ΔEmin = min_d ΔE(α_max(d) d)``,
found by sampling the directions and refining the best samples locally.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline
from scipy.optimize import minimize, minimize_scalar
from scipy.spatial.transform import Rotation

from ..constants import FAILED_AT_REST
from ..exceptions import InputError, SolverError, UnknownNameError
from ..model.grasp import Grasp
from ..model.spatial import safe_unit
from .result import StabilityResult
from .solver import METHODS, make_solver

Array = NDArray[np.float64]


# 4-point Gauss-Legendre rule on [0, 1]: exact for the degree-5 integrand α(t)·X'(t) of
# two cubic splines (the position part); the rotation part adds a smooth factor.
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(4)
_GAUSS_X = 0.5 * (_GAUSS_X + 1.0)
_GAUSS_W = 0.5 * _GAUSS_W


# --------------------------------------------------------------------------- work
def work_along_path(result: StabilityResult, grasp: Grasp) -> float:
    """Work ``∫ α d·dX`` of the disturbance along the recorded path [J].

    The path ``(path_alpha, path_pose)`` starts at the settled reference state. Its points
    are joined by cubic splines of ``α`` and of the object displacement ``(Δp, θ)``
    (``θ`` the rotation vector of ``R R_refᵀ``) in a chord-length parameter, which stays
    smooth through a fold where ``dX/dα`` is infinite; the integrand
    ``α (f·Δp' + m·J_l(θ) θ')`` (``J_l`` the left Jacobian of SO(3), so ``J_l θ'`` is the
    world angular velocity) is integrated by 4-point Gauss-Legendre on each interval. The
    error falls like the fourth power of the spacing of the points: record a dense path
    (equilibrium option ``max_step`` small) for an accurate figure.

    A constant moment in 3D is not a conservative load: its work depends on the rotation
    path, and only the angular velocity (not ``θ'``) gives it. Along an equilibrium path
    it still equals the rise of the stored energy (minus the base load's work), which is
    what :attr:`StabilityResult.energy` reports when the base load has no moment.

    Args:
        result: a result with a recorded path (``record_path=True``) of at least 2 points.
        grasp: the grasp it was computed for (gives the analysed object motions).

    Returns:
        The work [J].

    Raises:
        InputError: the result has no recorded path or does not match the grasp.
    """
    alpha = np.asarray(result.path_alpha, dtype=float)
    poses = np.asarray(result.path_pose, dtype=float)
    if alpha.size < 2 or poses.shape[0] != alpha.size:
        raise InputError(
            "result",
            f"expected a recorded path of >= 2 points, got {alpha.size}; solve with "
            "record_path=True (the linear method records none: its energy is closed-form)",
        )
    basis = grasp.space.object_basis
    direction = np.asarray(result.direction, dtype=float)
    if direction.shape != (basis.shape[1],):
        raise InputError(
            "result",
            f"direction has {direction.size} components but the grasp analyses "
            f"{basis.shape[1]} {grasp.space.dof_names}",
        )
    d6 = basis @ direction
    ref = poses[0]
    dp = poses[:, :3, 3] - ref[:3, 3]
    theta = Rotation.from_matrix(poses[:, :3, :3] @ ref[:3, :3].T).as_rotvec()
    coords = np.column_stack([alpha, dp, theta])
    span = np.ptp(coords, axis=0)
    span = np.where(span > 0, span, 1.0)
    seg = np.linalg.norm(np.diff(coords / span, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-13])
    coords = coords[keep]
    if coords.shape[0] < 2:
        return 0.0
    t = np.concatenate([[0.0], np.cumsum(seg[keep[1:]])])
    spline = CubicSpline(t, coords, axis=0)
    deriv = spline.derivative()
    h = np.diff(t)
    nodes = (t[:-1, None] + h[:, None] * _GAUSS_X[None, :]).ravel()
    weights = (h[:, None] * _GAUSS_W[None, :]).ravel()
    val = spline(nodes)
    der = deriv(nodes)
    omega = _left_jacobian_times(val[:, 4:7], der[:, 4:7])
    rate = der[:, 1:4] @ d6[:3] + omega @ d6[3:]
    return float(np.sum(weights * val[:, 0] * rate))


def _left_jacobian_times(theta: Array, rate: Array) -> Array:
    """``J_l(θ) θ'`` row by row: the world angular velocity of ``exp(θ) R_ref``, (p, 3)."""
    phi = np.linalg.norm(theta, axis=1)
    small = phi < 1e-6
    safe = np.where(small, 1.0, phi)
    a = np.where(small, 0.5 - phi**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    b = np.where(small, 1.0 / 6.0 - phi**2 / 120.0, (safe - np.sin(safe)) / safe**3)
    cross1 = np.cross(theta, rate)
    cross2 = np.cross(theta, cross1)
    return np.asarray(rate + a[:, None] * cross1 + b[:, None] * cross2)


# --------------------------------------------------------------------------- ΔEmin
@dataclass(frozen=True)
class MinEnergyResult:
    """The smallest destabilising energy over the disturbance directions (paper Eq. 1).

    Attributes:
        energy: ΔEmin, the smallest energy at the limit over the directions [J]; 0 when
            the grasp fails at rest (``mode`` says how).
        direction: unit reduced wrench direction of the minimum (Euclidean norm 1, as in
            :attr:`StabilityResult.direction`), shape (mo,).
        result: the stability result at that direction.
        mode: failure mode at the minimum (see ``MODE_DESCRIPTIONS``).
        method: the solver used.
        wrench_space: ``"force"`` (force directions only) or ``"wrench"``.
        lever_arm: length that scales moments in ``"wrench"`` space [m] (see
            :func:`min_destabilising_energy`); 0 in ``"force"`` space.
        sample_directions: the sampled unit reduced wrench directions, shape (s, mo).
        sample_energies: energy at the limit for each sample [J], shape (s,).
        sampled_minimum: the smallest sampled energy [J] (before refinement).
        solves: number of stability solves made.
        diagnostics: ``refined_starts`` (local refinements run), ``spacing`` (typical
            angle between samples [rad]), ``failed`` (directions whose solve failed).
    """

    energy: float
    direction: Array
    result: StabilityResult
    mode: str
    method: str
    wrench_space: str
    lever_arm: float
    sample_directions: Array
    sample_energies: Array
    sampled_minimum: float
    solves: int
    diagnostics: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict (arrays as lists; the result without its path)."""
        return {
            "energy": self.energy,
            "direction": self.direction.tolist(),
            "mode": self.mode,
            "method": self.method,
            "wrench_space": self.wrench_space,
            "lever_arm": self.lever_arm,
            "sample_directions": self.sample_directions.tolist(),
            "sample_energies": self.sample_energies.tolist(),
            "sampled_minimum": self.sampled_minimum,
            "solves": self.solves,
            "result": self.result.to_dict(),
        }


class _Sampler:
    """Map sample vectors ``v`` (unit, in the sampled space) to directions, and solve."""

    def __init__(
        self,
        grasp: Grasp,
        method: str,
        wrench_space: str,
        options: dict[str, Any],
    ) -> None:
        # one solver: the rest check and the settling under the base load are shared
        self.solve_fn: Callable[[Array], StabilityResult] = make_solver(
            grasp, method, **options
        ).solve
        self.grasp = grasp
        self.method = method
        self.options = options
        space = grasp.space
        mo = space.n_object
        if wrench_space == "force":
            self.index = [i for i, dof in enumerate(space.object_dofs) if dof < 3]
            if not self.index:
                raise InputError(
                    "wrench_space",
                    f"the grasp analyses no force direction {space.dof_names}; use 'wrench'",
                )
            self.scale = np.ones(len(self.index))
            self.lever_arm = 0.0
        else:
            self.index = list(range(mo))
            self.lever_arm = grasp.lever_arm()
            self.scale = np.array([1.0 if dof < 3 else self.lever_arm for dof in space.object_dofs])
        self.k = len(self.index)
        self.mo = mo
        self.solves = 0
        self.cache: dict[bytes, StabilityResult | None] = {}
        self.failures: list[tuple[Array, SolverError]] = []

    def direction(self, v: Array) -> Array:
        """Unit reduced wrench direction (mo,) of a sample vector ``v`` (k,)."""
        d = np.zeros(self.mo)
        d[self.index] = self.scale * v
        return np.asarray(d / np.linalg.norm(d))

    def vector(self, direction: Array) -> Array:
        """Unit sample vector (k,) of a reduced wrench direction (mo,)."""
        unit_d = safe_unit(direction)  # user samples: scaled first, no overflow
        if unit_d is None:
            raise InputError("samples", "sample directions must be finite and non-zero")
        other = np.delete(unit_d, self.index)
        if other.size and np.any(np.abs(other) > 1e-12):
            raise InputError("samples", "force-space samples must have zero moment components")
        v = safe_unit(unit_d[self.index] / self.scale)
        if v is None:
            raise InputError("samples", "sample directions must be finite and non-zero")
        return v

    def solve(self, v: Array) -> StabilityResult | None:
        """The result along ``v`` (cached); None when the solver fails there (recorded)."""
        v = np.asarray(v, dtype=float) / float(np.linalg.norm(v))
        key = np.round(v, 14).tobytes()
        if key not in self.cache:
            self.solves += 1
            try:
                self.cache[key] = self.solve_fn(self.direction(v))
            except SolverError as exc:
                self.failures.append((self.direction(v), exc))
                self.cache[key] = None
        return self.cache[key]

    def energy(self, v: Array) -> float:
        """Energy at the limit along ``v`` [J]; inf where the solver fails."""
        res = self.solve(v)
        return np.inf if res is None else res.energy


def min_destabilising_energy(
    grasp: Grasp,
    method: str = "equilibrium",
    samples: int | ArrayLike | None = None,
    wrench_space: str = "force",
    refine: bool = True,
    starts: int = 2,
    refine_tol: float = 1e-4,
    **options: Any,
) -> MinEnergyResult:
    """Tsuji's ΔEmin (paper Eq. 1): the smallest energy at the limit over all directions.

    Each direction ``d`` is solved for its limit ``α_max(d)`` and the energy stored there
    (:attr:`StabilityResult.energy`); ΔEmin is the smallest. Directions are sampled, then
    the best samples are refined locally:

    - ``wrench_space="force"``: force directions. Planar (two force motions): the circle,
      default 36 samples, refined by ``minimize_scalar`` (bounded Brent) on the angle
      between the neighbouring samples. Spatial (three): the sphere, Fibonacci points,
      default 64, refined by Nelder-Mead on azimuth and elevation.
    - ``wrench_space="wrench"``: every analysed motion (forces and moments). A sample is a
      unit vector ``u = (u_f, u_m)`` of the n_object-space with the moment components
      measured per lever arm: the wrench direction is ``(u_f, L u_m)`` normalised, with
      ``L`` the largest distance from the object origin to a contact
      (:meth:`Grasp.lever_arm`), so a moment ``L`` [N·m] weighs like a force of 1 N. The
      energy at the limit depends only on the ray of ``d``, not on its length, so ``L``
      only decides where the samples lie. Three motions (planar): Fibonacci sphere in
      ``(Fx, Fy, Mz/L)``, default 64, Nelder-Mead on two angles; six: the ±axes and
      Halton points on the unit 5-sphere, default 200, Nelder-Mead on ``u`` (normalised).

    Where the grasp fails before any disturbance (``unstable_at_rest``,
    ``base_load_not_held``) ΔEmin is 0 with that mode, from the first solve; a direction
    whose settled state is already at a limit also gives energy 0. A direction whose solve
    raises :class:`~pingrasp.exceptions.SolverError` is kept with energy NaN and listed in
    ``diagnostics["failed"]`` (direction, message); the search goes on without it.

    Args:
        grasp: the grasp.
        method: ``"equilibrium"`` (default), ``"incremental"`` or ``"linear"``.
        samples: number of sample directions, or the directions themselves (reduced
            wrench directions, shape (s, mo), moments in N·m; force space: zero moments).
        wrench_space: ``"force"`` (default) or ``"wrench"``.
        refine: refine the best samples locally.
        starts: how many of the best samples to refine (distinct ones: a start is skipped
            when it lies within two sample spacings of one already chosen).
        refine_tol: angular tolerance of the refinement [rad].
        **options: solver options, passed to :func:`~pingrasp.stability.max_disturbance`.

    Returns:
        The minimum, its direction and result, the samples and the number of solves.

    Raises:
        InputError: bad samples, starts, tolerance or option.
        UnknownNameError: unknown ``method`` or ``wrench_space``.
        DegenerateGraspError: some object motion is unresisted.
        SolverError: every sampled direction failed (the first error is raised).
    """
    if method not in METHODS:
        raise UnknownNameError("method", method, list(METHODS), what="method")
    if wrench_space not in ("force", "wrench"):
        raise UnknownNameError("wrench_space", wrench_space, ["force", "wrench"], "space")
    if isinstance(starts, bool) or not isinstance(starts, int | np.integer) or starts < 1:
        raise InputError("starts", f"expected an integer >= 1, got {starts!r}")
    if not (np.isfinite(refine_tol) and refine_tol > 0):
        raise InputError("refine_tol", f"expected a positive angle [rad], got {refine_tol}")
    grasp.check_resisted()
    sampler = _Sampler(grasp, method, wrench_space, dict(options))
    vectors = _sample_vectors(sampler, samples)

    energies = np.full(len(vectors), np.nan)
    for i, v in enumerate(vectors):
        res = sampler.solve(v)
        if res is None:
            continue  # energy NaN, listed in the diagnostics
        if res.mode in FAILED_AT_REST:
            out = _pack(sampler, v, res, vectors[: i + 1], [*energies[:i], 0.0], 0.0, wrench_space)
            out.diagnostics.update(refined_starts=0, spacing=0.0, failed=_failed(sampler))
            return out
        energies[i] = res.energy
    if not np.any(np.isfinite(energies)):
        raise sampler.failures[0][1]
    order = np.argsort(energies, kind="stable")  # NaN (failed solves) last
    best_v = vectors[int(order[0])]
    best_e = float(energies[order[0]])
    sampled_min = best_e
    spacing = _spacing(sampler.k, len(vectors))
    refined = 0
    if refine and sampler.k >= 2 and best_e > 0:
        chosen: list[Array] = []
        for i in order:
            if len(chosen) >= starts:
                break
            v = vectors[int(i)]
            if any(_angle(v, c) < 2.0 * spacing for c in chosen):
                continue
            chosen.append(v)
        for v0 in chosen:
            v, e = _refine(sampler, v0, spacing, refine_tol)
            refined += 1
            if e < best_e:
                best_v, best_e = v, e
    res = sampler.solve(best_v)
    if res is None:  # cannot happen: best_v was solved successfully
        raise SolverError("min_destabilising_energy: lost the best direction (internal error)")
    out = _pack(sampler, best_v, res, vectors, energies, sampled_min, wrench_space)
    out.diagnostics.update(
        refined_starts=refined,
        spacing=spacing,
        failed=_failed(sampler),
    )
    return out


def _failed(sampler: _Sampler) -> list[tuple[list[float], str]]:
    return [(d.tolist(), str(e)) for d, e in sampler.failures]


def _pack(
    sampler: _Sampler,
    v: Array,
    res: StabilityResult,
    vectors: Array,
    energies: Any,
    sampled_min: float,
    wrench_space: str,
) -> MinEnergyResult:
    energy = 0.0 if res.mode in FAILED_AT_REST else float(res.energy)
    dirs = np.array([sampler.direction(u) for u in vectors]).reshape(len(vectors), sampler.mo)
    return MinEnergyResult(
        energy=energy,
        direction=sampler.direction(v),
        result=res,
        mode=res.mode,
        method=sampler.method,
        wrench_space=wrench_space,
        lever_arm=sampler.lever_arm,
        sample_directions=dirs,
        sample_energies=np.asarray(energies, dtype=float),
        sampled_minimum=sampled_min,
        solves=sampler.solves,
    )


def _sample_vectors(sampler: _Sampler, samples: int | ArrayLike | None) -> Array:
    """Unit sample vectors (s, k) in the sampled space."""
    k = sampler.k
    if samples is None or isinstance(samples, int | np.integer):
        if isinstance(samples, bool):
            raise InputError("samples", f"expected a count or directions, got {samples!r}")
        count = int(samples) if samples is not None else (36 if k == 2 else 64 if k == 3 else 200)
        if count < 1:
            raise InputError("samples", f"expected at least 1 sample, got {count}")
        return _unit_vectors(k, count)
    try:
        arr = np.atleast_2d(np.asarray(samples, dtype=float))
    except (TypeError, ValueError):
        raise InputError("samples", f"expected a count or directions, got {samples!r}") from None
    if arr.ndim != 2 or arr.shape[1] != sampler.mo or arr.shape[0] < 1:
        raise InputError(
            "samples",
            f"expected directions of shape (s, {sampler.mo}) {sampler.grasp.space.dof_names}, "
            f"got {arr.shape}",
        )
    if not np.all(np.isfinite(arr)):
        raise InputError("samples", "sample directions must be finite")
    return np.array([sampler.vector(d) for d in arr])


def _unit_vectors(k: int, count: int) -> Array:
    """``count`` well-spread unit vectors in R^k, shape (count, k)."""
    if k == 1:
        return np.array([[1.0], [-1.0]])
    if k == 2:
        ang = 2.0 * np.pi * np.arange(count) / count
        return np.column_stack([np.cos(ang), np.sin(ang)])
    if k == 3:
        # Fibonacci lattice: equal-area rows in z, golden-angle turns in azimuth
        i = np.arange(count) + 0.5
        z = 1.0 - 2.0 * i / count
        r = np.sqrt(np.maximum(1.0 - z * z, 0.0))
        az = np.pi * (3.0 - math.sqrt(5.0)) * np.arange(count)
        return np.column_stack([r * np.cos(az), r * np.sin(az), z])
    from scipy.stats import norm, qmc

    axes = np.vstack([np.eye(k), -np.eye(k)])
    extra = max(count - axes.shape[0], 0)
    if extra == 0:
        return axes[:count]
    pts = qmc.Halton(d=k, scramble=False).random(extra + 1)[1:]
    g = norm.ppf(np.clip(pts, 1e-12, 1 - 1e-12))
    g /= np.linalg.norm(g, axis=1, keepdims=True)
    return np.vstack([axes, g])


def _spacing(k: int, count: int) -> float:
    """Typical angle between neighbouring samples [rad]."""
    if k == 2:
        return 2.0 * np.pi / max(count, 1)
    if k == 3:
        return math.sqrt(4.0 * np.pi / max(count, 1))
    # area of the unit (k-1)-sphere shared among the samples
    area = 2.0 * np.pi ** (k / 2) / math.gamma(k / 2)
    return float((area / max(count, 1)) ** (1.0 / (k - 1)))


def _angle(a: Array, b: Array) -> float:
    return float(np.arccos(np.clip(a @ b, -1.0, 1.0)))


def _refine(sampler: _Sampler, v0: Array, spacing: float, tol: float) -> tuple[Array, float]:
    """Local minimum of the energy near the sample ``v0``: (unit vector, energy)."""
    h = 0.5 * spacing
    to_v: Callable[[Array], Array]
    if sampler.k == 2:
        th0 = math.atan2(float(v0[1]), float(v0[0]))
        found = minimize_scalar(
            lambda th: sampler.energy(_on_circle(th)),
            bounds=(th0 - spacing, th0 + spacing),
            method="bounded",
            options={"xatol": tol},
        )
        v = _on_circle(float(found.x))
        return v, sampler.energy(v)
    if sampler.k == 3:
        az0 = math.atan2(float(v0[1]), float(v0[0]))
        el0 = math.asin(float(np.clip(v0[2], -1.0, 1.0)))
        x0 = np.array([az0, el0])
        # near a pole the azimuth turns fast: widen its simplex edge by 1/cos(el)
        simplex = x0 + np.array([[0.0, 0.0], [h / max(math.cos(el0), 0.2), 0.0], [0.0, h]])
        to_v = _on_sphere
    else:
        x0 = np.asarray(v0, dtype=float)
        basis = np.linalg.qr(np.column_stack([x0, np.eye(sampler.k)]))[0][:, 1:]
        simplex = np.vstack([x0, x0 + h * basis.T])  # edges orthogonal to x0
        to_v = _normalised

    def objective(x: Array) -> float:
        return sampler.energy(to_v(x))

    e0 = objective(x0)
    found = minimize(
        objective,
        x0,
        method="Nelder-Mead",
        options={
            "initial_simplex": simplex,
            "xatol": tol,
            "fatol": 1e-7 * max(abs(e0), 1e-300),
            "maxfev": 200,
        },
    )
    v = to_v(np.asarray(found.x, dtype=float))
    return v, sampler.energy(v)


def _on_circle(th: float) -> Array:
    return np.array([math.cos(th), math.sin(th)])


def _on_sphere(x: Array) -> Array:
    az, el = float(x[0]), float(x[1])
    return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])


def _normalised(x: Array) -> Array:
    return np.asarray(x / np.linalg.norm(x))
