"""The paper reproduction's figures (Fig. 4, 5, 6, sensitivity) drawn from computed results.

:func:`make_figures` writes the PNG files of ``pingrasp paper`` from the sweeps of
:func:`pingrasp.paper.experiments.run`; it computes nothing (matplotlib, lazily imported
through :mod:`pingrasp.viz.plots`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from concurrent.futures import Executor, Future
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..design.sweep import SweepResult
from ..design.task import PROFILES, Task
from ..exceptions import IKError, InputError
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
#: The figure groups in file order, and the computed parts each needs (results.json keys).
FIGURE_NEEDS: dict[str, tuple[str, ...]] = {
    "fig4": ("table_I", "fig4"),
    "rings": ("rings",),
    "trajectory": ("settings", "table_II"),
    "sensitivity": ("table_I", "sensitivity"),
}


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
    figures = FigureJobs(out, executor)
    for part in ("table_I", "table_II", "settings", "rings", "sensitivity"):
        figures.ready(part, results[part])
    figures.ready("fig4", sweeps["fig4"])
    return figures.names()


class FigureJobs:
    """The figures as jobs, each submitted as soon as the parts it draws are computed.

    ``pingrasp paper`` hands each part to :meth:`ready` when it is done (issue 12), so the
    figures are drawn on the pool while the other parts still run instead of after all of
    them; the files and their order are those of :func:`make_figures`.

    Args:
        out: the output folder.
        executor: the pool (default: draw here, at once).
    """

    def __init__(self, out: Path, executor: Executor | None = None) -> None:
        self.out = out
        self.executor = executor
        self.parts: dict[str, Any] = {}
        self.jobs: dict[str, list[Future[list[str]] | list[str]]] = {}
        self.start: float | None = None

    def ready(self, part: str, value: Any) -> None:
        """A computed part (a key of :data:`FIGURE_NEEDS`' lists); submits what it completes."""
        self.parts[part] = value
        for group, needs in FIGURE_NEEDS.items():
            if group not in self.jobs and all(n in self.parts for n in needs):
                if self.start is None:
                    self.start = time.perf_counter()
                self.jobs[group] = [self._submit(fn, args) for fn, args in self._group(group)]

    def names(self) -> list[str]:
        """Wait for every figure; the file names in :func:`make_figures`' order.

        Raises:
            InputError: a part was never given (a figure could not be drawn).
        """
        missing = [g for g in FIGURE_NEEDS if g not in self.jobs]
        if missing:
            raise InputError("figures", f"no data for the figures {missing}")
        names: list[str] = []
        for group in FIGURE_NEEDS:
            for job in self.jobs[group]:
                names += job if isinstance(job, list) else job.result()
        return names

    def _submit(
        self, fn: Callable[..., list[str]], args: tuple[Any, ...]
    ) -> Future[list[str]] | list[str]:
        if self.executor is None:
            return fn(*args)
        return self.executor.submit(fn, *args)

    def _group(self, group: str) -> list[tuple[Callable[..., list[str]], tuple[Any, ...]]]:
        parts, out = self.parts, self.out
        if group == "fig4":
            labels = parts["table_I"]["labels"]
            return [
                (_fig4_figure, (labels, parts["fig4"], out, kind)) for kind in FIG4_FILES
            ]
        if group == "rings":
            rings = parts["rings"]
            return [
                (_ring_figure, (entry_eq, entry_inc, out))
                for entry_eq, entry_inc in zip(
                    rings["equilibrium"], rings["incremental"], strict=True
                )
            ]
        if group == "trajectory":
            return [(_trajectory_figure, (parts["settings"], parts["table_II"], out))]
        labels = parts["table_I"]["labels"]
        return [(_sensitivity_figure, (labels, parts["sensitivity"], parts["table_I"], out))]


#: Fig. 4's two files: the admissible sets and the smallest α_max (one job each).
FIG4_FILES = ("admissible_sets", "alpha_min")


def _fig4_figure(
    labels: list[str], fig4: Mapping[str, SweepResult], out: Path, kind: str
) -> list[str]:
    """One file of :func:`_fig4_figures` (``kind``: one of :data:`FIG4_FILES`)."""
    return _fig4_figures(labels, fig4, out, kinds=(kind,))


def _fig4_figures(
    labels: list[str],
    fig4: Mapping[str, SweepResult],
    out: Path,
    kinds: tuple[str, ...] = FIG4_FILES,
) -> list[str]:
    """Fig. 4: admissible sets and the smallest α_max (two files, or the ``kinds`` asked)."""
    from ..viz import plots

    files: list[str] = []
    n = len(FIG4_PANELS)
    if "admissible_sets" in kinds:
        fig = plots.new_figure(6.6 * n, 5.6)
        for ax, (key, method, _, title) in zip(fig.subplots(1, n), FIG4_PANELS, strict=True):
            res: SweepResult = fig4[key]
            kp, ang = res.axes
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
                title=f"{title}{_step_note(res, method)}\nS_dk and S* (α_max ≥ {THRESHOLD:g} N)",
                errors=np.any(res.errors(), axis=-1),
            )
        fig.subplots_adjust(wspace=0.25)
        files.append(plots.save(fig, out / "fig4_admissible_sets.png").name)
    if "alpha_min" in kinds:
        fig2 = plots.new_figure(6.6 * n, 4.8)
        for ax2, (key, method, _, title) in zip(fig2.subplots(1, n), FIG4_PANELS, strict=True):
            res = fig4[key]
            kp, ang = res.axes
            plots.plot_alpha_map(
                ax2,
                kp,
                ang,
                np.min(res.alpha(), axis=-1),
                THRESHOLD,
                title=f"{title}{_step_note(res, method)}\nmin over directions of α_max; "
                f"white: {THRESHOLD:g} N",
                colour_label="min over directions of α_max [N]"
                + (
                    f" (search stopped at {res.options['alpha_limit']:g} N)"
                    if "alpha_limit" in res.options
                    else ""
                ),
            )
        fig2.subplots_adjust(wspace=0.45)
        files.append(plots.save(fig2, out / "fig4_alpha_min.png").name)
    return files


def _step_note(res: SweepResult, method: str) -> str:
    """``", δα = 0.05 N"`` for Algorithm 1's panels (empty for the exact model's)."""
    return f", δα = {res.options['step']:g} N" if method == "incremental" else ""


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
