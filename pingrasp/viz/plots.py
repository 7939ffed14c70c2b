"""Static figures of grasps and of their stability (matplotlib, headless).

Every function draws on given axes (or returns a new :class:`~matplotlib.figure.Figure`
from :func:`new_figure`), labels axes with units and follows the paper's conventions:
world x to the right, y up, forces in N, positions in m, gains in N·m/rad.
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InputError
from ..io.atomic import atomic_write_bytes
from ..model.hand import Hand

try:
    from matplotlib.axes import Axes
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Patch, Polygon
except ImportError as exc:  # pragma: no cover - depends on the environment
    raise ImportError('pingrasp.viz.plots needs matplotlib: pip install "pingrasp[plots]"') from exc

Array = NDArray[np.float64]

#: One colour per task direction (tab10), in TASK_DIRECTIONS order.
DIRECTION_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")
_STYLES = ("-", "--", "-.", ":", (0, (5, 1)), (0, (3, 1, 1, 1)))


def new_figure(width: float = 6.4, height: float = 4.8, **kwargs: Any) -> Figure:
    """A figure with an Agg canvas (no pyplot, no display)."""
    fig = Figure(figsize=(width, height), **kwargs)
    FigureCanvasAgg(fig)
    return fig


def save(fig: Figure, path: str | Path, dpi: int = 120, option: str = "--out") -> Path:
    """Save a figure as PNG (tight bounding box), atomically; returns the path.

    Raises:
        OutputError: the file cannot be written (the message names ``option`` and it).
    """
    out = Path(path)
    buffer = io.BytesIO()  # rendered whole, then moved in place (pingrasp.io.atomic)
    if not _save_cropped(fig, buffer, dpi):
        fig.savefig(buffer, format="png", dpi=dpi, bbox_inches="tight")
    return atomic_write_bytes(out, buffer.getvalue(), option)


def _save_cropped(fig: Figure, buffer: io.BytesIO, dpi: int) -> bool:
    """PNG of the figure's tight bounding box, drawn once (issue 12).

    ``savefig(bbox_inches="tight")`` lays the figure out twice (once to measure, once to
    draw the cropped canvas); here it is drawn once at full size and the tight box (padded
    by ``savefig.pad_inches``, as savefig does) is cut out of the pixels. The content is
    the same; edges may differ by the sub-pixel offset of the box. Returns False (nothing
    written) when the box reaches outside the figure (then savefig's own way is needed).
    """
    from matplotlib import image, rcParams

    canvas = fig.canvas
    if not isinstance(canvas, FigureCanvasAgg) or fig.get_layout_engine() is not None:
        return False
    old_dpi = fig.dpi
    try:
        fig.dpi = dpi
        canvas.draw()
        pad = float(rcParams["savefig.pad_inches"])
        box = fig.get_tightbbox(canvas.get_renderer()).padded(pad)
        width, height = fig.bbox.width, fig.bbox.height
        x0, x1 = box.x0 * dpi, box.x1 * dpi
        y0, y1 = box.y0 * dpi, box.y1 * dpi
        if x0 < 0 or y0 < 0 or x1 > width or y1 > height:
            return False
        pixels = np.asarray(canvas.buffer_rgba())
        rows, cols = int(box.height * dpi), int(box.width * dpi)  # savefig's canvas size
        # savefig draws the figure moved by (-x0, -y0) on that canvas (y up, rows down)
        top, left = round(height - rows - y0), round(x0)
        crop = pixels[top : top + rows, left : left + cols]
        image.imsave(buffer, crop, format="png", dpi=dpi, metadata=None)
    finally:
        fig.dpi = old_dpi
    return True


def direction_label(d: ArrayLike) -> str:
    """A short label for an in-plane force direction, e.g. ``(−1, −1)/√2`` or ``(1, 0)``."""
    v = np.asarray(d, dtype=float)[:2]
    s = math.sqrt(0.5)
    for scale, suffix in ((1.0, ""), (s, "/√2")):
        r = v / scale
        if np.allclose(r, np.round(r), atol=1e-9):
            parts = [str(round(float(x))).replace("-", "−") for x in r]
            return f"({parts[0]}, {parts[1]}){suffix}"
    return f"({v[0]:.2f}, {v[1]:.2f})"


# ------------------------------------------------------------------ grasp selection
def _fill(ax: Axes, x: Array, y: Array, mask: NDArray[np.bool_], **kwargs: Any) -> None:
    """Fill the region where ``mask`` (shape (len(x), len(y))) is True."""
    if not np.any(mask):
        return
    z = mask.astype(float).T
    if np.all(mask):
        z = z.copy()
        z[0, 0] = 0.999  # contourf needs some variation; still inside the level
    ax.contourf(x, y, z, levels=[0.5, 1.5], **kwargs)


def _outline(ax: Axes, x: Array, y: Array, mask: NDArray[np.bool_], **kwargs: Any) -> bool:
    """Draw the boundary of ``mask``; False when there is no boundary to draw."""
    if not np.any(mask) or np.all(mask):
        return False
    ax.contour(x, y, mask.astype(float).T, levels=[0.5], **kwargs)
    return True


def plot_admissible_sets(
    ax: Axes,
    kp: ArrayLike,
    angle: ArrayLike,
    admissible: ArrayLike,
    reachable: ArrayLike,
    unstable: ArrayLike,
    dropped: ArrayLike,
    labels: Sequence[str],
    threshold: float,
    title: str = "",
    errors: ArrayLike | None = None,
) -> None:
    """The sets ``S_dk`` and ``S*`` over (kp, α_Xc1), like the paper's Fig. 4.

    Args:
        ax: axes to draw on.
        kp: joint gains [N·m/rad], shape (a,).
        angle: contact-1 angles α_Xc1 [rad], shape (b,).
        admissible: ``alpha_max >= threshold`` per point and direction, shape (a, b, k).
        reachable: points the hand reaches, shape (a, b).
        unstable: points whose grasp is unstable at rest, shape (a, b).
        dropped: points whose grasp cannot hold its weight (base load), shape (a, b).
        labels: direction labels, k of them.
        threshold: the threshold [N] (for the title).
        title: axes title.
        errors: points where the solver failed, shape (a, b) (drawn as crosses).
    """
    x, y = np.asarray(kp, dtype=float), np.asarray(angle, dtype=float)
    adm = np.asarray(admissible, dtype=bool)
    reach = np.asarray(reachable, dtype=bool)
    star = np.all(adm, axis=-1) & reach
    handles: list[Any] = []
    _fill(ax, x, y, ~reach, colors=["0.88"], hatches=["///"])
    handles.append(Patch(facecolor="0.88", hatch="///", edgecolor="0.5", label="unreachable (IK)"))
    _fill(ax, x, y, np.asarray(unstable, dtype=bool) & reach, colors=["#f6c9c4"])
    handles.append(Patch(facecolor="#f6c9c4", label="unstable at rest"))
    _fill(ax, x, y, np.asarray(dropped, dtype=bool) & reach, colors=["#fde3a7"])
    handles.append(Patch(facecolor="#fde3a7", label="weight not held"))
    _fill(ax, x, y, star, colors=["#b9e3b0"])
    handles.append(Patch(facecolor="#b9e3b0", edgecolor="k", label=f"S* (all {adm.shape[-1]})"))
    _outline(ax, x, y, star, colors=["k"], linewidths=2.2)
    for k, label in enumerate(labels):
        colour = DIRECTION_COLOURS[k % len(DIRECTION_COLOURS)]
        style = _STYLES[k % len(_STYLES)]
        mask = adm[..., k] & reach
        _outline(ax, x, y, mask, colors=[colour], linewidths=1.4, linestyles=[style])
        handles.append(Line2D([], [], color=colour, ls=style, label=f"∂S_d{k + 1}: {label}"))
    if errors is not None and np.any(errors):
        err = np.asarray(errors, dtype=bool)
        gx, gy = np.meshgrid(x, y, indexing="ij")
        ax.plot(gx[err], gy[err], "x", color="0.2", ms=4, ls="none")
        handles.append(Line2D([], [], marker="x", color="0.2", ls="none", label="solver error"))
    ax.set_xlim(x.min(), x.max())
    ax.set_ylim(y.min(), y.max())
    ax.set_xlabel("joint gain kp [N·m/rad] (all joints)")
    ax.set_ylabel("contact-1 angle α_Xc1 [rad]")
    ax.set_title(title or f"admissible sets, α_max ≥ {threshold:g} N", fontsize=10)
    ax.legend(handles=handles, fontsize=7, loc="upper right", framealpha=0.9)


def plot_alpha_map(
    ax: Axes,
    kp: ArrayLike,
    angle: ArrayLike,
    alpha_min: ArrayLike,
    threshold: float,
    title: str = "",
    colour_label: str = "",
) -> None:
    """``min_k α_max(d_k)`` over (kp, α_Xc1) with the ``threshold`` contour (= ∂S*).

    Grey: points not analysed (unreachable or a solver error).

    Args:
        ax: axes.
        kp: gains [N·m/rad], shape (a,).
        angle: angles [rad], shape (b,).
        alpha_min: smallest α_max over the directions [N], shape (a, b) (NaN: not
            analysed, drawn blank).
        threshold: contour level [N].
        title: axes title.
        colour_label: label of the colour bar.
    """
    x, y = np.asarray(kp, dtype=float), np.asarray(angle, dtype=float)
    z = np.ma.masked_invalid(np.asarray(alpha_min, dtype=float)).T
    top = float(np.ma.max(z)) if z.count() else 0.0
    ax.set_facecolor("0.85")  # not analysed (unreachable, solver error)
    mesh = ax.pcolormesh(
        x, y, z, shading="nearest", cmap="viridis", vmin=0.0, vmax=max(top, 2 * threshold)
    )
    fig = ax.get_figure()
    if fig is not None:
        fig.colorbar(mesh, ax=ax, label=colour_label or "min over directions of α_max [N]")
    filled = np.ma.filled(z, np.nan)
    if np.nanmin(filled) < threshold < np.nanmax(filled):
        ax.contour(x, y, np.ma.filled(z, 0.0), levels=[threshold], colors=["w"], linewidths=2)
    ax.set_xlabel("joint gain kp [N·m/rad] (all joints)")
    ax.set_ylabel("contact-1 angle α_Xc1 [rad]")
    ax.set_title(title or f"min α_max; white: {threshold:g} N (∂S*)", fontsize=10)


# ------------------------------------------------------------------ tolerated forces
def plot_tolerated_forces(
    ax: Axes,
    ring_angles: ArrayLike,
    ring_alpha: ArrayLike,
    task_angles: ArrayLike,
    task_alpha: ArrayLike,
    threshold: float,
    note: str = "",
    title: str = "",
) -> None:
    """Maximum tolerated force per in-plane direction on polar axes (Fig. 5a/6a).

    Grey: a dense ring of directions; black arrows: the task directions; dashed circle:
    the threshold.

    Args:
        ax: polar axes (``projection="polar"``).
        ring_angles: direction angles from +x, counter-clockwise [rad], shape (p,).
        ring_alpha: α_max per ring direction [N], shape (p,) (NaN: not analysed).
        task_angles: task direction angles [rad], shape (k,).
        task_alpha: α_max per task direction [N], shape (k,).
        threshold: the required force [N].
        note: text written in the axes (e.g. "unstable at rest").
        title: axes title.
    """
    th = np.asarray(ring_angles, dtype=float)
    r = np.asarray(ring_alpha, dtype=float)
    tt = np.asarray(task_angles, dtype=float)
    tr = np.asarray(task_alpha, dtype=float)
    order = np.argsort(th)
    closed_t = np.append(th[order], th[order][0] + 2 * np.pi)
    closed_r = np.append(r[order], r[order][0])
    ax.plot(closed_t, closed_r, color="0.6", lw=1.2, label="α_max, all directions")
    for a, v in zip(th, r, strict=True):
        if np.isfinite(v) and v > 0:
            ax.annotate(
                "",
                xy=(a, v),
                xytext=(0, 0),
                arrowprops={"arrowstyle": "-|>", "color": "0.75", "lw": 0.6},
            )
    for a, v in zip(tt, tr, strict=True):
        if np.isfinite(v) and v > 0:
            ax.annotate(
                "",
                xy=(a, v),
                xytext=(0, 0),
                arrowprops={"arrowstyle": "-|>", "color": "k", "lw": 1.6},
            )
    circle_t = np.linspace(0, 2 * np.pi, 181)
    ax.plot(circle_t, np.full_like(circle_t, threshold), "r--", lw=1.2, label=f"{threshold:g} N")
    top = np.nanmax(np.concatenate([r, tr, [threshold]]))
    ax.set_ylim(0, 1.1 * top if np.isfinite(top) and top > 0 else 1.0)
    handles = [
        Line2D([], [], color="0.6", label="α_max, all directions"),
        Line2D([], [], color="k", lw=1.6, label="task directions (Eq. 22)"),
        Line2D([], [], color="r", ls="--", label=f"required {threshold:g} N"),
    ]
    ax.legend(handles=handles, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.06), ncol=3)
    if note:
        _note(ax, note, y=0.5, va="center", fontsize=9)
    if title:
        ax.set_title(title, fontsize=9, pad=18)


# ------------------------------------------------------------------ equilibrium region
def hand_polylines(hand: Hand, q: ArrayLike) -> list[Array]:
    """Joint positions of each finger, base to tip, world axes [m]: a list of (j + 1, 3)."""
    lines = []
    for finger in hand.fingers:
        pts = [np.asarray(hand.frame_placement(q, j).translation) for j in finger.joint_names]
        pts.append(np.asarray(hand.frame_placement(q, finger.tip_frame).translation))
        lines.append(np.array(pts))
    return lines


def plot_hand(ax: Axes, hand: Hand, q: ArrayLike, colour: str = "tab:blue") -> None:
    """The hand in the x-y plane: links as lines between the joints, joints as dots."""
    lines = hand_polylines(hand, q)
    bases = np.array([ln[0] for ln in lines])
    if len(bases) > 1:
        ax.plot(bases[:, 0], bases[:, 1], color="0.4", lw=5, solid_capstyle="butt", zorder=1)
    for i, ln in enumerate(lines):
        ax.plot(
            ln[:, 0],
            ln[:, 1],
            "-o",
            color=colour,
            lw=2.5,
            ms=5,
            zorder=3,
            label="hand" if i == 0 else None,
        )


def plot_equilibrium_region(
    ax: Axes,
    hand: Hand,
    q: ArrayLike,
    centre: ArrayLike,
    radius: float,
    contact_points: ArrayLike,
    contact_labels: Sequence[str],
    positions: ArrayLike | None,
    reference: ArrayLike | None,
    note: str = "",
    title: str = "",
) -> float:
    """The equilibrium region P_move with the hand and the object (Fig. 5b/6b).

    ``P_move`` (the object centre at the limit over a ring of directions) is usually
    tiny next to the hand; like the paper ("P_move ×4.3") it is drawn magnified about the
    settled centre so that it spans about half the object radius, and the factor is
    written in the legend.

    Args:
        ax: axes.
        hand: the hand.
        q: its configuration at rest, shape (nq,).
        centre: object centre at rest [m], shape (2,) or (3,).
        radius: object radius [m].
        contact_points: contact points [m], shape (n, 2|3).
        contact_labels: their labels (the paper: C1, C2).
        positions: object centre at the limit per ring direction [m], shape (p, 2|3),
            or None when there is no region (grasp unstable).
        reference: settled centre under the base load [m], shape (2|3,), or None.
        note: text written in the axes.
        title: axes title.

    Returns:
        The magnification used (1 when nothing was drawn).
    """
    c = np.asarray(centre, dtype=float)[:2]
    plot_hand(ax, hand, q)
    ax.add_patch(Circle(tuple(c), radius, fill=False, color="k", lw=1.5))
    ax.text(c[0], c[1] + 0.45 * radius, "Obj", ha="center", fontsize=9)
    cps = np.atleast_2d(np.asarray(contact_points, dtype=float))[:, :2]
    for p, label in zip(cps, contact_labels, strict=True):
        ax.plot(*p, "s", color="tab:red", ms=6, zorder=4)
        ax.annotate(label, p, textcoords="offset points", xytext=(6, 6), fontsize=9)
    scale = 1.0
    if positions is not None:
        pos = np.asarray(positions, dtype=float)[:, :2]
        ok = np.all(np.isfinite(pos), axis=1)
        ref = c if reference is None else np.asarray(reference, dtype=float)[:2]
        if np.any(ok):
            rel = pos[ok] - ref
            extent = float(np.max(np.linalg.norm(rel, axis=1)))
            if extent > 0:
                scale = max(1.0, 0.5 * radius / extent)
            shown = ref + scale * rel
            label = "P_move" + (f" ×{scale:.3g}" if scale > 1 else "")
            ax.add_patch(
                Polygon(
                    shown,
                    closed=True,
                    facecolor="tab:orange",
                    alpha=0.45,
                    edgecolor="tab:orange",
                    label=label,
                )
            )
            ax.plot(*ref, "+", color="k", ms=8, label="settled centre")
            if np.linalg.norm(ref - c) > 1e-3 * radius:
                ax.add_patch(
                    Circle(
                        (float(ref[0]), float(ref[1])),
                        radius,
                        fill=False,
                        color="0.4",
                        lw=1,
                        ls="--",
                        label="object settled under its weight",
                    )
                )
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_xlim(-0.25, 0.25)
    ax.set_ylim(-0.05, 0.42)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3)
    if note:
        _note(ax, note, y=0.93, va="top", fontsize=8)
    if title:
        ax.set_title(title, fontsize=9)
    return scale


# ------------------------------------------------------------------ trajectory
def plot_trajectory(
    axes: Sequence[Axes],
    samples: Mapping[str, Array],
    waypoint_times: ArrayLike,
    names: Sequence[str],
    label: str = "",
    colour: str = "tab:blue",
) -> None:
    """Speed and acceleration along the path vs time, with the acceleration limits.

    The limit drawn is the one of the current phase, with the sign of the acceleration
    (positive while speeding up, negative while braking).

    Args:
        axes: two axes (speed, acceleration).
        samples: from :meth:`pingrasp.design.task.Trajectory.sample`.
        waypoint_times: times at the waypoints [s], shape (k,).
        names: waypoint names.
        label: legend label of this trajectory.
        colour: its colour.
    """
    if len(axes) != 2:
        raise InputError("axes", f"expected 2 axes (speed, acceleration), got {len(axes)}")
    t = np.asarray(samples["t"])
    ax_v, ax_a = axes
    ax_v.plot(t, samples["speed"], color=colour, label=label or None)
    ax_a.plot(t, samples["acceleration_along"], color=colour, label=label or None)
    lim = np.asarray(samples["limit"])
    sign = np.where(np.asarray(samples["braking"]), -1.0, 1.0)
    ax_a.plot(
        t,
        sign * lim,
        color="k",
        ls="--",
        lw=0.9,
        label="±limit of the phase",
    )
    for ax in axes:
        for tw, n in zip(np.asarray(waypoint_times), names, strict=True):
            ax.axvline(tw, color="0.7", lw=0.8, zorder=0)
            ax.text(
                tw, 1.0, n, transform=ax.get_xaxis_transform(), ha="center", va="bottom", fontsize=8
            )
    ax_v.set_ylabel("speed ‖v‖ [m/s]")
    ax_a.set_ylabel("acceleration along the path [m/s²]")
    ax_a.set_xlabel("time t [s]")
    ax_a.axhline(0, color="0.5", lw=0.6)


# ------------------------------------------------------------------ sensitivity
def plot_sensitivity(
    ax: Axes,
    compliance_mm: ArrayLike,
    alpha: ArrayLike,
    labels: Sequence[str],
    title: str = "",
    paper: ArrayLike | None = None,
    show: Sequence[int] | None = None,
) -> None:
    """α_max per direction vs fingertip compliance (log scale).

    Args:
        ax: axes.
        compliance_mm: normal fingertip compliance [mm/N], shape (c,).
        alpha: α_max [N], shape (c, k); zeros (unstable) are drawn at the bottom edge.
        labels: direction labels, k of them.
        title: axes title.
        paper: the paper's |W| per direction [N], shape (k,), drawn as dotted lines.
        show: indices of the directions to draw (default: all).
    """
    x = np.asarray(compliance_mm, dtype=float)
    a = np.asarray(alpha, dtype=float)
    ks = list(range(a.shape[1])) if show is None else list(show)
    floor = 0.05
    for k in ks:
        colour = DIRECTION_COLOURS[k % len(DIRECTION_COLOURS)]
        ax.plot(
            x,
            np.maximum(a[:, k], floor),
            marker="o",
            ms=4,
            color=colour,
            ls=_STYLES[k % len(_STYLES)],
            label=labels[k],
        )
        if paper is not None:
            ax.axhline(float(np.asarray(paper)[k]), color=colour, ls=":", lw=1.0)
    ax.set_yscale("log")
    top = float(np.nanmax(np.concatenate([a[:, ks].ravel(), [1.0]])))
    ax.set_ylim(floor * 0.9, 2 * top)
    ax.set_xlabel("fingertip compliance Cs_n = Cs_t [mm/N]")
    ax.set_ylabel("α_max [N] (log)")
    handles, _ = ax.get_legend_handles_labels()
    handles.append(Line2D([], [], color="0.3", ls=":", label="paper's |W| (dotted)"))
    ax.legend(handles=handles, fontsize=7)
    if title:
        ax.set_title(title, fontsize=9)


def _note(ax: Any, text: str, y: float, va: str, fontsize: float) -> None:
    """A dark-red boxed remark centred across the axes at height ``y`` (axes fraction)."""
    ax.text(
        0.5,
        y,
        text,
        transform=ax.transAxes,
        ha="center",
        va=va,
        fontsize=fontsize,
        color="darkred",
        bbox={"facecolor": "w", "alpha": 0.85, "edgecolor": "darkred"},
    )
