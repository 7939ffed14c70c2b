"""The engine's limit of a grasp with its own fingertip spheres, converged in the ramp rate.

:mod:`pingrasp.sim.extrapolate` fits a point tip (``r → 0``) together with the ramp
rate; a grasp whose fingertips are spheres of radius r (rolling tips, docs/model.md
"Rolling fingertips") is simulated with those spheres instead
(:attr:`SimSettings.grasp_tips`), so the only bias left to remove is the ramp's lag
(and the contact's softness, shown separately). Two ways, by what pingrasp predicts:

- **slip** (and any mode but a fold): ramps at the rates ``v_i = f_i · α_max`` per second
  (``f`` = :data:`RATE_FRACTIONS`, 0.5 %, 1 % and 2 % of the predicted limit per second),
  fitted by least squares to

      α(v) = α₀ + e v + c v²          (+ b ρ when the engine's tip radius ρ is varied)

  The lag is not linear in the rate over this range (paper grasp, 1 mm tip, "surface":
  −0.04, −0.12, −0.30, −0.76 % at 0.25, 0.5, 1, 2 %/s; −1.57 % at 4 %/s, where a
  quadratic no longer fits), hence the quadratic term over 0.5–2 %/s; with three rates the
  fit is exact (a residual is left when more runs are given). A point-tip grasp
  (``r = 0``) has no sphere to copy, so its engine tip radius ρ is varied as well
  (``radii``) and ``α₀`` is also the ``ρ → 0`` limit.
- **instability** (a fold): a ramp overshoots a fold (docs/simulate.md), so the fold is
  bracketed by holds (:func:`~pingrasp.sim.protocol.hold`, slow ramp then 3 s at the load):
  at ``(1 ∓ margin)`` of pingrasp's fold, widened by ``margin`` steps when both are held
  (or both lost), then bisected ``refine`` times; ``α`` is the bracket's midpoint.

:func:`converged_limit` chooses; :func:`ramp_limit` and :func:`hold_limit` do one each.
"""

from __future__ import annotations

import dataclasses
import math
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
from .protocol import FOLD_PROTOCOL, FOLD_TIP_RADIUS, RampProtocol, hold, simulate
from .result import SimulationResult

Array = NDArray[np.float64]

#: Ramp rates as fractions of pingrasp's α_max per second [1/s] (slowest: 80 s of ramp).
RATE_FRACTIONS = (0.005, 0.01, 0.02)
#: Engine tip radii of a point-tip grasp [m] (as :data:`pingrasp.sim.extrapolate.RADII`).
POINT_RADII = (5e-5, 1e-4, 2e-4)
#: Relative distance of the first two holds from pingrasp's fold.
HOLD_MARGIN = 0.01
#: Bisections of a hold bracket (each halves it).
HOLD_REFINE = 1
#: Widening steps tried when both first holds agree (held, or both lost).
HOLD_WIDEN = 3


@dataclass(frozen=True)
class ConvergedLimit:
    """The engine's limit of one grasp and direction, and how it was obtained.

    Attributes:
        alpha: the engine's limit [N]: ``α₀`` of the rate fit (ramps), or the midpoint of
            the hold bracket (folds; NaN when no bracket was found).
        alpha_exact: pingrasp's exact α_max [N].
        mode: the engine's mode in the slowest ramp (ramps), or of the lowest hold that
            was lost (folds; ``held`` when none was).
        mode_exact: pingrasp's mode.
        method: ``"ramp"`` or ``"hold"``.
        coefficients: ramps: ``{"alpha0", "rate" [s], "rate2" [s²/N], "radius" [N/m]}``.
        residual: RMS residual of the rate fit [N] (holds: half the bracket's width).
        bracket: holds: ``(held, lost)`` loads [N] (None for an open side).
        runs: every simulation, in the order run.
        wall_time: wall-clock time [s].
        cpu_time: CPU time of this process [s].
        simulated_time: total simulated time [s].
    """

    alpha: float
    alpha_exact: float
    mode: str
    mode_exact: str
    method: str
    coefficients: dict[str, float] = field(default_factory=dict)
    residual: float = 0.0
    bracket: tuple[float | None, float | None] = (None, None)
    runs: tuple[SimulationResult, ...] = field(default_factory=tuple)
    wall_time: float = 0.0
    cpu_time: float = 0.0
    simulated_time: float = 0.0

    @property
    def relative_error(self) -> float:
        """``alpha / alpha_exact − 1``."""
        return self.alpha / self.alpha_exact - 1.0 if self.alpha_exact > 0 else float("nan")

    def to_dict(self, runs: bool = True) -> dict[str, Any]:
        """JSON-friendly dict (``runs=False``: each run only as its rate, radius, α, mode)."""
        out = {
            f.name: json_value(getattr(self, f.name))
            for f in dataclasses.fields(self)
            if f.name != "runs"
        }
        out["bracket"] = list(self.bracket)
        out["relative_error"] = self.relative_error
        out["runs"] = [
            r.to_dict()
            if runs
            else {
                "rate": r.rate,
                "tip_radius": r.tip_radius,
                "alpha": r.alpha,
                "mode": r.mode,
                "hold_alpha": r.diagnostics.get("hold_alpha"),
                "timestep": r.settings.get("timestep"),
                "contact_timeconst": r.settings.get("contact_timeconst"),
                "simulated_time": r.simulated_time,
            }
            for r in self.runs
        ]
        return out


def fit_rate(points: Array, alphas: Array) -> tuple[dict[str, float], float]:
    """Least-squares fit of ``α = α₀ + e v + c v² + b ρ``.

    ``c`` needs three rates, ``b`` two radii, ``e`` two rates; a term whose data are
    missing is left out (coefficient 0).

    Args:
        points: ``(v [N/s], ρ [m])`` per run, shape (p, 2).
        alphas: the engine's limit per run [N], shape (p,).

    Returns:
        The coefficients (``alpha0``, ``rate``, ``rate2``, ``radius``) and the RMS
        residual [N].
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    a = np.asarray(alphas, dtype=float)
    if pts.shape[0] != a.size or a.size == 0 or not np.all(np.isfinite(a)):
        raise InputError("alphas", f"expected {pts.shape[0]} finite limits, got {a.tolist()}")
    cols = {"alpha0": np.ones(a.size)}
    n_rates = len(set(pts[:, 0].tolist()))
    if n_rates >= 2:
        cols["rate"] = pts[:, 0]
    if n_rates >= 3:
        cols["rate2"] = pts[:, 0] ** 2
    if len(set(pts[:, 1].tolist())) >= 2:
        cols["radius"] = pts[:, 1]
    mat = np.column_stack(list(cols.values()))
    coef, *_ = np.linalg.lstsq(mat, a, rcond=None)
    res = a - mat @ coef
    out = {"alpha0": 0.0, "rate": 0.0, "rate2": 0.0, "radius": 0.0}
    out.update({k: float(c) for k, c in zip(cols, coef, strict=True)})
    return out, float(np.sqrt(np.mean(res**2)))


def _clock() -> tuple[float, float]:
    return time.perf_counter(), time.process_time()


def ramp_limit(
    grasp: Grasp,
    direction: Any,
    *,
    settings: SimSettings | None = None,
    protocol: RampProtocol | None = None,
    rate_fractions: tuple[float, ...] = RATE_FRACTIONS,
    radii: tuple[float, ...] | None = None,
    reference: StabilityResult | None = None,
) -> ConvergedLimit:
    """Ramps at several rates, fitted to zero rate (module docstring).

    Args:
        grasp: the grasp (its contacts' tip radii are the engine's spheres).
        direction: the disturbance direction.
        settings: engine settings (``grasp_tips`` is set; ``tip_radius`` by ``radii``).
        protocol: the protocol (``rate`` is set by the design).
        rate_fractions: ramp rates as fractions of pingrasp's α_max per second.
        radii: engine tip radii of contacts without a tip sphere [m] (None: only the
            grasp's own, or :data:`POINT_RADII` when a contact has none). The smallest
            is run at every rate, the others at the second and third rates.
        reference: pingrasp's exact result (computed when None).
    """
    if not rate_fractions or any(not (math.isfinite(f) and f > 0) for f in rate_fractions):
        raise InputError("rate_fractions", f"expected positive fractions, got {rate_fractions}")
    settings = dataclasses.replace(settings or SimSettings(), grasp_tips=True)
    protocol = protocol or RampProtocol()
    d6 = direction_6d(grasp, direction)
    if reference is None:
        reference = max_disturbance(grasp, d6)
    wall0, cpu0 = _clock()
    if radii is None and any(c.tip_radius <= 0 for c in grasp.contacts):
        radii = POINT_RADII
    scale = max(float(reference.alpha_max), 0.1)
    rates = sorted(f * scale for f in rate_fractions)
    plan: list[tuple[float, float | None]] = [(v, min(radii) if radii else None) for v in rates]
    if radii:
        plan += [(v, rho) for rho in sorted(radii)[1:] for v in rates[1:3]]
    runs = []
    for v, rho in plan:
        sim = build_model(grasp, dataclasses.replace(settings, tip_radius=rho))
        runs.append(simulate(sim, d6, dataclasses.replace(protocol, rate=v), reference))
    pts = np.array([(v, rho or 0.0) for v, rho in plan])
    coef, residual = fit_rate(pts, np.array([r.alpha for r in runs]))
    wall1, cpu1 = _clock()
    return ConvergedLimit(
        alpha=coef["alpha0"],
        alpha_exact=float(reference.alpha_max),
        mode=runs[0].mode,
        mode_exact=str(reference.mode),
        method="ramp",
        coefficients=coef,
        residual=residual,
        runs=tuple(runs),
        wall_time=wall1 - wall0,
        cpu_time=cpu1 - cpu0,
        simulated_time=float(sum(r.simulated_time for r in runs)),
    )


def hold_limit(
    grasp: Grasp,
    direction: Any,
    *,
    settings: SimSettings | None = None,
    protocol: RampProtocol | None = None,
    margin: float = HOLD_MARGIN,
    refine: int = HOLD_REFINE,
    widen: int = HOLD_WIDEN,
    reference: StabilityResult | None = None,
) -> ConvergedLimit:
    """A fold bracketed by holds, then bisected (module docstring).

    Args:
        grasp: the grasp (its contacts' tip radii are the engine's spheres; point tips
            get :data:`~pingrasp.sim.protocol.FOLD_TIP_RADIUS` unless ``settings`` names one).
        direction: the disturbance direction.
        settings: engine settings (``grasp_tips`` is set).
        protocol: the hold protocol (default :data:`~pingrasp.sim.protocol.FOLD_PROTOCOL`).
        margin: relative distance of the first holds from pingrasp's load, in (0, 0.5).
        refine: bisections of the bracket.
        widen: at most this many further steps of ``margin`` outwards when the first two
            holds agree.
        reference: pingrasp's exact result (computed when None).
    """
    if not (0 < margin < 0.5):
        raise InputError("margin", f"expected a relative margin in (0, 0.5), got {margin}")
    settings = settings or SimSettings()
    if settings.tip_radius is None:
        settings = dataclasses.replace(settings, tip_radius=FOLD_TIP_RADIUS)
    settings = dataclasses.replace(settings, grasp_tips=True)
    protocol = protocol or FOLD_PROTOCOL
    d6 = direction_6d(grasp, direction)
    if reference is None:
        reference = max_disturbance(grasp, d6)
    wall0, cpu0 = _clock()
    sim = build_model(grasp, settings)
    a_exact = float(reference.alpha_max)
    runs: list[SimulationResult] = []

    def held(load: float) -> bool:
        res = hold(sim, d6, load, protocol, reference)
        runs.append(res)
        return res.mode == "held"

    lo: float | None = None
    hi: float | None = None
    if held((1 - margin) * a_exact):
        lo = (1 - margin) * a_exact
    else:
        hi = (1 - margin) * a_exact
    k = 1
    while k <= 1 + widen and (lo is None or hi is None):
        if lo is not None:  # held below: look above
            load = (1 + k * margin) * a_exact
            if held(load):
                lo = load
            else:
                hi = load
        else:  # lost below: look further below
            load = (1 - (k + 1) * margin) * a_exact
            if load <= 0:
                break
            if held(load):
                lo = load
            else:
                hi = load
        k += 1
    if lo is not None and hi is not None:
        for _ in range(refine):
            mid = 0.5 * (lo + hi)
            if held(mid):
                lo = mid
            else:
                hi = mid
    alpha = 0.5 * (lo + hi) if lo is not None and hi is not None else math.nan
    lost = [r for r in runs if r.mode != "held"]
    mode = (
        min(lost, key=lambda r: r.diagnostics.get("hold_alpha") or math.inf).mode
        if lost
        else "held"
    )
    wall1, cpu1 = _clock()
    return ConvergedLimit(
        alpha=alpha,
        alpha_exact=a_exact,
        mode=mode,
        mode_exact=str(reference.mode),
        method="hold",
        residual=0.5 * (hi - lo) if lo is not None and hi is not None else math.nan,
        bracket=(lo, hi),
        runs=tuple(runs),
        wall_time=wall1 - wall0,
        cpu_time=cpu1 - cpu0,
        simulated_time=float(sum(r.simulated_time for r in runs)),
    )


def converged_limit(
    grasp: Grasp,
    direction: Any,
    *,
    settings: SimSettings | None = None,
    reference: StabilityResult | None = None,
    **options: Any,
) -> ConvergedLimit:
    """:func:`hold_limit` where pingrasp predicts a fold (``instability``), else :func:`ramp_limit`.

    Args:
        grasp: the grasp.
        direction: the disturbance direction.
        settings: engine settings.
        reference: pingrasp's exact result (computed when None).
        **options: passed to the chosen function.
    """
    d6 = direction_6d(grasp, direction)
    if reference is None:
        reference = max_disturbance(grasp, d6)
    if str(reference.mode) == "instability":
        return hold_limit(grasp, d6, settings=settings, reference=reference, **options)
    return ramp_limit(grasp, d6, settings=settings, reference=reference, **options)
