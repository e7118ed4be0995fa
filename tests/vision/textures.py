"""Synthetic images for the SIFT tests."""

from __future__ import annotations

import numpy as np


def blobs(seed: int, size: tuple[int, int] = (240, 320)) -> np.ndarray:
    """Blobs of grey on grey (H, W) uint8: corners and blobs for SIFT, no repeating
    pattern."""
    rng = np.random.default_rng(seed)
    image = np.full(size, 90, np.uint8)
    for _ in range(60):
        y, x = rng.integers(0, size[0]), rng.integers(0, size[1])
        h, w = rng.integers(4, 25, 2)
        image[y : y + h, x : x + w] = rng.integers(0, 255)
    return image
