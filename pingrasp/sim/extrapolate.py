"""The engine's limit extrapolated to a point tip, a vanishing ramp rate and stiff contact.

One simulation is biased: a contact sphere of radius ``r`` is not the model's point
contact (the limit moves about linearly with ``r``), a ramp at rate ``v`` lags the
quasi-static path (linearly with ``v``: the servo damping delays the contact forces by
about ``kv / kp``), and a soft contact of time constant ``τ`` (MuJoCo ``solref[0]``) is
not rigid. :func:`extrapolate` runs the protocol on a small design and fits

    α(r, v, τ) = α₀ + b r + e v + g τ      (+ c r² with four radii or more)

by least squares; ``α₀`` is the engine's limit for a point tip, an infinitely slow ramp and
rigid contact. The design: every radius of ``radii`` at every rate of ``rates`` with the
first time constant, plus one run with the smallest radius and rate and each further time
constant (7 runs with the defaults, 4 unknowns); the fit's residual is reported.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..exceptions import InputError
from ..model.grasp import Grasp
from ..stability import StabilityResult, direction_6d, max_disturbance
from ..stability.result import json_value
from .mujoco_model import SimSettings, build_model
from .protocol import RampProtocol, simulate
from .result import SimulationResult

Array = NDArray[np.float64]

#: Default design: contact sphere radii [m], ramp rates [N/s], contact time constants [s].
RADII = (5e-5, 1e-4, 2e-4)
#: Default ramp rates as fractions of pingrasp's α_max per second [1/s]: the lag of the
#: engine behind the quasi-static path is then the same fraction of the limit for every
#: grasp and direction (a 2 N limit is ramped at 0.02 and 0.04 N/s, a 9 N one at 0.09 and
#: 0.18 N/s).
RELATIVE_RATES = (0.01, 0.02)
TIMECONSTS = (1e-3, 2e-3)


@dataclass(frozen=True)
class Extrapolation:
    """The fit of the engine's limit over tip radius, ramp rate and contact time constant.

    Attributes:
        alpha: the extrapolated limit α₀ [N] (point tip, zero rate, rigid contact).
        alpha_exact: pingrasp's exact α_max [N].
        mode: the mode the engine saw in the run closest to the limit (smallest radius,
            slowest rate, stiffest contact).
        mode_exact: pingrasp's mode.
        coefficients: ``{"alpha0", "r" [N/m], "r2" [N/m²], "rate" [s], "timeconst" [N/s]}``.
        residual: RMS residual of the fit [N].
        runs: the simulations, in design order.
        wall_time: total wall-clock time [s].
        simulated_time: total simulated time [s].
    """

    alpha: float
    alpha_exact: float
    mode: str
    mode_exact: str
    coefficients: dict[str, float]
    residual: float
    runs: tuple[SimulationResult, ...] = field(default_factory=tuple)
    wall_time: float = 0.0
    simulated_time: float = 0.0

    @property
    def relative_error(self) -> float:
        """``alpha / alpha_exact − 1``."""
        return self.alpha / self.alpha_exact - 1.0 if self.alpha_exact > 0 else float("nan")

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict (the runs as :meth:`SimulationResult.to_dict`)."""
        out = {
            f.name: json_value(getattr(self, f.name))
            for f in dataclasses.fields(self)
            if f.name != "runs"
        }
        out["runs"] = [r.to_dict() for r in self.runs]
        return out


def design(
    radii: tuple[float, ...] = RADII,
    rates: tuple[float, ...] = (0.1, 0.2),
    timeconsts: tuple[float, ...] = TIMECONSTS,
) -> list[tuple[float, float, float]]:
    """The ``(radius, rate, timeconst)`` runs of an extrapolation (module docstring)."""
    if len(radii) < 2 or not rates or not timeconsts:
        raise InputError("radii", "expected at least two radii, one rate and one time constant")
    for name, values in (("radii", radii), ("rates", rates), ("timeconsts", timeconsts)):
        if any(not (np.isfinite(v) and v > 0) for v in values):
            raise InputError(name, f"expected positive values, got {list(values)}")
    runs = [(r, v, timeconsts[0]) for r in radii for v in rates]
    runs += [(min(radii), min(rates), tc) for tc in timeconsts[1:]]
    return runs


def fit(points: Array, alphas: Array) -> tuple[dict[str, float], float]:
    """Least-squares fit of ``α = α₀ + b r + c r² + e v + g τ``.

    ``r²`` is fitted only from four radii on (with three, the ~0.003 N scatter of the
    detected limits makes its coefficient noise that the extrapolation to ``r = 0``
    amplifies; measured on the paper's grasp); ``v`` needs two rates and ``τ`` two time
    constants, else the term is left out.

    Args:
        points: ``(r [m], v [N/s], τ [s])`` per run, shape (p, 3).
        alphas: the engine's limit per run [N], shape (p,).

    Returns:
        The coefficients (``alpha0``, ``r``, ``r2``, ``rate``, ``timeconst``) and the RMS
        residual [N].
    """
    pts = np.asarray(points, dtype=float)
    a = np.asarray(alphas, dtype=float)
    cols = {"alpha0": np.ones(len(a)), "r": pts[:, 0]}
    if len(set(pts[:, 0])) >= 4:
        cols["r2"] = pts[:, 0] ** 2
    if len(set(pts[:, 1])) >= 2:
        cols["rate"] = pts[:, 1]
    if len(set(pts[:, 2])) >= 2:
        cols["timeconst"] = pts[:, 2]
    mat = np.column_stack(list(cols.values()))
    coef, *_ = np.linalg.lstsq(mat, a, rcond=None)
    res = a - mat @ coef
    out = {"alpha0": 0.0, "r": 0.0, "r2": 0.0, "rate": 0.0, "timeconst": 0.0}
    out.update({k: float(c) for k, c in zip(cols, coef, strict=True)})
    return out, float(np.sqrt(np.mean(res**2)))


def extrapolate(
    grasp: Grasp,
    direction: Any,
    *,
    settings: SimSettings | None = None,
    protocol: RampProtocol | None = None,
    radii: tuple[float, ...] = RADII,
    rates: tuple[float, ...] | None = None,
    timeconsts: tuple[float, ...] = TIMECONSTS,
    reference: StabilityResult | None = None,
) -> Extrapolation:
    """Run the design along one direction and fit the limit (module docstring).

    Args:
        grasp: the grasp.
        direction: the disturbance direction.
        settings: engine settings (``tip_radius`` and ``contact_timeconst`` are set by the
            design).
        protocol: the protocol (``rate`` is set by the design).
        radii: contact sphere radii [m].
        rates: ramp rates [N/s] (default: :data:`RELATIVE_RATES` times pingrasp's α_max,
            at least 0.1 N).
        timeconsts: contact time constants [s] (each ≥ 2 timesteps).
        reference: pingrasp's exact result (computed when None).
    """
    settings = settings or SimSettings()
    protocol = protocol or RampProtocol()
    d6 = direction_6d(grasp, direction)
    if reference is None:
        reference = max_disturbance(grasp, d6)
    t0 = time.perf_counter()
    runs = []
    if rates is None:
        scale = max(float(reference.alpha_max), 0.1)
        rates = tuple(f * scale for f in RELATIVE_RATES)
    plan = design(radii, rates, timeconsts)
    for r, v, tc in plan:
        sim = build_model(grasp, dataclasses.replace(settings, tip_radius=r, contact_timeconst=tc))
        runs.append(simulate(sim, d6, dataclasses.replace(protocol, rate=v), reference))
    coef, residual = fit(np.array(plan), np.array([r.alpha for r in runs]))
    best = min(range(len(plan)), key=lambda i: plan[i])
    return Extrapolation(
        alpha=coef["alpha0"],
        alpha_exact=float(reference.alpha_max),
        mode=runs[best].mode,
        mode_exact=str(reference.mode),
        coefficients=coef,
        residual=residual,
        runs=tuple(runs),
        wall_time=time.perf_counter() - t0,
        simulated_time=float(sum(r.simulated_time for r in runs)),
    )
