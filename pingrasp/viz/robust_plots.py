"""Figures of a robustness analysis (issue 18): α_max distributions, probability maps.

:func:`plot_distributions` draws, per direction of a
:class:`~pingrasp.design.robust.RobustnessResult`, the histogram of the sampled α_max with
the threshold, the nominal α_max and the first-order normal density
``N(α₀ + g·(E p − p₀), Σ g_i² Var p_i)`` when the nominal grasp is differentiable;
:func:`plot_probability_map` the probability that every direction holds over a grid of two
design parameters (:class:`~pingrasp.design.robust.RobustMap`), with the 0.5 and 0.9
contours. :func:`save_robust_figures` writes them.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..design.robust import RobustMap, RobustnessResult
from . import plots

try:
    from matplotlib.figure import Figure
except ImportError as exc:  # pragma: no cover - depends on the environment
    raise ImportError(
        'pingrasp.viz.robust_plots needs matplotlib: pip install "pingrasp[plots]"'
    ) from exc

__all__ = ["plot_distributions", "plot_probability_map", "save_robust_figures"]


def plot_distributions(result: RobustnessResult) -> Figure:
    """One panel per direction: the sampled α_max histogram (density) [N]."""
    k = len(result.directions)
    cols = min(k, 3)
    rows = math.ceil(k / cols)
    fig = plots.new_figure(4.2 * cols, 3.2 * rows)
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    for ax, d in zip(axes, result.directions, strict=False):
        alpha = d.alpha
        spread = float(np.ptp(alpha))
        bins = 1 if spread == 0 else min(40, max(8, int(math.sqrt(alpha.size))))
        ax.hist(alpha, bins=bins, density=spread > 0, color="tab:blue", alpha=0.6, label="sampled")
        ax.axvline(
            result.threshold, color="tab:red", ls="--", label=f"threshold {result.threshold:g} N"
        )
        fo = d.first_order
        if fo is not None:
            ax.axvline(fo.alpha_nominal, color="k", lw=1, label=f"nominal {fo.alpha_nominal:.3g} N")
            if fo.std > 0 and spread > 0:
                x = np.linspace(float(alpha.min()), float(alpha.max()), 200)
                pdf = np.exp(-0.5 * ((x - fo.mean) / fo.std) ** 2) / (
                    fo.std * math.sqrt(2 * math.pi)
                )
                ax.plot(x, pdf, color="tab:orange", label="first order")
        lo, hi = d.interval
        ax.set_title(
            f"{plots.direction_label(d.direction)}: P = {d.probability:.3f} [{lo:.3f}, {hi:.3f}]",
            fontsize=9,
        )
        ax.set_xlabel("alpha_max [N]")
        ax.legend(fontsize=7)
    for ax in axes[k:]:
        ax.set_visible(False)
    return fig


def plot_probability_map(result: RobustMap) -> Figure:
    """P(every direction holds the threshold) over the two design parameters."""
    fig = plots.new_figure(6.4, 5.0)
    ax = fig.subplots()
    x, y = result.axes
    prob = result.probability_all
    mesh: Any
    if x.size > 1 and y.size > 1:
        mesh = ax.pcolormesh(x, y, prob.T, shading="nearest", vmin=0.0, vmax=1.0, cmap="viridis")
        levels = [lv for lv in (0.5, 0.9) if prob.min() < lv < prob.max()]
        if levels:
            cs = ax.contour(x, y, prob.T, levels=levels, colors="w", linewidths=1)
            ax.clabel(cs, fmt="%.1f", fontsize=8)
    else:
        xx, yy = np.meshgrid(x, y, indexing="ij")
        mesh = ax.scatter(
            xx.ravel(), yy.ravel(), c=prob.ravel(), vmin=0.0, vmax=1.0, cmap="viridis"
        )
    fig.colorbar(mesh, ax=ax, label=f"P(alpha_max >= {result.threshold:g} N, all directions)")
    ax.set_xlabel(result.names[0])
    ax.set_ylabel(result.names[1])
    return fig


def save_robust_figures(
    result: RobustnessResult | None, robust_map: RobustMap | None, folder: str | Path
) -> list[Path]:
    """Write ``alpha_distributions.png`` and/or ``probability_map.png`` into ``folder``."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    if result is not None:
        paths.append(plots.save(plot_distributions(result), out / "alpha_distributions.png"))
    if robust_map is not None:
        paths.append(plots.save(plot_probability_map(robust_map), out / "probability_map.png"))
    return paths
