"""The answer of a simulation: :class:`SimulationResult` (frozen, JSON-serialisable)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..stability.result import json_value

Array = NDArray[np.float64]

#: What each engine mode means (the modes of :data:`pingrasp.stability.MODE_DESCRIPTIONS`
#: seen in the engine, plus ``held``).
ENGINE_MODES: dict[str, str] = {
    "slip": "a fingertip slid on the object (slip speed above the threshold)",
    "separation": "a fingertip lost contact with the object",
    "instability": "the object left the quasi-static path with every contact sticking (fold)",
    "held": "the load was held to the end of the protocol",
    "base_load_not_held": "the grasp did not hold its base load while settling",
}


def _frozen(a: Any) -> Array:
    arr = np.array(a, dtype=float)
    arr.setflags(write=False)
    return arr


def _floats(value: Any) -> Any:
    """Nested lists with the strings ``"nan"``, ``"inf"``, ``"-inf"`` back as floats."""
    if isinstance(value, list):
        return [_floats(v) for v in value]
    return float(value)


_ARRAYS = ("direction", "times", "alphas", "displacements", "qs_displacements", "slip_speeds")


@dataclass(frozen=True)
class SimulationResult:
    """One simulated load ramp (or hold) along a direction, and what the engine saw.

    Vectors are in world axes, restricted to the grasp's object motions (planar
    ``(x, y, θz)``, spatial ``(x, y, z, rx, ry, rz)``); displacements are from the state
    the engine settled in under the base load.

    Attributes:
        engine: ``"mujoco"``.
        direction: unit disturbance direction, shape (k,).
        alpha: the engine's limit [N] (the load at the onset of the mode seen; for
            ``held``, the largest load applied).
        mode: what the engine saw (see :data:`ENGINE_MODES`).
        limiting_contact: finger of the contact that slipped or separated, else None.
        alpha_exact: pingrasp's exact α_max for the same grasp and direction [N].
        mode_exact: its mode.
        rate: slow ramp rate [N/s] (0 for a hold).
        tip_radius: radius of the contact spheres [m].
        times: simulated times of the recorded samples [s], shape (p,).
        alphas: disturbance at the samples [N], shape (p,).
        displacements: the engine's object displacement at the samples [m, rad], (p, k).
        qs_displacements: pingrasp's quasi-static displacement at the same α, (p, k)
            (NaN past the end of its path).
        slip_speeds: largest contact slip speed at the samples [m/s], shape (p,).
        simulated_time: simulated time of the whole run [s].
        wall_time: wall-clock time of the run [s].
        settings: the engine settings (:class:`~pingrasp.sim.SimSettings` as a dict).
        protocol: the protocol (:class:`~pingrasp.sim.RampProtocol` as a dict).
        diagnostics: detection details (thresholds crossed, settling, ...).
    """

    engine: str
    direction: Array
    alpha: float
    mode: str
    limiting_contact: str | None
    alpha_exact: float
    mode_exact: str
    rate: float
    tip_radius: float
    times: Array
    alphas: Array
    displacements: Array
    qs_displacements: Array
    slip_speeds: Array
    simulated_time: float
    wall_time: float
    settings: dict[str, Any] = field(default_factory=dict)
    protocol: dict[str, Any] = field(default_factory=dict)
    diagnostics: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in _ARRAYS:
            object.__setattr__(self, name, _frozen(getattr(self, name)))
        for name in ("alpha", "alpha_exact", "rate", "tip_radius", "simulated_time", "wall_time"):
            object.__setattr__(self, name, float(getattr(self, name)))

    @property
    def relative_error(self) -> float:
        """``alpha / alpha_exact − 1`` (NaN when the exact α is 0)."""
        return self.alpha / self.alpha_exact - 1.0 if self.alpha_exact > 0 else float("nan")

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict (arrays as lists, non-finite floats as strings)."""
        return {f.name: json_value(getattr(self, f.name)) for f in fields(self)}

    def to_json(self) -> str:
        """The result as a JSON string."""
        return json.dumps(self.to_dict())

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SimulationResult:
        """Inverse of :meth:`to_dict`."""
        kwargs = dict(data)
        for name in _ARRAYS:
            kwargs[name] = np.array(_floats(data[name]), dtype=float)
        return cls(**kwargs)
