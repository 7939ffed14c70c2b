"""Classical grasp quality metrics beside the compliance-aware ``α_max`` and ``ΔEmin``.

Every metric is named in :data:`METRICS` and computed by :func:`evaluate`, which returns a
frozen, JSON-serialisable :class:`QualityReport`. The definitions, units and defaults are
in ``docs/quality.md``; the short version:

- **Force closure** with a margin: the grasp is force closure iff the contact forces
  allowed by the *exact* friction cones can balance any wrench, i.e. (Murray, Li & Sastry,
  *A Mathematical Introduction to Robotic Manipulation*, 1994, Prop. 5.2; Prattichizzo &
  Trinkle, *Grasping*, Springer Handbook of Robotics, 2016, §38.4) ``G`` maps the span of
  the cones onto the wrench space and some internal force ``G φ = 0`` lies strictly inside
  every cone. The margin is the largest Euclidean distance from the cone boundaries that
  such an internal force keeps at every contact, with the mean normal force fixed to 1:
  ``max t`` s.t. ``G φ = 0``, ``Σ φ_n = n``, ``μ_k φ_n,k − ‖φ_t,k‖ ≥ t √(1 + μ_k²)``.
- **Ferrari–Canny ε** (Ferrari & Canny, ICRA 1992) with L1 and L∞ bounds on the normal
  contact forces, over an inscribed polyhedral cone of ``edges`` edges per contact
  (planar cones are exact with 2), with wrench moments divided by a torque scale ``L``
  (default: the object's bounding radius). Also the grasp wrench space volume
  (Miller & Allen, ICRA 1999) and the disturbance direction that attains ε.
- **σmin(G)** and the **isotropy** ``σmin/σmax`` of the (torque-scaled) grasp map, the
  **hand–object manipulability** of the compliant grasp, the **distance to singularity**
  ``σmin(J_c)`` of the hand Jacobian at the contacts (the definitions of SynGrasp:
  Malvezzi et al., IEEE RAM 22(4), 2015; Prattichizzo & Trinkle 2016, §38.5).
- **PCR**, the potential contact robustness (Bicchi & Prattichizzo, ICRA 1997;
  Prattichizzo, Malvezzi, Gabiccini & Bicchi, IEEE T-RO 29(6), 2013; Pozzi, Malvezzi &
  Prattichizzo, IEEE RA-L 2(2), 2017): under the base load, with the contact forces that
  the compliance gives and the best *controllable* internal force, the smallest distance
  of the contact forces to a friction cone, to zero normal force and to the joint torque
  limits [N].
- The compliance-aware metrics: the worst ``α_max`` over a task's directions
  (:func:`pingrasp.stability.analyse`) and Tsuji's ``ΔEmin``
  (:func:`pingrasp.stability.min_destabilising_energy`).

Solvers. The second-order cone programs (the force-closure margin on the exact cone and
PCR) are solved exactly with scipy alone: ``scipy.optimize.linprog`` (HiGHS) on an outer
polyhedral approximation of each cone, refined by Kelley's cutting planes (a tangent plane
added at the current tangential force of every contact that violates its cone). The LP
optimum bounds the SOCP optimum from above and the true margin of the LP's solution bounds
it from below; the iteration stops when they agree to ``GAP_TOL`` (1e-10) times the size of
the forces (HiGHS's feasibility tolerances are set to 1e-10 for this), and the report gives
the lower bound, which the reported forces attain. A conic solver (Clarabel, ECOS) would
do the same in one call, but it would be a new dependency for problems of at most a few
dozen variables; planar cones are linear, so there the LP is exact at once. Hulls are
Qhull (``scipy.spatial.ConvexHull``).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, QhullError

from .exceptions import (
    DegenerateGraspError,
    InputError,
    PinGraspError,
    SolverError,
    UnknownNameError,
)
from .model.grasp import Grasp
from .stability.result import json_value

Array = NDArray[np.float64]

#: Default number of edges of the polyhedral friction cone of a spatial contact.
DEFAULT_EDGES = 8
#: Largest number of cone edges accepted (the L∞ hull grows like (edges + 1)^n).
MAX_EDGES = 64
#: Relative rank tolerance on singular values (of G, of the hull's point cloud).
RANK_RTOL = 1e-10
#: Largest number of L∞ Minkowski sums ``(edges + 1)^n`` computed when the metrics are not
#: named (``metrics=None``): beyond it the 6-D hull takes seconds to minutes (4 contacts ×
#: 8 edges: 6561 sums, ~40 s); naming ``epsilon_linf`` or ``volume_linf`` computes it anyway.
LINF_DEFAULT_LIMIT = 1000
#: Cutting-plane stop: largest cone violation, relative to the size of the forces.
SOC_TOL = 1e-12
#: Cutting-plane stop: gap between the LP bound and the true margin, relative to the forces.
GAP_TOL = 1e-10
#: HiGHS tolerances (its defaults, 1e-7, would cap the accuracy of the margins).
_HIGHS = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}
#: Cutting-plane iteration cap.
SOC_MAX_ITER = 200
#: Upper bound on a margin in the LPs [N]; a margin that reaches it is reported as inf.
UNBOUNDED = 1e9

#: Metric name -> one-line description (the units are in :data:`UNITS`).
METRICS: dict[str, str] = {
    "force_closure": "force closure on the exact friction cones (true/false)",
    "force_closure_margin": "largest distance of an internal force from the cone boundaries, "
    "mean normal force 1 (> 0 iff force closure)",
    "epsilon_l1": "Ferrari–Canny ε, total normal contact force <= 1 (polyhedral cones)",
    "epsilon_linf": "Ferrari–Canny ε, each normal contact force <= 1 (polyhedral cones)",
    "volume_l1": "volume of the L1 grasp wrench space (moments / torque scale)",
    "volume_linf": "volume of the L∞ grasp wrench space (moments / torque scale)",
    "sigma_min_G": "smallest singular value of the torque-scaled grasp map G",
    "isotropy_G": "σmin/σmax of the torque-scaled grasp map G",
    "manipulability": "sqrt(det(V Vᵀ)): object motion per unit joint-reference motion "
    "of the compliant grasp, V = Ko⁻¹ G Kc J_c (twist rotations × torque scale)",
    "hand_singularity_distance": "smallest singular value of the hand Jacobian at the "
    "contacts J_c (0 at a singular finger configuration)",
    "pcr": "potential contact robustness under the base load: distance of the contact "
    "forces from slip, separation and the joint torque limits, best controllable "
    "internal force",
    "worst_alpha": "smallest α_max over the task's disturbance directions",
    "min_energy": "ΔEmin: smallest energy at the limit over all force directions (Tsuji)",
}
#: Units of each metric (``d`` = number of analysed object motions, 3 planar, 6 spatial).
UNITS: dict[str, str] = {
    "force_closure": "-",
    "force_closure_margin": "N per N of mean normal force",
    "epsilon_l1": "N per N of normal force (moments in N·m / torque_scale)",
    "epsilon_linf": "N per N of normal force (moments in N·m / torque_scale)",
    "volume_l1": "N^d per (N of normal force)^d",
    "volume_linf": "N^d per (N of normal force)^d",
    "sigma_min_G": "- (force rows; moment rows per torque_scale)",
    "isotropy_G": "-",
    "manipulability": "m^d / rad^d (per unit joint-reference motion)",
    "hand_singularity_distance": "m/rad",
    "pcr": "N",
    "worst_alpha": "N",
    "min_energy": "J",
}
#: The metrics that run the stability solvers (costly: many equilibrium solves).
COMPLIANCE_AWARE = ("worst_alpha", "min_energy")
#: The classical metrics (closed-form, LP or hull; milliseconds).
CLASSICAL = tuple(name for name in METRICS if name not in COMPLIANCE_AWARE)


# ======================================================================== results
@dataclass(frozen=True)
class ForceClosure:
    """Force closure on the exact friction cones, with its margin.

    Attributes:
        closure: True when the grasp is force closure.
        margin: largest ``t`` such that an internal force with mean normal force 1 keeps a
            Euclidean distance ``t`` from every contact's cone boundary [N per N]; > 0 iff
            force closure (given ``rank_ok``); -inf when no internal force has a positive
            total normal force.
        rank_ok: G maps the span of the cones onto every analysed object motion.
        internal_force: the internal force attaining the margin, stacked contact components
            [N], shape (n m,), or None.
        gap: upper minus lower bound of the margin left by the cutting planes [N per N].
        iterations: LPs solved.
    """

    closure: bool
    margin: float
    rank_ok: bool
    internal_force: Array | None
    gap: float
    iterations: int


@dataclass(frozen=True)
class WrenchSpace:
    """A grasp wrench space (GWS) and its Ferrari–Canny ε.

    Wrenches are in *scaled* components: forces [N], moments divided by the torque scale
    (N·m / m = N), per unit of normal contact force.

    Attributes:
        norm: ``"l1"`` or ``"linf"``.
        epsilon: radius of the largest origin-centred ball inside the GWS; 0 when the
            origin is not strictly inside (no force closure with these cones).
        volume: volume of the GWS (0 when it is not full-dimensional).
        direction: unit *disturbance* wrench direction the grasp resists least, in
            physical reduced components (forces, moments [N·m]), Euclidean norm 1,
            shape (d,); an external wrench ``ε'·direction`` needs the full contact-force
            budget. None when ε = 0 for lack of a full-dimensional GWS.
        scaled_normal: unit outward normal of the GWS facet nearest the origin, scaled
            components, shape (d,) (the contact wrench that attains ε is ``ε`` times it).
        points: the hull's points (scaled wrenches), shape (p, d).
        n_facets: number of facets of the hull.
    """

    norm: str
    epsilon: float
    volume: float
    direction: Array | None
    scaled_normal: Array | None
    points: Array
    n_facets: int


@dataclass(frozen=True)
class QualityReport:
    """The quality metrics of one grasp (see :data:`METRICS` and :data:`UNITS`).

    Every metric is None when it was not asked for, or could not be computed (then
    ``notes[name]`` says why).

    Attributes:
        grasp: the grasp's name.
        space: ``"planar"`` or ``"spatial"``.
        dofs: the analysed object motions, e.g. ``("x", "y", "rz")``.
        metrics: the metric names asked for, in :data:`METRICS` order.
        edges: edges of each polyhedral friction cone used for ε and the volumes
            (2 for planar contacts, whose cones are exact).
        torque_scale: the characteristic length moments are divided by [m].
        force_closure: force closure on the exact cones.
        force_closure_margin: see :class:`ForceClosure` [N per N].
        epsilon_l1: Ferrari–Canny ε, L1 normal-force bound.
        epsilon_linf: Ferrari–Canny ε, L∞ normal-force bound.
        epsilon_l1_direction: the disturbance direction attaining ``epsilon_l1``, reduced
            physical components, unit norm, shape (d,).
        epsilon_linf_direction: the same for ``epsilon_linf``.
        volume_l1: GWS volume, L1.
        volume_linf: GWS volume, L∞.
        sigma_min_G: σmin of the torque-scaled G.
        isotropy_G: σmin/σmax of the torque-scaled G.
        manipulability: ``sqrt(det(V Vᵀ))`` of the compliant grasp's motion map.
        hand_singularity_distance: σmin(J_c) [m/rad].
        pcr: potential contact robustness [N] (inf when no limit bounds the forces).
        worst_alpha: smallest α_max over the directions [N].
        worst_alpha_direction: its direction (unit, reduced), shape (d,).
        worst_alpha_mode: how it ends (``slip``, ``instability``, ...).
        alphas: α_max per direction [N].
        alpha_directions: the directions, shape (k, d).
        min_energy: ΔEmin [J].
        min_energy_direction: its direction (unit, reduced), shape (d,).
        min_energy_mode: how the grasp fails there.
        notes: metric name -> why it is None, or a remark.
        timings: metric group -> seconds spent.
    """

    grasp: str
    space: str
    dofs: tuple[str, ...]
    metrics: tuple[str, ...]
    edges: int
    torque_scale: float
    force_closure: bool | None = None
    force_closure_margin: float | None = None
    epsilon_l1: float | None = None
    epsilon_linf: float | None = None
    epsilon_l1_direction: tuple[float, ...] | None = None
    epsilon_linf_direction: tuple[float, ...] | None = None
    volume_l1: float | None = None
    volume_linf: float | None = None
    sigma_min_G: float | None = None
    isotropy_G: float | None = None
    manipulability: float | None = None
    hand_singularity_distance: float | None = None
    pcr: float | None = None
    worst_alpha: float | None = None
    worst_alpha_direction: tuple[float, ...] | None = None
    worst_alpha_mode: str | None = None
    alphas: tuple[float, ...] | None = None
    alpha_directions: tuple[tuple[float, ...], ...] | None = None
    min_energy: float | None = None
    min_energy_direction: tuple[float, ...] | None = None
    min_energy_mode: str | None = None
    notes: Mapping[str, str] = field(default_factory=dict)
    timings: Mapping[str, float] = field(default_factory=dict)

    def __getitem__(self, name: str) -> Any:
        """The value of a metric (or another field) by name."""
        if name not in {f.name for f in fields(self)}:
            raise UnknownNameError("metric", name, list(METRICS), what="metric")
        return getattr(self, name)

    def row(self) -> dict[str, float | bool | None]:
        """The scalar metrics asked for, name -> value (a sweep row's extra columns)."""
        return {name: getattr(self, name) for name in self.metrics}

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict (tuples as lists, inf as the string ``"inf"``), with units."""
        out = {f.name: json_value(getattr(self, f.name)) for f in fields(self)}
        out["units"] = {name: UNITS[name] for name in self.metrics}
        return out

    def to_json(self, indent: int | None = 2) -> str:
        """The report as a JSON string."""
        return json.dumps(self.to_dict(), indent=indent)


# ======================================================================== helpers
def torque_scale_of(grasp: Grasp, torque_scale: float | None = None) -> float:
    """The characteristic length [m]: ``torque_scale`` if given, else the bounding radius.

    The bounding radius is that of the object's shape about its origin
    (:attr:`pingrasp.model.objects.Shape.bounding_radius`), the point moments are taken about.

    Raises:
        InputError: ``torque_scale`` is not a finite positive length.
    """
    if torque_scale is None:
        return float(grasp.shape.bounding_radius)
    if isinstance(torque_scale, bool) or not (
        isinstance(torque_scale, int | float) and math.isfinite(torque_scale) and torque_scale > 0
    ):
        raise InputError("torque_scale", f"expected a length > 0 m, got {torque_scale!r}")
    return float(torque_scale)


def wrench_scaling(object_dofs: Sequence[int], torque_scale: float) -> Array:
    """Row scaling of reduced wrenches: 1 for forces, ``1/L`` for moments, shape (d,)."""
    return np.array([1.0 if dof < 3 else 1.0 / torque_scale for dof in object_dofs])


def _check_edges(edges: int) -> int:
    if isinstance(edges, bool) or not isinstance(edges, int | np.integer) or edges < 3:
        raise InputError("edges", f"expected an integer number of cone edges >= 3, got {edges!r}")
    if edges > MAX_EDGES:
        raise InputError("edges", f"expected at most {MAX_EDGES} cone edges, got {edges}")
    return int(edges)


def _mu_array(mu: ArrayLike, n: int) -> Array:
    arr = np.broadcast_to(np.asarray(mu, dtype=float), (n,)).copy()
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise InputError("mu", f"expected friction coefficients >= 0, got {arr.tolist()}")
    return arr


def cone_edges(mu: float, n_components: int, edges: int = DEFAULT_EDGES) -> Array:
    """Edges of the friction cone inscribed polyhedron, unit normal component.

    Args:
        mu: friction coefficient (>= 0; 0 gives the single edge along the normal).
        n_components: 2 (planar ``(t, n)``: the exact cone, 2 edges) or 3
            (``(t1, t2, n)``: ``edges`` edges ``(μ cos θ_j, μ sin θ_j, 1)``,
            ``θ_j = 2π j / edges``).
        edges: number of edges of a spatial cone.

    Returns:
        The edges in contact components, one per row, shape (e, n_components).
    """
    if mu == 0:
        e = np.zeros((1, n_components))
        e[0, -1] = 1.0
        return e
    if n_components == 2:
        return np.array([[mu, 1.0], [-mu, 1.0]])
    th = 2.0 * np.pi * np.arange(edges) / edges
    return np.column_stack([mu * np.cos(th), mu * np.sin(th), np.ones(edges)])


def primitive_wrenches(
    grasp_matrix: ArrayLike,
    mu: ArrayLike,
    n_components: int,
    edges: int = DEFAULT_EDGES,
    scaling: ArrayLike | None = None,
) -> list[Array]:
    """Wrenches of each contact's cone edges (unit normal force), per contact.

    Args:
        grasp_matrix: G in contact components, shape (d, n m).
        mu: friction coefficient(s), scalar or shape (n,), >= 0.
        n_components: m, 2 (planar) or 3.
        edges: edges per spatial cone.
        scaling: row scaling of the wrenches (see :func:`wrench_scaling`), shape (d,).

    Returns:
        One array per contact, shape (e_k, d): the scaled wrenches ``S G_k e_kj``.
    """
    g = np.asarray(grasp_matrix, dtype=float)
    m = n_components
    n = g.shape[1] // m
    mus = _mu_array(mu, n)
    s = np.ones(g.shape[0]) if scaling is None else np.asarray(scaling, dtype=float)
    out = []
    for k in range(n):
        block = s[:, None] * g[:, k * m : (k + 1) * m]
        out.append(cone_edges(float(mus[k]), m, edges) @ block.T)
    return out


def _full_rank(points: Array) -> bool:
    """The points span the whole space (affinely, from the origin)."""
    sv = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
    return bool(
        sv.size >= points.shape[1] and sv[points.shape[1] - 1] > RANK_RTOL * max(sv[0], 1e-300)
    )


def _hull(points: Array) -> ConvexHull | None:
    """Qhull's hull of full-dimensional points; None when they span less than the space.

    Raises:
        SolverError: Qhull fails on full-dimensional points (a precision error with many
            nearly coplanar points: dense cones in 6D); the message says what to change.
    """
    if points.shape[0] <= points.shape[1] or not _full_rank(points):
        return None
    try:
        return ConvexHull(points)
    except QhullError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else "QhullError"
        raise SolverError(
            f"quality: Qhull could not build the {points.shape[1]}-D hull of "
            f"{points.shape[0]} wrenches ({first[:120]}); use fewer cone edges"
        ) from None


def gws_points(prims: Sequence[Array], norm: str) -> Array:
    """Points whose convex hull is the grasp wrench space, shape (p, d).

    L1: the origin and every primitive wrench (total normal force <= 1). L∞: the
    Minkowski sum of each contact's ``conv(0, its primitives)`` (each normal force <= 1),
    built contact by contact and pruned to the hull's vertices after each sum.
    """
    d = prims[0].shape[1]
    if norm == "l1":
        return np.vstack([np.zeros((1, d)), *prims])
    if norm != "linf":
        raise UnknownNameError("norm", norm, ["l1", "linf"], what="norm")
    acc = np.zeros((1, d))
    for p in prims:
        local = np.vstack([np.zeros((1, d)), p])
        acc = (acc[:, None, :] + local[None, :, :]).reshape(-1, d)
        hull = _hull(acc)
        if hull is not None:
            acc = acc[hull.vertices]
        else:
            acc = np.unique(np.round(acc, 14), axis=0)
    return acc


def wrench_space(
    prims: Sequence[Array], norm: str, scaling: ArrayLike | None = None
) -> WrenchSpace:
    """The GWS of primitive wrenches, its ε, volume and weakest direction.

    Args:
        prims: per-contact scaled primitive wrenches (:func:`primitive_wrenches`).
        norm: ``"l1"`` or ``"linf"``.
        scaling: the row scaling used for ``prims``, shape (d,), to report the weakest
            direction in physical components (default: none).
    """
    pts = gws_points(prims, norm)
    d = pts.shape[1]
    s = np.ones(d) if scaling is None else np.asarray(scaling, dtype=float)
    hull = _hull(pts)
    if hull is None:
        return WrenchSpace(norm, 0.0, 0.0, None, None, pts, 0)
    eq = hull.equations  # unit normal a, offset b: a·x + b <= 0 inside
    dist = -eq[:, -1]
    i = int(np.argmin(dist))
    eps = float(dist[i])
    normal = np.asarray(eq[i, :-1])
    # the contact wrench ε·normal (scaled) is on the boundary: physical w = normal / s;
    # the disturbance that needs it is -w
    phys = -normal / s
    direction = phys / float(np.linalg.norm(phys))
    return WrenchSpace(
        norm,
        max(eps, 0.0),
        float(hull.volume),
        direction,
        normal,
        pts,
        int(eq.shape[0]),
    )


# ======================================================================== SOC by LP
def _soc_max(
    n_var: int,
    objective: int,
    a_eq: Array | None,
    b_eq: Array | None,
    a_ub: Array | None,
    b_ub: Array | None,
    cones: Sequence[tuple[Array, Array]],
    bounds: Sequence[tuple[float | None, float | None]],
    scale: float,
    lower: Callable[[Array], float],
) -> tuple[Array | None, float, int]:
    """Maximise ``x[objective]`` under linear constraints and ``‖P x‖ <= q·x`` cones.

    Kelley's cutting planes: each cone ``(P, q)`` with ``P`` of one row is two linear
    constraints (exact); with more rows it starts as an 8-sided outer polygon and gets the
    tangent plane ``u·P x <= q·x``, ``u = P x*/‖P x*‖``, wherever the LP's ``x*`` violates
    it by more than ``SOC_TOL · scale``. It stops when the LP's optimum (an upper bound)
    is within ``GAP_TOL · scale`` of ``lower(x)``, the true objective of the LP's point
    (a lower bound), or when no cone is violated.

    Returns:
        ``(x, upper bound, LPs solved)``; x None when the LP is infeasible.
    """
    c = np.zeros(n_var)
    c[objective] = -1.0
    cuts: list[Array] = []
    for p, q in cones:
        if p.shape[0] == 1:
            cuts += [p[0] - q, -p[0] - q]
        else:
            for th in 2 * np.pi * np.arange(8) / 8:
                u = np.array([math.cos(th), math.sin(th)])
                cuts.append(u @ p - q)
    rows_lin = [] if a_ub is None else list(a_ub)
    rhs_lin = [] if b_ub is None else list(b_ub)
    x: Array | None = None
    upper = math.inf
    for it in range(1, SOC_MAX_ITER + 1):
        a = np.array(rows_lin + cuts) if rows_lin or cuts else None
        b = np.array(rhs_lin + [0.0] * len(cuts)) if a is not None else None
        res = linprog(
            c,
            A_ub=a,
            b_ub=b,
            A_eq=a_eq,
            b_eq=b_eq,
            bounds=bounds,
            method="highs",
            options=_HIGHS,
        )
        if res.status == 2:  # infeasible
            return None, -math.inf, it
        if res.status != 0:
            raise DegenerateGraspError(f"quality: the cone LP failed ({res.message})")
        x = np.asarray(res.x)
        upper = float(-res.fun)
        if upper - lower(x) <= GAP_TOL * scale:
            return x, upper, it
        added = 0
        for p, q in cones:
            if p.shape[0] == 1:
                continue
            v = p @ x
            nv = float(np.linalg.norm(v))
            if nv - float(q @ x) > SOC_TOL * scale and nv > 0:
                cuts.append((v / nv) @ p - q)
                added += 1
        if not added:
            return x, upper, it
    return x, upper, SOC_MAX_ITER


def force_closure_map(grasp_matrix: ArrayLike, mu: ArrayLike, n_components: int) -> ForceClosure:
    """Force closure of contacts given by their grasp map, on the exact cones.

    Args:
        grasp_matrix: G in contact components, shape (d, n m) (moments may be scaled:
            the answer does not depend on the row scaling).
        mu: friction coefficient(s) >= 0, scalar or shape (n,); μ = 0 is a frictionless
            contact (its cone is the normal ray; its distance to the boundary is φ_n).
        n_components: m, 2 (planar ``(t, n)``) or 3 (``(t1, t2, n)``).

    Returns:
        The verdict, the margin and the internal force attaining it.
    """
    g = np.asarray(grasp_matrix, dtype=float)
    m = n_components
    n = g.shape[1] // m
    mus = _mu_array(mu, n)
    span_cols = [k * m + j for k in range(n) for j in range(m) if mus[k] > 0 or j == m - 1]
    sv = np.linalg.svd(g[:, span_cols], compute_uv=False)
    rank_ok = bool(sv.size >= g.shape[0] and sv[g.shape[0] - 1] > RANK_RTOL * max(sv[0], 1e-300))
    nv = n * m + 1  # φ, t
    t_idx = n * m
    a_eq = [np.concatenate([row, [0.0]]) for row in g]
    b_eq = [0.0] * g.shape[0]
    total = np.zeros(nv)
    total[[k * m + m - 1 for k in range(n)]] = 1.0
    a_eq.append(total)
    b_eq.append(float(n))
    a_ub: list[Array] = []
    cones: list[tuple[Array, Array]] = []
    for k in range(n):
        idx_n = k * m + m - 1
        if mus[k] == 0:
            for j in range(m - 1):  # no tangential force
                row = np.zeros(nv)
                row[k * m + j] = 1.0
                a_eq.append(row)
                b_eq.append(0.0)
            row = np.zeros(nv)  # t <= φ_n
            row[t_idx], row[idx_n] = 1.0, -1.0
            a_ub.append(row)
            continue
        p = np.zeros((m - 1, nv))
        for j in range(m - 1):
            p[j, k * m + j] = 1.0
        q = np.zeros(nv)
        q[idx_n] = mus[k]
        q[t_idx] = -math.sqrt(1.0 + mus[k] ** 2)
        cones.append((p, q))
    bounds: list[tuple[float | None, float | None]] = [(None, None)] * (n * m) + [(-1.0, 1.0)]
    x, upper, iters = _soc_max(
        nv,
        t_idx,
        np.array(a_eq),
        np.array(b_eq),
        np.array(a_ub) if a_ub else None,
        np.zeros(len(a_ub)) if a_ub else None,
        cones,
        bounds,
        scale=float(n),
        lower=lambda x: _cone_distance(x[:t_idx].reshape(n, m), mus),
    )
    if x is None:
        return ForceClosure(False, -math.inf, rank_ok, None, 0.0, iters)
    phi = x[:t_idx]
    margin = _cone_distance(phi.reshape(n, m), mus)
    margin = min(margin, upper)
    closure = bool(rank_ok and margin > 1e-9)
    return ForceClosure(closure, margin, rank_ok, phi, max(upper - margin, 0.0), iters)


def _cone_distance(f: Array, mus: Array) -> float:
    """Smallest distance of contact forces (n, m) to their cone boundaries (signed)."""
    out = []
    for fk, mu in zip(f, mus, strict=True):
        ft = float(np.linalg.norm(fk[:-1]))
        if mu == 0:
            out.append(float(fk[-1]) if ft <= 1e-12 * max(1.0, abs(fk[-1])) else -ft)
        else:
            out.append((mu * float(fk[-1]) - ft) / math.sqrt(1.0 + mu * mu))
    return min(out)


def force_closure(grasp: Grasp) -> ForceClosure:
    """Force closure of a grasp on its exact friction cones (see :func:`force_closure_map`)."""
    return force_closure_map(
        grasp.grasp_map(), [c.mu for c in grasp.contacts], grasp.space.n_components
    )


def ferrari_canny(
    grasp: Grasp,
    norm: str = "l1",
    *,
    edges: int = DEFAULT_EDGES,
    torque_scale: float | None = None,
) -> WrenchSpace:
    """Ferrari–Canny ε, GWS volume and weakest direction of a grasp.

    Args:
        grasp: the grasp.
        norm: ``"l1"`` (total normal force <= 1) or ``"linf"`` (each normal force <= 1).
        edges: edges of each spatial polyhedral cone (inscribed; planar cones are exact).
        torque_scale: length moments are divided by [m] (default: bounding radius).
    """
    edges = _check_edges(edges)
    scale = torque_scale_of(grasp, torque_scale)
    s = wrench_scaling(grasp.space.object_dofs, scale)
    prims = primitive_wrenches(
        grasp.grasp_map(), [c.mu for c in grasp.contacts], grasp.space.n_components, edges, s
    )
    return wrench_space(prims, norm, s)


# ======================================================================== SynGrasp-style
def grasp_map_singular_values(grasp: Grasp, torque_scale: float | None = None) -> Array:
    """Singular values of the torque-scaled grasp map ``S G``, descending, shape (d,)."""
    s = wrench_scaling(grasp.space.object_dofs, torque_scale_of(grasp, torque_scale))
    return np.asarray(np.linalg.svd(s[:, None] * grasp.grasp_map(), compute_uv=False))


def motion_map(grasp: Grasp, torque_scale: float | None = None) -> Array:
    """``V = Ko⁻¹ G Kc J_c``: object motion per joint-reference motion, shape (d, nv).

    Prattichizzo et al. (T-RO 2013), the compliant grasp's quasi-static map from reference
    joint displacements to object displacements (here without synergies: every joint is
    its own input). Rotation rows are multiplied by the torque scale (the dual of
    dividing moments by it), so every row is in metres per radian.

    Raises:
        DegenerateGraspError: the contact compliance is singular (``Kc`` does not exist).
    """
    grasp.check_contact_stiffness("manipulability")
    kc = grasp.contact_stiffness()
    g = grasp.grasp_map()
    ko = grasp.object_stiffness()
    v = np.linalg.solve(ko, g @ kc @ grasp.hand_jacobian())
    s = wrench_scaling(grasp.space.object_dofs, torque_scale_of(grasp, torque_scale))
    return np.asarray(v / s[:, None])


def manipulability(grasp: Grasp, torque_scale: float | None = None) -> float:
    """``sqrt(det(V Vᵀ))`` of :func:`motion_map` (the product of its singular values)."""
    sv = np.linalg.svd(motion_map(grasp, torque_scale), compute_uv=False)
    return float(np.prod(sv))


def hand_singularity_distance(grasp: Grasp) -> float:
    """σmin of the hand Jacobian at the contacts ``J_c`` (n m, nv) [m/rad].

    SynGrasp's distance from singular configurations: 0 when the fingers cannot move the
    contact points in some contact direction (a stretched finger; also whenever the hand
    has fewer joints than constrained contact components).
    """
    jc = grasp.hand_jacobian()
    sv = np.linalg.svd(jc, compute_uv=False)
    if jc.shape[1] < jc.shape[0]:
        return 0.0
    return float(sv[-1]) if sv.size else 0.0


# ======================================================================== PCR
def joint_torque_limits(grasp: Grasp) -> Array | None:
    """Joint effort limits of the hand's model [N·m], shape (nv,), or None when absent.

    A joint with no (or a non-positive, or infinite) effort limit gets ``inf``.
    """
    eff = np.asarray(grasp.hand.model.effortLimit, dtype=float)
    if eff.shape != (grasp.hand.nv,):
        return None
    lim = np.where((eff > 0) & np.isfinite(eff), eff, np.inf)
    return None if np.all(np.isinf(lim)) else lim


def controllable_internal_forces(grasp: Grasp) -> Array:
    """Orthonormal basis of the internal forces the joint references can set, (n m, r).

    ``E = (I − Kc Gᵀ Ko⁻¹ G) Kc J_c`` (Prattichizzo et al., T-RO 2013): the contact-force
    change caused by a change of the servo references at constant external load.
    """
    grasp.check_contact_stiffness("pcr")
    kc = grasp.contact_stiffness()
    g = grasp.grasp_map()
    ko = grasp.object_stiffness()
    kj = kc @ grasp.hand_jacobian()
    e = kj - kc @ g.T @ np.linalg.solve(ko, g @ kj)
    u, sv, _ = np.linalg.svd(e, full_matrices=False)
    if not sv.size or sv[0] == 0:
        return np.zeros((e.shape[0], 0))
    return np.asarray(u[:, sv > RANK_RTOL * sv[0]])


def pcr(
    grasp: Grasp,
    wrench: ArrayLike | None = None,
    *,
    torque_limits: ArrayLike | None = None,
    min_normal_force: float = 0.0,
    max_normal_force: float | None = None,
) -> float:
    """Potential contact robustness under an external wrench [N].

    The contact forces are ``φ(y) = φ₀ − Kc Gᵀ Ko⁻¹ w + E y``: the preload, the compliant
    response to the external wrench ``w`` (``G φ + w = 0``), and a controllable internal
    force (:func:`controllable_internal_forces`). PCR is ``max_y`` of the smallest distance
    in contact-force space from ``φ(y)`` to a constraint boundary: each exact friction
    cone (``(μ φ_n − ‖φ_t‖)/√(1+μ²)``), ``φ_n >= min_normal_force``,
    ``φ_n <= max_normal_force``, and ``|τ_j| <= τ_max,j`` with ``τ = J_cᵀ φ`` (distance
    ``(τ_max,j − |τ_j|)/‖J_c[:, j]‖``). After Bicchi & Prattichizzo (1997) and Pozzi et
    al. (2017), who also bound the normal forces; solved exactly (cutting planes).

    Args:
        grasp: the grasp.
        wrench: external wrench, reduced components (d,) or 6 [N, N·m]; default the base
            load (the weight).
        torque_limits: joint torque limits [N·m], shape (nv,) (default: the model's
            effort limits, :func:`joint_torque_limits`); ``inf`` for none.
        min_normal_force: lower bound of each normal force [N].
        max_normal_force: upper bound of each normal force [N] (None: none).

    Returns:
        PCR [N]; negative when no controllable internal force holds the load; inf when no
        bound limits how hard the fingers may squeeze.

    Raises:
        DegenerateGraspError: ``Kc`` does not exist.
        InputError: bad wrench or limits.
    """
    space = grasp.space
    basis = controllable_internal_forces(grasp)
    g = grasp.grasp_map()
    kc = grasp.contact_stiffness()
    ko = grasp.object_stiffness()
    w6 = (
        grasp.base_load
        if wrench is None
        else space.embed_wrench(np.asarray(wrench, dtype=float), "wrench")
    )
    if not np.all(np.isfinite(w6)):
        raise InputError("wrench", "expected finite components")
    w = w6[list(space.object_dofs)]
    phi_base = grasp.preload_vector() - kc @ g.T @ np.linalg.solve(ko, w)
    jc = grasp.hand_jacobian()
    lim = joint_torque_limits(grasp) if torque_limits is None else np.asarray(torque_limits, float)
    if lim is not None and (
        lim.shape != (grasp.hand.nv,) or np.any(np.isnan(lim)) or np.any(lim <= 0)
    ):
        raise InputError(
            "torque_limits", f"expected {grasp.hand.nv} positive joint torque limits [N·m]"
        )
    if not (math.isfinite(min_normal_force) and min_normal_force >= 0):
        raise InputError("min_normal_force", f"expected a force >= 0 N, got {min_normal_force}")
    if max_normal_force is not None and not (
        math.isfinite(max_normal_force) and max_normal_force > min_normal_force
    ):
        raise InputError(
            "max_normal_force", f"expected a force > min_normal_force, got {max_normal_force}"
        )
    m, n, r = space.n_components, grasp.n_contacts, basis.shape[1]
    nv = r + 1  # y, t
    t_idx = r

    def affine(row_phi: Array) -> tuple[Array, float]:
        """``row·φ(y)`` as (coefficients on (y, t), constant)."""
        return np.concatenate([row_phi @ basis, [0.0]]), float(row_phi @ phi_base)

    a_ub: list[Array] = []
    b_ub: list[float] = []

    def at_least(row_phi: Array, bound: float, weight: float) -> None:
        """``(row·φ − bound) / weight >= t``."""
        coef, const = affine(row_phi)
        a = -coef / weight
        a[t_idx] = 1.0
        a_ub.append(a)
        b_ub.append((const - bound) / weight)

    cones: list[tuple[Array, Array]] = []
    mus = [c.mu for c in grasp.contacts]
    for k in range(n):
        e_n = np.zeros(n * m)
        e_n[k * m + m - 1] = 1.0
        at_least(e_n, min_normal_force, 1.0)
        if max_normal_force is not None:
            at_least(-e_n, -max_normal_force, 1.0)
    # the cones ‖φ_t‖ <= μ φ_n − √(1+μ²) t are written on (y, t, 1): φ is affine in y
    nv += 1
    one = nv - 1
    a_ub = [np.concatenate([a, [0.0]]) for a in a_ub]
    for k in range(n):
        p = np.zeros((m - 1, nv))
        for j in range(m - 1):
            coef, const = affine(_unit(n * m, k * m + j))
            p[j, :r] = coef[:r]
            p[j, one] = const
        coef, const = affine(_unit(n * m, k * m + m - 1))
        q = np.zeros(nv)
        q[:r] = mus[k] * coef[:r]
        q[one] = mus[k] * const
        q[t_idx] = -math.sqrt(1.0 + mus[k] ** 2)
        cones.append((p, q))
    if lim is not None:
        for j in np.flatnonzero(np.isfinite(lim)).tolist():
            col = jc[:, j]
            size = float(np.linalg.norm(col))
            if size <= 0:
                continue
            for sign in (1.0, -1.0):  # τ_max − sign·τ_j >= size·t
                coef, const = affine(sign * col)
                a = np.concatenate([coef / size, [0.0]])
                a[t_idx] = 1.0
                a_ub.append(a)
                b_ub.append((float(lim[j]) - const) / size)
    a_eq = np.zeros((1, nv))
    a_eq[0, one] = 1.0
    bounds: list[tuple[float | None, float | None]] = [(None, None)] * r + [
        (-UNBOUNDED, UNBOUNDED),
        (1.0, 1.0),
    ]
    scale = max(1.0, float(np.linalg.norm(phi_base)))
    a_arr, b_arr, mu_arr = np.array(a_ub), np.array(b_ub), np.asarray(mus)

    def margin(x: Array) -> float:
        """The true smallest distance at the point x (a lower bound of PCR)."""
        lin = a_arr @ x - b_arr  # t − margin_i
        lin_margin = float(x[t_idx] - np.max(lin)) if lin.size else math.inf
        phi = phi_base + basis @ x[:r]
        return min(lin_margin, _cone_distance(phi.reshape(n, m), mu_arr))

    x, upper, _ = _soc_max(
        nv, t_idx, a_eq, np.ones(1), a_arr, b_arr, cones, bounds, scale, lower=margin
    )
    if x is None:
        return -math.inf
    if upper >= 0.5 * UNBOUNDED:
        return math.inf
    return float(min(margin(x), upper))


def _unit(size: int, i: int) -> Array:
    e = np.zeros(size)
    e[i] = 1.0
    return e


# ======================================================================== evaluate
def evaluate(
    grasp: Grasp,
    metrics: Iterable[str] | None = None,
    *,
    edges: int = DEFAULT_EDGES,
    torque_scale: float | None = None,
    task: Any = None,
    method: str = "equilibrium",
    options: Mapping[str, Any] | None = None,
    energy_options: Mapping[str, Any] | None = None,
    torque_limits: ArrayLike | None = None,
    max_normal_force: float | None = None,
    fallback_options: Sequence[Mapping[str, Any]] = (),
) -> QualityReport:
    """The quality metrics of a grasp, by name.

    Args:
        grasp: the grasp.
        metrics: names from :data:`METRICS` (default: all of them, except the L∞ pair
            when its hull would sum more than :data:`LINF_DEFAULT_LIMIT` points: then
            ``notes`` says so). The classical ones take milliseconds; ``worst_alpha`` and
            ``min_energy`` run the stability solver.
        edges: edges of each spatial polyhedral friction cone (ε, volumes).
        torque_scale: the length moments are divided by [m] (default: the object's
            bounding radius, :func:`torque_scale_of`).
        task: the disturbances of ``worst_alpha``: a :class:`~pingrasp.design.task.Task` (its
            distinct directions; its weight replaces the grasp's base load for the
            compliance-aware metrics), an array of directions (k, d), or None (the
            :func:`~pingrasp.stability.default_directions`).
        method: stability method of the compliance-aware metrics.
        options: solver options for ``worst_alpha`` and ``min_energy``.
        energy_options: extra :func:`~pingrasp.stability.min_destabilising_energy`
            arguments (``samples``, ``starts``, ``wrench_space``...).
        torque_limits: joint torque limits for ``pcr`` [N·m] (default: the model's).
        max_normal_force: normal-force bound for ``pcr`` [N] (default: none).
        fallback_options: solver options tried in turn, merged over ``options``, when
            the solver raises :class:`~pingrasp.exceptions.SolverError` (as in
            :func:`pingrasp.design.sweep.sweep`); the one used is named in ``notes``.

    Returns:
        The report; a metric that cannot be computed for this grasp (e.g. manipulability
        without ``Kc``) is None with the reason in ``notes``.

    Raises:
        UnknownNameError: an unknown metric name.
        InputError: bad edges, torque scale or task.
    """
    names = _metric_names(metrics)
    edges = _check_edges(edges)
    if grasp.has_soft_contacts:  # issue 19: the metrics' cones and maps are point contacts'
        raise InputError(
            "contacts.model",
            "the classical quality metrics take point contacts only (their polyhedral cones "
            "and 6 × 3 maps); analyse soft-finger grasps with pingrasp analyse",
        )
    sums = (edges + 1) ** grasp.n_contacts if not grasp.space.is_planar else 3**grasp.n_contacts
    skip_linf = metrics is None and sums > LINF_DEFAULT_LIMIT
    scale = torque_scale_of(grasp, torque_scale)
    space = grasp.space
    values: dict[str, Any] = {}
    notes: dict[str, str] = {}
    timings: dict[str, float] = {}

    def timed(group: str, fn: Callable[[], None]) -> None:
        t0 = time.perf_counter()
        fn()
        timings[group] = timings.get(group, 0.0) + time.perf_counter() - t0

    wanted = set(names)
    if wanted & {"force_closure", "force_closure_margin"}:

        def do_fc() -> None:
            fc = force_closure(grasp)
            values["force_closure"] = fc.closure
            values["force_closure_margin"] = fc.margin
            if not fc.rank_ok:
                notes["force_closure"] = "G does not span every analysed object motion"

        timed("force_closure", do_fc)
    if skip_linf:
        for name in ("epsilon_linf", "volume_linf"):
            notes[name] = (
                f"skipped: the L∞ wrench space sums {sums} points per hull "
                f"((edges + 1)^n, > {LINF_DEFAULT_LIMIT}); name the metric to compute it, "
                "or use fewer edges"
            )
    for norm in ("l1",) if skip_linf else ("l1", "linf"):
        if wanted & {f"epsilon_{norm}", f"volume_{norm}"}:

            def do_gws(norm: str = norm) -> None:
                try:
                    ws = ferrari_canny(grasp, norm, edges=edges, torque_scale=scale)
                except SolverError as exc:  # Qhull's precision: say so, keep the others
                    notes[f"epsilon_{norm}"] = notes[f"volume_{norm}"] = str(exc)
                    return
                values[f"epsilon_{norm}"] = ws.epsilon
                values[f"volume_{norm}"] = ws.volume
                if ws.direction is not None:
                    values[f"epsilon_{norm}_direction"] = tuple(ws.direction.tolist())
                else:
                    notes[f"epsilon_{norm}"] = "the wrench space is not full-dimensional"

            timed(f"gws_{norm}", do_gws)
    if wanted & {"sigma_min_G", "isotropy_G"}:
        sv = grasp_map_singular_values(grasp, scale)
        values["sigma_min_G"] = float(sv[-1]) if sv.size >= space.n_object else 0.0
        values["isotropy_G"] = values["sigma_min_G"] / float(sv[0]) if sv[0] > 0 else 0.0
    if "hand_singularity_distance" in wanted:
        values["hand_singularity_distance"] = hand_singularity_distance(grasp)
    if "manipulability" in wanted:
        _guarded(values, notes, "manipulability", lambda: manipulability(grasp, scale))
    if "pcr" in wanted:
        timed(
            "pcr",
            lambda: _guarded(
                values,
                notes,
                "pcr",
                lambda: pcr(grasp, torque_limits=torque_limits, max_normal_force=max_normal_force),
            ),
        )
    if wanted & set(COMPLIANCE_AWARE):
        loaded, directions = _task_grasp(grasp, task)
        attempts = [dict(options or {})] + [{**(options or {}), **fb} for fb in fallback_options]
        if "worst_alpha" in wanted:
            timed(
                "worst_alpha",
                lambda: _with_fallbacks(
                    "worst_alpha",
                    attempts,
                    lambda o: _worst_alpha(loaded, directions, method, o, values),
                    notes,
                ),
            )
        if "min_energy" in wanted:
            timed(
                "min_energy",
                lambda: _with_fallbacks(
                    "min_energy",
                    attempts,
                    lambda o: _min_energy(loaded, method, o, energy_options or {}, values),
                    notes,
                ),
            )
    return QualityReport(
        grasp=grasp.name,
        space="planar" if space.is_planar else "spatial",
        dofs=space.dof_names,
        metrics=names,
        edges=2 if space.is_planar else edges,
        torque_scale=scale,
        notes=notes,
        timings=timings,
        **values,
    )


def _metric_names(metrics: Iterable[str] | None) -> tuple[str, ...]:
    if metrics is None:
        return tuple(METRICS)
    if isinstance(metrics, str):
        metrics = [metrics]
    asked = list(metrics)
    for name in asked:
        if name not in METRICS:
            raise UnknownNameError("metric", name, list(METRICS), what="metric")
    return tuple(name for name in METRICS if name in asked)


def _guarded(
    values: dict[str, Any], notes: dict[str, str], name: str, fn: Callable[[], float]
) -> None:
    try:
        values[name] = fn()
    except DegenerateGraspError as exc:
        notes[name] = " ".join(str(exc).split())


def _task_grasp(grasp: Grasp, task: Any) -> tuple[Grasp, list[Array]]:
    from .design.task import Task
    from .stability import default_directions

    if task is None:
        return grasp, [np.asarray(d, dtype=float) for d in default_directions(grasp)]
    if isinstance(task, Task):
        from .design.parameters import task_base_load

        loaded = grasp.replace(base_load=task_base_load(task), mass=task.mass)
        return loaded, [np.asarray(d, dtype=float) for d in task.unique_directions()]
    try:
        arr = np.atleast_2d(np.asarray(task, dtype=float))
    except (TypeError, ValueError):
        raise InputError("task", "expected a Task or directions of shape (k, d)") from None
    if arr.ndim != 2 or arr.shape[0] == 0:
        raise InputError("task", f"expected directions of shape (k, d), got {arr.shape}")
    return grasp, list(arr)


def _with_fallbacks(
    name: str,
    attempts: Sequence[dict[str, Any]],
    fn: Callable[[dict[str, Any]], None],
    notes: dict[str, str],
) -> None:
    """Run ``fn`` with each option set until the solver converges; note what happened."""
    for k, opts in enumerate(attempts):
        try:
            fn(opts)
        except SolverError as exc:
            notes[name] = " ".join(str(exc).split())
            continue
        except InputError:
            raise
        except PinGraspError as exc:  # a degenerate grasp: no option helps
            notes[name] = " ".join(str(exc).split())
            return
        if k:
            notes[name] = f"solved with the fallback options {opts}"
        else:
            notes.pop(name, None)
        return


def _worst_alpha(
    grasp: Grasp,
    directions: list[Array],
    method: str,
    options: Mapping[str, Any],
    values: dict[str, Any],
) -> None:
    from .stability import analyse

    results = analyse(grasp, directions, method=method, **options)
    alphas = [r.alpha_max for r in results]
    i = int(np.argmin(alphas))
    values["worst_alpha"] = float(alphas[i])
    values["worst_alpha_direction"] = tuple(results[i].direction.tolist())
    values["worst_alpha_mode"] = results[i].mode
    values["alphas"] = tuple(float(a) for a in alphas)
    values["alpha_directions"] = tuple(tuple(r.direction.tolist()) for r in results)


def _min_energy(
    grasp: Grasp,
    method: str,
    options: Mapping[str, Any],
    energy_options: Mapping[str, Any],
    values: dict[str, Any],
) -> None:
    from .stability import min_destabilising_energy

    res = min_destabilising_energy(grasp, method, **energy_options, **options)
    values["min_energy"] = float(res.energy)
    values["min_energy_direction"] = tuple(res.direction.tolist())
    values["min_energy_mode"] = res.mode
