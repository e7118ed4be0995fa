"""The augmentation paper's Fig. 5: the demonstrated path cut into segments with the motion
direction m̂ of each (left), and for each segment its hypothesised force directions, the
chosen f̂ drawn bold and the discarded ones dashed, with their outcomes (right)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from learning.plots import COLORS

if TYPE_CHECKING:
    from learning.augmentation.report import AugmentationReport
    from learning.augmentation.search import AugmentationPlan

#: One colour per hypothesis, the same in every panel.
HYPOTHESIS_COLORS = {
    "next_motion": "#ff7f0e",
    "previous_motion": "#9467bd",
    "lowest": "#2ca02c",
    "minus_lowest": "#17becf",
    "zero": "#7f7f7f",
}


def plot_augmentation(
    plan: AugmentationPlan, report: AugmentationReport, path: str | Path, title: str = ""
) -> Path:
    """Draw the segments with m̂, and per segment the hypotheses with the chosen f̂ (PNG)."""
    segments = plan.segments
    n = len(segments)
    fig = plt.figure(figsize=(4.2 + 3.2 * n, 4.6))
    grid = fig.add_gridspec(1, n + 1, width_ratios=[1.4] + [1.0] * n)
    whole = np.concatenate([s.points for s in segments])
    scale = 0.25 * float(np.ptp(whole, axis=0).max() or 0.01)
    ax = fig.add_subplot(grid[0, 0], projection="3d")
    for k, seg in enumerate(segments):
        c = COLORS[k % len(COLORS)]
        p = seg.points
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color=c, lw=2, label=f"S{k + 1}")
        mid = p[len(p) // 2]
        ax.quiver(*mid, *(seg.directions.motion * scale), color=c, arrow_length_ratio=0.25)
    ax.set_title("segments and m̂", fontsize=9)
    ax.legend(fontsize=7)
    _cube(
        ax, 0.5 * (whole.min(axis=0) + whole.max(axis=0)), 0.55 * float(np.ptp(whole, axis=0).max())
    )
    for k, (seg, outcome) in enumerate(zip(segments, report.segments, strict=True)):
        axk = fig.add_subplot(grid[0, k + 1], projection="3d")
        p = seg.points
        axk.plot(p[:, 0], p[:, 1], p[:, 2], color=COLORS[k % len(COLORS)], lw=1.5, alpha=0.6)
        mid = p[len(p) // 2]
        axk.quiver(*mid, *(seg.directions.motion * scale), color="k", arrow_length_ratio=0.2)
        for h in outcome.hypotheses:
            colour = HYPOTHESIS_COLORS.get(h.key, "k")
            chosen = h.key == outcome.chosen
            text = f"{h.label}: {h.outcome}" + (" (chosen)" if chosen else "")
            if not np.any(h.force):  # the zero force has no arrow: a marker
                axk.scatter(*mid, color=colour, s=60 if chosen else 15, label=text)
                continue
            axk.quiver(
                *mid,
                *(h.force * scale),
                color=colour,
                lw=3.0 if chosen else 1.0,
                linestyle="solid" if chosen else "dashed",
                arrow_length_ratio=0.2,
                label=text,
            )
        axk.set_title(f"S{k + 1}: f̂ = {outcome.chosen_label}, ends {outcome.end}", fontsize=9)
        axk.legend(fontsize=6, loc="upper left")
        _cube(axk, mid, max(0.6 * float(np.ptp(p, axis=0).max()), 1.2 * scale))
    fig.suptitle(title or "augmentation (Fig. 5): m̂ black, hypotheses coloured, chosen bold")
    # Not tight_layout: it draws the 3-D axes once more only to measure them (seconds).
    fig.subplots_adjust(left=0.02, right=0.98, bottom=0.06, top=0.86, wspace=0.15)
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _cube(ax: plt.Axes, centre: np.ndarray, half: float) -> None:
    """Equal scales on all three axes (a cube of ``half`` [m] about ``centre``), so
    directions look as they are; labels in metres."""
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)  # type: ignore[attr-defined]
    ax.set_box_aspect((1.0, 1.0, 1.0))  # type: ignore[arg-type]
    ax.set_xlabel("x [m]", fontsize=7)
    ax.set_ylabel("y [m]", fontsize=7)
    ax.set_zlabel("z [m]", fontsize=7)  # type: ignore[attr-defined]
    ax.tick_params(labelsize=6)
