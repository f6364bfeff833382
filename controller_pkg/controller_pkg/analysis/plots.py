"""Figures in the manner of the paper, one per constraint, one column per run.

Chosen by the geometry (time on x, after control state 0, in [s]):

- position rows (distance, box, field of view; Fig. 5 / 6): the value (blue), the bound
  (red dashed), the bound plus the safety margin h_d (green dash-dot) and the true rate of the
  value (orange, right axis);
- ``joint_position`` (Fig. 10): the joint position (blue), its lower and upper bounds (red
  dashed) and its velocity (green, right axis), one panel per joint;
- ``com_polygon`` (Fig. 8): the CoM x and y over time (top) and the CoM xy path inside the
  polygon (bottom; dark green: the polygon at its bounds, light green: where active);
- VELOCITY rows (Fig. 11): the velocity (blue) against its bounds (red dashed).

The grey band is where the controller reported the row active (its own estimate, labelled so).
Plots use matplotlib's object API with the Agg canvas: no pyplot, no global backend.
"""

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from controller_pkg.analysis.constraint_replay import ConstraintTrace
from controller_pkg.analysis.controller_log import ControllerRowLog, message_row_name
from controller_pkg.constraints import ConstraintKind

BLUE, RED, GREEN, ORANGE, GREY = "tab:blue", "tab:red", "tab:green", "tab:orange", "0.5"
_PANEL = (4.2, 2.4)  # inches per panel


@dataclass(frozen=True)
class PlotPanel:
    """One run's column of a figure.

    Attributes:
        label: column title (the formulation).
        trace: the constraint on the ground truth.
        controller_rows: the controller's rows by message name (for the active band).
        t0: sim time of control state 0 in [s].
    """

    label: str
    trace: ConstraintTrace
    controller_rows: dict[str, ControllerRowLog]
    t0: float


def row_groups(row_names: Sequence[str]) -> list[tuple[str, list[int]]]:
    """Rows grouped by their name without a ``:lower`` / ``:upper`` suffix, in order."""
    groups: dict[str, list[int]] = {}
    for j, name in enumerate(row_names):
        key = name.removesuffix(":lower").removesuffix(":upper")
        groups.setdefault(key, []).append(j)
    return list(groups.items())


def _active_band(ax, panel: PlotPanel, rows: Sequence[int]) -> None:
    tr = panel.trace
    for j in rows:
        log = panel.controller_rows.get(message_row_name(tr.name, tr.row_names[j], tr.n_rows))
        if log is not None and log.active.any():
            ax.fill_between(log.t - panel.t0, 0, 1, where=log.active, step="mid", color=GREY,
                            alpha=0.15, lw=0, transform=ax.get_xaxis_transform(),
                            label="active (controller)")
            return


def _unit(tr: ConstraintTrace) -> str:
    return tr.unit or "unit"


def _position_panel(ax, panel: PlotPanel, rows: list[int]) -> list:
    tr, t = panel.trace, panel.trace.t - panel.t0
    (j,) = rows[:1]
    ax.plot(t, tr.value[:, j], color=BLUE, lw=1.2, label="value (true)")
    ax.plot(t, tr.bound[:, j], color=RED, ls="--", lw=1.0, label="bound")
    if tr.h_d is not None:
        ax.plot(t, tr.bound[:, j] + tr.sign[j] * tr.h_d, color=GREEN, ls="-.", lw=1.0,
                label="bound + h_d")
    _active_band(ax, panel, rows)
    ax.set_ylabel(f"[{_unit(tr)}]")
    right = ax.twinx()
    right.plot(t, tr.value_rate[:, j], color=ORANGE, lw=0.8, label="velocity (true)")
    right.set_ylabel(f"[{_unit(tr)}/s]", color=ORANGE)
    return [ax, right]


def _joint_panel(ax, panel: PlotPanel, rows: list[int]) -> list:
    tr, t = panel.trace, panel.trace.t - panel.t0
    ax.plot(t, tr.value[:, rows[0]], color=BLUE, lw=1.2, label="position (true)")
    for k, j in enumerate(rows):
        ax.plot(t, tr.bound[:, j], color=RED, ls="--", lw=1.0, label="bounds" if k == 0 else None)
    _active_band(ax, panel, rows)
    ax.set_ylabel("[rad]")
    right = ax.twinx()
    right.plot(t, tr.value_rate[:, rows[0]], color=GREEN, lw=0.8, label="velocity (true)")
    right.set_ylabel("[rad/s]", color=GREEN)
    return [ax, right]


def _velocity_panel(ax, panel: PlotPanel, rows: list[int]) -> list:
    tr, t = panel.trace, panel.trace.t - panel.t0
    ax.plot(t, tr.value[:, rows[0]], color=BLUE, lw=1.2, label="velocity (true)")
    for k, j in enumerate(rows):
        ax.plot(t, tr.bound[:, j], color=RED, ls="--", lw=1.0, label="bound" if k == 0 else None)
    _active_band(ax, panel, rows)
    ax.set_ylabel(f"[{_unit(tr)}]")
    return [ax]


def polygon_vertices(normals: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Vertices of {p: n_k^T p >= b_k} from consecutive edge lines, shape (k, 2)."""
    k = len(offsets)
    out = np.empty((k, 2))
    for i in range(k):
        A = np.vstack([normals[i - 1], normals[i]])
        out[i] = np.linalg.solve(A, [offsets[i - 1], offsets[i]])
    return out


def _com_panels(ax_t, ax_xy, panel: PlotPanel) -> None:
    tr, t = panel.trace, panel.trace.t - panel.t0
    N = tr.geometry.normals
    com = np.linalg.lstsq(N, tr.value.T, rcond=None)[0].T  # value = N c_xy
    active = np.zeros(t.size, dtype=bool) if tr.h_d is None else (tr.h <= tr.h_d).any(axis=1)
    ax_t.plot(t, com[:, 0], color=BLUE, lw=1.2, label="CoM x (true)")
    ax_t.plot(t, com[:, 1], color=ORANGE, lw=1.2, label="CoM y (true)")
    ax_t.fill_between(t, 0, 1, where=active, step="mid", color=GREEN, alpha=0.2, lw=0,
                      transform=ax_t.get_xaxis_transform(), label="h <= h_d (true)")
    ax_t.set_ylabel("[m]")
    ax_t.set_xlabel("t [s]")
    for b, ls, lbl in ((tr.bound[0], "-", "polygon (bounds at start)"),
                       (tr.bound[-1], "--", "polygon (bounds at end)")):
        if ls == "--" and np.allclose(tr.bound[-1], tr.bound[0]):
            continue
        P = polygon_vertices(N, b)
        if ls == "-":
            ax_xy.fill(P[:, 0], P[:, 1], fc=(0.0, 0.39, 0.0, 0.25), ec="darkgreen", label=lbl)
        else:
            ax_xy.fill(P[:, 0], P[:, 1], fill=False, ls=ls, ec="darkgreen", label=lbl)
    V = tr.geometry.vertices
    ax_xy.fill(V[:, 0], V[:, 1], fill=False, ec=GREY, lw=0.8, label="polygon vertices")
    ax_xy.plot(com[:, 0], com[:, 1], color=BLUE, lw=1.0, label="CoM path (true)")
    ax_xy.plot(com[active, 0], com[active, 1], ".", color="limegreen", ms=2,
               label="h <= h_d (true)")
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_xy.set_xlabel("x [m]")
    ax_xy.set_ylabel("y [m]")


def constraint_figure(panels: Sequence[PlotPanel]) -> Figure:
    """The figure of one constraint, one column per run (all runs: the same constraint)."""
    first = panels[0].trace
    ncols = len(panels)
    if first.geometry_type == "com_polygon":
        fig = Figure(figsize=(_PANEL[0] * ncols, 2 * _PANEL[1] + 2.0), layout="constrained")
        axes = fig.subplots(2, ncols, squeeze=False, gridspec_kw={"height_ratios": [1, 1.6]})
        for c, p in enumerate(panels):
            _com_panels(axes[0, c], axes[1, c], p)
            axes[0, c].set_title(f"{p.label}: {first.name}")
        axes[0, 0].legend(fontsize=7, loc="best")
        axes[1, 0].legend(fontsize=7, loc="best")
        return fig
    if first.geometry_type == "joint_position":
        draw = _joint_panel
    elif first.kind is ConstraintKind.VELOCITY:
        draw = _velocity_panel
    else:
        draw = _position_panel
    groups = row_groups(first.row_names)
    fig = Figure(figsize=(_PANEL[0] * ncols, _PANEL[1] * len(groups) + 0.6),
                 layout="constrained")
    axes = fig.subplots(len(groups), ncols, squeeze=False, sharex=True)
    for r, (group, rows) in enumerate(groups):
        for c, p in enumerate(panels):
            ax = axes[r, c]
            drawn = draw(ax, p, rows)
            ax.set_title(f"{p.label}: {first.name} {group}", fontsize=9)
            ax.grid(alpha=0.3)
            if r == 0 and c == 0:
                handles = [h for a in drawn for h in a.get_legend_handles_labels()[0]]
                labels = [lb for a in drawn for lb in a.get_legend_handles_labels()[1]]
                ax.legend(handles, labels, fontsize=7, loc="best")
        for c in range(ncols):
            axes[-1, c].set_xlabel("t [s] (after control start)")
    return fig


def save_figure(fig: Figure, path: Path, dpi: int = 110) -> Path:
    """Write ``fig`` as a PNG through the Agg canvas; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=dpi)
    return path
