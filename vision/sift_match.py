"""SIFT features of the image at the demonstrated grasp, matched in each new frame: the
features of the SIFT visual-servoing baseline (augmentation paper, Sec. V; the law is
``vision.ibvs``).

Matching is the usual pipeline, each step OpenCV's: SIFT keypoints and descriptors, the two
nearest target descriptors of each frame descriptor (brute force, L2), Lowe's ratio test
(``ratio``), and RANSAC on a homography (``ransac_px``) to drop matches that disagree with
the rest. Nothing here is tuned to the mechanisms; these are OpenCV's and Lowe's usual
values.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

#: Lowe's ratio: keep a match whose nearest descriptor is this much nearer than the second.
RATIO = 0.75
#: RANSAC's reprojection threshold for the homography [px].
RANSAC_PX = 4.0
#: Fewer matches than this are no match (a homography needs 4; IBVS 3).
MIN_MATCHES = 4


@dataclass(frozen=True)
class Matches:
    """Matched keypoints: ``frame_px`` (N, 2) in the new frame, ``target_px`` (N, 2) in the
    target image, row for row; N = 0 when the frame did not match."""

    frame_px: NDArray[np.float64]
    target_px: NDArray[np.float64]

    def __len__(self) -> int:
        return len(self.frame_px)


def _grey(image: Any) -> NDArray[np.uint8]:
    array = np.asarray(image)
    if array.ndim == 3:
        grey = cv2.cvtColor(np.ascontiguousarray(array, dtype=np.uint8), cv2.COLOR_RGB2GRAY)
        return np.asarray(grey, dtype=np.uint8)
    if array.ndim != 2:
        raise ValueError(f"expected an (H, W) or (H, W, 3) image, got shape {array.shape}")
    return np.ascontiguousarray(array, dtype=np.uint8)


class SiftMatcher:
    """Matches frames against one target image (RGB (H, W, 3) or grey (H, W) uint8)."""

    def __init__(self, target: Any, ratio: float = RATIO, ransac_px: float = RANSAC_PX) -> None:
        self.ratio = ratio
        self.ransac_px = ransac_px
        self._sift = cv2.SIFT.create()
        self._matcher = cv2.BFMatcher(cv2.NORM_L2)
        keypoints, descriptors = self._sift.detectAndCompute(_grey(target), None)
        if descriptors is None or len(keypoints) < MIN_MATCHES:
            raise ValueError(
                f"the target image has {len(keypoints)} SIFT keypoints, fewer than "
                f"{MIN_MATCHES}: nothing to servo on"
            )
        self._target_px = np.array([k.pt for k in keypoints], dtype=np.float64)
        self._target_descriptors = descriptors

    @property
    def target_keypoints(self) -> int:
        return len(self._target_px)

    def match(self, frame: Any) -> Matches:
        """The frame's keypoints that match the target's and agree on one homography."""
        none = Matches(np.zeros((0, 2)), np.zeros((0, 2)))
        keypoints, descriptors = self._sift.detectAndCompute(_grey(frame), None)
        if descriptors is None or len(keypoints) < 2:
            return none
        pairs = self._matcher.knnMatch(descriptors, self._target_descriptors, k=2)
        good = [p[0] for p in pairs if len(p) == 2 and p[0].distance < self.ratio * p[1].distance]
        if len(good) < MIN_MATCHES:
            return none
        frame_px = np.array([keypoints[m.queryIdx].pt for m in good], dtype=np.float64)
        target_px = self._target_px[[m.trainIdx for m in good]]
        _, inliers = cv2.findHomography(frame_px, target_px, cv2.RANSAC, self.ransac_px)
        if inliers is None:
            return none
        keep = inliers.reshape(-1).astype(bool)
        if keep.sum() < MIN_MATCHES:
            return none
        return Matches(frame_px[keep], target_px[keep])
