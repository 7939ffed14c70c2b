"""What each grasp metric would choose: ε, σmin(G), ΔEmin and the worst α_max compared.

``pingrasp compare-metrics --out DIR [--quick]`` calls :func:`main`, which evaluates four
metrics (:mod:`pingrasp.quality`) on two families of grasps and writes
``DIR/compare_metrics.md`` (a markdown section), ``DIR/compare_metrics.json`` (every
number of it) and, with matplotlib, maps of ε and of the worst α_max on the Fig. 4 grid
(``DIR/fig4*_epsilon_alpha.png``):

- the paper's Fig. 4 grid: the planar two-finger hand, gain kp on every joint and the
  angle α_Xc1 of contact 1 on the disc (:func:`pingrasp.paper.build_paper_grasp`, weight
  on), the six task directions of Eq. 22 and the paper's threshold of 0.7 N;
- a set of Allegro fingertip grasps of a 35 mm, 50 g sphere (authored with
  :func:`pingrasp.model.authoring.author_grasp`: several finger sets, each at several gains),
  the six force directions ±x, ±y, ±z and a threshold of :data:`ALLEGRO_THRESHOLD`.

For each family: the Spearman rank correlation (``scipy.stats.spearmanr``) between the
metrics; the grasps each metric ranks best and whether they hold the task's
disturbances (worst α_max ≥ threshold); and the grasps ε ranks in its top quartile that
drop the weight, fold (unstable at rest, or a fold before slip) or miss the threshold.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.stats import spearmanr

from ..design.executors import SerialExecutor, process_pool
from ..exceptions import IKError, InputError, PinGraspError
from ..io.atomic import atomic_write_text, make_folder
from ..model.grasp import Grasp
from ..stability.result import json_value

Array = NDArray[np.float64]

#: The four metrics compared (names of :data:`pingrasp.quality.METRICS`).
COMPARED = ("epsilon_l1", "sigma_min_G", "min_energy", "worst_alpha")
#: Everything computed per grasp.
COMPUTED = ("force_closure", "epsilon_l1", "sigma_min_G", "min_energy", "worst_alpha")
#: Task threshold of the Allegro grasps [N]: a 50 g sphere shaken at about 2 g.
ALLEGRO_THRESHOLD = 1.0
#: Allegro sphere: radius [m], mass [kg], squeeze [N], friction.
ALLEGRO_RADIUS, ALLEGRO_MASS, ALLEGRO_SQUEEZE, ALLEGRO_MU = 0.035, 0.05, 3.0, 1.0
THUMB, INDEX, MIDDLE, RING = "link_15.0_tip", "link_3.0_tip", "link_7.0_tip", "link_11.0_tip"
#: Allegro finger sets and sphere centres [m] (hand base frame: palm +x, fingers +z).
ALLEGRO_SETS: tuple[tuple[str, tuple[str, ...], tuple[float, float, float]], ...] = (
    ("thumb-index-middle", (THUMB, INDEX, MIDDLE), (0.08, 0.04, 0.05)),
    ("thumb-index-middle-ring", (THUMB, INDEX, MIDDLE, RING), (0.08, 0.02, 0.06)),
    ("thumb-middle-ring", (THUMB, MIDDLE, RING), (0.08, 0.01, 0.06)),
    ("thumb-index-ring", (THUMB, INDEX, RING), (0.08, 0.02, 0.06)),
)
#: Modes that mean the grasp fails with no disturbance.
FAIL_AT_REST = ("unstable_at_rest", "base_load_not_held")


@dataclass(frozen=True)
class StudySettings:
    """Resolution of the study.

    Attributes:
        quick: the coarse check.
        fig4_grid: (kp, α_Xc1) points of the Fig. 4 grid.
        energy_samples: sampled directions of ΔEmin per grasp (then one local refinement).
        allegro_gains: joint gains of the Allegro grasps [N·m/rad].
        allegro_sets: how many of :data:`ALLEGRO_SETS` to use.
        top: how many best grasps to list per metric.
        jobs: worker processes (1: serial).
    """

    quick: bool = False
    fig4_grid: tuple[int, int] = (10, 10)
    energy_samples: int = 24
    allegro_gains: tuple[float, ...] = (1.5, 2.5, 4.0)
    allegro_sets: int = 4
    top: int = 5
    jobs: int = 2

    @classmethod
    def coarse(cls) -> StudySettings:
        """The quick check (~15 s on 2 cores)."""
        return cls(
            quick=True,
            fig4_grid=(3, 4),
            energy_samples=6,
            allegro_gains=(1.5, 3.0),
            allegro_sets=1,
            top=3,
            jobs=1,
        )


# ----------------------------------------------------------------------------- workers
def _evaluate(grasp: Grasp, directions: Array, samples: int) -> dict[str, Any]:
    """The compared metrics of one grasp, and how its worst direction ends."""
    from ..quality import evaluate
    from .experiments import EQUILIBRIUM_FALLBACKS

    rep = evaluate(
        grasp,
        COMPUTED,
        task=directions,
        energy_options={"samples": samples, "starts": 1},
        fallback_options=EQUILIBRIUM_FALLBACKS,
    )
    row: dict[str, Any] = {name: rep[name] for name in COMPUTED}
    row["worst_mode"] = rep.worst_alpha_mode
    row["worst_direction"] = list(rep.worst_alpha_direction or ())
    row["alphas"] = list(rep.alphas or ())
    row["energy_mode"] = rep.min_energy_mode
    row["notes"] = dict(rep.notes)
    row["seconds"] = sum(rep.timings.values())
    return row


def fig4_point(kp: float, angle: float, samples: int, weight: bool = True) -> dict[str, Any]:
    """One Fig. 4 grid point: the paper's grasp at (kp, α_Xc1), with or without weight."""
    from .casestudy import TASK_DIRECTIONS
    from .experiments import build_paper_grasp

    out: dict[str, Any] = {"kp": kp, "contact_angle": angle}
    try:
        grasp = build_paper_grasp({"kp": kp, "contact_angle": angle, "weight": weight})
    except IKError as exc:
        return {**out, "status": "unreachable", "message": str(exc)}
    return {**out, "status": "ok", **_evaluate(grasp, TASK_DIRECTIONS, samples)}


def allegro_grasp(fingers: Sequence[str], centre: Sequence[float], kp: float, name: str) -> Grasp:
    """An Allegro fingertip grasp of the study's sphere (closed by IK, squeezed, weighed)."""
    from ..model.authoring import author_grasp
    from ..model.hand import Hand
    from ..model.objects import Pose, Sphere

    hand = Hand.load("allegro_right_hand")
    return author_grasp(
        hand,
        Sphere(ALLEGRO_RADIUS),
        Pose(np.asarray(centre, dtype=float), np.eye(3)),
        list(fingers),
        squeeze=ALLEGRO_SQUEEZE,
        gains=kp,
        mu=ALLEGRO_MU,
        mass=ALLEGRO_MASS,
        gravity=[0.0, 0.0, -9.81],
        name=name,
    )


def allegro_directions() -> Array:
    """The six force directions ±x, ±y, ±z, shape (6, 6)."""
    out = np.zeros((6, 6))
    for i in range(3):
        out[2 * i, i], out[2 * i + 1, i] = 1.0, -1.0
    return out


def allegro_point(
    label: str, fingers: Sequence[str], centre: Sequence[float], kp: float, samples: int
) -> dict[str, Any]:
    """One Allegro grasp of the set."""
    out: dict[str, Any] = {"name": label, "kp": kp, "fingers": list(fingers)}
    try:
        grasp = allegro_grasp(fingers, centre, kp, label)
    except PinGraspError as exc:
        return {**out, "status": "not_built", "message": " ".join(str(exc).split())}
    return {**out, "status": "ok", **_evaluate(grasp, allegro_directions(), samples)}


# ----------------------------------------------------------------------------- analysis
def _label(row: Mapping[str, Any]) -> str:
    if "contact_angle" in row:
        return f"kp={row['kp']:.3g}, α_Xc1={row['contact_angle']:.3g}"
    return f"{row['name']}, kp={row['kp']:.3g}"


def _category(row: Mapping[str, Any], threshold: float) -> str:
    """The verdict without its number (``folds``, not ``folds at 0.2 N``)."""
    text = _verdict(row, threshold)
    return text if row.get("worst_mode") in FAIL_AT_REST else text.split(" at ")[0]


def _verdict(row: Mapping[str, Any], threshold: float) -> str:
    """``holds``, ``drops the weight``, ``unstable at rest``, ``folds``, ``slips``..."""
    mode = row.get("worst_mode")
    alpha = row.get("worst_alpha")
    if mode == "base_load_not_held":
        return "drops the weight"
    if mode == "unstable_at_rest":
        return "unstable at rest"
    if alpha is None:
        return "not analysed"
    if alpha >= threshold:
        return "holds"
    return {"instability": "folds"}.get(str(mode), f"fails by {mode}") + f" at {alpha:.3g} N"


def analyse_family(rows: Sequence[Mapping[str, Any]], threshold: float, top: int) -> dict[str, Any]:
    """Correlations, best grasps per metric and ε's false positives for one family."""
    ok = [r for r in rows if r.get("status") == "ok" and r.get("worst_alpha") is not None]
    out: dict[str, Any] = {
        "grasps": len(rows),
        "analysed": len(ok),
        "threshold": threshold,
        "verdicts": {},
    }
    for r in ok:
        v = _category(r, threshold)
        out["verdicts"][v] = out["verdicts"].get(v, 0) + 1
    stable = [r for r in ok if r["worst_mode"] not in FAIL_AT_REST]
    out["stable_at_rest"] = len(stable)
    out["spearman_all"] = _spearman(ok)
    out["spearman_stable"] = _spearman(stable)
    best: dict[str, Any] = {}
    for name in COMPARED:
        vals = np.array([_num(r[name]) for r in ok])
        if not vals.size:
            continue
        order = np.argsort(-vals, kind="stable")
        top_val = float(vals[order[0]])
        ties = [r for r, v in zip(ok, vals, strict=True) if _close(v, top_val)]
        listed = [ok[int(i)] for i in order[:top]]
        best[name] = {
            "best_value": top_val,
            "tied_at_best": len(ties),
            "tied_holding": sum(_verdict(r, threshold) == "holds" for r in ties),
            "top": [
                {
                    "grasp": _label(r),
                    "value": _num(r[name]),
                    "worst_alpha": r["worst_alpha"],
                    "mode": r["worst_mode"],
                    "verdict": _verdict(r, threshold),
                }
                for r in listed
            ],
            "top_holding": sum(_verdict(r, threshold) == "holds" for r in listed),
        }
    out["best"] = best
    # how much the geometric metrics change with the gains at a fixed contact geometry
    group = "contact_angle" if ok and "contact_angle" in ok[0] else "name"
    spread: dict[str, float] = {}
    for name in COMPARED:
        worst = 0.0
        for key in {r[group] for r in ok}:
            same = [_num(r[name]) for r in ok if r[group] == key]
            if len(same) > 1 and all(math.isfinite(v) for v in same):
                worst = max(worst, max(same) - min(same))
        spread[name] = worst
    out["spread_over_gains"] = spread
    out["geometries"] = len({r[group] for r in ok})
    eps = np.array([_num(r["epsilon_l1"]) for r in ok])
    if eps.size:
        q3 = float(np.quantile(eps, 0.75))
        good = [r for r, e in zip(ok, eps, strict=True) if e >= q3 - 1e-12]
        bad = [r for r in good if _verdict(r, threshold) != "holds"]
        out["epsilon_top_quartile"] = {
            "threshold_epsilon": q3,
            "grasps": len(good),
            "not_holding": len(bad),
            "drops_weight": sum(r["worst_mode"] == "base_load_not_held" for r in bad),
            "unstable_at_rest": sum(r["worst_mode"] == "unstable_at_rest" for r in bad),
            "folds": sum(r["worst_mode"] == "instability" for r in bad),
            "examples": [
                {
                    "grasp": _label(r),
                    "epsilon_l1": r["epsilon_l1"],
                    "verdict": _verdict(r, threshold),
                }
                for r in bad[:top]
            ],
        }
    return out


def _num(x: Any) -> float:
    return float("nan") if x is None else float(x)


def _close(a: float, b: float) -> bool:
    return bool(abs(a - b) <= 1e-9 * max(1.0, abs(b)))


def _spearman(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Pairwise Spearman ρ (and p-value) between the compared metrics; None if constant."""
    out: dict[str, Any] = {}
    for i, a in enumerate(COMPARED):
        for b in COMPARED[i + 1 :]:
            x = np.array([_num(r[a]) for r in rows])
            y = np.array([_num(r[b]) for r in rows])
            keep = np.isfinite(x) & np.isfinite(y)
            x, y = x[keep], y[keep]
            if x.size < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
                out[f"{a}~{b}"] = {"rho": None, "p": None, "n": int(x.size)}
                continue
            res = spearmanr(x, y)
            out[f"{a}~{b}"] = {
                "rho": float(res.statistic),
                "p": float(res.pvalue),
                "n": int(x.size),
            }
    return out


# ----------------------------------------------------------------------------- run
def run(settings: StudySettings, executor: Executor | None = None) -> dict[str, Any]:
    """Evaluate both families and analyse them; returns the JSON-able results."""
    from .experiments import THRESHOLD, fig4_grid

    own = executor is None
    if executor is None:
        executor = process_pool(settings.jobs) if settings.jobs > 1 else SerialExecutor()
    t0 = time.perf_counter()
    try:
        grid = fig4_grid(*settings.fig4_grid)
        points = [(float(k), float(a)) for k in grid["kp"] for a in grid["contact_angle"]]
        fig4_futs = {
            key: [
                executor.submit(fig4_point, k, a, settings.energy_samples, weight)
                for k, a in points
            ]
            for key, weight in (("fig4", True), ("fig4_no_weight", False))
        }
        specs = [
            (f"{name}", fingers, centre, float(kp))
            for name, fingers, centre in ALLEGRO_SETS[: settings.allegro_sets]
            for kp in settings.allegro_gains
        ]
        allegro_futs = [
            executor.submit(allegro_point, n, f, c, kp, settings.energy_samples)
            for n, f, c, kp in specs
        ]
        fig4_rows = {key: [f.result() for f in futs] for key, futs in fig4_futs.items()}
        allegro_rows = [f.result() for f in allegro_futs]
    finally:
        if own:
            executor.shutdown()
    return {
        "settings": asdict(settings),
        "elapsed_s": time.perf_counter() - t0,
        **{
            key: {"rows": rows, "summary": analyse_family(rows, THRESHOLD, settings.top)}
            for key, rows in fig4_rows.items()
        },
        "allegro": {
            "rows": allegro_rows,
            "summary": analyse_family(allegro_rows, ALLEGRO_THRESHOLD, settings.top),
        },
    }


NAMES = {
    "epsilon_l1": "ε (L1)",
    "sigma_min_G": "σmin(G)",
    "min_energy": "ΔEmin",
    "worst_alpha": "worst α_max",
}


def _fmt(x: Any, nd: int = 3) -> str:
    if x is None:
        return "n/a"
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    return f"{x:.{nd}g}"


def render(results: Mapping[str, Any]) -> str:
    """The markdown section, generated from :func:`run`'s results."""
    s = results["settings"]
    lines = [
        "## What each metric would choose",
        "",
        "Generated by `pingrasp compare-metrics"
        + (" --quick" if s["quick"] else "")
        + f"` in {results['elapsed_s']:.0f} s. Metrics of `pingrasp.quality`: ε (L1) is "
        "Ferrari–Canny's with the total normal force ≤ 1, torque scale = the object's "
        "bounding radius; σmin(G) of the torque-scaled grasp map; ΔEmin (Tsuji, the "
        f"paper's Eq. 1) from {s['energy_samples']} sampled force directions and one local "
        "refinement; worst α_max = the smallest largest disturbance over the task's "
        "directions (exact equilibrium model, weight as the base load). A grasp *holds* "
        "when its worst α_max reaches the task threshold.",
        "",
    ]
    families = (
        (
            "fig4",
            f"The paper's Fig. 4 grid ({s['fig4_grid'][0]} × {s['fig4_grid'][1]} points, "
            "kp ∈ [0.02, 2] N·m/rad, α_Xc1 ∈ [−0.6, 1.0] rad; 1 kg disc with its weight; the "
            "six directions of Eq. 22)",
        ),
        (
            "fig4_no_weight",
            "The same grid without the weight (the paper's Fig. 4 as drawn: α_max of the "
            "disturbances alone)",
        ),
        (
            "allegro",
            f"Allegro fingertip grasps ({len(results['allegro']['rows'])} grasps: "
            f"{s['allegro_sets']} finger sets × gains "
            f"{', '.join(_fmt(g) for g in s['allegro_gains'])} N·m/rad; 35 mm sphere of "
            "50 g, 3 N squeeze, μ = 1; the six directions ±x, ±y, ±z)",
        ),
    )
    for key, title in families:
        summ = results[key]["summary"]
        lines += [f"### {title}", ""]
        lines.append(
            f"{summ['analysed']} of {summ['grasps']} grasps analysed "
            f"({summ['grasps'] - summ['analysed']} unreachable or not built); "
            f"{summ['stable_at_rest']} hold their weight stably at rest; threshold "
            f"{_fmt(summ['threshold'])} N. Outcomes: "
            + ", ".join(f"{v}: {n}" for v, n in sorted(summ["verdicts"].items()))
            + "."
        )
        lines += [
            "",
            "Spearman rank correlation ρ (all analysed grasps / those stable at rest):",
            "",
        ]
        lines += ["| | " + " | ".join(NAMES[b] for b in COMPARED[1:]) + " |"]
        lines += ["|---" * len(COMPARED) + "|"]
        for i, a in enumerate(COMPARED[:-1]):
            cells = []
            for j, b in enumerate(COMPARED[1:], start=1):
                if j <= i:
                    cells.append("")
                    continue
                k = f"{a}~{b}"
                cells.append(
                    f"{_fmt(summ['spearman_all'][k]['rho'], 2)} / "
                    f"{_fmt(summ['spearman_stable'][k]['rho'], 2)}"
                )
            lines.append(f"| {NAMES[a]} | " + " | ".join(cells) + " |")
        lines += ["", "n/a: the metric is constant over the set (no ranking).", ""]
        lines += ["| metric | best value | tied at best | of those, hold | top picks (verdict) |"]
        lines += ["|---|---|---|---|---|"]
        for name in COMPARED:
            b = summ["best"].get(name)
            if b is None:
                continue
            picks = "; ".join(f"{t['grasp']} ({t['verdict']})" for t in b["top"])
            lines.append(
                f"| {NAMES[name]} | {_fmt(b['best_value'], 4)} | {b['tied_at_best']} | "
                f"{b['tied_holding']} | {picks} |"
            )
        e = summ.get("epsilon_top_quartile")
        if e:
            lines += [
                "",
                f"ε's top quartile (ε ≥ {_fmt(e['threshold_epsilon'], 4)}): {e['grasps']} "
                f"grasps, of which {e['not_holding']} do not hold the task: "
                f"{e['drops_weight']} drop the weight, {e['unstable_at_rest']} are unstable "
                f"at rest, {e['folds']} fold under a disturbance below the threshold."
                + (
                    " For example: "
                    + "; ".join(
                        f"{x['grasp']} (ε = {_fmt(x['epsilon_l1'])}, {x['verdict']})"
                        for x in e["examples"]
                    )
                    + "."
                    if e["examples"]
                    else ""
                ),
            ]
        lines.append("")
    sp = {key: results[key]["summary"].get("spread_over_gains", {}) for key, _ in families}
    lines += [
        "Why they disagree: ε and σmin(G) depend only on the contact geometry and μ, not on "
        "the gains. Largest change over the gains at a fixed geometry (Fig. 4: same α_Xc1; "
        "Allegro: same finger set): "
        + "; ".join(
            f"{key}: ε {_fmt(sp[key].get('epsilon_l1'), 2)}, "
            f"σmin {_fmt(sp[key].get('sigma_min_G'), 2)}, "
            f"worst α_max {_fmt(sp[key].get('worst_alpha'), 3)} N"
            for key, _ in families
        )
        + ". So the geometric metrics rank a grasp that is unstable at rest or drops the "
        "weight at a low gain exactly as high as the same contacts at a gain that holds; "
        "ΔEmin and the worst α_max come from the same compliant equilibrium model and rank "
        "the gains.",
        "",
    ]
    return "\n".join(lines)


def main(out: Path, quick: bool = False, jobs: int | None = None) -> int:
    """Run the study and write ``compare_metrics.md`` and ``compare_metrics.json`` in ``out``.

    Raises:
        InputError: ``out`` exists and is not a folder.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError("--out", f"{out} exists and is not a folder")
    settings = StudySettings.coarse() if quick else StudySettings()
    if jobs is not None:
        settings = StudySettings(**{**asdict(settings), "jobs": jobs})
    elif not quick:
        settings = StudySettings(**{**asdict(settings), "jobs": min(2, os.cpu_count() or 1)})
    results = run(settings)
    make_folder(out, "--out")
    atomic_write_text(
        out / "compare_metrics.json", json.dumps(json_value(results), indent=1) + "\n", "--out"
    )
    figures = _figures(results, out)
    text = render(results)
    if figures:
        text += (
            "\nMaps of ε and of the worst α_max on the Fig. 4 grid: "
            + ", ".join(f"`{name}`" for name in figures)
            + ".\n"
        )
    else:
        text += '\n(No figures: matplotlib is not installed, `pip install "pingrasp[plots]"`.)\n'
    atomic_write_text(out / "compare_metrics.md", text, "--out")
    print(text)
    print(f"written: {out / 'compare_metrics.md'}, {out / 'compare_metrics.json'}")
    return 0


def _figures(results: Mapping[str, Any], out: Path) -> list[str]:
    """The ε / worst-α_max maps of the Fig. 4 grid (none without matplotlib)."""
    try:
        from ..viz.quality_plots import metric_maps
    except ImportError:
        return []
    from .experiments import THRESHOLD

    names = []
    for key, what in (("fig4", "weight on"), ("fig4_no_weight", "no weight")):
        name = f"{key}_epsilon_alpha.png"
        metric_maps(
            results[key]["rows"],
            out / name,
            threshold=THRESHOLD,
            title=f"Fig. 4 grid, {what}: ε (geometry only) beside the worst α_max",
        )
        names.append(name)
    return names




__all__ = [
    "ALLEGRO_SETS",
    "COMPARED",
    "StudySettings",
    "allegro_grasp",
    "analyse_family",
    "main",
    "render",
    "run",
]
