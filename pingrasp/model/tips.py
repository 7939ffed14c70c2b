"""Fingertip spheres from a link's collision geometry, with how they were found and how well.

A fingertip touches the object with a sphere (radius and centre in the tip frame).
:func:`tip_estimate` reads it from the collision geometry on the tip's joint and says how:

- ``"sphere"``: a collision sphere (on the tip frame, else the farthest one on the joint);
- ``"capsule"``: the end cap of a capsule farthest from the joint;
- ``"mesh fit"``: a sphere fitted by least squares to the far end of the link's meshes
  (:func:`fit_pad_sphere`);
- ``"mesh end"``: meshes whose end no sphere fits (a flat or odd end): the sphere inside the
  far end (:func:`sphere_in_end`), a guess;
- ``"box end"``: boxes or cylinders only: the sphere inside their far end, a guess;
- ``"none"``: no collision geometry on the joint.

``fit`` (:attr:`TipEstimate.fit`) says how far the tip surface lies from the link: the
root-mean-square distance [m] from the sphere's outer half (the half facing away from the
joint, sampled at 64 points) to the link's collision geometry (exact point-to-shape
distances by coal): 0 for a collision sphere or capsule, small when the sphere follows the
end of the mesh, large when part of it sticks out of a narrow or flat pad.
:func:`tip_warning` turns a guess or a poor fit into a one-line warning that names the
finger and what to do.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray
from scipy.optimize import least_squares

Array = NDArray[np.float64]

#: How a tip sphere was found (see the module docstring); ``"given"`` = by the user.
TIP_SOURCES = ("sphere", "capsule", "mesh fit", "mesh end", "box end", "none", "given")

#: Sources that are guesses (always warned about).
GUESSED_SOURCES = ("mesh end", "box end")

#: A mesh fit is poor when its RMS distance to the end points exceeds both this [m] ...
POOR_FIT_ABS = 0.5e-3
#: ... and this fraction of the fitted radius.
POOR_FIT_REL = 0.1

#: Points (vertices or surface samples) a fit needs at least.
_MIN_POINTS = 8
#: End points a fit uses at most (evenly strided).
_MAX_FIT_POINTS = 1500


class TipWarning(UserWarning):
    """A fingertip sphere that is a guess or fits its link's geometry poorly."""


@dataclass(frozen=True)
class TipEstimate:
    """A fingertip sphere read from collision geometry.

    Attributes:
        radius: sphere radius [m] (0 for a point tip).
        center: centre in the tip frame [m], shape (3,).
        source: how it was found (one of :data:`TIP_SOURCES`).
        fit: RMS distance [m] from the sphere's outer half to the link's collision
            geometry (0 for a sphere or capsule; None when there is no geometry).
    """

    radius: float
    center: tuple[float, float, float]
    source: str
    fit: float | None


def tip_estimate(
    model: pin.Model, collision: pin.GeometryModel | None, fid: int
) -> TipEstimate | None:
    """The tip sphere of fingertip frame ``fid`` from the collision geometry of its joint.

    In order: a sphere or capsule on the frame itself; a sphere (the farthest from the
    joint) or capsule (its far end cap) on the same joint; else the meshes on that joint
    (:func:`fit_pad_sphere`, falling back to :func:`sphere_in_end`); else boxes and
    cylinders (:func:`sphere_in_end`).

    Args:
        model: the Pinocchio model.
        collision: its collision geometry (None: no geometry loaded).
        fid: the tip frame id.

    Returns:
        The estimate, or None when the model has no collision geometry at all (a
        kinematic description: point tips). A joint without collision geometry in a model
        that has some gives ``source="none"`` (radius 0).
    """
    if collision is None or len(collision.geometryObjects) == 0:
        return None
    frame = model.frames[fid]
    own = round_tip(model, collision, fid)
    if own is not None:
        return own
    jid = frame.parentJoint
    on_joint = [g for g in collision.geometryObjects if g.parentJoint == jid]
    spheres = [g for g in on_joint if type(g.geometry).__name__ == "Sphere"]
    if spheres:
        g = max(spheres, key=lambda g: float(np.linalg.norm(g.placement.translation)))
        c = frame.placement.actInv(g.placement.translation)
        return TipEstimate(float(g.geometry.radius), _as_tuple(c), "sphere", 0.0)
    capsules = [g for g in on_joint if type(g.geometry).__name__ == "Capsule"]
    if capsules:
        g = max(capsules, key=lambda g: float(np.linalg.norm(_capsule_cap(g))))
        c = frame.placement.actInv(_capsule_cap(g))
        return TipEstimate(float(g.geometry.radius), _as_tuple(c), "capsule", 0.0)
    meshes = [p for p in (_mesh_points(g) for g in on_joint) if p is not None and len(p)]
    prims = [p for p in (_primitive_points(g) for g in on_joint) if p is not None and len(p)]
    fit: tuple[float, Array, float] | None = None
    source = "none"
    if meshes:
        points = np.vstack(meshes)
        fit = fit_pad_sphere(points)
        source = "mesh fit"
        if fit is None:
            fit, source = _end_fit(points), "mesh end"
    elif prims:
        fit, source = _end_fit(np.vstack(prims)), "box end"
    if fit is None:
        return TipEstimate(0.0, (0.0, 0.0, 0.0), "none", None)
    radius, centre, _ = fit
    gap = surface_gap(centre, radius, on_joint)
    return TipEstimate(radius, _as_tuple(frame.placement.actInv(centre)), source, gap)


#: Sample points on a tip sphere's outer half for :func:`surface_gap`.
GAP_SAMPLES = 64


def surface_gap(centre: Array, radius: float, geoms: list[pin.GeometryObject]) -> float:
    """RMS distance [m] from a sphere's outer half to the nearest of some collision shapes.

    The outer half faces away from the joint origin (direction ``centre / |centre|``); its
    points are a Fibonacci lattice of :data:`GAP_SAMPLES` points. Each distance is coal's
    point-to-shape distance (absolute value: a point inside a box counts by its depth).

    Args:
        centre: sphere centre in the joint frame [m], shape (3,).
        radius: sphere radius [m].
        geoms: the collision objects on the joint (placements in the joint frame).
    """
    import coal

    norm = float(np.linalg.norm(centre))
    u = centre / norm if norm > 1e-12 else np.array([0.0, 0.0, 1.0])
    k = np.arange(GAP_SAMPLES) + 0.5
    z = k / GAP_SAMPLES  # cos of the angle to u, uniform in (0, 1]: uniform on the half
    phi = np.pi * (1.0 + np.sqrt(5.0)) * k
    rho = np.sqrt(1.0 - z**2)
    a = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(u, a)
    dirs = np.outer(z, u) + np.outer(rho * np.cos(phi), a) + np.outer(rho * np.sin(phi), b)
    points = centre + radius * dirs
    probe = coal.Sphere(1e-12)
    request = coal.DistanceRequest()
    shapes = [
        (g.geometry, coal.Transform3s(g.placement.rotation, g.placement.translation)) for g in geoms
    ]
    eye = np.eye(3)
    out = np.empty(len(points))
    for i, p in enumerate(points):
        where = coal.Transform3s(eye, p)
        out[i] = min(
            abs(float(coal.distance(probe, where, shape, tf, request, coal.DistanceResult())))
            for shape, tf in shapes
        )
    return float(np.sqrt(np.mean(out**2)))


def tip_warning(finger: str, tip: TipEstimate) -> str | None:
    """A one-line warning for a guessed or poorly fitted tip sphere, else None."""
    what = (
        f"finger {finger}: tip sphere r = {1e3 * tip.radius:.1f} mm "
        f"at {_mm(tip.center)} mm in its tip frame"
    )
    todo = (
        "check it with `pingrasp inspect` and give the tip (--tip LINK X Y Z R, grasp file "
        "hand.fingers = [{frame, tip_center, tip_radius}], Python FingerSpec or tips=)"
    )
    if tip.source in GUESSED_SOURCES:
        kind = "boxes/cylinders" if tip.source == "box end" else "a mesh no sphere fits"
        return f"{what} is a guess from the end of {kind}; {todo}"
    if tip.source == "mesh fit" and tip.fit is not None and _poor(tip.radius, tip.fit):
        return (
            f"{what} fits the link's mesh poorly (its outer half lies {1e3 * tip.fit:.2f} mm "
            f"RMS from the mesh); {todo}"
        )
    return None


def _poor(radius: float, rms: float) -> bool:
    return rms > max(POOR_FIT_ABS, POOR_FIT_REL * radius)


# ------------------------------------------------------------------------------ fitting
def fit_pad_sphere(points: Array) -> tuple[float, Array, float] | None:
    """The sphere that best fits the far end of a link (its pad), by least squares.

    The link direction ``u`` goes from the joint origin to the centre of the points'
    bounding box. The end points are those within one radius of the farthest point along
    ``u``. Starting from the sphere inside the end (:func:`sphere_in_end`), it alternates
    (at most 10 times): an algebraic fit (``|p|² = 2 c·p + k``, linear least squares)
    refined by a geometric one (``min Σ (|p − c| − r)²``, ``scipy.optimize.least_squares``)
    on the end points, then the end points of the new radius. A fit is rejected (None)
    when the link has fewer than 8 points (a coarse mesh uses the 8 nearest its
    end), its radius exceeds the link's largest width, or its
    centre is outside the link's bounding box.

    Args:
        points: vertices in the joint frame [m], shape (k, 3).

    Returns:
        ``(radius [m], centre in the joint frame [m] (3,), RMS residual [m])`` or None.
    """
    start = sphere_in_end(points)
    if start is None:
        return None
    u, s, s_max, length = _direction(points)
    lo, hi = points.min(axis=0), points.max(axis=0)
    perp = points - np.outer(s, u)
    width = 2.0 * float(np.max(np.linalg.norm(perp - perp.mean(axis=0), axis=1)))
    radius, centre = start
    rms = np.inf
    for _ in range(10):
        end = points[s >= s_max - min(radius, length)]
        if len(end) < _MIN_POINTS:  # a coarse mesh: the points nearest the end
            if len(points) < _MIN_POINTS:
                return None
            end = points[np.argsort(-s)[:_MIN_POINTS]]
        if len(end) > _MAX_FIT_POINTS:  # every k-th point: the fit, not the mesh, is costly
            end = end[:: int(np.ceil(len(end) / _MAX_FIT_POINTS))]
        c0, r0 = _algebraic_sphere(end)
        if c0 is None:
            return None
        res = least_squares(
            _sphere_residuals, np.r_[c0, r0], jac=_sphere_jacobian, args=(end,), x_scale="jac"
        )
        new_c, new_r = np.asarray(res.x[:3]), abs(float(res.x[3]))
        rms = float(np.sqrt(np.mean(res.fun**2)))
        done = abs(new_r - radius) <= 1e-6 * max(new_r, 1e-3)
        radius, centre = new_r, new_c
        if done:
            break
    if not np.isfinite(rms) or radius > width or radius <= 1e-6:
        return None
    if np.any(centre < lo - 1e-9) or np.any(centre > hi + 1e-9):
        return None
    return radius, centre, rms


def _sphere_residuals(x: Array, pts: Array) -> Array:
    return np.asarray(np.linalg.norm(pts - x[:3], axis=1) - x[3])


def _sphere_jacobian(x: Array, pts: Array) -> Array:
    diff = pts - x[:3]
    dist = np.maximum(np.linalg.norm(diff, axis=1), 1e-15)
    return np.hstack([-diff / dist[:, None], -np.ones((len(pts), 1))])


def sphere_in_end(points: Array) -> tuple[float, Array] | None:
    """The sphere inside the far end of a link, from points in its joint frame.

    The link direction ``u`` goes from the joint origin to the centre of the points'
    bounding box. The sphere touches the farthest point along ``u``; its radius is half the
    smaller width of the link's cross-section near that end (the points within one radius
    of the end, found by fixed-point iteration), centred in that cross-section.

    Returns:
        ``(radius [m], centre in the joint frame [m])``, or None for degenerate points.
    """
    u, s, s_max, length = _direction(points)
    if length <= 0.0:
        return None
    depth = 0.25 * length
    radius, middle = 0.0, np.zeros(3)
    for _ in range(5):
        slab = points[s >= s_max - depth]
        perp = slab - np.outer(slab @ u, u)
        mean = perp.mean(axis=0)
        _, _, vt = np.linalg.svd(perp - mean, full_matrices=False)
        axes = vt[:2] if vt.shape[0] >= 2 else np.vstack([vt, np.cross(u, vt[0])])
        coords = (perp - mean) @ axes.T
        c_lo, c_hi = coords.min(axis=0), coords.max(axis=0)
        middle = mean + 0.5 * (c_lo + c_hi) @ axes
        radius = 0.5 * float(np.min(c_hi - c_lo))
        if radius <= 1e-6:
            return None
        depth = min(radius, length)
    return radius, np.asarray(middle + (s_max - radius) * u)


def _end_fit(points: Array) -> tuple[float, Array, float] | None:
    """:func:`sphere_in_end` with its RMS distance to the end points."""
    got = sphere_in_end(points)
    if got is None:
        return None
    radius, centre = got
    _, s, s_max, _ = _direction(points)
    end = points[s >= s_max - radius]
    rms = float(np.sqrt(np.mean((np.linalg.norm(end - centre, axis=1) - radius) ** 2)))
    return radius, centre, rms


def _direction(points: Array) -> tuple[Array, Array, float, float]:
    """Link direction u (3,), coordinates along it (k,), their max and range [m]."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = 0.5 * (lo + hi)
    if float(np.linalg.norm(centre)) < 1e-9:
        _, _, vt = np.linalg.svd(points - points.mean(axis=0), full_matrices=False)
        u = vt[0]
        if (points @ u).max() < -(points @ u).min():
            u = -u
    else:
        u = centre / np.linalg.norm(centre)
    s = points @ u
    return u, s, float(s.max()), float(s.max() - s.min())


def _algebraic_sphere(points: Array) -> tuple[Array | None, float]:
    """Sphere through points in the least-squares sense of ``|p|² = 2 c·p + k``."""
    a = np.hstack([2.0 * points, np.ones((len(points), 1))])
    b = np.sum(points**2, axis=1)
    sol, _, rank, _ = np.linalg.lstsq(a, b, rcond=None)
    if rank < 4:
        return None, 0.0
    c = sol[:3]
    r2 = float(sol[3] + c @ c)
    if r2 <= 0.0:
        return None, 0.0
    return c, float(np.sqrt(r2))


# --------------------------------------------------------------------- geometry helpers
def round_tip(
    model: pin.Model, collision: pin.GeometryModel | None, fid: int
) -> TipEstimate | None:
    """A sphere (or a capsule's far cap) attached to frame ``fid``, else None."""
    if collision is None:
        return None
    frame = model.frames[fid]
    for geom in collision.geometryObjects:
        if geom.parentFrame != fid:
            continue
        kind = type(geom.geometry).__name__
        if kind == "Sphere":
            # geometry placement is relative to the parent joint; express it in the frame
            c = frame.placement.actInv(geom.placement).translation
            return TipEstimate(float(geom.geometry.radius), _as_tuple(c), "sphere", 0.0)
        if kind == "Capsule":
            c = frame.placement.actInv(_capsule_cap(geom))
            return TipEstimate(float(geom.geometry.radius), _as_tuple(c), "capsule", 0.0)
    return None


def _capsule_cap(geom: pin.GeometryObject) -> Array:
    """Centre of a capsule's end cap farthest from its joint, in the joint frame [m]."""
    half = float(geom.geometry.halfLength)
    caps = [geom.placement.act(np.array([0.0, 0.0, s * half])) for s in (1.0, -1.0)]
    return np.asarray(max(caps, key=lambda c: float(np.linalg.norm(c))))


def _placed(geom: pin.GeometryObject, pts: Array) -> Array:
    rot, trans = geom.placement.rotation, geom.placement.translation
    return np.asarray(pts @ rot.T + trans)


def _mesh_points(geom: pin.GeometryObject) -> Array | None:
    """Vertices of a mesh or convex collision shape in its joint frame [m], (k, 3)."""
    shape = geom.geometry
    kind = type(shape).__name__
    if kind.startswith("BVHModel"):
        pts = np.asarray(shape.vertices(), dtype=float).reshape(-1, 3)
    elif kind.startswith("Convex"):
        pts = np.asarray(shape.points(), dtype=float).reshape(-1, 3)
    else:
        return None
    return _placed(geom, pts)


def _primitive_points(geom: pin.GeometryObject) -> Array | None:
    """Surface samples of a box or cylinder in its joint frame [m], (k, 3)."""
    shape = geom.geometry
    kind = type(shape).__name__
    if kind == "Box":
        h = np.asarray(shape.halfSide, dtype=float)
        g = np.linspace(-1.0, 1.0, 9)
        a, b = np.meshgrid(g, g)
        face = np.stack([a.ravel(), b.ravel()], axis=1)
        pts = []
        for axis in range(3):
            others = [i for i in range(3) if i != axis]
            for sign in (-1.0, 1.0):
                p = np.zeros((len(face), 3))
                p[:, others] = face
                p[:, axis] = sign
                pts.append(p * h)
        return _placed(geom, np.vstack(pts))
    if kind == "Cylinder":
        ang = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)
        ring = np.stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)], axis=1) * shape.radius
        half = float(shape.halfLength)
        rings = [ring + np.array([0.0, 0.0, z]) for z in np.linspace(-half, half, 9)]
        return _placed(geom, np.vstack(rings))
    return None


def _as_tuple(p: Array) -> tuple[float, float, float]:
    return (float(p[0]), float(p[1]), float(p[2]))


def _mm(p: tuple[float, float, float]) -> str:
    return "(" + ", ".join(f"{1e3 * v:.1f}" for v in p) + ")"
