"""Visual augmentation (augmentation paper, Sec. IV, Fig. 4): the robot sweeps its wrist
camera through poses in a cone pointing at the demonstrated grasp point, and every frame is
labelled from proprioception alone.

It runs as a client of the daemon, as any vision process does. The cone's poses
(``vision.cone``), in an order that travels little, are the waypoints of sweeps: each sweep
starts with a ``move_to_pose`` to its first waypoint and then follows the rest as one
``track_trajectory`` at a slow, steady pace, while the camera streams. Every frame is
stamped with its exposure on the device clock (docs/protocol.md), so it is paired with the
state of that instant: the camera's pose is that state's end-effector pose times the
hand-eye calibration from ``tf``, and the label is the demonstrated gripper's volume
projected into that view (``vision.labels``), a box and the grasp's yaw in the image.
Taking the views in motion, rather than stopping at each, is what makes 2500 images a
matter of minutes: the camera gives 15 of them per second of device time.

Views the arm could only reach with a joint near its limit are left out before they are
asked for (``Reach``: IK on Franka's DH table, each view of a sweep solved from the one before
it and halfway between, pulled to the posture the collection started from, which every move
and sweep pulls the arm's redundancy back to).

Nothing here reads the simulator's ground truth. In sim the caller may pass
``change_appearance``, which asks the daemon's sim services for a new look of the scene
(domain randomization) before every sweep of ``appearance_every`` images. A sweep the arm
cannot make (a waypoint out of reach, a safety stop) ends early and the next one starts:
its frames up to then are kept, the failure is counted in the summary, never hidden.
"""

from __future__ import annotations

import itertools
import logging
import math
import re
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from controller.client import ClientError, TetherClient
from drivers.panda.ik import solve_ik
from drivers.panda.kinematics import flange_pose
from drivers.spatial import quat_xyzw_from_matrix, rotation_error, so3_exp, so3_log
from vision.camera_feed import CameraFeed, CameraFrame, CameraSilentError, FrameError
from vision.cone import ConeSpec, cone_axis, order_for_travel, sample_camera_poses
from vision.dataset import DatasetWriter
from vision.grasp_demo import GraspDemonstration
from vision.labels import Box, grasp_yaw_rad, project_box
from vision.state_history import StateHistory

log = logging.getLogger(__name__)

#: The move to a sweep's start: peak speeds [m/s], [rad/s], and what counts as arrived [m,
#: rad]. The label uses the pose the arm reached, not the one it was sent to.
MOVE_SPEED_M_PER_S = 0.3
MOVE_ANGULAR_SPEED_RAD_PER_S = 1.2
POSITION_TOLERANCE_M = 0.004
ROTATION_TOLERANCE_RAD = 0.03
SETTLE_TIME_S = 1.0
MOVE_TIMEOUT_S = 30.0
#: The sweep's pace between waypoints [m/s], [rad/s], and its shortest leg [s]: slow enough
#: that a frame is sharp on a real camera and that the impedance controller tracks closely.
SWEEP_SPEED_M_PER_S = 0.12
SWEEP_ANGULAR_SPEED_RAD_PER_S = 0.8
MIN_LEG_S = 0.25
#: About this many frames fall in one leg, at the sim camera's 15 Hz: a waypoint per five
#: images keeps every view a fresh one.
IMAGES_PER_WAYPOINT = 5
#: Joint 7's range the views keep to [rad]: the Panda's ±2.897 less room for the tracking.
WRIST_RANGE_RAD = 2.3
#: A view is kept only where the arm reaches it with every joint this far inside its limits
#: [rad] (IK from the collection's posture, which the sweeps pull the redundancy back to):
#: tracking and the elbow's give took joint 6 0.13 rad past its IK solution in a sweep, and
#: the safety stop trips 0.05 rad before the limit.
LIMIT_ROOM_RAD = 0.35
#: Half a turn about a camera's optical axis (z).
_HALF_TURN = np.diag([-1.0, -1.0, 1.0, 1.0])
#: Largest joint step between the poses of a way from one posture to another [rad], and
#: the pace along it (as ``sweep_spec``'s: [m/s], [rad/s], shortest leg [s]); the shortest
#: leg keeps every joint under 0.6 rad/s, as near the wrist's singularity a small turn of
#: the hand is a fast one of joint 5 (a 0.1 s leg tripped its velocity limit).
PATH_STEP_RAD = 0.15
TRAVEL_PACE = (0.2, 1.0, PATH_STEP_RAD / 0.6)
#: A camera silent this long ends the sweep [s] (CameraSilentError), counted as a failure:
#: a render process starved on a loaded host goes quiet for seconds (the next look starts
#: the sim's renderer anew), a pulled cable for good (``MAX_FAILED_SWEEPS`` then end it).
FRAME_TIMEOUT_S = 15.0
#: This many sweeps failing in a row ends a collection: the arm is stuck somewhere.
MAX_FAILED_SWEEPS = 5
#: Images per sweep, and per look in sim. A detector generalizes across looks by the number
#: it saw: 2500 images of latch lock 1 at a look per 100 asked (48 taken, as sweeps end
#: early) found the grasp in 15 held-out looks at AP50 0.93 (own colours 0.84), at a look
#: per 40 (21 taken) at 0.995 (0.976); a look costs the sim 3-9 s, 2500 images 9.2 min.
IMAGES_PER_LOOK = 40


class CollectError(RuntimeError):
    """A collection that cannot go on; the message says why and what was kept."""


@dataclass
class CollectSummary:
    images: int = 0
    labelled: int = 0
    failed_sweeps: int = 0
    #: Sweeps left out before the arm moved, none of their views within reach.
    skipped_sweeps: int = 0
    #: Failures counted by kind (``_kind``), and the last one in full.
    failures: dict[str, int] = field(default_factory=dict)
    last_failure: str = ""

    def count_failure(self, reason: str) -> None:
        log.info("failed: %s", reason)
        kind = _kind(reason)
        self.failures[kind] = self.failures.get(kind, 0) + 1
        self.last_failure = reason

    appearance_changes: int = 0
    wall_s: float = 0.0
    device_s: float = 0.0

    def to_json(self) -> dict[str, Any]:
        return {
            **self.__dict__,
            "wall_s": round(self.wall_s, 1),
            "device_s": round(self.device_s, 1),
        }


def grasp_label(
    demo: GraspDemonstration,
    base_T_camera: NDArray[np.float64],
    camera_matrix: NDArray[np.float64],
    image_size_wh: tuple[int, int],
) -> tuple[Box | None, float | None]:
    """The demonstrated grasp as seen from ``base_T_camera``: its box and yaw, or (None,
    None) where it is out of view (``vision.labels``)."""
    grasp = demo.base_T_tcp_grasp
    box = project_box(grasp, base_T_camera, camera_matrix, image_size_wh, demo.grasp_width_m)
    if box is None:
        return None, None
    return box, grasp_yaw_rad(grasp, base_T_camera, camera_matrix)


def target_tcp_pose(
    base_T_camera: NDArray[np.float64], tcp_T_camera: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The end-effector pose (4, 4) that puts the wrist camera at ``base_T_camera``."""
    out: NDArray[np.float64] = base_T_camera @ np.linalg.inv(tcp_T_camera)
    return out


def move_spec(
    base_T_tcp: NDArray[np.float64], posture_rad: NDArray[np.float64] | None = None
) -> dict[str, Any]:
    """A ``move_to_pose`` skill to ``base_T_tcp``, the arm's redundancy pulled toward
    ``posture_rad`` (7,) if given."""
    return {
        "type": "move_to_pose",
        "timeout_s": MOVE_TIMEOUT_S,
        **_posture(posture_rad),
        "params": {
            "position_m": base_T_tcp[:3, 3].tolist(),
            "quaternion_xyzw": list(quat_xyzw_from_matrix(base_T_tcp[:3, :3])),
            "max_speed_m_per_s": MOVE_SPEED_M_PER_S,
            "max_angular_speed_rad_per_s": MOVE_ANGULAR_SPEED_RAD_PER_S,
            "position_tolerance_m": POSITION_TOLERANCE_M,
            "rotation_tolerance_rad": ROTATION_TOLERANCE_RAD,
            "settle_time_s": SETTLE_TIME_S,
        },
    }


def collect(
    client: TetherClient,
    feed: CameraFeed,
    demo: GraspDemonstration,
    out: str | Path,
    images: int,
    cone: ConeSpec | None = None,
    seed: int = 0,
    change_appearance: Callable[[int], dict[str, Any]] | None = None,
    appearance_every: int = IMAGES_PER_LOOK,
    overwrite: bool = False,
    progress: Callable[[int, int], None] | None = None,
    randomization: dict[str, Any] | None = None,
) -> CollectSummary:
    """Take ``images`` labelled views of the demonstrated grasp into the dataset folder
    ``out``, in sweeps of ``appearance_every`` images; ``change_appearance(seed)`` (sim only)
    is called before each sweep, and ``randomization`` says in the manifest what it draws.
    The caller holds the command lease and has the hand clear of the mechanism."""
    cone = cone or ConeSpec()
    rng = np.random.default_rng(seed)
    axis = cone_axis(cone, demo.base_T_tcp_grasp, demo.base_T_camera_at_start)
    # Three times the waypoints the images need: sweeps that end early skip some, and views
    # out of reach are left out as each sweep is planned (so IK runs on the visited ones).
    count = 3 * max(2, -(-images // IMAGES_PER_WAYPOINT))
    poses = sample_camera_poses(demo.base_T_tcp_grasp[:3, 3], axis, cone, count, rng)
    now = client.state(timeout_s=5.0)
    reach = Reach(now.q.copy(), np.linalg.inv(flange_pose(now.q)) @ now.ee_pose, demo.tcp_T_camera)
    poses = within_wrist_range(poses, now.ee_pose, float(now.q[6]), demo.tcp_T_camera)
    here = now.ee_pose @ demo.tcp_T_camera
    off_axis = np.arccos(np.clip(-(poses[:, :3, 2] @ axis), -1.0, 1.0))
    centre = next((v for v in map(reach.view, poses[np.argsort(off_axis)]) if v is not None), None)
    home_q = None if centre is None else reach.joints(centre, reach.posture_rad)
    if home_q is None:
        raise CollectError(f"the arm reaches none of the cone's {count} views")
    nearest = int(np.argmin(np.linalg.norm(poses[:, :3, 3] - here[:3, 3], axis=1)))
    waypoints = [
        target_tcp_pose(poses[i], demo.tcp_T_camera) for i in order_for_travel(poses, start=nearest)
    ]
    per_sweep = max(2, -(-appearance_every // IMAGES_PER_WAYPOINT) + 1)
    summary = CollectSummary()
    began, device_began = time.perf_counter(), client.state().time_s
    manifest = {
        "mechanism": demo.metadata.get("mechanism", demo.metadata.get("scene", "")),
        "demo": str(demo.path),
        "camera": {
            "image_size_wh": list(demo.image_size_wh),
            "tcp_T_camera": _rows(demo.tcp_T_camera),
        },
        "cone": cone.model_dump(mode="json") | {"axis_base": axis.tolist(), "seed": seed},
        "randomization": {
            "appearance_every": appearance_every if change_appearance else 0,
            **(randomization or {}),
        },
    }
    with DatasetWriter(out, manifest, overwrite=overwrite) as writer:
        sweep = _Sweep(client, feed, demo, writer, summary, progress, images, reach)
        failures_in_a_row = 0
        while summary.images < images and waypoints:
            legs, waypoints = waypoints[:per_sweep], waypoints[per_sweep - 1 :]
            if len(waypoints) < 2:
                waypoints = []
            appearance_seed = 0
            if change_appearance is not None:
                appearance_seed = int(rng.integers(0, 2**31))
                change_appearance(appearance_seed)
                summary.appearance_changes += 1
            quota = min(images, summary.images + appearance_every)
            failed, skipped = summary.failed_sweeps, summary.skipped_sweeps
            sweep.run(legs, quota, appearance_seed)
            if summary.skipped_sweeps > skipped:
                # Planned out before the arm moved: a stretch of the cone out of reach (a
                # drawer's views from below need joint 6 past its limit), not a stuck arm.
                continue
            if summary.failed_sweeps == failed:
                failures_in_a_row = 0
                continue
            failures_in_a_row += 1
            # After a failure (a view out of reach, a safety stop), back to the cone's
            # centre, away from the joint limits, and on past the views near the failed one
            # (the travel order keeps neighbours together).
            waypoints = waypoints[per_sweep:]
            _back_home(client, reach, home_q, summary)
            if failures_in_a_row >= MAX_FAILED_SWEEPS:
                raise CollectError(
                    f"{failures_in_a_row} sweeps in a row failed ({summary.failures}; the"
                    f" last: {summary.last_failure}); {summary.images} images kept in {out}"
                )
    if summary.images < images:
        log.warning(
            "%d of the %d images asked for: the cone's views ran out (%d sweeps out of reach,"
            " %d failed)",
            summary.images,
            images,
            summary.skipped_sweeps,
            summary.failed_sweeps,
        )
    summary.wall_s = time.perf_counter() - began
    summary.device_s = client.state().time_s - device_began
    return summary


def _back_home(
    client: TetherClient, reach: Reach, home_q: NDArray[np.float64], summary: CollectSummary
) -> None:
    """The arm back to the cone's centre after a failed sweep. A way back that fails too is
    counted, and the next sweep's travel starts from there (the safety layer never blocks
    backing out of a limit)."""
    now = client.state(timeout_s=5.0)
    if now.mode == "stopped":  # a stop the arm must recover from
        client.set_mode("hold")
    reason = travel(client, reach, now.q, home_q)
    if reason:
        summary.count_failure(f"way back {reason}")


def within_wrist_range(
    base_T_cameras: NDArray[np.float64],
    base_T_tcp_now: NDArray[np.float64],
    q7_now_rad: float,
    tcp_T_camera: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The camera poses (n, 4, 4), each turned half a turn about its optical axis where that
    keeps the wrist's last joint inside ``WRIST_RANGE_RAD``. Joint 7 turns the hand about its
    approach, so a view rolled by r from the present hand needs q7 + r, roughly; the
    gripper's π-symmetry makes the half-turned view the same view for a label (its yaw is
    π-periodic), so every yaw is still covered, within the wrist's reach."""
    out = np.array(base_T_cameras, dtype=np.float64)
    reference = base_T_tcp_now[:3, :3]
    for i, camera in enumerate(out):
        options = (camera, camera @ _HALF_TURN)
        q7 = [
            q7_now_rad + _turn_about_z(reference, (c @ np.linalg.inv(tcp_T_camera))[:3, :3])
            for c in options
        ]
        out[i] = options[int(np.argmin(np.abs(q7)))] if abs(q7[0]) > WRIST_RANGE_RAD else camera
    return out


def _turn_about_z(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    """The angle [rad] that turns rotation ``a`` (3, 3) into ``b`` about its own z axis."""
    relative = a.T @ b
    return math.atan2(relative[1, 0] - relative[0, 1], relative[0, 0] + relative[1, 1])


def sweep_spec(
    waypoints: list[NDArray[np.float64]],
    posture_rad: NDArray[np.float64] | None = None,
    pace: tuple[float, float, float] = (
        SWEEP_SPEED_M_PER_S,
        SWEEP_ANGULAR_SPEED_RAD_PER_S,
        MIN_LEG_S,
    ),
) -> dict[str, Any]:
    """A ``track_trajectory`` through ``waypoints`` (TCP poses (4, 4)) at ``pace`` (speed
    [m/s], angular speed [rad/s], shortest leg [s]; default: the sweep's), the arm's
    redundancy pulled toward ``posture_rad`` (7,) if given."""
    speed, angular_speed, min_leg = pace
    times = [0.0]
    for a, b in itertools.pairwise(waypoints):
        length = float(np.linalg.norm(b[:3, 3] - a[:3, 3]))
        turn = float(np.linalg.norm(rotation_error(b[:3, :3], a[:3, :3])))
        times.append(times[-1] + max(min_leg, length / speed, turn / angular_speed))
    return {
        "type": "track_trajectory",
        "timeout_s": times[-1] + 30.0,
        **_posture(posture_rad),
        "params": {
            "times_s": [round(t, 6) for t in times],
            "positions": [p[:3, 3].tolist() for p in waypoints],
            "quaternions": [list(quat_xyzw_from_matrix(p[:3, :3])) for p in waypoints],
            "hold_s": 0.1,
        },
    }


@dataclass(frozen=True)
class Reach:
    """Which camera views the arm can take, by IK from the Panda's DH table.

    ``posture_rad`` is the posture the collection started from (a natural one, far from the
    limits): every move and sweep pulls the arm's redundancy back to it, or the elbow drifts
    from sweep to sweep (each starts from where the last ended) until a wrist joint meets its
    limit; the IK starts from it and is pulled to it the same way. ``flange_T_tcp`` and
    ``tcp_T_camera`` (4, 4) place the TCP and the camera on the flange.
    """

    posture_rad: NDArray[np.float64]
    flange_T_tcp: NDArray[np.float64]
    tcp_T_camera: NDArray[np.float64]

    def view(self, base_T_camera: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """``base_T_camera`` (4, 4) if the arm reaches it with ``LIMIT_ROOM_RAD`` to spare,
        else the same view turned half a turn about its optical axis (the same label) if
        that is reached, else None."""
        for view in (base_T_camera, base_T_camera @ _HALF_TURN):
            if self.joints(view, self.posture_rad) is not None:
                return view
        return None

    def sweep(
        self, q_now_rad: NDArray[np.float64], base_T_cameras: Iterable[NDArray[np.float64]]
    ) -> tuple[list[NDArray[np.float64]], list[NDArray[np.float64]]]:
        """The views of a sweep (each (4, 4), as given or turned half a turn) that the arm
        takes one after the other from ``q_now_rad`` (7,), with ``LIMIT_ROOM_RAD`` to spare
        at each view and halfway to it, and the joints (7,) [rad] it takes each with; views
        it cannot are left out.

        Each view's joints are solved from the last view's, as the arm moves on from there:
        a view reached from the natural posture can need the other wrist branch from where
        the sweep arrives, and joint 7 then turns into its limit on the way (the stops the
        views checked one by one still met)."""
        q = np.asarray(q_now_rad, dtype=np.float64)
        here = flange_pose(q) @ self.flange_T_tcp @ self.tcp_T_camera
        views: list[NDArray[np.float64]] = []
        joints: list[NDArray[np.float64]] = []
        for camera in base_T_cameras:
            for view in (camera, camera @ _HALF_TURN):
                halfway = self.joints(_between(here, view), q)
                reached = None if halfway is None else self.joints(view, halfway)
                if reached is not None:
                    views.append(view)
                    joints.append(reached)
                    q, here = reached, view
                    break
        return views, joints

    def joints(
        self, base_T_camera: NDArray[np.float64], q_seed_rad: NDArray[np.float64]
    ) -> NDArray[np.float64] | None:
        """Joints (7,) [rad] that put the camera at ``base_T_camera`` with room to spare,
        solved from ``q_seed_rad`` and pulled to the posture; None where none was found."""
        target = base_T_camera @ np.linalg.inv(self.tcp_T_camera)
        return solve_ik(
            target, q_seed_rad, self.flange_T_tcp, LIMIT_ROOM_RAD, posture=self.posture_rad
        )

    def path(
        self, q_from_rad: NDArray[np.float64], q_to_rad: NDArray[np.float64]
    ) -> list[NDArray[np.float64]]:
        """TCP poses (4, 4) along the straight line from ``q_from_rad`` to ``q_to_rad`` in
        joint space, ``PATH_STEP_RAD`` apart at most at any joint: a Cartesian trajectory
        that turns the wrist the way its joints allow (a move's shortest turn can take
        joint 7 into its limit, the way a stopped arm came)."""
        a, b = np.asarray(q_from_rad, dtype=np.float64), np.asarray(q_to_rad, dtype=np.float64)
        steps = max(1, math.ceil(float(np.abs(b - a).max()) / PATH_STEP_RAD))
        return [flange_pose(a + (b - a) * k / steps) @ self.flange_T_tcp for k in range(steps + 1)]


def _between(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """The pose halfway from ``a`` to ``b`` (4, 4): the position's midpoint, the rotation
    half its way along the shortest turn (as the trajectory's slerp goes)."""
    out = np.eye(4)
    out[:3, :3] = a[:3, :3] @ so3_exp(0.5 * so3_log(a[:3, :3].T @ b[:3, :3]))
    out[:3, 3] = 0.5 * (a[:3, 3] + b[:3, 3])
    return out


@dataclass
class _Sweep:
    """One sweep at a time: to its start, then along it, labelling the frames it takes."""

    client: TetherClient
    feed: CameraFeed
    demo: GraspDemonstration
    writer: DatasetWriter
    summary: CollectSummary
    progress: Callable[[int, int], None] | None
    images: int
    reach: Reach

    def run(self, waypoints: list[NDArray[np.float64]], quota: int, appearance_seed: int) -> None:
        # The wrist's range from where the arm is now: the estimate is good near the hand.
        now = self.client.state(timeout_s=5.0)
        hand_eye = self.demo.tcp_T_camera
        cameras = within_wrist_range(
            np.array([w @ hand_eye for w in waypoints]), now.ee_pose, float(now.q[6]), hand_eye
        )
        views, joints = self.reach.sweep(now.q, cameras)
        waypoints = [target_tcp_pose(c, hand_eye) for c in views]
        if len(waypoints) < 2:
            self.summary.skipped_sweeps += 1
            self.summary.count_failure("no two views of the sweep within reach")
            return
        posture = self.reach.posture_rad
        reason = travel(self.client, self.reach, now.q, joints[0])
        if reason:
            self._failed(f"start {reason}")
            return
        with self.client.subscribe_state(capacity=20_000) as states:
            skill_id = self.client.start_skill(sweep_spec(waypoints, posture))
            started_s = self.client.state(timeout_s=5.0).time_s
            history = StateHistory()
            while self.summary.images < quota:
                try:
                    frame = self.feed.frame(timeout_s=FRAME_TIMEOUT_S)
                except FrameError:
                    continue
                except CameraSilentError as exc:  # the next look restarts a sim's renderer
                    self._abort(skill_id)
                    self._failed(str(exc))
                    return
                history.extend(states.drain())
                status = self.client.skill_status(skill_id)
                if frame.stamp_ns * 1e-9 < started_s:
                    continue  # exposed before the sweep began
                pose = history.at(frame.stamp_ns * 1e-9)
                if pose is not None:
                    self._label(frame, pose, appearance_seed)
                if status.status != "running":
                    if not status.ok:
                        self._failed(status.message or status.status)
                    break
            else:
                self._abort(skill_id)

    def _abort(self, skill_id: str) -> None:
        try:
            self.client.abort_skill(skill_id)
        except ClientError:
            pass  # it ended meanwhile

    def _label(self, frame: CameraFrame, base_T_tcp: NDArray[np.float64], seed: int) -> None:
        demo = self.demo
        base_T_camera = base_T_tcp @ demo.tcp_T_camera
        size = (frame.color.shape[1], frame.color.shape[0])
        box, yaw = grasp_label(demo, base_T_camera, frame.camera_matrix, size)
        self.summary.labelled += box is not None
        self.writer.add(
            frame.color,
            frame.depth_m,
            frame.camera_matrix,
            base_T_camera,
            box,
            yaw,
            frame.stamp_ns,
            seed,
        )
        self.summary.images += 1
        if self.progress is not None:
            self.progress(self.summary.images, self.images)

    def _failed(self, reason: str) -> None:
        self.summary.failed_sweeps += 1
        self.summary.count_failure(reason)


def _posture(posture_rad: NDArray[np.float64] | None) -> dict[str, list[float]]:
    return {} if posture_rad is None else {"posture_rad": [float(q) for q in posture_rad]}


def travel(
    client: TetherClient,
    reach: Reach,
    q_from_rad: NDArray[np.float64],
    q_to_rad: NDArray[np.float64],
) -> str:
    """Take the arm from ``q_from_rad`` (where it is) to ``q_to_rad`` (7,) [rad]: along
    ``Reach.path``, then settled there by a move; "" when it got there, else why not."""
    path = reach.path(q_from_rad, q_to_rad)
    spec = sweep_spec(path, reach.posture_rad, TRAVEL_PACE)
    reason = _run(client, spec, spec["timeout_s"]) if len(path) > 2 else ""
    return reason or _run(client, move_spec(path[-1], reach.posture_rad), MOVE_TIMEOUT_S)


def _run(client: TetherClient, spec: dict[str, Any], timeout_s: float) -> str:
    """Run a skill to its end; "" when it ended well, else why not."""
    try:
        result = client.run_skill(spec, timeout_s=timeout_s, check=False)
    except ClientError as exc:
        return f"{type(exc).__name__}: {exc}"
    return "" if result.ok else result.message or result.status


def _kind(message: str) -> str:
    """A failure's message without its measurements (joint numbers kept), to count failures
    of one kind together."""
    return re.sub(r"-?\d+\.\d+", "#", message)[:120]


def _rows(matrix: NDArray[np.float64]) -> list[list[float]]:
    return [[float(v) for v in row] for row in matrix]
