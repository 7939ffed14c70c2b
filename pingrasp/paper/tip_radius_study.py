"""How the tip radius changes the paper grasp's limit: α_max against r, rolling tips.

The paper's grasp (kp = 5 N·m/rad, μ = 1, φ₀ = 5 N, rigid tips) with fingertip spheres of
radius r in [0, 10] mm, in both tip geometries of docs/model.md ("Rolling fingertips"):
``"centre"`` (the same tip centres, the disc shrunk to 0.1 − r) and ``"surface"`` (the same
joints and disc, the spheres' centres moved r outward), rolling (the exact model) and, for
comparison, with the contact kept at a fixed material point of the tip. With and without
the 1 kg weight. :func:`tip_radius_study` returns the table; :func:`render_markdown`
writes it as a short report section (a section of ``pingrasp paper``'s report).
:func:`soft_finger_rows` is the soft-finger counterpart on a 3D grasp (the shipped
Allegro example; exact model, point contacts against soft pads). Run it as

    python -m pingrasp.paper.tip_radius_study [--quick]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import PinGraspError
from ..model.fingers import FingerSpec
from ..model.grasp import Grasp, TipGeometry
from ..model.hand import Hand
from ..model.objects import Disc, Pose
from ..stability import max_disturbance
from ..stability.linear import solve_linear
from .casestudy import GRAVITY, PAPER_CENTRE, PAPER_FINGERS, PAPER_MASS, PAPER_Q, PAPER_RADIUS

#: Tip radii of the study [m] (0 to 10 mm).
RADII = tuple(float(r) for r in np.array([0.0, 0.1, 0.3, 1.0, 2.0, 3.0, 5.0, 7.0, 10.0]) * 1e-3)
#: Fewer radii for a quick run [m].
QUICK_RADII = (0.0, 1e-3, 5e-3, 1e-2)
#: The load direction of the study: (−1, −1)/√2, the paper's first task direction.
DIRECTION = np.array([-1.0, -1.0, 0.0, 0.0, 0.0, 0.0]) / np.sqrt(2.0)


@dataclass(frozen=True)
class TipRadiusRow:
    """One grasp of the study.

    Attributes:
        radius: tip radius [m].
        geometry: ``"centre"`` or ``"surface"``.
        weight: the 1 kg weight acts (gravity −y).
        rolling: the tips roll (False: fixed contact points on the tips).
        alpha_max: the limit along :data:`DIRECTION` [N] (None: the grasp failed to build).
        mode: how it ends (``slip``, ``instability``, ...) or the error.
    """

    radius: float
    geometry: str
    weight: bool
    rolling: bool
    alpha_max: float | None
    mode: str


def paper_grasp_with_tips(
    radius: float, geometry: TipGeometry = "centre", *, rolling: bool = True, weight: bool = True
) -> Grasp:
    """The paper's grasp with fingertip spheres of radius ``radius`` [m].

    Args:
        radius: tip radius [m] (0: point tips, the paper's grasp).
        geometry: ``"centre"``: same tip centres, disc radius 0.1 − r; ``"surface"``: same
            joints and disc, the spheres' centres r outward along the normals.
        rolling: the tips roll (default) or keep fixed contact points.
        weight: include the 1 kg weight.
    """
    hand = Hand.load(
        "planar_two_finger", fingers=[FingerSpec(f, tip_radius=radius) for f in PAPER_FINGERS]
    )
    disc = Disc(PAPER_RADIUS - radius if geometry == "centre" else PAPER_RADIUS)
    return Grasp.from_configuration(
        hand,
        PAPER_Q,
        disc,
        Pose(PAPER_CENTRE, np.eye(3)),
        PAPER_FINGERS,
        gains=5.0,
        mu=1.0,
        preload=[[0.0, 5.0], [0.0, 5.0]],
        mass=PAPER_MASS,
        gravity=[0.0, -GRAVITY, 0.0] if weight else None,
        tip_geometry=geometry,
        rolling=rolling,
        name=f"paper, tips r = {radius * 1e3:g} mm ({geometry})",
    )


def tip_radius_study(radii: Sequence[float] = RADII) -> list[TipRadiusRow]:
    """α_max along (−1, −1)/√2 of the paper grasp for each radius, geometry, weight, model.

    Args:
        radii: tip radii [m].

    Returns:
        One row per (radius, geometry, weight, rolling), in that nesting order.
    """
    return [study_row(*case) for case in study_cases(radii)]


def study_cases(radii: Sequence[float]) -> list[tuple[float, TipGeometry, bool, bool]]:
    """The (radius, geometry, weight, rolling) of every row of :func:`tip_radius_study`."""
    geometries: tuple[TipGeometry, ...] = ("centre", "surface")
    return [
        (float(radius), geometry, weight, rolling)
        for weight in (True, False)
        for geometry in geometries
        for radius in radii
        for rolling in (True, False)
    ]


def study_row(radius: float, geometry: TipGeometry, weight: bool, rolling: bool) -> TipRadiusRow:
    """One row of :func:`tip_radius_study` (``pingrasp paper`` runs each on its pool)."""
    try:
        grasp = paper_grasp_with_tips(radius, geometry, rolling=rolling, weight=weight)
        res = max_disturbance(grasp, DIRECTION)
        alpha, mode = float(res.alpha_max), str(res.mode)
    except PinGraspError as exc:  # reported, not hidden
        alpha, mode = None, f"error: {exc}"
    return TipRadiusRow(radius, geometry, weight, rolling, alpha, mode)


def render_markdown(rows: Sequence[TipRadiusRow]) -> str:
    """The study as a Markdown section (one table per weight case)."""
    lines = [
        "## α_max against the fingertip radius (rolling tips)",
        "",
        "The paper's grasp along (−1, −1)/√2 with fingertip spheres of radius r, rigid "
        "tips, kp = 5 N·m/rad. *centre*: the same tip centres, the disc shrunk to 0.1 − r; "
        "*surface*: the same joints and disc, the spheres' centres r outward. *rolling*: "
        "the exact model (docs/model.md, Rolling fingertips); *fixed*: the contact kept at "
        "a material point of the tip (the model before rolling). α_max [N] and how it ends.",
        "",
    ]
    for weight in (True, False):
        lines += [
            f"### {'With' if weight else 'Without'} the 1 kg weight",
            "",
            "| r [mm] | centre, rolling | centre, fixed | surface, rolling | surface, fixed |",
            "|---|---|---|---|---|",
        ]
        radii = sorted({r.radius for r in rows if r.weight == weight})
        for radius in radii:
            cells = []
            for geometry in ("centre", "surface"):
                for rolling in (True, False):
                    row = next(
                        x
                        for x in rows
                        if x.weight == weight
                        and x.radius == radius
                        and x.geometry == geometry
                        and x.rolling == rolling
                    )
                    cells.append(
                        f"{row.alpha_max:.4f} ({row.mode})"
                        if row.alpha_max is not None
                        else row.mode
                    )
            lines.append(f"| {radius * 1e3:g} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def as_dicts(rows: Sequence[TipRadiusRow]) -> list[dict[str, Any]]:
    """The rows as JSON-ready dicts."""
    return [dict(vars(r)) for r in rows]


#: The soft-finger study's directions (f, m): the weight's axis both ways, a side force,
#: and moments about the vertical and a horizontal axis [unit].
SOFT_DIRECTIONS = (
    (1.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    (0.0, 0.0, 1.0, 0.0, 0.0, 0.0),
    (0.0, 0.0, -1.0, 0.0, 0.0, 0.0),
    (0.0, 0.0, 0.0, 1.0, 0.0, 0.0),
    (0.0, 0.0, 0.0, 0.0, 0.0, 1.0),
)
#: Torsional compliances of the soft pads [rad/(N·m)] (quick run: the middle one), and
#: their torsional friction coefficient γ [m] (a 5 mm pad).
SOFT_COMPLIANCES = (10.0, 1.0, 0.1)
SOFT_GAMMA = 5e-3


@dataclass(frozen=True)
class SoftFingerRow:
    """One direction and contact model of the soft-finger study.

    Attributes:
        direction: unit world wrench direction (f, m), shape (6,) as a list.
        model: ``"point"`` (fixed contact points) or ``"soft"``.
        torsional_compliance: c_τ [rad/(N·m)] (None for point contacts).
        alpha_max: exact limit [N or N·m] (None: the solve failed).
        mode: how it ends, or the error.
        alpha_linear: the linear model's limit, for comparison [N or N·m].
    """

    direction: list[float]
    model: str
    torsional_compliance: float | None
    alpha_max: float | None
    mode: str
    alpha_linear: float | None


def soft_finger_rows(
    grasp: Grasp,
    directions: ArrayLike = SOFT_DIRECTIONS,
    gamma: float = SOFT_GAMMA,
    compliances: Sequence[float] = SOFT_COMPLIANCES,
) -> list[SoftFingerRow]:
    """The soft-finger counterpart of the study: exact α_max, point against soft pads.

    The grasp's contacts are kept at fixed material points (soft pads do not roll,
    docs/model.md "Soft-finger contacts"); the point column is that grasp, the soft ones
    the same grasp with every contact a soft pad of torsional friction ``gamma`` and each
    compliance, the same preload (no pad moments at rest). Exact model
    (:func:`pingrasp.stability.max_disturbance`), linear model beside it.

    Args:
        grasp: a spatial grasp.
        directions: unit world wrench directions (f, m), shape (k, 6).
        gamma: γ [m].
        compliances: c_τ [rad/(N·m)].
    """
    fixed = grasp.replace(contacts=[dataclasses.replace(c, rolling=False) for c in grasp.contacts])
    variants: list[tuple[str, float | None, Grasp]] = [("point", None, fixed)]
    for ctau in compliances:
        pads = [
            dataclasses.replace(
                c, model="soft", torsional_friction=gamma, torsional_compliance=float(ctau)
            )
            for c in fixed.contacts
        ]
        variants.append(("soft", float(ctau), fixed.replace(contacts=pads)))
    rows = []
    for d in np.atleast_2d(np.asarray(directions, dtype=float)):
        unit = d / np.linalg.norm(d)
        for model, c_tau, g in variants:
            alpha: float | None
            try:
                res = max_disturbance(g, unit)
                alpha, mode = res.alpha_max, str(res.mode)
            except PinGraspError as exc:
                alpha, mode = None, f"error: {exc}"
            try:
                lin: float | None = solve_linear(g, unit).alpha_max
            except PinGraspError:
                lin = None
            rows.append(SoftFingerRow(unit.tolist(), model, c_tau, alpha, mode, lin))
    return rows


def render_soft_markdown(rows: Sequence[SoftFingerRow], name: str, gamma: float) -> str:
    """The soft-finger rows as a Markdown section (one line per direction)."""
    ctaus = list(dict.fromkeys(r.torsional_compliance for r in rows if r.model == "soft"))
    head = " | ".join(f"soft, c_τ = {c:g}" for c in ctaus)
    lines = [
        "### Soft-finger contacts (3D)",
        "",
        f"Exact α_max [N, N·m] of {name!r} with its contacts at fixed points, point contacts "
        f"against soft pads (γ = {gamma * 1e3:g} mm, torsional compliance c_τ [rad/(N·m)], "
        'elliptic coupled cone; docs/model.md, "Soft-finger contacts"); the limit mode, '
        "then the linear model's α_max in parentheses.",
        "",
        f"| direction (f, m) | point | {head} |",
        "|---" * (2 + len(ctaus)) + "|",
    ]

    def cell(r: SoftFingerRow) -> str:
        lin = "-" if r.alpha_linear is None else f"{r.alpha_linear:.4f}"
        if r.alpha_max is None:
            return f"failed ({lin})"
        return f"{r.alpha_max:.4f} {r.mode} ({lin})"

    by_dir: dict[tuple[float, ...], list[SoftFingerRow]] = {}
    for r in rows:
        by_dir.setdefault(tuple(r.direction), []).append(r)
    for d, group in by_dir.items():
        label = "(" + ", ".join(f"{x:g}" for x in d) + ")"
        lines.append(f"| {label} | " + " | ".join(cell(r) for r in group) + " |")
    return "\n".join(lines) + "\n"


def soft_finger_study(
    grasp: Grasp,
    directions: ArrayLike,
    torsion_mu: float = SOFT_GAMMA,
    torsion_compliances: tuple[float, ...] = SOFT_COMPLIANCES,
) -> str:
    """:func:`soft_finger_rows` rendered by :func:`render_soft_markdown`.

    Args:
        grasp: a spatial grasp.
        directions: unit world wrench directions (f, m), shape (k, 6).
        torsion_mu: γ [m].
        torsion_compliances: the pads' torsional compliances c_τ [rad/(N·m)].
    """
    rows = soft_finger_rows(grasp, directions, torsion_mu, torsion_compliances)
    return render_soft_markdown(rows, grasp.name, torsion_mu)


def soft_finger_as_dicts(rows: Sequence[SoftFingerRow]) -> list[dict[str, Any]]:
    """The rows as JSON-friendly dicts (``SoftFingerRow(**d)`` rebuilds them)."""
    return [dataclasses.asdict(r) for r in rows]


#: The 3D grasp of the soft-finger study: the shipped Allegro example.
SOFT_EXAMPLE = "allegro_sphere"


def soft_finger_section(quick: bool = False) -> dict[str, Any]:
    """The soft-finger study of :data:`SOFT_EXAMPLE` as results.json data.

    Args:
        quick: only c_τ = 1 rad/(N·m) and the first three directions.
    """
    from ..io.grasp_reader import load_grasp  # (io is above paper's model imports)

    grasp = load_grasp(SOFT_EXAMPLE)
    dirs = SOFT_DIRECTIONS[:3] if quick else SOFT_DIRECTIONS
    ctaus = (1.0,) if quick else SOFT_COMPLIANCES
    rows = soft_finger_rows(grasp, dirs, SOFT_GAMMA, ctaus)
    return {"grasp": grasp.name, "gamma": SOFT_GAMMA, "rows": soft_finger_as_dicts(rows)}


def render_soft_section(data: dict[str, Any]) -> str:
    """:func:`render_soft_markdown` of :func:`soft_finger_section`'s data."""
    rows = [SoftFingerRow(**r) for r in data["rows"]]
    return render_soft_markdown(rows, str(data["grasp"]), float(data["gamma"]))


def main(argv: Sequence[str] | None = None) -> int:
    """Print the study as Markdown (``--quick``: four radii; ``--soft``: the 3D soft pads)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="radii 0, 1, 5, 10 mm only")
    parser.add_argument(
        "--soft", action="store_true", help="only the soft-finger study of the Allegro example"
    )
    args = parser.parse_args(argv)
    if args.soft:
        sys.stdout.write(render_soft_section(soft_finger_section(args.quick)))
        return 0
    sys.stdout.write(render_markdown(tip_radius_study(QUICK_RADII if args.quick else RADII)))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
