"""Quality-metric columns of a sweep: the metrics of :mod:`pingrasp.quality` per point.

``sweep(..., metrics=NAMES)`` adds one column per name to every row (the same value in
every direction's row of a point). The classical metrics (:data:`pingrasp.quality.CLASSICAL`)
are computed once per grasp point by :func:`pingrasp.quality.evaluate`; ``worst_alpha`` is
the smallest ``alpha_max`` of the point's own rows (NaN when some direction was not
analysed, as :meth:`~pingrasp.design.sweep.SweepResult.worst`); ``min_energy`` (ΔEmin,
many solves) runs only when asked, with the sweep's method and options. A point whose
grasp cannot be built has None in every column.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

from .. import quality
from ..exceptions import DegenerateGraspError, InputError, SolverError, UnknownNameError
from ..io.sweep_store import SweepRow
from ..model.grasp import Grasp

__all__ = ["QualityColumns", "quality_columns"]


@dataclass(frozen=True)
class QualityColumns:
    """The metric columns a sweep asked for.

    Attributes:
        names: metric names, in :data:`pingrasp.quality.METRICS` order.
        edges: edges of each spatial polyhedral friction cone (ε, volumes).
        torque_scale: the length moments are divided by [m] (None: the object's
            bounding radius, :func:`pingrasp.quality.torque_scale_of`).
    """

    names: tuple[str, ...]
    edges: int = quality.DEFAULT_EDGES
    torque_scale: float | None = None

    def to_meta(self) -> dict[str, Any]:
        """JSON-able description (recorded in ``sweep.json`` and checked on resume)."""
        return {"names": list(self.names), "edges": self.edges, "torque_scale": self.torque_scale}


def quality_columns(
    metrics: Iterable[str] | None, edges: int, torque_scale: float | None
) -> QualityColumns | None:
    """Check the metric names and settings of a sweep; None when no metric is asked.

    Raises:
        UnknownNameError: a name not in :data:`pingrasp.quality.METRICS` (field ``metric``).
        InputError: bad edges or torque scale.
    """
    if metrics is None:
        return None
    asked = [metrics] if isinstance(metrics, str) else list(metrics)
    if not asked:
        return None
    for name in asked:
        if name not in quality.METRICS:
            raise UnknownNameError("metric", name, list(quality.METRICS), what="metric")
    edges = quality._check_edges(edges)
    if torque_scale is not None and not (
        isinstance(torque_scale, int | float)
        and not isinstance(torque_scale, bool)
        and math.isfinite(torque_scale)
        and torque_scale > 0
    ):
        raise InputError("torque_scale", f"expected a positive length [m], got {torque_scale!r}")
    names = tuple(n for n in quality.METRICS if n in asked)
    scale = None if torque_scale is None else float(torque_scale)
    return QualityColumns(names, edges, scale)


def with_metrics(
    rows: Sequence[SweepRow],
    grasp: Grasp | None,
    columns: QualityColumns,
    method: str,
    options: Mapping[str, Any],
) -> list[SweepRow]:
    """The point's rows with its metric columns (``grasp`` None: not built, all None)."""
    values: dict[str, float | bool | None] = dict.fromkeys(columns.names)
    if grasp is not None:
        classical = [n for n in columns.names if n in quality.CLASSICAL]
        if classical:
            try:
                values.update(
                    quality.evaluate(
                        grasp, classical, edges=columns.edges, torque_scale=columns.torque_scale
                    ).row()
                )
            except (DegenerateGraspError, InputError):
                pass  # a grasp the metrics cannot be computed for: None (as not built)
        if "min_energy" in columns.names:
            try:
                report = quality.evaluate(
                    grasp, ["min_energy"], method=method, options=dict(options)
                )
                values["min_energy"] = report.min_energy
            except (DegenerateGraspError, InputError, SolverError):
                pass
    if "worst_alpha" in columns.names:
        values["worst_alpha"] = min((r.alpha_max for r in rows), default=float("nan"))
        if any(math.isnan(r.alpha_max) for r in rows):
            values["worst_alpha"] = float("nan")
    cells = tuple((n, values[n]) for n in columns.names)
    return [replace(r, metrics=cells) for r in rows]
