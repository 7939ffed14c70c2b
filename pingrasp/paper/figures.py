"""The paper reproduction's figures (Fig. 4, 5, 6, sensitivity) drawn from computed results.

:func:`make_figures` writes the PNG files of ``pingrasp paper`` from the sweeps of
:func:`pingrasp.paper.experiments.run`; it computes nothing (matplotlib, lazily imported
through :mod:`pingrasp.viz.plots`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..design.sweep import SweepResult
from ..design.task import PROFILES, Task
from ..exceptions import IKError
from . import casestudy as cs
from .experiments import (
    FIG4_PANELS,
    METHOD_NAMES,
    METHODS,
    THRESHOLD,
    build_paper_grasp,
    shared_hand,
)
from .report import ring_file, ring_note

Array = NDArray[np.float64]


# ---------------------------------------------------------------------- figures
def make_figures(
    results: Mapping[str, Any],
    sweeps: Mapping[str, Any],
    out: Path,
    executor: Executor | None = None,
) -> list[str]:
    """Draw every figure into ``out``; returns the file names.

    Args:
        results: the results of :func:`pingrasp.paper.experiments.run`.
        sweeps: its sweeps.
        out: the output folder.
        executor: draw the figures on this pool, one job per figure (default: here, one
            after another). The files are the same.
    """
    labels = results["table_I"]["labels"]
    jobs: list[tuple[Callable[..., list[str]], tuple[Any, ...]]] = [
        (_fig4_figures, (labels, sweeps["fig4"], out)),
    ]
    jobs += [
        (_ring_figure, (entry_eq, entry_inc, out))
        for entry_eq, entry_inc in zip(
            results["rings"]["equilibrium"], results["rings"]["incremental"], strict=True
        )
    ]
    jobs += [
        (_trajectory_figure, (results["settings"], results["table_II"], out)),
        (_sensitivity_figure, (labels, results["sensitivity"], results["table_I"], out)),
    ]
    if executor is None:
        names = [fn(*args) for fn, args in jobs]
    else:
        futures = [executor.submit(fn, *args) for fn, args in jobs]
        names = [f.result() for f in futures]
    return [name for group in names for name in group]


def _fig4_figures(labels: list[str], fig4: Mapping[str, SweepResult], out: Path) -> list[str]:
    """Fig. 4: admissible sets and the smallest α_max (two files)."""
    from ..viz import plots

    files: list[str] = []

    # Fig. 4: admissible sets and the smallest α_max
    n = len(FIG4_PANELS)
    fig = plots.new_figure(6.6 * n, 5.6)
    axes = fig.subplots(1, n)
    fig2 = plots.new_figure(6.6 * n, 4.8)
    axes2 = fig2.subplots(1, n)
    for ax, ax2, (key, method, _, title) in zip(axes, axes2, FIG4_PANELS, strict=True):
        res: SweepResult = fig4[key]
        kp, ang = res.axes
        extra = ""
        if method == "incremental":
            extra = f", δα = {res.options['step']:g} N"
        modes = res.modes()
        plots.plot_admissible_sets(
            ax,
            kp,
            ang,
            res.admissible(),
            res.reachable(),
            np.any(modes == "unstable_at_rest", axis=-1),
            np.any(modes == "base_load_not_held", axis=-1),
            labels,
            THRESHOLD,
            title=f"{title}{extra}\nS_dk and S* (α_max ≥ {THRESHOLD:g} N)",
            errors=np.any(res.errors(), axis=-1),
        )
        plots.plot_alpha_map(
            ax2,
            kp,
            ang,
            np.min(res.alpha(), axis=-1),
            THRESHOLD,
            title=f"{title}{extra}\nmin over directions of α_max; white: {THRESHOLD:g} N",
            colour_label="min over directions of α_max [N]"
            + (
                f" (search stopped at {res.options['alpha_limit']:g} N)"
                if "alpha_limit" in res.options
                else ""
            ),
        )
    fig.subplots_adjust(wspace=0.25)
    fig2.subplots_adjust(wspace=0.45)
    files.append(plots.save(fig, out / "fig4_admissible_sets.png").name)
    files.append(plots.save(fig2, out / "fig4_alpha_min.png").name)
    return files


def _ring_figure(
    entry_eq: Mapping[str, Any], entry_inc: Mapping[str, Any], out: Path
) -> list[str]:
    """Fig. 5/6: tolerated forces and P_move of one grasp, both methods (one file)."""
    from ..viz import plots

    files: list[str] = []
    hand = shared_hand()
    kp, angle = entry_eq["kp"], entry_eq["contact_angle"]
    name = ring_file(kp, angle)
    fig = plots.new_figure(12, 11.5)
    grid = fig.add_gridspec(2, 2, hspace=0.35)
    try:
        grasp = build_paper_grasp({"kp": kp, "contact_angle": angle})
    except IKError:
        grasp = None
    for col, entry in enumerate((entry_eq, entry_inc)):
        method = METHODS[col]
        ax = fig.add_subplot(grid[0, col], projection="polar")
        note = ring_note(entry, method)
        plots.plot_tolerated_forces(
            ax,
            entry["theta"],
            entry["alpha"],
            np.asarray(entry["theta"])[entry["task_index"]],
            entry["task_alpha"],
            THRESHOLD,
            note=note,
            title=f"(a) {METHOD_NAMES[method]}: maximum tolerated force [N]",
        )
        ax_b = fig.add_subplot(grid[1, col])
        if grasp is not None:
            held = not (entry["unstable_at_rest"] or entry["weight_not_held"])
            plots.plot_equilibrium_region(
                ax_b,
                hand,
                grasp.q,
                grasp.pose.position,
                cs.PAPER_RADIUS,
                grasp.contact_points(),
                ["C1", "C2"],
                entry["positions"] if held else None,
                entry["reference"],
                note=note,
                title=f"(b) {METHOD_NAMES[method]}: equilibrium region P_move",
            )
    fig.suptitle(
        f"kp = {kp:g} N·m/rad, α_Xc1 = {angle:.4g} rad, "
        f"weight {cs.PAPER_MASS:g} kg (base load)",
        fontsize=11,
    )
    files.append(plots.save(fig, out / name).name)
    return files


def _trajectory_figure(
    settings: Mapping[str, Any], table_two: Mapping[str, Any], out: Path
) -> list[str]:
    """The time-scaled task within the exact model's limits (one file)."""
    from ..viz import plots

    files: list[str] = []
    task = Task.paper(settings["task_lengths"])
    limits = np.asarray(table_two["ours"]["equilibrium"]["weight"])
    safety = settings["safety"]
    fig = plots.new_figure(13, 6.5)
    axes = fig.subplots(2, 2, sharex="col")
    for col, (profile, colour) in enumerate(zip(PROFILES, ("tab:blue", "tab:orange"), strict=True)):
        traj = task.time_scale(limits, profile, safety)
        plots.plot_trajectory(
            (axes[0, col], axes[1, col]),
            traj.sample(1500),
            traj.waypoint_times,
            task.names,
            label=f"{profile}, T = {traj.duration:.3g} s",
            colour=colour,
        )
        axes[0, col].legend(fontsize=8, loc="upper right")
        axes[1, col].legend(fontsize=7, loc="upper right")
        axes[0, col].set_title(f"{profile} profile, safety {safety:g}", fontsize=10, pad=14)
    fig.suptitle("time-scaled task within the exact model's limits (with the weight)", fontsize=11)
    files.append(plots.save(fig, out / "trajectory.png").name)
    return files


def _sensitivity_figure(
    labels: list[str],
    sensitivity: Mapping[str, Any],
    table_one: Mapping[str, Any],
    out: Path,
) -> list[str]:
    """α_max against the fingertip compliance, both methods, weight off and on (one file)."""
    from ..viz import plots

    files: list[str] = []
    fig = plots.new_figure(12, 9)
    axes = fig.subplots(2, 2)
    for i, method in enumerate(METHODS):
        sens = sensitivity[method]
        alpha = np.asarray(sens["alpha"], dtype=float)
        for j, weight in enumerate((False, True)):
            plots.plot_sensitivity(
                axes[i, j],
                sens["compliance_mm"],
                alpha[:, j, :],
                labels,
                title=f"{METHOD_NAMES[method]}, {'with' if weight else 'without'} the weight "
                "(mirror directions coincide)",
                paper=table_one["paper_alpha"],
                show=(0, 1, 2),
            )
    files.append(plots.save(fig, out / "sensitivity.png").name)
    return files
