"""Maps of a grasp metric beside the worst α_max over a two-parameter grid (matplotlib).

:func:`metric_maps` draws, side by side, a classical metric (default Ferrari–Canny ε) and the
worst α_max of the same grasps over a grid of two parameters (the Fig. 4 grid: kp and the
contact angle), with the unreachable points blank, the grasps that fail at rest marked, and
the task threshold as a contour on the α_max map.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

try:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
except ImportError as exc:  # pragma: no cover - depends on the environment
    raise ImportError(
        'pingrasp.viz.quality_plots needs matplotlib: pip install "pingrasp[plots]"'
    ) from exc

#: Modes that mean the grasp fails with no disturbance.
FAIL_AT_REST = ("unstable_at_rest", "base_load_not_held")
_LABELS = {
    "kp": "kp [N·m/rad]",
    "contact_angle": "α_Xc1 [rad]",
    "epsilon_l1": "Ferrari–Canny ε (L1)",
    "sigma_min_G": "σmin(G)",
    "min_energy": "ΔEmin [J]",
    "worst_alpha": "worst α_max [N]",
}


def metric_maps(
    rows: Sequence[Mapping[str, Any]],
    path: str | Path,
    *,
    x: str = "contact_angle",
    y: str = "kp",
    metric: str = "epsilon_l1",
    threshold: float | None = None,
    title: str = "",
) -> Path:
    """Write a PNG with the map of ``metric`` and the map of the worst α_max side by side.

    Args:
        rows: one dict per grid point with ``x``, ``y``, ``status`` (``"ok"`` when analysed),
            ``metric``, ``worst_alpha`` and ``worst_mode`` (the rows of
            :mod:`pingrasp.paper.compare_metrics`).
        path: the PNG file to write.
        x: the parameter along the horizontal axis.
        y: the parameter along the vertical axis.
        metric: the metric of the left panel.
        threshold: the task threshold [N], drawn as a contour on the α_max map.
        title: the figure's title.

    Returns:
        The path written.
    """
    xs = np.unique([float(r[x]) for r in rows])
    ys = np.unique([float(r[y]) for r in rows])
    grids = {k: np.full((ys.size, xs.size), np.nan) for k in (metric, "worst_alpha")}
    rest = np.zeros((ys.size, xs.size), dtype=bool)
    for r in rows:
        i, j = int(np.searchsorted(ys, float(r[y]))), int(np.searchsorted(xs, float(r[x])))
        if r.get("status") != "ok":
            continue
        for k in grids:
            v = r.get(k)
            grids[k][i, j] = np.nan if v is None else float(v)
        rest[i, j] = r.get("worst_mode") in FAIL_AT_REST
    fig = Figure(figsize=(12, 4.4))
    FigureCanvasAgg(fig)
    fig.subplots_adjust(wspace=0.45)
    for panel, (name, grid) in enumerate(grids.items()):
        ax = fig.add_subplot(1, 2, panel + 1)
        mesh = ax.pcolormesh(xs, ys, grid, shading="nearest", cmap="viridis")
        fig.colorbar(mesh, ax=ax, label=_LABELS.get(name, name))
        ii, jj = np.nonzero(rest)
        if ii.size:
            ax.plot(xs[jj], ys[ii], "x", color="tab:red", ms=4, label="fails at rest")
            ax.legend(loc="upper right", fontsize=7)
        if name == "worst_alpha" and threshold is not None and np.any(np.isfinite(grid)):
            finite = np.where(np.isfinite(grid), grid, 0.0)
            if finite.max() > threshold > finite.min():
                ax.contour(xs, ys, finite, levels=[threshold], colors="white", linewidths=1.2)
        ax.set_xlabel(_LABELS.get(x, x))
        ax.set_ylabel(_LABELS.get(y, y))
        ax.set_title(_LABELS.get(name, name) + " (blank: unreachable)", fontsize=9)
    if title:
        fig.suptitle(title, fontsize=10)
    out = Path(path)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    return out


#: The ε columns a sweep's map shows, in order of preference.
EPSILONS = ("epsilon_l1", "epsilon_linf")


def sweep_metric_maps(
    result: Any, path: str | Path, *, metric: str | None = None, title: str = ""
) -> Path | None:
    """:func:`metric_maps` of a two-parameter grid sweep with a metric column.

    The left panel is ``metric`` (default: the sweep's first ε column of :data:`EPSILONS`),
    the right one the worst α_max of the sweep's own rows, with the sweep's threshold.

    Args:
        result: a :class:`~pingrasp.design.sweep.SweepResult` over a grid of two parameters
            (``sweep(..., metrics=...)``).
        path: the PNG file to write.
        metric: the metric column of the left panel.
        title: the figure's title.

    Returns:
        The path written, or None when the sweep is not a two-parameter grid or has no
        such metric column.
    """
    if metric is None:
        metric = next((m for m in EPSILONS if m in result.metrics), None)
    if metric is None or metric not in result.metrics:
        return None
    if len(result.names) != 2 or len(result.axes) != 2 or not result.complete:
        return None
    k = max(result.n_directions, 1)
    values = result.metric(metric).ravel()
    worst = result.worst().ravel()
    alpha = result.alpha().reshape(-1, k)
    modes = result.modes().reshape(-1, k)
    rows: list[dict[str, Any]] = []
    for i in range(values.size):
        params = result.rows[i * k].param_dict
        built = not np.any(np.isin(modes[i], ("unreachable", "invalid_grasp")))
        j = int(np.nanargmin(alpha[i])) if np.any(np.isfinite(alpha[i])) else 0
        rows.append(
            {
                result.names[0]: float(params[result.names[0]]),
                result.names[1]: float(params[result.names[1]]),
                "status": "ok" if built else str(modes[i][0]),
                metric: None if not np.isfinite(values[i]) else float(values[i]),
                "worst_alpha": None if not np.isfinite(worst[i]) else float(worst[i]),
                "worst_mode": str(modes[i][j]),
            }
        )
    return metric_maps(
        rows,
        path,
        x=result.names[0],
        y=result.names[1],
        metric=metric,
        threshold=result.threshold,
        title=title,
    )
