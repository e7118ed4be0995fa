"""Figures of the visual augmentation: a grid of labelled images (what the detector trains on,
like the augmentation paper's Fig. 4) and the sampled camera poses in 3-D around the grasp."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from numpy.typing import ArrayLike, NDArray

from vision.dataset import GraspDataset, load_color

BOX_COLOR = "#00e000"
YAW_COLOR = "#ff3030"
#: The frusta's depth in the 3-D figure, as a share of the mean camera distance.
FRUSTUM_SHARE = 0.15


def _save(fig: Figure, out_png: str | Path, dpi: int) -> Path:
    """Lay ``fig`` out, write it to ``out_png`` (its folder made) and close it."""
    fig.tight_layout()
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out


def augmented_grid_figure(
    dataset: GraspDataset, out_png: str | Path, n: int = 16, seed: int = 0
) -> Path:
    """``n`` images drawn at random (``seed``) with their boxes and, through each box's
    centre, a double-headed arrow along the yaw (pi-symmetric, as the gripper is)."""
    if len(dataset) == 0:
        raise ValueError(f"dataset {dataset.root} has no images to show")
    rng = np.random.default_rng(seed)
    picks = np.sort(rng.choice(len(dataset), size=min(n, len(dataset)), replace=False))
    cols = math.ceil(math.sqrt(len(picks)))
    rows = math.ceil(len(picks) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(2.4 * cols, 1.9 * rows), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for ax, index in zip(axes.flat, picks, strict=False):
        sample = dataset[int(index)]
        ax.imshow(load_color(sample), extent=(0, sample.width, sample.height, 0))
        title = f"#{sample.image_id}"
        if sample.box is not None and sample.yaw_rad is not None:
            x0, y0, x1, y1 = sample.box.xyxy
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, color=BOX_COLOR, lw=1.2))
            cx, cy = sample.box.center
            half = 0.4 * max(x1 - x0, y1 - y0)
            # Image v points down, as the yaw's +v does: (cos, sin) is the arrow as shown.
            du, dv = half * math.cos(sample.yaw_rad), half * math.sin(sample.yaw_rad)
            ax.annotate(
                "",
                xy=(cx + du, cy + dv),
                xytext=(cx - du, cy - dv),
                arrowprops={"arrowstyle": "<->", "color": YAW_COLOR, "lw": 1.2},
            )
            title += f"  yaw {math.degrees(sample.yaw_rad):.0f}°"
        else:
            title += "  (no grasp in view)"
        ax.set_xlim(0, sample.width)
        ax.set_ylim(sample.height, 0)
        ax.set_title(title, fontsize=7)
    fig.suptitle(f"{dataset.manifest.mechanism}: {len(dataset)} augmented images", fontsize=9)
    return _save(fig, out_png, dpi=120)


def _frustum_lines(pose: NDArray[np.float64], depth_m: float) -> list[NDArray[np.float64]]:
    """Edges (each (2, 3)) of a camera pyramid ``depth_m`` deep, 4:3 like the images."""
    half_w, half_h = 0.5 * depth_m, 0.375 * depth_m
    corners_cam = np.array(
        [[-half_w, -half_h, depth_m], [half_w, -half_h, depth_m], [half_w, half_h, depth_m],
         [-half_w, half_h, depth_m]]
    )  # fmt: skip
    corners = corners_cam @ pose[:3, :3].T + pose[:3, 3]
    apex = pose[:3, 3]
    lines = [np.stack([apex, c]) for c in corners]
    lines += [np.stack([corners[i], corners[(i + 1) % 4]]) for i in range(4)]
    return lines


def cone_figure(
    base_T_cameras: ArrayLike, target_point: ArrayLike, out_png: str | Path, frusta: int = 6
) -> Path:
    """The camera poses (n, 4, 4) in the base frame: positions, optical axes to the target's
    distance and ``frusta`` of them as small pyramids, and the target point (3,) [m]."""
    poses = np.asarray(base_T_cameras, dtype=np.float64)
    target = np.asarray(target_point, dtype=np.float64)
    if poses.ndim != 3 or poses.shape[1:] != (4, 4) or len(poses) == 0:
        raise ValueError(f"base_T_cameras must be (n, 4, 4) with n > 0, got {poses.shape}")
    if target.shape != (3,):
        raise ValueError(f"target_point must be (3,), got {target.shape}")
    positions = poses[:, :3, 3]
    axes_z = poses[:, :3, 2]
    distances = np.linalg.norm(positions - target, axis=1)
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    ax.scatter(*positions.T, s=4, c=distances, cmap="viridis", label="camera")
    ends = positions + axes_z * distances[:, None]
    for start, end in zip(positions, ends, strict=True):
        ax.plot(*np.stack([start, end]).T, color="0.6", lw=0.3, alpha=0.4)
    depth = FRUSTUM_SHARE * float(distances.mean())
    for index in np.linspace(0, len(poses) - 1, min(frusta, len(poses))).astype(int):
        for line in _frustum_lines(poses[index], depth):
            ax.plot(*line.T, color="#1f77b4", lw=0.8)
    ax.scatter(*target, s=80, marker="*", color="#d62728", label="grasp point")
    everything = np.vstack([positions, target])
    center = everything.mean(axis=0)
    radius = 0.55 * float(np.ptp(everything, axis=0).max()) or 0.1
    ax.set_xlim(center[0] - radius, center[0] + radius)
    ax.set_ylim(center[1] - radius, center[1] + radius)
    ax.set_zlim(center[2] - radius, center[2] + radius)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(f"{len(poses)} camera poses in the augmentation cone", fontsize=9)
    ax.legend(loc="upper left", fontsize=7)
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def servo_strip_figure(
    frames: list[tuple[NDArray[np.uint8], str]],
    out_png: str | Path,
    title: str = "",
    scene: list[tuple[NDArray[np.uint8], str]] | None = None,
) -> Path:
    """A row of wrist frames (colour (H, W, 3), caption) of one servo run, in time order:
    what the camera saw on the way to the grasp, or to a failure; with ``scene``, a second
    row of the scene camera's pictures of the trial, as a person beside the table saw it."""
    if not frames:
        raise ValueError("no frames to show")
    rows = [frames] if not scene else [frames, scene]
    columns = max(len(r) for r in rows)
    fig, axes = plt.subplots(
        len(rows), columns, figsize=(2.2 * columns, 2.1 * len(rows)), squeeze=False
    )
    for row, shown in zip(axes, rows, strict=True):
        for ax in row:
            ax.axis("off")
        for ax, (color, caption) in zip(row, shown, strict=False):
            ax.imshow(color)
            ax.set_title(caption, fontsize=7)
    if title:
        fig.suptitle(title, fontsize=9)
    return _save(fig, out_png, dpi=90)
