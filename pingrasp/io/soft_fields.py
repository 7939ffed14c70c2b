"""The soft-finger keys of grasp files (docs/grasp_file.md; docs/model.md, "Soft-finger contacts").

``[grasp]`` gives defaults for every contact (``contact_model``, ``torsional_friction``,
``torsional_compliance``); each ``[[contacts]]`` table may override them (``model``,
``torsional_friction``, ``torsional_compliance``) and give its ``preload_moment``. The
reader checks types and signs here; the physics (γ > 0 for a soft pad, no soft pad in the
plane or on a rolling tip) is checked by :class:`pingrasp.model.grasp.Contact`, whose
errors the reader labels with the contact's TOML path.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..exceptions import InputError
from ..model.grasp import Grasp
from ..model.soft_contact import (
    CONTACT_MODELS,
    MAX_TORSIONAL_COMPLIANCE,
    MAX_TORSIONAL_FRICTION,
)
from .fields import choice, number

#: Keys of ``[grasp]``: the defaults of every contact.
SOFT_GRASP_KEYS = ("contact_model", "torsional_friction", "torsional_compliance")
#: Keys of a ``[[contacts]]`` table.
SOFT_CONTACT_KEYS = ("model", "torsional_friction", "torsional_compliance", "preload_moment")


def _values(t: Mapping[str, Any], field: str, model_key: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    if model_key in t:
        out["model"] = choice(t[model_key], f"{field}.{model_key}", CONTACT_MODELS, "contact model")
    if "torsional_friction" in t:
        out["torsional_friction"] = number(
            t["torsional_friction"],
            f"{field}.torsional_friction",
            positive=True,
            maximum=MAX_TORSIONAL_FRICTION,
        )
    if "torsional_compliance" in t:
        out["torsional_compliance"] = number(
            t["torsional_compliance"],
            f"{field}.torsional_compliance",
            minimum=0.0,
            maximum=MAX_TORSIONAL_COMPLIANCE,
        )
    return out


def read_soft_contact(t: Mapping[str, Any], field: str) -> dict[str, Any]:
    """The soft-finger values of one ``[[contacts]]`` table (only the keys given)."""
    out = _values(t, field, "model")
    if "preload_moment" in t:
        out["preload_moment"] = number(t["preload_moment"], f"{field}.preload_moment")
    return out


def soft_grasp_kwargs(
    t: Mapping[str, Any], contacts: list[dict[str, Any]], is_planar: bool
) -> dict[str, Any]:
    """:meth:`Grasp.from_configuration` keywords of the soft-finger keys (none: {})."""
    defaults = _values(t, "grasp", "contact_model")
    keys = ("model", "torsional_friction", "torsional_compliance", "preload_moment")
    if not defaults and not any(k in c for c in contacts for k in keys):
        return {}
    models = [c.get("model", defaults.get("model", "point")) for c in contacts]
    if is_planar and "soft" in models:
        k = models.index("soft")
        where = f"contacts[{k}].model" if "model" in contacts[k] else "grasp.contact_model"
        raise InputError(
            where,
            "a soft-finger contact needs space = 'spatial': in the plane the moment about "
            "the contact normal is out of the plane (use model = 'point')",
        )
    gam = [
        c.get("torsional_friction", defaults.get("torsional_friction", 0.0) if m == "soft" else 0.0)
        for c, m in zip(contacts, models, strict=True)
    ]
    ctau = [
        c.get("torsional_compliance", defaults.get("torsional_compliance", 0.0))
        if m == "soft"
        else c.get("torsional_compliance", 0.0)
        for c, m in zip(contacts, models, strict=True)
    ]
    for k, (m, g) in enumerate(zip(models, gam, strict=True)):
        if m == "soft" and g == 0.0:
            raise InputError(
                f"contacts[{k}].torsional_friction",
                "missing: a soft contact needs its torsional friction coefficient γ [m] "
                "(here or as grasp.torsional_friction)",
            )
    return {
        "contact_model": models,
        "torsional_friction": gam,
        "torsional_compliance": ctau,
        "preload_moments": [c.get("preload_moment", 0.0) for c in contacts],
    }


def write_soft_fields(grasp: Grasp, g: dict[str, Any], entries: list[dict[str, Any]]) -> None:
    """Add the soft-finger keys of ``grasp`` to the ``[grasp]`` dict and contact tables.

    Nothing is written for a grasp of point contacts (the file stays as before).
    """
    if not grasp.has_soft_contacts:
        return
    for c, entry in zip(grasp.contacts, entries, strict=True):
        if c.model != "soft":
            continue
        entry["model"] = "soft"
        entry["torsional_friction"] = float(c.torsional_friction)
        entry["torsional_compliance"] = float(c.torsional_compliance)
        if c.preload_moment != 0.0:
            entry["preload_moment"] = float(c.preload_moment)
