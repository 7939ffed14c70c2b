"""The answer format shared by the three stability solvers."""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

Mode = Literal[
    "slip",
    "separation",
    "instability",
    "joint_limit",
    "torque_limit",
    "collision",
    "unstable_at_rest",
    "base_load_not_held",
    "search_limit",
]
Method = Literal["equilibrium", "incremental", "linear"]

#: What each failure mode means, for reports and the CLI.
MODE_DESCRIPTIONS: dict[str, str] = {
    "slip": "a contact force reached the friction cone (the contact slips)",
    "separation": "a contact's normal force reached zero (the finger lets go)",
    "instability": "the equilibrium stopped being stable (fold: the object runs away)",
    "joint_limit": "a joint reached its limit",
    "torque_limit": "a joint servo reached its torque limit (URDF effort or [grasp.effort])",
    "collision": "two bodies that are not a declared contact touch (hand-object or finger-finger)",
    "unstable_at_rest": "the grasp is unstable with no disturbance at all",
    "base_load_not_held": "the grasp cannot hold its base load (weight)",
    "search_limit": "no limit found up to the search bound (alpha_limit)",
}


class ReadOnlyDict(dict[str, Any]):
    """A dict that cannot be changed after it is built (picklable, JSON-friendly)."""

    def _read_only(self, *args: Any, **kwargs: Any) -> None:
        raise TypeError("the diagnostics of a result are read-only")

    __setitem__ = __delitem__ = _read_only
    clear = pop = popitem = setdefault = update = _read_only  # type: ignore[assignment]
    __ior__ = _read_only  # type: ignore[assignment]

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (dict(self),))


def _frozen(a: Any) -> Array:
    arr = np.array(a, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class StabilityResult:
    """Largest disturbance a grasp tolerates along one direction, and the state there.

    All vectors are in world axes; wrenches are ``(f, m)`` with the moment about the
    object origin, displacements ``(dp, rotation vector)``, restricted to the analysed
    object motions (planar: ``(x, y, θz)``, size 3; spatial: size 6).

    Attributes:
        alpha_max: largest disturbance magnitude held all the way from 0 [N].
        direction: unit disturbance direction ``d``, shape (k,).
        wrench: ``alpha_max * d`` [N, N·m], shape (k,).
        base_load: constant load applied first (weight) [N, N·m], shape (k,).
        displacement: object displacement at the limit from the settled reference state
            [m, rad], shape (k,).
        pose: object pose at the limit, 4x4 homogeneous matrix, shape (4, 4).
        q: joint configuration at the limit, shape (nq,).
        contact_forces: contact forces at the limit, contact axes [N], shape (n, m).
        energy: energy stored by the disturbance from the settled state to the limit [J].
        limiting_contact: finger of the contact that limits (None for instability).
        limiting_joint: joint that reached its limit (mode ``joint_limit``) or its torque
            limit (mode ``torque_limit``), else None.
        mode: why the limit is reached (see :data:`MODE_DESCRIPTIONS`).
        method: ``"equilibrium"``, ``"incremental"`` or ``"linear"``.
        diagnostics: solver details (steps, Newton iterations, tolerance reached, ...).
        energy_paper: Algorithm 1 only: the paper's line-16 accumulation
            ``Σ Xoᵀ G Kc Gᵀ δXo`` [J] (pose rather than displacement), for comparison.
        path_alpha: α at the points of the solution path, shape (p,).
        path_q: joint configurations along the path, shape (p, nq).
        path_pose: object poses along the path, shape (p, 4, 4).
        path_forces: contact forces along the path [N], shape (p, n, m).

    A result is immutable (read-only arrays, read-only diagnostics) and compares by
    identity (two solves give two results; compare their fields, or :meth:`to_dict`).
    """

    alpha_max: float
    direction: Array
    wrench: Array
    base_load: Array
    displacement: Array
    pose: Array
    q: Array
    contact_forces: Array
    energy: float
    limiting_contact: str | None
    mode: Mode
    method: Method
    diagnostics: dict[str, Any] = field(default_factory=dict)
    limiting_joint: str | None = None
    energy_paper: float | None = None
    path_alpha: Array = field(default_factory=lambda: _frozen(np.zeros(0)))
    path_q: Array = field(default_factory=lambda: _frozen(np.zeros((0, 0))))
    path_pose: Array = field(default_factory=lambda: _frozen(np.zeros((0, 4, 4))))
    path_forces: Array = field(default_factory=lambda: _frozen(np.zeros((0, 0, 0))))

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name.startswith("path_") or f.name in (
                "direction",
                "wrench",
                "base_load",
                "displacement",
                "pose",
                "q",
                "contact_forces",
            ):
                object.__setattr__(self, f.name, _frozen(value))
        object.__setattr__(self, "alpha_max", float(self.alpha_max))
        object.__setattr__(self, "energy", float(self.energy))
        object.__setattr__(self, "diagnostics", ReadOnlyDict(self.diagnostics))

    def redirected(self, direction: Array, wrench: Array) -> StabilityResult:
        """A copy with another ``direction`` and ``wrench``, sharing every other field.

        (The fields are read-only: sharing them is safe. For a result that does not depend
        on the direction, e.g. ``unstable_at_rest``; it is not checked.)
        """
        out = object.__new__(type(self))
        out.__dict__.update(self.__dict__)  # (a shallow copy: copy.copy costs 2x more)
        object.__setattr__(out, "direction", _frozen(direction))
        object.__setattr__(out, "wrench", _frozen(wrench))
        return out

    @property
    def position(self) -> Array:
        """Object origin at the limit [m], shape (3,)."""
        return np.asarray(self.pose[:3, 3])

    def to_dict(self, path: bool = False) -> dict[str, Any]:
        """JSON-friendly dict (arrays as lists); the path only when ``path`` is True."""
        out: dict[str, Any] = {}
        for f in fields(self):
            if f.name.startswith("path_") and not path:
                continue
            out[f.name] = json_value(getattr(self, f.name))
        return out

    def to_json(self, path: bool = False) -> str:
        """The result as a JSON string."""
        return json.dumps(self.to_dict(path=path))


def json_value(value: Any) -> Any:
    """``value`` as plain JSON data (the convention of every result's ``to_dict``).

    Numpy arrays and scalars become Python lists and numbers, mappings get string keys,
    non-finite floats become the strings ``"nan"``, ``"inf"``, ``"-inf"``.
    """
    if isinstance(value, np.ndarray):
        return json_value(value.tolist())
    if isinstance(value, Mapping):
        return {str(k): json_value(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_value(v) for v in value]
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, float | np.floating):
        v = float(value)
        return v if np.isfinite(v) else str(v)
    if isinstance(value, np.integer):
        return int(value)
    return value
