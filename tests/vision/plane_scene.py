"""A scene the vision tests can compute exactly: a grasp above a flat surface (the knob's
top), cameras looking at it, the surface's depth image and the grasp's label."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from vision.grasp_target import DemoView
from vision.labels import Box, grasp_yaw_rad, project_box

K = np.array([[307.0, 0.0, 159.5], [0.0, 307.0, 119.5], [0.0, 0.0, 1.0]])
W, H = 320, 240
SURFACE_Z_M = 0.05  # the knob's top, a plane the camera sees
WIDTH_M = 0.04
DOWN = np.array([0.0, 0.0, -1.0])


def grasp_at(turn_deg: float, xy_m: tuple[float, float] = (0.6, 0.02)) -> np.ndarray:
    """A grasp 2 cm below the surface at ``xy_m``, approaching straight down, its closing
    axis turned ``turn_deg`` about the approach."""
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_euler("xz", [180, turn_deg], degrees=True).as_matrix()
    pose[:3, 3] = [xy_m[0], xy_m[1], SURFACE_Z_M - 0.02]
    return pose


def camera_looking_at(
    grasp: np.ndarray, tilt_deg: float, azimuth_deg: float, roll_deg: float
) -> np.ndarray:
    """A camera 0.3 m from the grasp, tilted from straight above, looking at it."""
    direction = Rotation.from_euler("zy", [azimuth_deg, tilt_deg], degrees=True).apply([0, 0, 1])
    at = grasp[:3, 3] + 0.3 * direction
    z = -direction
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    rotation = np.column_stack((x, np.cross(z, x), z))
    rotation = rotation @ Rotation.from_euler("z", roll_deg, degrees=True).as_matrix()
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = rotation, at
    return pose


def depth_image(camera: np.ndarray) -> np.ndarray:
    """The plane z = SURFACE_Z_M rendered: each pixel's ray met with it, z in the camera."""
    u, v = np.meshgrid(np.arange(W, dtype=float), np.arange(H, dtype=float))
    rays = np.stack(((u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)), -1)
    rays_base = rays @ camera[:3, :3].T
    # The ray's z in the camera is 1, so its depth is the scale that meets the plane.
    depth: np.ndarray = (SURFACE_Z_M - camera[2, 3]) / rays_base[..., 2]
    return depth


def label(grasp: np.ndarray, camera: np.ndarray) -> tuple[Box, float] | None:
    """The grasp's label box and yaw in the camera's image, None out of view."""
    box = project_box(grasp, camera, K, (W, H), WIDTH_M)
    return None if box is None else (box, grasp_yaw_rad(grasp, camera, K))


def view(grasp: np.ndarray, camera: np.ndarray) -> tuple[Box, float, np.ndarray]:
    """The label box, yaw and depth image of a grasp in view."""
    seen = label(grasp, camera)
    assert seen is not None
    return seen[0], seen[1], depth_image(camera)


def demo_views(n: int, seed: int = 0) -> list[DemoView]:
    """A demonstration's ``n`` views of a grasp turned 20°, from cameras up to 20° off
    straight above, all around it, rolled up to 60°."""
    rng = np.random.default_rng(seed)
    demo = grasp_at(20.0)
    views = []
    for _ in range(n):
        camera = camera_looking_at(demo, *rng.uniform([0, -180, -60], [20, 180, 60]))
        box, _, depth = view(demo, camera)
        views.append(DemoView(box, depth, K, camera, demo))
    return views
