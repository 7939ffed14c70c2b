"""MJCF hands: a MuJoCo model file read by Pinocchio's MJCF parser into a :class:`Hand`.

:func:`hand_from_mjcf` reads the kinematics, inertias and joint limits with
``pin.buildModelFromMJCF``, the geometry with ``pin.buildGeomFromMJCF`` (the fingertips are
detected from it as for a URDF: a leaf body with a sphere or capsule geom), and the joint
couplings from ``<equality><joint joint1="a" joint2="b" polycoef="c0 c1 0 0 0"/>``, which
become Pinocchio mimic joints ``q[a] = c1 q[b] + c0`` (the same representation as a URDF
``<mimic>``). Then the hand is built by :meth:`Hand.from_model`, so every command works on
it. :meth:`Hand.load` dispatches a ``.xml`` path here.

Not supported (refused with a message): couplings with non-linear ``polycoef`` terms,
ball and free joints (pingrasp hands have 1-DoF joints). Tendon equalities and other
constraints (connect, weld) are recorded in :attr:`Hand.notes` and not modelled.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import pinocchio as pin

from ..exceptions import ModelLoadError
from ..safety import MAX_URDF_BYTES, read_capped
from .urdf import Mimic, apply_mimics

#: Largest MJCF read [bytes] (the URDF limit).
MAX_MJCF_BYTES = MAX_URDF_BYTES


def is_mjcf(path: str | os.PathLike[str]) -> bool:
    """True for a ``.xml`` path (how :meth:`Hand.load` tells an MJCF file)."""
    return Path(path).suffix.lower() == ".xml"


def check_mjcf_file(path: str | os.PathLike[str], field: str = "hand") -> ET.Element:
    """Read and check an MJCF file before Pinocchio's parser reads it.

    Args:
        path: the file.
        field: the field named in messages.

    Returns:
        The parsed ``<mujoco>`` element.

    Raises:
        ModelLoadError: missing, too large, a DOCTYPE or entity declaration, not
            well-formed XML, not a ``<mujoco>`` document, or ``<include>`` elements
            (pingrasp reads one self-contained file).
    """
    data = read_capped(path, MAX_MJCF_BYTES, field)
    if b"<!DOCTYPE" in data or b"<!ENTITY" in data:
        raise ModelLoadError(f"{field}: MJCF '{path}' declares a DOCTYPE or an entity; refused")
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise ModelLoadError(f"{field}: MJCF '{path}' is not well-formed XML: {exc}") from exc
    if root.tag != "mujoco":
        raise ModelLoadError(
            f"{field}: '{path}': expected an MJCF <mujoco> root element, got <{root.tag}>"
        )
    if root.find(".//include") is not None:
        raise ModelLoadError(f"{field}: MJCF '{path}' uses <include>; give one self-contained file")
    return root


def mjcf_couplings(root: ET.Element, notes: list[str]) -> list[Mimic]:
    """The joint couplings of an MJCF document (module docstring).

    Args:
        root: the ``<mujoco>`` element.
        notes: remarks are appended here (constraints that are not modelled).

    Raises:
        ModelLoadError: a joint equality with a non-linear polynomial, or one that fixes a
            joint (no ``joint2``: lock it with ``locked`` instead).
    """
    out: list[Mimic] = []
    for eq in root.iter("equality"):
        for el in eq:
            if el.tag != "joint":
                notes.append(f"MJCF <equality><{el.tag}> is not modelled (only joint couplings)")
                continue
            a, b = el.get("joint1"), el.get("joint2")
            coef = [float(c) for c in (el.get("polycoef") or "0 1 0 0 0").split()]
            coef += [0.0] * (5 - len(coef))
            if not a or not b:
                raise ModelLoadError(
                    f"hand: MJCF joint equality on '{a}' has no joint2 (it fixes the joint); "
                    "lock the joint instead (hand.locked)"
                )
            if any(abs(c) > 0 for c in coef[2:]):
                raise ModelLoadError(
                    f"hand: MJCF coupling of '{a}' to '{b}' has non-linear polycoef "
                    f"{coef}; pingrasp couples joints linearly (q_a = c1 q_b + c0)"
                )
            out.append(Mimic(joint=a, mimicked=b, multiplier=coef[1], offset=coef[0]))
    return out


def read_mjcf(
    path: str | os.PathLike[str], *, mimic: bool = True
) -> tuple[pin.Model, pin.GeometryModel | None, pin.GeometryModel | None, tuple[str, ...]]:
    """Read an MJCF hand's kinematics and geometry (module docstring).

    :meth:`pingrasp.model.hand.Hand.from_mjcf` builds the :class:`Hand` from these.

    Args:
        path: the ``.xml`` file.
        mimic: couple the joints of ``<equality><joint>`` (False: independent joints).

    Returns:
        The Pinocchio model (couplings as mimic joints), the visual and collision
        geometry models (None when they cannot be built) and remarks.

    Raises:
        ModelLoadError: the file is refused (:func:`check_mjcf_file`), Pinocchio cannot
            parse it, or a coupling is not supported.
    """
    file = Path(path).expanduser()
    root = check_mjcf_file(file)
    try:
        model = pin.buildModelFromMJCF(str(file))
    except Exception as exc:  # Pinocchio raises bare RuntimeError/ValueError
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ModelLoadError(f"hand: cannot parse MJCF '{file}': {msg}") from exc
    geoms: list[pin.GeometryModel | None] = []
    for kind in (pin.GeometryType.VISUAL, pin.GeometryType.COLLISION):
        try:
            geoms.append(pin.buildGeomFromMJCF(model, str(file), kind))
        except Exception:  # meshes not found: kinematics only
            geoms.append(None)
    notes: list[str] = []
    couplings = mjcf_couplings(root, notes) if mimic else []
    for m in couplings:
        for joint in (m.joint, m.mimicked):
            if not model.existJointName(joint):
                raise ModelLoadError(f"hand: MJCF coupling names joint '{joint}', not in the model")
    if couplings:
        model = apply_mimics(model, couplings, notes)
    return model, geoms[0], geoms[1], tuple(notes)
