"""Shared plotting helpers: one fixed style, limit lines, joint grids, sole rectangles.

Every figure of the pipeline is made with :func:`use_style` (Agg backend, fixed fonts and sizes)
so that a rebuild gives the same PDF layout.
"""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

STYLE = {
    "font.family": "serif",
    "font.size": 8,
    "axes.titlesize": 8,
    "axes.labelsize": 8,
    "legend.fontsize": 7,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
    "lines.linewidth": 1.0,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.5,
    "figure.dpi": 150,
    "figure.constrained_layout.use": True,
    "savefig.bbox": "tight",
    "pdf.fonttype": 42,
    "svg.hashsalt": "wbto",
}
FOOT_COLORS = {"left": "tab:blue", "right": "tab:red"}
LIMIT_STYLE = {"color": "k", "linestyle": "--", "linewidth": 0.7, "alpha": 0.8}
REFERENCE_STYLE = {"color": "k", "linestyle": "-", "linewidth": 1.2, "alpha": 0.6}
TEXT_WIDTH_IN = 6.3  # width of the thesis text block (inches)


def use_style() -> None:
    """Apply the pipeline's fixed matplotlib style."""
    plt.rcdefaults()
    plt.rcParams.update(STYLE)


def controller_color(index: int) -> str:
    return f"C{(index + 2) % 10}"


def limit_lines(ax, lower=None, upper=None, label="limit") -> None:
    """Dashed horizontal lines at the lower/upper limits (skipped when not finite)."""
    first = True
    for value in (lower, upper):
        if value is None or not np.isfinite(value):
            continue
        ax.axhline(float(value), label=label if first else None, **LIMIT_STYLE)
        first = False


def joint_grid(n: int, ncols: int = 4, rows_per_joint: int = 1, height_per_row: float = 0.9):
    """Figure and a (n, rows_per_joint) list of axes for ``n`` joints in ``ncols`` columns."""
    nrows = math.ceil(n / ncols)
    fig, axes = plt.subplots(nrows * rows_per_joint, ncols, sharex=True, squeeze=False,
                             figsize=(TEXT_WIDTH_IN * 1.3, height_per_row * nrows * rows_per_joint
                                      + 0.6))
    cells = []
    for j in range(nrows * ncols):
        r, c = divmod(j, ncols)
        group = [axes[r * rows_per_joint + k, c] for k in range(rows_per_joint)]
        if j >= n:
            for ax in group:
                ax.set_visible(False)
        else:
            cells.append(group)
    # x labels on the lowest visible axis of each column
    for c in range(ncols):
        visible = [axes[r, c] for r in range(nrows * rows_per_joint) if axes[r, c].get_visible()]
        if visible:
            visible[-1].set_xlabel("time (s)")
            visible[-1].xaxis.set_tick_params(labelbottom=True)
    return fig, cells


def shade_flight(ax, t, in_contact_left, in_contact_right) -> None:
    """Grey background where neither foot is in contact."""
    t = np.asarray(t)
    flight = ~(np.asarray(in_contact_left, bool) | np.asarray(in_contact_right, bool))
    n = min(len(flight), len(t) - 1)
    k = 0
    while k < n:
        if flight[k]:
            start = k
            while k < n and flight[k]:
                k += 1
            ax.axvspan(t[start], t[k], color="0.85", alpha=0.6, linewidth=0, zorder=0)
        k += 1


def sole_rectangle(ax, center, length, width, yaw=0.0, **kwargs):
    """Draw a sole rectangle (length along the sole x axis) centred on ``center`` (x, y)."""
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = -length / 2, -width / 2
    corner = (center[0] + c * dx - s * dy, center[1] + s * dx + c * dy)
    style = {"fill": False, "linewidth": 1.0}
    style.update(kwargs)
    patch = Rectangle(corner, length, width, angle=math.degrees(yaw), rotation_point="xy", **style)
    ax.add_patch(patch)
    return patch


def save(fig, path, dpi: int = 150) -> None:
    """Save as PDF (creating the folder) and close the figure. Metadata is fixed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, metadata={"CreationDate": None, "ModDate": None,
                                         "Creator": "wbto", "Producer": "wbto"})
    plt.close(fig)


def run_label(meta: dict) -> str:
    """'<robot> (arms_free) jump_vertical' from a solution or validation JSON."""
    robot = meta.get("robot", "")
    if isinstance(robot, dict):
        robot = f"{robot.get('name', '')} ({robot.get('reduction', '')})"
    return f"{robot} {meta.get('experiment', '')}".strip()
