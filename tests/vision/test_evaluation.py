"""AP50 and the yaw error on hand-made detections, where the right numbers are known."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from vision.evaluation import (
    ImageDetections,
    ImageLabel,
    average_precision,
    box_iou,
    score_detections,
)

A = (10.0, 10.0, 50.0, 50.0)
B = (100.0, 100.0, 140.0, 160.0)


def dets(*found: tuple[tuple[float, ...], float, float]) -> ImageDetections:
    """Detections from (box, score, yaw [rad]) triples."""
    if not found:
        return ImageDetections.empty()
    return ImageDetections(
        np.array([f[0] for f in found]),
        np.array([f[1] for f in found]),
        np.array([f[2] for f in found]),
    )


def test_perfect_detections_have_ap_one_and_no_yaw_error() -> None:
    result = score_detections(
        [dets((A, 0.9, 0.2)), dets((B, 0.8, -1.0))],
        [ImageLabel(A, 0.2), ImageLabel(B, -1.0)],
    )
    assert result.ap50 == pytest.approx(1.0)
    assert (result.true_positives, result.false_positives, result.missed) == (2, 0, 0)
    assert result.yaw_error_median_deg == pytest.approx(0.0, abs=1e-9)


def test_one_missed_grasp_of_two_halves_the_ap() -> None:
    result = score_detections(
        [dets((A, 0.9, 0.0)), dets()], [ImageLabel(A, 0.0), ImageLabel(B, 0.0)]
    )
    assert result.ap50 == pytest.approx(0.5)
    assert result.missed == 1


def test_a_duplicate_counts_as_a_false_positive() -> None:
    # Ranked A (tp), A again (fp), B (tp): precision 1, 1/2, 2/3 at recall 1/2, 1/2, 1.
    result = score_detections(
        [dets((A, 0.9, 0.0), (A, 0.8, 0.0)), dets((B, 0.7, 0.0))],
        [ImageLabel(A, 0.0), ImageLabel(B, 0.0)],
    )
    assert result.ap50 == pytest.approx(0.5 * 1.0 + 0.5 * 2.0 / 3.0)
    assert (result.true_positives, result.false_positives) == (2, 1)
    # A duplicate scored below every true positive costs nothing.
    late = score_detections(
        [dets((A, 0.9, 0.0), (A, 0.1, 0.0)), dets((B, 0.7, 0.0))],
        [ImageLabel(A, 0.0), ImageLabel(B, 0.0)],
    )
    assert late.ap50 == pytest.approx(1.0)
    assert late.false_positives == 1


def test_a_detection_in_an_image_without_a_grasp_is_a_false_positive() -> None:
    result = score_detections(
        [dets((A, 0.8, 0.0)), dets((A, 0.95, 0.0))], [ImageLabel(A, 0.0), ImageLabel(None)]
    )
    # fp first (precision 0), then tp at recall 1 with precision 1/2.
    assert result.ap50 == pytest.approx(0.5)
    assert result.negative_images == 1
    assert (result.true_positives, result.false_positives, result.grasps) == (1, 1, 1)


def test_a_box_below_the_iou_threshold_is_a_miss_and_a_false_positive() -> None:
    shifted = (30.0, 10.0, 70.0, 50.0)  # IoU with A = 20·40 / (2·1600 - 800) = 1/3
    assert box_iou(shifted, np.array([A]))[0] == pytest.approx(1 / 3)
    result = score_detections([dets((shifted, 0.9, 0.0))], [ImageLabel(A, 0.0)])
    assert result.ap50 == 0.0
    assert (result.false_positives, result.missed) == (1, 1)
    loose = score_detections([dets((shifted, 0.9, 0.0))], [ImageLabel(A, 0.0)], iou=0.3)
    assert loose.ap50 == pytest.approx(1.0)


def test_yaw_errors_wrap_at_pi() -> None:
    deg = math.radians
    result = score_detections(
        [dets((A, 0.9, deg(89.0))), dets((B, 0.9, deg(-80.0))), dets((A, 0.9, deg(10.0)))],
        [ImageLabel(A, deg(-89.0)), ImageLabel(B, deg(100.0)), ImageLabel(A, deg(190.0))],
    )
    # 89 vs -89: 2°; -80 vs 100 (= -80 + 180): 0°; 10 vs 190: 0°.
    assert result.yaw_error_median_deg == pytest.approx(0.0, abs=1e-9)
    assert result.yaw_error_p90_deg == pytest.approx(1.6)  # numpy's linear percentile of 0, 0, 2


def test_no_ground_truth_gives_no_ap_and_no_yaw() -> None:
    result = score_detections([dets((A, 0.5, 0.0))], [ImageLabel(None)])
    assert result.ap50 is None and result.yaw_error_median_deg is None
    assert result.false_positives == 1
    json.dumps(result.to_json())  # None is JSON's null


def test_all_point_ap_interpolates_precision_from_the_right() -> None:
    # tp fp tp, 2 ground truths: precision 1 up to recall 1/2, then 2/3 up to recall 1.
    assert average_precision(np.array([True, False, True]), 2) == pytest.approx(5 / 6)
    assert average_precision(np.array([False, True]), 1) == pytest.approx(0.5)
    assert average_precision(np.array([], dtype=bool), 3) == 0.0


def test_detections_and_labels_must_pair_up() -> None:
    with pytest.raises(ValueError, match="images"):
        score_detections([dets()], [])
