"""Figures of a sweep over two parameters: the admissible sets ``S_d`` and ``S*``.

:func:`plot_admissible` draws, over two parameters of a :class:`~pingrasp.design.sweep.SweepResult`
(any names, any grasp), the unreachable points, the grasps that fail at rest, ``S*`` and
the boundary of each ``S_d``, like the paper's Fig. 4; :func:`plot_worst` the smallest
``α_max`` over the directions with the threshold contour (``∂S*``). A grid is drawn with
filled regions and contours (:func:`pingrasp.viz.plots.plot_admissible_sets`,
:func:`pingrasp.viz.plots.plot_alpha_map`); a sampled design (Sobol, Halton, random) as
scattered points, the boundaries by triangulation. :func:`save_figures` writes both.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..constants import FAILED_AT_REST
from ..design.sweep import SweepResult
from ..exceptions import InputError
from . import plots

try:
    from matplotlib.axes import Axes
    from matplotlib.lines import Line2D
    from matplotlib.tri import Triangulation
except ImportError as exc:  # pragma: no cover - depends on the environment
    raise ImportError(
        'pingrasp.viz.selection_plots needs matplotlib: pip install "pingrasp[plots]"'
    ) from exc

Array = NDArray[np.float64]

__all__ = ["plot_admissible", "plot_worst", "save_figures"]


def _two(result: SweepResult) -> None:
    if len(result.names) != 2:
        raise InputError(
            "result", f"a 2D figure needs a sweep over two parameters, got {list(result.names)}"
        )


def _labels(result: SweepResult) -> list[str]:
    return [plots.direction_label(d) for d in result.directions]


def _flat(result: SweepResult) -> tuple[Array, Array, NDArray[Any]]:
    vals = result.values().reshape(-1, 2)
    return vals[:, 0], vals[:, 1], result.modes().reshape(vals.shape[0], -1)


def plot_admissible(
    ax: Axes, result: SweepResult, threshold: float | None = None, title: str = ""
) -> None:
    """``S_d`` per direction and ``S*`` over the sweep's two parameters.

    Args:
        ax: the axes.
        result: a complete sweep over exactly two parameters.
        threshold: the threshold [N] (default: the sweep's).
        title: the title (default: the threshold).

    Raises:
        InputError: the sweep is not over two parameters.
    """
    _two(result)
    thr = result.threshold if threshold is None else float(threshold)
    adm = result.admissible(thr)
    modes = result.modes()
    labels = _labels(result)
    title = title or f"S_d and S* (α_max ≥ {thr:g} N)"
    if result.axes:
        plots.plot_admissible_sets(
            ax,
            np.asarray(result.axes[0], dtype=float),
            np.asarray(result.axes[1], dtype=float),
            adm,
            result.reachable(),
            np.any(modes == "unstable_at_rest", axis=-1),
            np.any(modes == "base_load_not_held", axis=-1),
            labels,
            thr,
            title=title,
            errors=np.any(result.errors(), axis=-1),
        )
    else:
        _scatter_sets(ax, result, thr, labels, title)
    ax.set_xlabel(result.names[0])
    ax.set_ylabel(result.names[1])


def _scatter_sets(ax: Axes, result: SweepResult, thr: float, labels: list[str], title: str) -> None:
    x, y, modes = _flat(result)
    adm = result.admissible(thr).reshape(x.size, -1)
    star = np.all(adm, axis=-1)
    unreach = np.any(modes == "unreachable", axis=-1)
    rest = np.any(np.isin(modes, FAILED_AT_REST), axis=-1)
    other = ~(star | unreach | rest)
    handles: list[Any] = []
    for mask, style, label in (
        (unreach, dict(marker="x", color="0.6"), "unreachable (IK)"),
        (rest, dict(marker="o", color="#e8a09a"), "fails at rest"),
        (other, dict(marker="o", color="0.35", mfc="none"), "holds, not all directions"),
        (star, dict(marker="o", color="#3c9a3c"), f"S* (all {adm.shape[-1]})"),
    ):
        if np.any(mask):
            ax.plot(x[mask], y[mask], ls="none", ms=4, **style)  # type: ignore[arg-type]
            handles.append(Line2D([], [], ls="none", label=label, **style))  # type: ignore[arg-type]
    alpha = result.alpha().reshape(x.size, -1)
    ok = ~np.any(np.isnan(alpha), axis=-1)
    if ok.sum() >= 3:
        tri = Triangulation(x[ok], y[ok])
        for k, label in enumerate(labels):
            # the level set α_max(d) = threshold of the interpolated α_max (0 where the
            # grasp fails at rest): smoother than the 0/1 indicator on scattered points
            z = np.minimum(alpha[ok, k], 10.0 * max(thr, 1e-3)) - thr
            if np.any(adm[ok, k]) and not np.all(adm[ok, k]):
                colour = plots.DIRECTION_COLOURS[k % len(plots.DIRECTION_COLOURS)]
                ax.tricontour(tri, z, levels=[0.0], colors=[colour], linewidths=1.2)
                handles.append(Line2D([], [], color=colour, label=f"∂S_d{k + 1}: {label}"))
    ax.set_title(title, fontsize=10)
    ax.legend(handles=handles, fontsize=7, loc="upper right", framealpha=0.9)


def plot_worst(ax: Axes, result: SweepResult, threshold: float | None = None) -> None:
    """The smallest ``α_max`` over the directions, with the threshold contour (``∂S*``).

    Args:
        ax: the axes.
        result: a complete sweep over exactly two parameters.
        threshold: the contour level [N] (default: the sweep's threshold).

    Raises:
        InputError: the sweep is not over two parameters.
    """
    _two(result)
    thr = result.threshold if threshold is None else float(threshold)
    worst = result.worst()
    title = f"min over directions of α_max; white: {thr:g} N (∂S*)"
    if result.axes:
        plots.plot_alpha_map(
            ax,
            np.asarray(result.axes[0], dtype=float),
            np.asarray(result.axes[1], dtype=float),
            worst,
            thr,
            title=title,
        )
    else:
        x, y, _ = _flat(result)
        z = worst.ravel()
        ok = np.isfinite(z)
        ax.set_facecolor("0.92")
        sc = ax.scatter(x[ok], y[ok], c=z[ok], s=14, cmap="viridis", vmin=0.0)
        ax.plot(x[~ok], y[~ok], "x", color="0.6", ms=4, ls="none")
        fig = ax.get_figure()
        if fig is not None:
            fig.colorbar(sc, ax=ax, label="min over directions of α_max [N]")
        if ok.sum() >= 3 and np.nanmin(z[ok]) < thr < np.nanmax(z[ok]):
            ax.tricontour(x[ok], y[ok], z[ok], levels=[thr], colors=["k"], linewidths=1.5)
        ax.set_title(title, fontsize=10)
    ax.set_xlabel(result.names[0])
    ax.set_ylabel(result.names[1])


def save_figures(result: SweepResult, folder: str | Path) -> list[Path]:
    """Write ``admissible.png`` and ``worst_alpha.png`` into ``folder``.

    Raises:
        InputError: the sweep is not over two parameters.
    """
    _two(result)
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    fig = plots.new_figure(7.2, 5.8)
    plot_admissible(fig.subplots(), result)
    paths = [plots.save(fig, out / "admissible.png")]
    fig = plots.new_figure(7.2, 5.2)
    plot_worst(fig.subplots(), result)
    paths.append(plots.save(fig, out / "worst_alpha.png"))
    return paths
