"""The grasp servo through a sim daemon, as ``tether vision servo`` runs it: with a
detector that sees nothing it holds and gives up, the arm where it was; with one that sees
the demonstrated grasp it brings the hand to the pre-grasp pose, and the fingers close on the
knob there (both pads on it, by the sim's ground truth, with no weld). The detector here is the
demonstration's label projected into each frame (proprioception only), so the test is of
the servo, not of a trained network."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from controller.client import TetherClient
from drivers.spatial import pose_error
from tests.vision.demo_setup import SCENE, SEED
from tether.daemon_process import DaemonProcess
from vision.camera_feed import CameraFeed, CameraFrame
from vision.collect import grasp_label
from vision.evaluation import ImageDetections
from vision.grasp_demo import GraspDemonstration, load_grasp_demonstration
from vision.servo import close_on_grasp, servo_to_pregrasp
from vision.servo_law import ServoConfig, standoff


class DemoLabel:
    """Detects the demonstrated grasp where its label says it is in the frame."""

    def __init__(self, demo: GraspDemonstration) -> None:
        self.demo = demo

    def __call__(self, frame: CameraFrame, base_T_camera: NDArray[np.float64]) -> ImageDetections:
        size = self.demo.image_size_wh
        box, yaw = grasp_label(self.demo, base_T_camera, frame.camera_matrix, size)
        if box is None or yaw is None:
            return ImageDetections.empty()
        return ImageDetections(np.array([box.xyxy]), np.array([0.95]), np.array([yaw]))


def test_the_servo_holds_on_nothing_seen_and_reaches_the_pregrasp_on_a_grasp_seen(
    grasp_demo: Path,
) -> None:
    demo = load_grasp_demonstration(grasp_demo)
    daemon = DaemonProcess(("--scene", SCENE, "--seed", str(SEED), "--camera-hz", "15")).start()
    try:
        with TetherClient(transport=daemon.transport) as client, client.control():
            client.extension("sim").reset(start="free")
            client.set_mode("hold")
            with CameraFeed(client.session, client.keys) as feed:
                start = client.state(timeout_s=5.0).ee_pose
                blind = servo_to_pregrasp(
                    client,
                    feed,
                    lambda f, c: ImageDetections.empty(),
                    demo,
                    ServoConfig(give_up_s=2.0),
                    timeout_s=10.0,
                )
                assert blind.status == "gave_up"
                # Nothing seen is held, then searched for; a frame late under load
                # (camera_silent) is held too.
                assert {"no_detection", "searching"} <= set(blind.statuses)
                holding = {"no_detection", "searching", "camera_silent", "gave_up"}
                assert set(blind.statuses) <= holding
                held = client.state(timeout_s=5.0).ee_pose
                # No lunge: the search went toward the demonstrated grasp backed off past
                # the pre-grasp, never nearer the grasp than that or than the start.
                config = ServoConfig()
                search = standoff(demo.base_T_tcp_grasp, config.standoff_m + config.search_back_m)
                grasp_at, approach = demo.base_T_tcp_grasp[:3, 3], demo.base_T_tcp_grasp[:3, 2]

                def back_m(pose: np.ndarray) -> float:
                    return -float((pose[:3, 3] - grasp_at) @ approach)

                assert back_m(held) > min(back_m(start), back_m(search)) - 0.003
                to_search = [np.linalg.norm(p[:3, 3] - search[:3, 3]) for p in (start, held)]
                assert to_search[1] < to_search[0] - 0.005
                seen = servo_to_pregrasp(client, feed, DemoLabel(demo), demo, timeout_s=40.0)
                assert seen.status == "reached", seen.to_json()
                reached = client.state(timeout_s=5.0).ee_pose
                assert seen.goal is not None
                grasp = close_on_grasp(client, np.array(seen.goal), demo)
                truth = client.extension("sim").ground_truth()
        target = standoff(demo.base_T_tcp_grasp, ServoConfig().standoff_m)
        error = pose_error(target, reached)
        assert np.linalg.norm(error[:3]) < 0.01 and np.linalg.norm(error[3:]) < 0.05
        assert seen.to_json()["frame_to_twist_ms"]["p50"] is not None
        # Closed on the knob, both pads on it, and no weld: a grasp by friction.
        assert grasp.reached and grasp.closed, grasp.to_json()
        assert truth.fingers_on_knob == 2 and not truth.grasped
    finally:
        daemon.stop()
