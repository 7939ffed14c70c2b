"""Issue 19's independent check: α_max of the paper grasp against the tip radius, in MuJoCo.

For each tip radius r (0 to 10 mm), both tip geometries of docs/model.md ("Rolling
fingertips"; built by :func:`pingrasp.paper.tip_radius_study.paper_grasp_with_tips`), with
and without the 1 kg weight, along (−1, −1)/√2 and (1, 0): pingrasp's exact rolling limit
beside MuJoCo's, whose fingertips are the grasp's own spheres (they roll on the object in
the engine as in the model) and whose limit is converged in the ramp rate (slips) or
bracketed by holds (folds) by :func:`pingrasp.sim.converge.converged_limit`. ``r = 0`` is
the same grasp in both geometries (point tips; the engine's tip radius is extrapolated to
zero as well). :func:`engine_convergence` shows the engine's own convergence in the
contact time constant and the timestep for a few cases. Run it as

    python -m pingrasp.paper.sim_tip_radius --json OUT.json [--quick] [--convergence]

(the JSON is written after every case and a rerun skips the cases it holds; ``--markdown``
prints the tables of an existing file). docs/simulate.md ("Tip radii") has the results.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import InputError
from ..io.atomic import atomic_write_text
from ..model.grasp import Grasp
from ..sim.converge import converged_limit, hold_limit
from ..sim.mujoco_model import SimSettings, build_model
from ..sim.protocol import RampProtocol, simulate
from ..stability import max_disturbance
from .tip_radius_study import paper_grasp_with_tips

#: Tip radii of the check [m].
RADII = (0.0, 1e-3, 2e-3, 5e-3, 1e-2)
#: Fewer radii for a quick run [m].
QUICK_RADII = (1e-3, 1e-2)
#: The issue's directions (planar wrench (fx, fy, mz)).
DIRECTIONS: dict[str, tuple[float, float, float]] = {
    "(-1,-1)/√2": (-1.0 / math.sqrt(2.0), -1.0 / math.sqrt(2.0), 0.0),
    "(1,0)": (1.0, 0.0, 0.0),
}
#: Cases of the convergence table: (radius [m], geometry, weight, direction).
CONVERGENCE_CASES = (
    (1e-3, "surface", True, "(-1,-1)/√2"),
    (1e-2, "surface", True, "(1,0)"),
    (5e-3, "centre", True, "(-1,-1)/√2"),  # a fold: the hold bracket per setting
)
#: Contact time constants [s] and timesteps [s] of the convergence table.
TIMECONSTS = (5e-4, 1e-3, 2e-3)
TIMESTEPS = (2.5e-4, 1.25e-4)
#: Ramp rate of the convergence runs, as a fraction of α_max per second.
CONVERGENCE_RATE = 0.01
#: The issue's tolerance on the engine's limit.
TOLERANCE = 0.01


@dataclass(frozen=True)
class Case:
    """One grasp and direction of the check.

    Attributes:
        radius: tip radius [m].
        geometry: ``"centre"``, ``"surface"`` (or ``"point"`` for r = 0).
        weight: the 1 kg weight acts.
        direction: a key of :data:`DIRECTIONS`.
    """

    radius: float
    geometry: str
    weight: bool
    direction: str

    @property
    def key(self) -> str:
        """A unique label."""
        w = "weight" if self.weight else "no weight"
        return f"r={self.radius * 1e3:g}mm {self.geometry} {w} {self.direction}"

    def grasp(self) -> Grasp:
        """The paper grasp of the case."""
        geometry = "centre" if self.geometry == "point" else self.geometry
        return paper_grasp_with_tips(self.radius, geometry, weight=self.weight)  # type: ignore[arg-type]


def cases(radii: Sequence[float] = RADII) -> list[Case]:
    """Every case: weight × direction × radius × geometry (r = 0 once, as ``point``)."""
    out = []
    for weight in (True, False):
        for direction in DIRECTIONS:
            for radius in radii:
                for geometry in ("point",) if radius == 0 else ("centre", "surface"):
                    out.append(Case(float(radius), geometry, weight, direction))
    return out


def run_case(case: Case) -> dict[str, Any]:
    """Pingrasp's exact limit and the engine's converged one for a case (a JSON row)."""
    grasp = case.grasp()
    d = np.array(DIRECTIONS[case.direction])
    ref = max_disturbance(grasp, d)
    res = converged_limit(grasp, d, reference=ref)
    row = {"case": dataclasses.asdict(case), "key": case.key}
    row.update(res.to_dict(runs=False))
    return row


def engine_convergence(case: Case) -> dict[str, Any]:
    """One ramp at :data:`CONVERGENCE_RATE` per contact time constant and timestep.

    Where pingrasp predicts a fold, the hold bracket of
    :func:`~pingrasp.sim.converge.hold_limit` per setting instead of a ramp.

    Returns:
        A JSON row: the case, pingrasp's limit, and per run the settings, α and mode (and
        the hold bracket for a fold).
    """
    grasp = case.grasp()
    d = np.array(DIRECTIONS[case.direction])
    ref = max_disturbance(grasp, d)
    protocol = RampProtocol(rate=CONVERGENCE_RATE * float(ref.alpha_max))
    runs = []
    variants = [(TIMESTEPS[0], tc) for tc in TIMECONSTS] + [
        (dt, TIMECONSTS[1]) for dt in TIMESTEPS[1:]
    ]
    wall0, cpu0 = time.perf_counter(), time.process_time()
    for dt, tc in variants:
        settings = SimSettings(timestep=dt, contact_timeconst=tc, grasp_tips=True)
        if str(ref.mode) == "instability":
            held = hold_limit(grasp, d, settings=settings, reference=ref)
            alpha, mode, bracket = held.alpha, held.mode, list(held.bracket)
        else:
            sim = simulate(build_model(grasp, settings), d, protocol, ref)
            alpha, mode, bracket = sim.alpha, sim.mode, None
        runs.append(
            {
                "timestep": dt,
                "contact_timeconst": tc,
                "alpha": alpha,
                "mode": mode,
                "bracket": bracket,
            }
        )
    return {
        "case": dataclasses.asdict(case),
        "key": case.key,
        "alpha_exact": float(ref.alpha_max),
        "mode_exact": str(ref.mode),
        "rate": protocol.rate,
        "runs": runs,
        "wall_time": time.perf_counter() - wall0,
        "cpu_time": time.process_time() - cpu0,
    }


def _fmt_alpha(value: float | None) -> str:
    return "—" if value is None or not math.isfinite(value) else f"{value:.4f}"


def render_markdown(data: dict[str, Any]) -> str:
    """The results (a file written by :func:`main`) as Markdown tables."""
    order = list(DIRECTIONS)
    rows = sorted(
        data.get("cases", []),
        key=lambda r: (
            not r["case"]["weight"],
            order.index(r["case"]["direction"]) if r["case"]["direction"] in order else 99,
            r["case"]["radius"],
            r["case"]["geometry"],
        ),
    )
    lines = [
        "| r [mm] | geometry | weight | direction | pingrasp α_max [N] (mode) | "
        "MuJoCo α [N] (mode) | how | error | within 1 % | CPU [s] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        c = row["case"]
        err = row["relative_error"]
        exact = row["alpha_exact"]
        finite = err is not None and math.isfinite(err)
        if row["method"] == "ramp":
            ok = finite and abs(err) < TOLERANCE
            n_rates = len({run["rate"] for run in row["runs"]})
            how = (
                f"{n_rates} rates, exact fit"
                if len(row["runs"]) == n_rates
                else f"{len(row['runs'])} runs, RMS {row['residual']:.4f} N"
            )
            error = f"{100 * err:+.2f} %" if finite else "—"
        else:
            lo, hi = row["bracket"]
            ok = lo is not None and hi is not None
            ok = ok and (1 - TOLERANCE) * exact <= lo + 1e-12 and hi <= (1 + TOLERANCE) * exact
            how = "holds: held " + _fmt_alpha(lo) + ", lost " + _fmt_alpha(hi)
            error = (
                f"[{100 * (lo / exact - 1):+.2f}, {100 * (hi / exact - 1):+.2f}] %"
                if lo is not None and hi is not None
                else "—"
            )
        lines.append(
            f"| {c['radius'] * 1e3:g} | {c['geometry']} | {'yes' if c['weight'] else 'no'} | "
            f"{c['direction']} | {exact:.4f} ({row['mode_exact']}) | "
            f"{_fmt_alpha(row['alpha'])} ({row['mode']}) | {how} | {error}"
            f" | {'yes' if ok else '**no**'} | {row['cpu_time']:.0f} |"
        )
    out = "\n".join(lines) + "\n"
    ramps = [r for r in rows if r["method"] == "ramp"]
    if ramps:
        fracs = sorted(
            {round(run["rate"] / r["alpha_exact"], 6) for r in ramps for run in r["runs"]}
        )
        head = " | ".join(f"{100 * f:g} %/s" for f in fracs)
        out += (
            "\nRamp-rate convergence (engine α / pingrasp α_max − 1 at each ramp rate, as a "
            "fraction of α_max per second; smallest engine tip radius for r = 0):\n\n"
            f"| case | {head} | fit α₀ | linear, 2 slowest |\n|---"
            + "|---" * (len(fracs) + 2)
            + "|\n"
        )
        for r in ramps:
            radius = min(run["tip_radius"] for run in r["runs"])
            by_rate = {
                round(run["rate"] / r["alpha_exact"], 6): run["alpha"]
                for run in r["runs"]
                if run["tip_radius"] == radius
            }
            cells = [
                f"{100 * (by_rate[f] / r['alpha_exact'] - 1):+.2f} %" if f in by_rate else "—"
                for f in fracs
            ]
            slow = sorted(by_rate)[:2]
            linear = "—"
            if len(slow) == 2 and len({run["tip_radius"] for run in r["runs"]}) == 1:
                (f1, a1), (f2, a2) = ((f, by_rate[f]) for f in slow)
                a0 = a1 - f1 * (a2 - a1) / (f2 - f1)
                linear = f"{100 * (a0 / r['alpha_exact'] - 1):+.2f} %"
            out += (
                f"| {r['key']} | "
                + " | ".join(cells)
                + f" | {100 * r['relative_error']:+.2f} % | {linear} |\n"
            )
    conv = data.get("convergence", [])
    if conv:
        out += (
            "\nContact stiffness and timestep (one ramp at "
            f"{100 * CONVERGENCE_RATE:g} % of α_max per second, or for a fold the hold "
            "bracket; error against pingrasp):\n\n"
            "| case | timestep [ms] | solref τ [ms] | MuJoCo α [N] (mode) | error |\n"
            "|---|---|---|---|---|\n"
        )
        for row in conv:
            exact = row["alpha_exact"]
            for run in row["runs"]:
                bracket = run.get("bracket")
                if bracket:  # a fold: the hold bracket
                    lo, hi = bracket
                    value = f"held {_fmt_alpha(lo)}, lost {_fmt_alpha(hi)}"
                    error = (
                        f"[{100 * (lo / exact - 1):+.2f}, {100 * (hi / exact - 1):+.2f}] %"
                        if lo is not None and hi is not None
                        else "—"
                    )
                else:
                    value = f"{run['alpha']:.4f} ({run['mode']})"
                    error = f"{100 * (run['alpha'] / exact - 1):+.2f} %"
                out += (
                    f"| {row['key']} | {run['timestep'] * 1e3:g} | "
                    f"{run['contact_timeconst'] * 1e3:g} | {value} | {error} |\n"
                )
    return out


def _load(path: Path) -> dict[str, Any]:
    if not path.exists():
        return {"cases": [], "convergence": []}
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise InputError("--json", f"cannot read {path}: {exc}") from exc
    if not isinstance(data, dict):
        raise InputError("--json", f"{path} is not a results file of this check")
    data.setdefault("cases", [])
    data.setdefault("convergence", [])
    return data


def main(argv: Sequence[str] | None = None) -> int:
    """Run the check (module docstring); prints the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, required=True, help="results file (resumed)")
    parser.add_argument("--quick", action="store_true", help="radii 1 and 10 mm only")
    parser.add_argument(
        "--radii", type=float, nargs="+", default=None, help="tip radii [mm] (default 0 1 2 5 10)"
    )
    parser.add_argument("--convergence", action="store_true", help="also the settings table")
    parser.add_argument("--only", default=None, help="run only cases whose label has this text")
    parser.add_argument("--markdown", action="store_true", help="print the tables and exit")
    args = parser.parse_args(argv)
    data = _load(args.json)
    if not args.markdown:
        done = {row["key"] for row in data["cases"]}
        radii = QUICK_RADII if args.quick else RADII
        if args.radii is not None:
            if any(not (math.isfinite(r) and 0 <= r <= 20) for r in args.radii):
                raise InputError("--radii", f"expected radii in [0, 20] mm, got {args.radii}")
            radii = tuple(r * 1e-3 for r in args.radii)
        for case in cases(radii):
            if case.key in done or (args.only and args.only not in case.key):
                continue
            row = run_case(case)
            data["cases"].append(row)
            atomic_write_text(args.json, json.dumps(data, indent=1))
            sys.stderr.write(
                f"{case.key}: {row['alpha']:.4f} vs {row['alpha_exact']:.4f} "
                f"({100 * row['relative_error']:+.2f} %), {row['cpu_time']:.0f} s CPU\n"
            )
        if args.convergence:
            done = {row["key"] for row in data["convergence"]}
            for radius, geometry, weight, direction in CONVERGENCE_CASES:
                case = Case(radius, geometry, weight, direction)
                if case.key in done:
                    continue
                data["convergence"].append(engine_convergence(case))
                atomic_write_text(args.json, json.dumps(data, indent=1))
    sys.stdout.write(render_markdown(data))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
