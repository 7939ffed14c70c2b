"""The paper reproduction's figures (Fig. 4, 5, 6, sensitivity) drawn from computed results.

:func:`make_figures` writes the PNG files of ``pingrasp paper`` from the sweeps of
:func:`pingrasp.paper.experiments.run`; it computes nothing (matplotlib, lazily imported
through :mod:`pingrasp.viz.plots`).
"""

from __future__ import annotations

from collections.abc import Mapping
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
def make_figures(results: Mapping[str, Any], sweeps: Mapping[str, Any], out: Path) -> list[str]:
    """Draw every figure into ``out``; returns the file names."""
    from ..viz import plots

    files: list[str] = []
    labels = results["table_I"]["labels"]

    # Fig. 4: admissible sets and the smallest α_max
    n = len(FIG4_PANELS)
    fig = plots.new_figure(6.6 * n, 5.6)
    axes = fig.subplots(1, n)
    fig2 = plots.new_figure(6.6 * n, 4.8)
    axes2 = fig2.subplots(1, n)
    for ax, ax2, (key, method, _, title) in zip(axes, axes2, FIG4_PANELS, strict=True):
        res: SweepResult = sweeps["fig4"][key]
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

    # Fig. 5/6: tolerated forces and P_move per grasp
    hand = shared_hand()
    for entry_eq, entry_inc in zip(
        results["rings"]["equilibrium"], results["rings"]["incremental"], strict=True
    ):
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

    # trajectory
    task = Task.paper(results["settings"]["task_lengths"])
    limits = np.asarray(results["table_II"]["ours"]["equilibrium"]["weight"])
    safety = results["settings"]["safety"]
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

    # sensitivity
    fig = plots.new_figure(12, 9)
    axes = fig.subplots(2, 2)
    for i, method in enumerate(METHODS):
        sens = results["sensitivity"][method]
        alpha = np.asarray(sens["alpha"], dtype=float)
        for j, weight in enumerate((False, True)):
            plots.plot_sensitivity(
                axes[i, j],
                sens["compliance_mm"],
                alpha[:, j, :],
                labels,
                title=f"{METHOD_NAMES[method]}, {'with' if weight else 'without'} the weight "
                "(mirror directions coincide)",
                paper=results["table_I"]["paper_alpha"],
                show=(0, 1, 2),
            )
    files.append(plots.save(fig, out / "sensitivity.png").name)
    return files
