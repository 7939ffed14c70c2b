"""The soft-finger parameters of sweeps (:mod:`pingrasp.design.parameters`).

``torsional_friction`` (γ [m]) and ``torsional_compliance`` (c_τ [rad/(N·m)]), for every
soft contact or ``.<finger>`` for one (docs/model.md, "Soft-finger contacts"). They exist
only for the soft contacts of a grasp.
"""

from __future__ import annotations

from typing import Any

from ..model.grasp import Grasp

#: Parameter kinds of soft-finger pads, in the order they are applied (after μ).
SOFT_KINDS: tuple[str, ...] = ("torsional_friction", "torsional_compliance")
#: Their units.
SOFT_UNITS = {"torsional_friction": "m", "torsional_compliance": "rad/(N·m)"}


def soft_names(grasp: Grasp) -> list[str]:
    """The soft-finger parameter names of ``grasp`` (none without soft contacts)."""
    fingers = [c.finger for c in grasp.contacts if c.model == "soft"]
    if not fingers:
        return []
    return [name for kind in SOFT_KINDS for name in (kind, *(f"{kind}.{f}" for f in fingers))]


def soft_place_kwargs(base: Grasp) -> dict[str, Any]:
    """:meth:`Grasp.from_configuration` keywords that keep the base's soft pads.

    Empty for a grasp of point contacts (its placement is unchanged). Soft pads sit on
    fixed contact points (``rolling=False``); the moved grasp starts without pad moments
    (the re-aimed internal force has none).
    """
    if not base.has_soft_contacts:
        return {}
    return {
        "contact_model": [c.model for c in base.contacts],
        "torsional_friction": [c.torsional_friction for c in base.contacts],
        "torsional_compliance": [c.torsional_compliance for c in base.contacts],
        "rolling": all(c.rolling for c in base.contacts),
    }
