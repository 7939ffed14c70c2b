"""Closing fingers until chosen links touch the object: a power grasp (issue 15).

:func:`close_until_touch` closes the fingers the way a hand wraps an object: the chosen
contact sites of one group of chains (links of :mod:`pingrasp.model.links` and fingertip
spheres) are taken from the root outwards (by the depth of their link in the chain); for
each, the joints no earlier site has fixed move together along the direction that closes
the gap fastest at the start (``-∂gap/∂v`` restricted to those joints), until the site
touches (the first root of the gap along that line, bracketed by steps and refined by
Brent's method); the joints that site depends on are then fixed. A link's gap is the
signed distance of its collision geometry to the object (:func:`link_gap`), which is
continuous but not smooth where a flat face meets a flat direction of the object (a
finger segment along a cylinder); closing along a line needs continuity only, where the
smallest-joint-motion closing of fingertips (:func:`pingrasp.model.authoring.close_fingers`)
needs a smooth gap.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from ..exceptions import IKError
from .fingers import Finger
from .hand import Hand
from .link_geometry import link_gap
from .links import is_link_site
from .objects import Pose, Shape

Array = NDArray[np.float64]

#: Step of the bracketing search along the closing direction [rad of joint motion].
CLOSE_STEP = 0.02
#: Joints whose share of the closing direction is below this are left still (an
#: abduction joint that does not bring the link closer).
MIN_SHARE = 1e-3


def site_gap(hand: Hand, q: Array, site: Finger, shape: Shape, pose: Pose) -> tuple[float, Array]:
    """Gap [m] of a site (link geometry or tip sphere) to the object and d gap/dv (nv,)."""
    if is_link_site(site):
        return link_gap(hand, q, site, shape, pose, f"links.{site.name}")
    p, jv, _ = hand.point_jacobians(q, site, site.tip_center)
    _, normal_o, dist = shape.closest_point(pose.inverse_point(p))
    return float(dist - site.tip_radius), -pose.transform_vector(normal_o) @ jv


def close_until_touch(
    hand: Hand, shape: Shape, pose: Pose, sites: list[Any], q0: Array, tol: float
) -> Array:
    """Close the sites' joints, root outwards, until each site touches the object.

    Args:
        hand: the hand.
        shape: the object's shape.
        pose: the object's pose in the world.
        sites: the contact sites of one group of chains (:class:`Finger` objects).
        q0: the configuration to start from, shape (nq,).
        tol: the accuracy of each touch [m].

    Returns:
        The configuration, shape (nq,).

    Raises:
        IKError: a site starts inside the object, or its joints reach their limits (or
            turn a full turn) before it touches; the message names it.
    """
    v = hand.to_tangent(q0).copy()
    fixed: set[int] = set()
    for site in sorted(sites, key=lambda s: len(s.v_indices)):
        q = hand.from_tangent(v)
        gap, _ = site_gap(hand, q, site, shape, pose)
        if gap < -tol:
            raise IKError(
                f"grasp: {site.name} starts {1e3 * -gap:.3g} mm inside the object; move the "
                "object (--position) or open the fingers (--open)",
                -gap,
                q,
            )
        free = [i for i in site.v_indices if i not in fixed]
        for joint in reversed(free):  # the joint nearest the site first, then backwards
            if abs(gap) <= tol:
                break
            v, gap = _close_joint(hand, shape, pose, site, v, joint)
        if abs(gap) > tol:
            raise IKError(
                f"grasp: {site.name} stays {1e3 * gap:.3g} mm from the object when the "
                f"joints {[hand.joint_names[i] for i in free]} reach their limits (those "
                "nearer the palm are fixed by the links chosen there); move the object "
                "(--position) within reach or choose other links",
                gap,
                hand.from_tangent(v),
            )
        fixed.update(site.v_indices)
    return hand.from_tangent(v)


def _close_joint(
    hand: Hand, shape: Shape, pose: Pose, site: Finger, v: Array, joint: int
) -> tuple[Array, float]:
    """Turn one joint, whichever way touches first, until the site touches (or a limit).

    Returns:
        The tangent configuration (nv,) and the site's gap there [m]: 0 to round-off when
        it touches; else the joint is left where its best direction ended.
    """
    lo, hi = float(hand.lower_limits[joint]), float(hand.upper_limits[joint])
    start = float(v[joint])

    def gap_at(x: float) -> float:
        w = v.copy()
        w[joint] = x
        return site_gap(hand, hand.from_tangent(w), site, shape, pose)[0]

    g0 = gap_at(start)
    best: tuple[float, float, float] | None = None  # (|motion|, x at touch or end, gap)
    for sign in (1.0, -1.0):
        end = hi if sign > 0 else lo
        end = start + sign * min(abs(end - start), 2.0 * np.pi)
        x_prev, g_prev, x = start, g0, start
        while (x - end) * sign < 0.0:
            x = start + sign * min(abs(x - start) + CLOSE_STEP, abs(end - start))
            g = gap_at(x)
            if g <= 0.0:
                root = brentq(gap_at, min(x_prev, x), max(x_prev, x), xtol=1e-15, rtol=1e-15)
                cand = (abs(root - start), float(root), 0.0)
                if best is None or best[2] > 0.0 or cand[0] < best[0]:
                    best = cand
                break
            x_prev, g_prev = x, g
        else:
            if best is None or (best[2] > 0.0 and g_prev < best[2]):
                best = (abs(x_prev - start), x_prev, g_prev)
    assert best is not None
    out = v.copy()
    out[joint] = best[1]
    return out, gap_at(best[1]) if best[2] == 0.0 else best[2]
