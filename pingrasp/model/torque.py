"""Joint torque limits: the URDF's ``effort``, per-joint overrides, the servo torque.

A joint servo exerts ``τ = Kq (q_ref ⊖ q)`` (tangent coordinates, [N·m] or [N] for a
prismatic joint), ``q_ref = q₀ ⊕ Kq⁻¹ J_cᵀ φ₀`` (docs/model.md), so at rest it exerts
``τ₀ = J_cᵀ φ₀``, the torque that holds the preload. A joint's torque limit ``τ̄`` bounds
``|τ|``; the torque margin ``τ̄ − |τ|`` is an event of the three solvers (mode
``torque_limit``), and a grasp whose preload torque already exceeds a limit is refused
(:func:`check_preload_torques`).

Limits come from the URDF's ``<limit effort="...">`` (Pinocchio's ``model.effortLimit``),
overridden per joint by :attr:`pingrasp.model.grasp.Grasp.effort` (the grasp file's
``[grasp.effort]`` table). URDF conventions: urdfdom writes ``effort="0"`` when a joint
gives no effort (a ``continuous`` joint without ``<limit>``), so an effort of 0 (or a
negative, non-finite or larger than :data:`UNLIMITED` value) means *unlimited*
(``inf``); an override of ``inf`` (TOML ``inf``) or above :data:`UNLIMITED` lifts a URDF
limit (the grasp writer writes a lifted limit as ``1e30``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..exceptions import InputError, UnknownNameError

if TYPE_CHECKING:  # pragma: no cover
    from .grasp import Grasp
    from .hand import Hand

Array = NDArray[np.float64]

#: Efforts above this [N·m or N] are "no limit" (URDF exporters write 1e30 and the like).
UNLIMITED = 1e10

#: A preload torque may exceed its limit by this relative amount before it is refused
#: (round-off of ``J_cᵀ φ₀``, about 1e-15 relative, with a wide margin).
PRELOAD_RTOL = 1e-9


def urdf_effort_limits(hand: Hand) -> Array:
    """The hand's torque limits from its model (URDF ``effort``), shape (nv,) [N·m or N].

    0, negative, non-finite and huge (> :data:`UNLIMITED`) values are ``inf`` (no limit).
    """
    raw = np.asarray(hand.model.effortLimit, dtype=float).copy()
    out = np.full(hand.nv, np.inf)
    out[: min(raw.size, hand.nv)] = raw[: hand.nv]
    out[~np.isfinite(out) | (out <= 0) | (out > UNLIMITED)] = np.inf
    return out


def effort_overrides(hand: Hand, table: Mapping[str, float], field: str = "effort") -> Array:
    """The per-joint override table as an (nv,) array: NaN where a joint is not overridden.

    Args:
        hand: the hand.
        table: joint name -> torque limit [N·m or N]; ``inf`` = unlimited.
        field: the field named in error messages (``grasp.effort`` in a grasp file).

    Raises:
        UnknownNameError: a name that is not an actuated joint of the hand.
        InputError: a value that is not a positive number (``inf`` allowed).
    """
    names = hand.joint_names
    out = np.full(hand.nv, np.nan)
    for name, value in table.items():
        if name not in names:
            raise UnknownNameError(f"{field}.{name}", name, names, what="actuated joint")
        try:
            val = float(value)
        except (TypeError, ValueError):
            raise InputError(
                f"{field}.{name}", f"expected a torque limit [N·m] > 0 or inf, got {value!r}"
            ) from None
        if not val > 0:  # NaN fails too
            raise InputError(
                f"{field}.{name}", f"expected a torque limit [N·m] > 0 or inf, got {value!r}"
            )
        out[names.index(name)] = val
    return out


def torque_limits(grasp: Grasp) -> Array:
    """The grasp's torque limits: the URDF's, with the grasp's overrides, (nv,) [N·m or N]."""
    limits = urdf_effort_limits(grasp.hand)
    override = getattr(grasp, "effort", None)
    if override is not None:
        over = np.asarray(override, dtype=float)
        given = ~np.isnan(over)
        limits[given] = np.where(over[given] > UNLIMITED, np.inf, over[given])
    return limits


def preload_torques(grasp: Grasp) -> Array:
    """Servo torques at rest ``τ₀ = J_cᵀ φ₀`` [N·m or N], shape (nv,)."""
    return np.asarray(grasp.hand_jacobian().T @ grasp.preload_vector())


def reference_configuration(grasp: Grasp) -> Array:
    """The servo set point ``q_ref = q₀ ⊕ Kq⁻¹ τ₀``, shape (nq,)."""
    return grasp.hand.integrate(grasp.q, preload_torques(grasp) / grasp.gains)


def servo_torques(grasp: Grasp, q: Array, q_ref: Array | None = None) -> Array:
    """Servo torques ``τ = Kq (q_ref ⊖ q)`` at configuration ``q``, shape (nv,)."""
    ref = reference_configuration(grasp) if q_ref is None else q_ref
    return np.asarray(grasp.gains * grasp.hand.difference(q, ref))


def limited_joints(limits: Array, moving: NDArray[np.intp] | None = None) -> NDArray[np.intp]:
    """Indices of the dofs with a finite limit (among ``moving`` when given)."""
    idx = np.flatnonzero(np.isfinite(limits))
    if moving is not None:
        idx = np.intersect1d(idx, moving)
    return idx.astype(np.intp)


def torque_margins(tau: Array, limits: Array, idx: NDArray[np.intp]) -> Array:
    """Relative torque margins ``1 − |τ_i| / τ̄_i`` of the dofs ``idx`` (>= 0 within limits)."""
    return np.asarray(1.0 - np.abs(tau[idx]) / limits[idx])


def check_preload_torques(grasp: Grasp) -> None:
    """Refuse a grasp whose preload torque ``|J_cᵀ φ₀|`` exceeds a joint's limit.

    Raises:
        InputError: (field ``effort.<joint>``) the joint, its preload torque and its limit.
    """
    limits = torque_limits(grasp)
    if not np.any(np.isfinite(limits)):
        return
    tau = preload_torques(grasp)
    over = np.abs(tau) > limits * (1.0 + PRELOAD_RTOL)
    if np.any(over):
        i = int(np.flatnonzero(over)[0])
        name = grasp.hand.joint_names[i]
        raise InputError(
            f"effort.{name}",
            f"the preload needs a torque of {abs(tau[i]):.4g} N·m at joint {name}, above its "
            f"limit of {limits[i]:.4g} N·m (lower the squeeze / preload, or raise the limit "
            "in [grasp.effort])",
        )
