"""Contact sites on any link of a hand (issue 15): the palm, proximal and middle links.

A grasp's contact names a *site*, which is either a finger (its contact point lies on the
fingertip link, as before) or a link of the hand: the contact point is then a point fixed
on that link (a material point of it, docs/model.md "Contacts on any link"). A link site is
named by the link itself, ``"link_2.0"``, and several contacts on one link by a suffix,
``"link_2.0#2"``, ``"link_2.0#3"`` (:func:`site_name`). :meth:`pingrasp.Hand.finger`
resolves such a name to a :class:`~pingrasp.model.fingers.Finger` whose "tip frame" is the
link (:func:`link_finger`), so that every Jacobian, stiffness and solver that works on
fingertip contacts works on link contacts unchanged. A link that no joint moves (the palm)
is a site whose Jacobians are zero.

How the contact point on the link is chosen when a grasp is built is a
:class:`LinkPoint`: a point given in the link's frame, or (the default) the point of the
link's collision geometry closest to the object (:mod:`pingrasp.model.link_geometry`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..exceptions import InputError, UnknownNameError
from .fingers import Finger, chain_joints
from .urdf import actuated_names

#: Separates a link's name from the number of a further contact on it (``link#2``).
SITE_SEPARATOR = "#"
#: :attr:`Finger.tip_source` of a link site.
LINK_SOURCE = "link"


@dataclass(frozen=True)
class LinkPoint:
    """Where a contact lies on its link when a grasp is built.

    Attributes:
        point: the contact point in the link's frame [m], shape (3,): the point of the link
            that touches the object (it must be on the object's surface to the contact
            tolerance). None: the point of the link's collision geometry closest to the
            object.
        radius: radius of the link's surface at the point [m]: the contact is that of a
            sphere of this radius whose centre is ``radius`` inside the link along the
            normal (it may roll, docs/model.md "Rolling fingertips"). None: 0 for a given
            point; the sphere's radius when the closest geometry is a sphere, else 0 (a
            fixed material point).
    """

    point: tuple[float, float, float] | None = None
    radius: float | None = None


def site_link(name: str) -> str:
    """The link a site name refers to: ``"link_2.0#2"`` -> ``"link_2.0"``."""
    return name.split(SITE_SEPARATOR, 1)[0]


def site_name(link: str, index: int) -> str:
    """Name of the ``index``-th (from 0) contact on ``link``: ``link``, ``link#2``, ..."""
    return link if index == 0 else f"{link}{SITE_SEPARATOR}{index + 1}"


def is_link_site(finger: Finger) -> bool:
    """True when ``finger`` is a link site (not one of the hand's fingers)."""
    return finger.tip_source == LINK_SOURCE


def body_frame_id(model: pin.Model, link: str) -> int | None:
    """Id of the link (BODY) frame called ``link``, or None."""
    if model.existFrame(link, pin.FrameType.BODY):
        return int(model.getFrameId(link, pin.FrameType.BODY))
    return None


def link_names(model: pin.Model) -> list[str]:
    """Names of the links (BODY frames) of a model, in frame order."""
    return [f.name for f in model.frames if f.type == pin.FrameType.BODY]


def link_finger(model: pin.Model, name: str, field: str = "link") -> Finger:
    """The site called ``name`` (a link, or ``link#k``) as a :class:`Finger`.

    Its "tip frame" is the link, its joints are the actuated joints that move the link
    (none for the palm), its tip radius and centre are 0 (a contact carries its own
    radius, :attr:`pingrasp.model.grasp.Contact.tip_radius`).

    Args:
        model: the hand's Pinocchio model.
        name: the site name.
        field: the field named in an error.

    Raises:
        UnknownNameError: no link of that name (the message lists the links).
        InputError: a malformed suffix (``link#x``).
    """
    link = site_link(name)
    fid = body_frame_id(model, link)
    if fid is None:
        raise UnknownNameError(field, link, link_names(model), what="link")
    if SITE_SEPARATOR in name:
        suffix = name.split(SITE_SEPARATOR, 1)[1]
        if not (suffix.isdigit() and int(suffix) >= 2):
            raise InputError(
                field, f"expected '{link}' or '{link}#2', '{link}#3', ..., got '{name}'"
            )
    names = actuated_names(model)
    v_indices: list[int] = []
    for j in chain_joints(model, fid):
        v = int(model.joints[j].idx_v)  # a mimic joint has the index of the joint it follows
        if v not in v_indices:
            v_indices.append(v)
    return Finger(
        name=name,
        tip_frame=link,
        tip_frame_id=fid,
        joint_names=tuple(names[v] for v in v_indices),
        v_indices=tuple(v_indices),
        tip_radius=0.0,
        tip_center=(0.0, 0.0, 0.0),
        tip_source=LINK_SOURCE,
        tip_fit=None,
    )


def check_link_point(value: LinkPoint, field: str) -> LinkPoint:
    """``value`` with its point and radius checked (3 finite coordinates, radius >= 0)."""
    point = value.point
    if point is not None:
        try:
            arr = np.asarray(point, dtype=float)
        except (TypeError, ValueError):
            raise InputError(
                f"{field}.point", f"expected 3 coordinates [m], got {point!r}"
            ) from None
        if arr.shape != (3,) or not np.all(np.isfinite(arr)):
            raise InputError(
                f"{field}.point", f"expected 3 finite coordinates [m], got shape {arr.shape}"
            )
        point = (float(arr[0]), float(arr[1]), float(arr[2]))
    radius = value.radius
    if radius is not None and not (np.isfinite(radius) and 0.0 <= radius < 1.0):
        raise InputError(f"{field}.radius", f"expected a radius in [0, 1) m, got {radius}")
    return LinkPoint(point, None if radius is None else float(radius))
