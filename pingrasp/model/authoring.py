"""Grasp authoring: close chosen fingertips on an object and squeeze it.

:func:`author_grasp` turns "this hand, this object there, these fingers" into a
:class:`~pingrasp.Grasp` in three steps:

1. **Open pose** (:func:`open_configuration`): the neutral configuration (zero joint
   angles) clipped to the joint limits, or the pose the user gives.
2. **Closing** (:func:`close_fingers`): the chosen fingertips close onto the surface by
   IK: ``min ½‖v − v_open‖²`` over the actuated joints of those fingers, subject to each
   tip sphere being tangent to the surface from outside (``signed_distance(tip centre) =
   tip radius``) and the joint limits (SLSQP, then a Gauss-Newton polish of the
   constraints). The contacts thus land where the fingers first meet the object near their
   open pose, i.e. on the surface closest to the fingers' tips. With ``points`` the user
   picks the contact points instead (each is projected on the surface and the tip centre
   put one tip radius out along the normal). The other links of the chosen fingers must
   stay outside the object (their joint origins are checked).
3. **Internal force** (:func:`internal_forces`): equal pushes along the contact normals,
   projected onto null(G) and scaled to a mean normal force ``squeeze``; where that leaves
   a friction cone (or is too close to its border) it is corrected toward the internal
   force that maximises the smallest cone margin (a linear program on null(G) with
   inscribed 16-facet cones), moving no further than needed to get half that best margin.

Every failure raises a pingrasp error whose one-line message says what to change (move the
object, choose other fingers, lower the squeeze).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linprog, minimize

from ..constants import DEFAULT_GAINS, DEFAULT_MU, DEFAULT_SQUEEZE
from ..exceptions import IKError, InputError, InternalForceError
from . import soft_contact as sc
from .grasp import CONTACT_TOL, Grasp
from .hand import Hand
from .link_closing import close_until_touch
from .link_geometry import link_gap
from .links import is_link_site
from .objects import Pose, Shape

Array = NDArray[np.float64]

#: Required tip-to-surface accuracy of the closing IK [m].
CLOSE_TOL = 1e-9
#: A finger whose tip gets this close to the surface on its own counts as reaching it [m].
_REACH_TOL = 1e-4
#: Closing keeps the joints this far from their limits when it can [rad or m] (at most
#: 10% of a joint's range): a closing that ends nearer is solved again with the bounds
#: pulled in by this much, and kept if it still reaches the object.
LIMIT_MARGIN = 0.05
#: Facets of the polyhedral cones inscribed in the exact cones for the internal-force LP.
LP_FACETS = 16
#: The corrected internal force keeps at least this fraction of the best cone margin.
MARGIN_FRACTION = 0.5


@dataclass(frozen=True)
class InternalForce:
    """An internal force chosen by :func:`internal_forces`.

    Attributes:
        phi: contact forces in contact components [N], shape (n, m).
        margins: their friction-cone margins [N], shape (n,).
        best_margin: the largest smallest-margin any internal force of this mean normal
            force has (from the LP) [N].
        corrected: True when the projected squeeze had to be corrected.
        moments: soft-finger contacts: the pads' moments about the normals [N·m], shape
            (n,) (0 for point contacts); None for a grasp of point contacts.
    """

    phi: Array
    margins: Array
    best_margin: float
    corrected: bool
    moments: Array | None = None


def open_configuration(hand: Hand) -> Array:
    """The natural open pose: neutral (zero) joint values clipped to the limits, (nq,)."""
    v = np.clip(np.zeros(hand.nv), hand.lower_limits, hand.upper_limits)
    return hand.from_tangent(v)


def close_fingers(
    hand: Hand,
    shape: Shape,
    pose: Pose,
    fingers: Sequence[str],
    q_open: ArrayLike | None = None,
    *,
    points: Mapping[str, ArrayLike] | None = None,
    tol: float = CLOSE_TOL,
) -> Array:
    """Close the chosen fingertips onto the object with the smallest joint motion.

    Args:
        hand: the hand.
        shape: the object's shape.
        pose: the object's pose in the world.
        fingers: the fingers to close (names).
        q_open: the pose to start from and stay close to, shape (nq,) (default:
            :func:`open_configuration`).
        points: optional finger name -> world point [m] (3,) where that finger should touch
            (projected on the surface); fingers not named close freely.
        tol: required tip-sphere-to-surface accuracy [m].

    Returns:
        The configuration, shape (nq,): every chosen tip sphere tangent to the surface.

    Raises:
        IKError: a finger cannot reach the surface or its links would enter the object
            (the message names the fingers and says what to change).
        UnknownNameError: a finger name does not exist.
        InputError: no finger, a repeated finger or a bad point.
    """
    names = list(fingers)
    if not names:
        raise InputError("fingers", "choose at least one finger to close")
    if len(set(names)) != len(names):
        raise InputError("fingers", f"each finger once, got {names}")
    objs = [hand.finger(n) for n in names]
    q0 = open_configuration(hand) if q_open is None else hand.check_configuration(q_open, "q_open")
    pts = dict(points or {})
    unknown = sorted(set(pts) - set(names))
    if unknown:
        raise InputError("points", f"points given for fingers that do not close: {unknown}")
    linked = sorted(n for n in pts if is_link_site(hand.finger(n)))
    if linked:
        raise InputError(
            f"points.{linked[0]}", "a link closes until it touches (no point); remove it"
        )
    if pts:
        q0 = _place_points(hand, shape, pose, pts, q0, tol)
    free = [f for f in objs if f.name not in pts]
    if free:
        q0 = _close_free(hand, shape, pose, free, q0, tol)
    _check_links_outside(hand, shape, pose, objs, q0)
    return q0


def internal_forces(grasp: Grasp, squeeze: float) -> InternalForce:
    """An internal force of mean normal component ``squeeze`` inside the friction cones.

    Args:
        grasp: the grasp (contacts, μ, cone model; its preload is ignored).
        squeeze: mean normal force over the contacts [N] (> 0).

    Returns:
        The forces and their margins.

    Raises:
        InputError: ``squeeze`` is not a positive number.
        InternalForceError: no internal force of that size keeps every contact inside
            its cone (the message names what to change).
    """
    if not (np.isfinite(squeeze) and squeeze > 0):
        raise InputError("squeeze", f"expected a squeeze > 0 N, got {squeeze}")
    n, m = grasp.n_contacts, grasp.space.n_components
    basis = grasp.internal_force_basis()  # (n m, k)
    fingers = list(grasp.fingers)
    if basis.shape[1] == 0:
        raise InternalForceError(
            "squeeze",
            f"the contacts {fingers} admit no internal force (null(G) is empty); "
            "add a finger on the other side of the object",
        )
    if grasp.has_soft_contacts:  # stacked (t1, t2, n[, m_n]) per contact
        normal_rows = np.zeros((n, basis.shape[0]))
        normal_rows[np.arange(n), sc.component_offsets(sc.is_soft(grasp.contacts))[:-1] + 2] = 1.0
    else:
        normal_rows = np.zeros((n, n * m))
        normal_rows[np.arange(n), np.arange(n) * m + m - 1] = 1.0
    mean_row = normal_rows.mean(axis=0)
    best_y, best_t = _max_margin(grasp, basis, mean_row, squeeze)
    phi_best = basis @ best_y
    margin_best = float(np.min(grasp.cone_margins(phi_best)))
    if best_t <= 1e-9 * squeeze or margin_best <= 0.0:
        mus = sorted({c.mu for c in grasp.contacts})
        raise InternalForceError(
            "squeeze",
            f"no internal force keeps the contacts of {fingers} inside their friction "
            f"cones (mu = {', '.join(f'{m:g}' for m in mus)}): they cannot squeeze the "
            "object; choose fingers on opposite sides of it or move it (--position)",
        )
    push = normal_rows.sum(axis=0)
    proj = basis @ (basis.T @ push)
    mean_n = float(mean_row @ proj)
    target = MARGIN_FRACTION * margin_best
    if mean_n > 1e-9:
        proj *= squeeze / mean_n
        if float(np.min(grasp.cone_margins(proj))) >= target:
            phi = proj
            corrected = False
        else:
            phi = _blend(grasp, proj, phi_best, target)
            corrected = True
    else:
        phi, corrected = phi_best, True
    phi = basis @ (basis.T @ phi)  # exactly internal (round-off of the blend)
    if grasp.has_soft_contacts:
        forces, moments = sc.split_components(phi, sc.is_soft(grasp.contacts))
        return InternalForce(
            phi=forces,
            margins=grasp.cone_margins(phi),
            best_margin=margin_best,
            corrected=corrected,
            moments=moments,
        )
    return InternalForce(
        phi=phi.reshape(n, m),
        margins=grasp.cone_margins(phi),
        best_margin=margin_best,
        corrected=corrected,
    )


def author_grasp(
    hand: Hand,
    shape: Shape,
    pose: Pose,
    fingers: Sequence[str],
    *,
    squeeze: float = DEFAULT_SQUEEZE,
    gains: float | ArrayLike | Mapping[str, float] = DEFAULT_GAINS,
    mu: float | Sequence[float] = DEFAULT_MU,
    compliance: float | ArrayLike = 0.0,
    mass: float = 0.0,
    gravity: ArrayLike | None = None,
    q_open: ArrayLike | None = None,
    points: Mapping[str, ArrayLike] | None = None,
    cone: str = "exact",
    name: str = "grasp",
    **kwargs: Any,
) -> Grasp:
    """Close the fingers on the object and squeeze it: a grasp ready to analyse.

    Args:
        hand: the hand.
        shape: the object's shape.
        pose: the object's pose in the world (the hand's base or root-link frame).
        fingers: the fingers in contact (names).
        squeeze: mean normal internal force [N].
        gains: joint servo gains kp [N·m/rad] (see :meth:`Grasp.from_configuration`).
        mu: friction coefficient(s).
        compliance: fingertip compliance [m/N] (see :meth:`Grasp.from_configuration`).
        mass: object mass [kg].
        gravity: gravity vector [m/s²], shape (3,), world axes (None: no weight).
        q_open: the open pose, shape (nq,) (default: :func:`open_configuration`).
        points: optional finger name -> world point [m] where it should touch.
        cone: friction cone model, ``"exact"`` or ``"pyramid"``.
        name: a label.
        **kwargs: other :meth:`Grasp.from_configuration` arguments (e.g. ``object_dofs``).

    Returns:
        The grasp (its preload is the internal force of :func:`internal_forces`).

    Raises:
        IKError: the fingers cannot close on the object there.
        InternalForceError: the contacts cannot squeeze the object.
        InputError: another invalid value (the message names the field).
    """
    q = close_fingers(hand, shape, pose, fingers, q_open, points=points)
    common: dict[str, Any] = dict(
        gains=gains,
        mu=mu,
        compliance=compliance,
        mass=mass,
        gravity=gravity,
        cone=cone,
        name=name,
        **kwargs,
    )
    draft = Grasp.from_configuration(hand, q, shape, pose, list(fingers), **common)
    force = internal_forces(draft, squeeze)
    if force.moments is not None:  # soft pads: the moments chosen with the forces
        common["preload_moments"] = force.moments
    return Grasp.from_configuration(
        hand, q, shape, pose, list(fingers), preload=force.phi, **common
    )


# ------------------------------------------------------------------------------ closing
def _tip_residuals(
    hand: Hand, shape: Shape, pose: Pose, fingers: list[Any], q: Array
) -> tuple[Array, Array]:
    """Gap of each tip sphere to the surface [m] (n,) and its Jacobian (n, nv)."""
    gaps = np.empty(len(fingers))
    jac = np.zeros((len(fingers), hand.nv))
    for k, f in enumerate(fingers):
        if is_link_site(f):  # a link closes until its collision geometry touches (issue 15)
            gaps[k], jac[k] = link_gap(hand, q, f, shape, pose, f"links.{f.name}")
            continue
        p, jv, _ = hand.point_jacobians(q, f, f.tip_center)
        _, normal_o, dist = shape.closest_point(pose.inverse_point(p))
        gaps[k] = dist - f.tip_radius
        jac[k] = -pose.transform_vector(normal_o) @ jv  # d(dist)/dp = outward normal
    return gaps, jac


def _finger_groups(fingers: list[Any]) -> list[list[Any]]:
    """Fingers grouped by shared actuated joints (connected components), in input order."""
    groups: list[tuple[set[int], list[Any]]] = []
    for f in fingers:
        joints = set(f.v_indices)
        touching = [g for g in groups if g[0] & joints]
        for g in touching:
            groups.remove(g)
            joints |= g[0]
        members = [m for g in touching for m in g[1]] + [f]
        groups.append((joints, sorted(members, key=fingers.index)))
    return [g[1] for g in sorted(groups, key=lambda g: fingers.index(g[1][0]))]


def _close_free(
    hand: Hand, shape: Shape, pose: Pose, fingers: list[Any], q0: Array, tol: float
) -> Array:
    """Close the fingers; fingers that share no joint are closed one group at a time.

    The objective and the constraints separate over groups of fingers that share no
    actuated joint, so solving each group alone gives the same configuration as solving
    them together, with a better-conditioned problem.
    """
    q = q0
    for group in _finger_groups(fingers):
        if not any(f.v_indices for f in group):  # the palm: no joint moves it (issue 15)
            _check_immobile(hand, shape, pose, group, q)
            continue
        if any(is_link_site(f) for f in group):  # links: close until each touches
            q = close_until_touch(hand, shape, pose, group, q, tol)
            continue
        q = _close_group(hand, shape, pose, group, q, tol, independent=len(fingers) > 1)
    return q


def _check_immobile(hand: Hand, shape: Shape, pose: Pose, sites: list[Any], q: Array) -> None:
    """Links no joint moves (the palm) must already touch the object, to CONTACT_TOL."""
    gaps, _ = _tip_residuals(hand, shape, pose, sites, q)
    for f, gap in zip(sites, gaps, strict=True):
        if abs(gap) > CONTACT_TOL:
            what = "is" if gap > 0 else "penetrates the object by"
            raise IKError(
                f"grasp: link {f.tip_frame} does not move (no joint) and {what} "
                f"{1e3 * abs(float(gap)):.3g} mm {'from the object' if gap > 0 else ''}; "
                f"place the object touching it (--position), to {CONTACT_TOL:g} m",
                float(abs(gap)),
                q,
            )


def _close_group(
    hand: Hand,
    shape: Shape,
    pose: Pose,
    fingers: list[Any],
    q0: Array,
    tol: float,
    *,
    independent: bool,
) -> Array:
    used = np.array(sorted({i for f in fingers for i in f.v_indices}), dtype=int)
    lo, hi = hand.lower_limits[used], hand.upper_limits[used]
    v_base = hand.to_tangent(q0)
    x_open = np.clip(v_base[used], lo, hi)

    def config(x: Array) -> Array:
        v = v_base.copy()
        v[used] = x
        return hand.from_tangent(v)

    def cons(x: Array) -> Array:
        return _tip_residuals(hand, shape, pose, fingers, config(x))[0]

    def cons_jac(x: Array) -> Array:
        return _tip_residuals(hand, shape, pose, fingers, config(x))[1][:, used]

    def solve(a: Array, b: Array, start: Array) -> Array:
        bounds = [
            (None if not np.isfinite(u) else float(u), None if not np.isfinite(w) else float(w))
            for u, w in zip(a, b, strict=True)
        ]
        res = minimize(
            lambda x: 0.5 * float((x - x_open) @ (x - x_open)),
            np.clip(start, a, b),
            jac=lambda x: x - x_open,
            constraints=[{"type": "eq", "fun": cons, "jac": cons_jac}],
            bounds=bounds,
            method="SLSQP",
            options={"maxiter": 300, "ftol": 1e-14},
        )
        return _polish(np.asarray(res.x, dtype=float), cons, cons_jac, a, b, tol)

    x = solve(lo, hi, x_open)
    if np.max(np.abs(cons(x))) <= tol:
        # away from the limits when it can: solve again with every bound pulled in
        margin = np.minimum(LIMIT_MARGIN, 0.1 * (hi - lo))
        near = np.minimum(x - lo, hi - x) < margin
        if np.any(near):
            inner = solve(lo + margin, hi - margin, np.clip(x, lo + margin, hi - margin))
            if np.max(np.abs(cons(inner))) <= tol:
                x = inner
    gaps = cons(x)
    if np.max(np.abs(gaps)) > tol:
        raise _unreachable(hand, shape, pose, fingers, q0, config(x), gaps, independent)
    return config(x)


def _unreachable(
    hand: Hand,
    shape: Shape,
    pose: Pose,
    fingers: list[Any],
    q0: Array,
    q: Array,
    gaps: Array,
    independent: bool,
) -> IKError:
    """The error for fingers that cannot close: which finger, by how much, and why."""
    alone = {f.name: _best_gap(hand, shape, pose, f, q0) for f in fingers}
    far = {n: g for n, g in alone.items() if abs(g) > _REACH_TOL}
    shared = sorted(
        {hand.joint_names[i] for f in fingers for i in f.v_indices}
        - {
            hand.joint_names[i]
            for f in fingers
            for i in f.v_indices
            if sum(i in g.v_indices for g in fingers) == 1
        }
    )
    if far:
        words = "; ".join(
            f"finger {n} stays {1e3 * g:.1f} mm away from the surface"
            if g > 0
            else f"finger {n} cannot leave the object ({1e3 * -g:.1f} mm inside)"
            for n, g in far.items()
        )
        what = f"the fingertips cannot reach the object ({words}, on its own)"
    else:
        worst = int(np.argmax(np.abs(gaps)))
        what = (
            f"the fingers {[f.name for f in fingers]} each reach the surface alone but not "
            f"together: they share the joints {shared}, and with them "
            f"{fingers[worst].name} stays {1e3 * abs(float(gaps[worst])):.1f} mm off"
        )
    if len(fingers) > 1 and not shared:
        what += "; their chains are independent"
    elif independent and len(fingers) == 1:
        what += " (its chain shares no joint with the other fingers)"
    return IKError(
        f"grasp: {what}; move the object (--position) within reach of those fingers or "
        "choose other fingers (--fingers)",
        float(np.max(np.abs(gaps))),
        q,
    )


def _polish(
    x: Array,
    cons: Any,
    cons_jac: Any,
    lo: Array,
    hi: Array,
    tol: float,
) -> Array:
    """Gauss-Newton (minimum-norm) steps on the constraints, clipped to the limits."""
    for _ in range(20):
        c = cons(x)
        if np.max(np.abs(c)) <= 0.01 * tol:
            break
        step = -np.linalg.lstsq(cons_jac(x), c, rcond=None)[0]
        trial = np.clip(x + step, lo, hi)
        if np.max(np.abs(cons(trial))) >= np.max(np.abs(c)):
            break
        x = trial
    return x


def _best_gap(hand: Hand, shape: Shape, pose: Pose, finger: Any, q0: Array) -> float:
    """Smallest |gap| one finger reaches alone (signed) [m]."""
    used = np.array(finger.v_indices, dtype=int)
    lo, hi = hand.lower_limits[used], hand.upper_limits[used]
    v_base = hand.to_tangent(q0)
    best = np.inf
    rng = np.random.default_rng(0)
    span_lo = np.where(np.isfinite(lo), lo, -np.pi)
    span_hi = np.where(np.isfinite(hi), hi, np.pi)
    starts = [np.clip(v_base[used], lo, hi)] + [rng.uniform(span_lo, span_hi) for _ in range(4)]
    for x0 in starts:

        def gap(x: Array) -> float:
            v = v_base.copy()
            v[used] = x
            return float(_tip_residuals(hand, shape, pose, [finger], hand.from_tangent(v))[0][0])

        res = minimize(
            lambda x: gap(x) ** 2,
            x0,
            bounds=list(zip(span_lo, span_hi, strict=True)),
            method="L-BFGS-B",
        )
        g = gap(np.asarray(res.x))
        if abs(g) < abs(best):
            best = g
    return float(best)


def _place_points(
    hand: Hand,
    shape: Shape,
    pose: Pose,
    points: Mapping[str, ArrayLike],
    q0: Array,
    tol: float,
) -> Array:
    targets = {}
    for name, value in points.items():
        p = np.asarray(value, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise InputError(
                f"points.{name}", f"expected 3 finite coordinates [m], got {p.tolist()}"
            )
        finger = hand.finger(name)
        point_o, normal_o, _ = shape.closest_point(pose.inverse_point(p))
        targets[name] = pose.transform_point(point_o - finger.tip_radius * normal_o)
    res = hand.inverse_kinematics(targets, q0, tol=tol)
    if not res.success:
        raise IKError(
            f"grasp: fingers {sorted(points)} cannot put their tips on the chosen points "
            f"(residual {res.residual:.3g} m); choose points within reach (--points) or "
            "move the object (--position)",
            res.residual,
            res.q,
        )
    return res.q


def _check_links_outside(
    hand: Hand, shape: Shape, pose: Pose, fingers: list[Any], q: Array
) -> None:
    """The joint origins of the closing fingers must be outside the object."""
    hand.frame_placement(q, 0)  # forward kinematics at q
    for f in fingers:
        for jname in f.joint_names:
            jid = hand.model.getJointId(jname)
            p = hand.data.oMi[jid].translation
            if shape.signed_distance(pose.inverse_point(p)) < 0.0:
                raise IKError(
                    f"grasp: finger {f.name} closes with its joint '{jname}' inside the "
                    "object; move the object away from the palm (--position) or choose "
                    "other fingers",
                    0.0,
                    q,
                )


# ----------------------------------------------------------------------- internal force
def _cone_rows(grasp: Grasp) -> Array:
    """Rows ``a`` with ``a·φ_k <= 0`` the inscribed polyhedral cones, per contact block."""
    if grasp.has_soft_contacts:
        return sc.inscribed_cone_rows(grasp.contacts, LP_FACETS)
    m = grasp.space.n_components
    if m == 2:
        dirs = np.array([[1.0], [-1.0]])
        shrink = 1.0
    else:
        ang = np.arange(LP_FACETS) * 2 * np.pi / LP_FACETS
        dirs = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        shrink = float(np.cos(np.pi / LP_FACETS))
    rows = []
    n = grasp.n_contacts
    for k, c in enumerate(grasp.contacts):
        for d in dirs:
            row = np.zeros(n * m)
            row[k * m : k * m + m - 1] = d
            row[k * m + m - 1] = -c.mu * shrink
            rows.append(row)
    return np.array(rows)


def _max_margin(grasp: Grasp, basis: Array, mean_row: Array, squeeze: float) -> tuple[Array, float]:
    """``max t`` s.t. every facet margin >= t, mean normal = squeeze, φ = basis y."""
    rows = _cone_rows(grasp)  # (r, n m): rows φ <= -t
    k = basis.shape[1]
    a_ub = np.hstack([rows @ basis, np.ones((rows.shape[0], 1))])
    b_ub = np.zeros(rows.shape[0])
    a_eq = np.hstack([(mean_row @ basis)[None, :], np.zeros((1, 1))])
    b_eq = np.array([squeeze])
    cost = np.zeros(k + 1)
    cost[-1] = -1.0
    mu_max = max(c.mu for c in grasp.contacts)
    scale = squeeze * max(1.0, mu_max) * grasp.n_contacts * 10.0
    bounds = [(-scale, scale)] * k + [(None, squeeze * mu_max)]
    res = linprog(cost, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=b_eq, bounds=bounds)
    if res.status != 0 or res.x is None:
        return np.zeros(k), -np.inf
    return np.asarray(res.x[:k]), float(res.x[-1])


def _blend(grasp: Grasp, start: Array, best: Array, target: float) -> Array:
    """The point nearest ``start`` on the segment to ``best`` whose margins reach ``target``.

    The smallest cone margin is concave along the segment, so the admissible part is an
    interval that contains ``best``: bisection finds its end nearest ``start``.
    """
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        phi = (1.0 - mid) * start + mid * best
        if float(np.min(grasp.cone_margins(phi))) >= target:
            hi = mid
        else:
            lo = mid
    return np.asarray((1.0 - hi) * start + hi * best)


# ------------------------------------------------------------------------ joint limits
@dataclass(frozen=True)
class LimitDistance:
    """The joint nearest one of its limits.

    Attributes:
        joint: its name (an actuated joint).
        distance: how far it is from that limit [rad or m] (inf: no joint has limits).
        side: ``"lower"`` or ``"upper"`` (``""`` when there is none).
    """

    joint: str
    distance: float
    side: str


def nearest_limit(hand: Hand, q: ArrayLike, fingers: Sequence[str] | None = None) -> LimitDistance:
    """The actuated joint of the given fingers (default: all) nearest a joint limit.

    Args:
        hand: the hand.
        q: configuration, shape (nq,).
        fingers: finger names whose joints count (None: every finger).

    Returns:
        The joint, its distance to the limit and which limit.
    """
    v = hand.to_tangent(hand.check_configuration(q))
    names = hand.finger_names if fingers is None else list(fingers)
    idx = sorted({i for n in names for i in hand.finger(n).v_indices})
    best = LimitDistance("", float("inf"), "")
    for i in idx:
        for side, d in (
            ("lower", v[i] - hand.lower_limits[i]),
            ("upper", hand.upper_limits[i] - v[i]),
        ):
            if np.isfinite(d) and d < best.distance:
                best = LimitDistance(hand.joint_names[i], float(d), side)
    return best
