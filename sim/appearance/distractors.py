"""Where distractor objects may stand on the table, and drawing them there.

They stand away from what the arm works on: at least ``CLEARANCE_M`` from every part of the
mechanism (its geoms' bounding circles at the closed state), outside a corridor along the
arm's way from its base to the grasp, and clear of the robot's base and of each other, but
near enough to the mechanism to be in the wrist camera's view of it.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from sim.appearance.look import Distractor, Shape
from sim.rig.scene import TABLE_CENTER_X_M, TABLE_HALF_SIZE_M
from sim.scenes import Scene

#: Gap between a distractor and the mechanism's parts [m].
CLEARANCE_M = 0.10
#: Half-width of the arm's corridor from its base to the grasp, and the base's radius [m].
CORRIDOR_HALF_WIDTH_M = 0.12
BASE_RADIUS_M = 0.3
#: Farthest a distractor stands from the mechanism's centre [m].
SPREAD_M = 0.45
#: Gap between two distractors [m].
GAP_M = 0.02
#: Where the camera looks in a scene without a mechanism: in front of the robot (base frame).
EMPTY_TARGET_XY_M = (0.55, 0.0)
_TRIES = 400
_SHAPES: tuple[Shape, ...] = ("box", "cylinder", "capsule")


@dataclass(frozen=True)
class KeepOut:
    """Circles (x, y, radius) [m] to stay ``CLEARANCE_M`` away from, the arm's corridor (from
    the base to ``grasp_xy_m``, if there is a mechanism) and the centre to stay near."""

    circles: tuple[tuple[float, float, float], ...]
    grasp_xy_m: tuple[float, float] | None
    center_xy_m: tuple[float, float]


def keep_out(scene: Scene) -> KeepOut:
    """What the distractors of ``scene`` must keep clear of, from its own model."""
    mechanism = scene.mechanism
    if mechanism is None:
        return KeepOut((), None, EMPTY_TARGET_XY_M)
    model = (scene.own or scene).spec.copy().compile()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    circles = []
    for geom in range(model.ngeom):
        body = model.body(model.geom_bodyid[geom]).name
        if body.startswith(mechanism.prefix):
            x, y = data.geom_xpos[geom, :2]
            circles.append((float(x), float(y), float(model.geom_rbound[geom])))
    grasp = data.site_xpos[model.site(mechanism.full(mechanism.grasp_site)).id]
    xy = np.array([c[:2] for c in circles])
    center = xy.mean(axis=0) if len(xy) else grasp[:2]
    return KeepOut(
        tuple(circles), (float(grasp[0]), float(grasp[1])), (float(center[0]), float(center[1]))
    )


def draw_distractors(rng: np.random.Generator, count: int, zone: KeepOut) -> tuple[Distractor, ...]:
    """Up to ``count`` distractors placed by rejection sampling; fewer where the free table
    near the mechanism runs out (the look's summary lists those placed)."""
    placed: list[Distractor] = []
    for _ in range(count):
        for _ in range(_TRIES):
            candidate = _draw_one(rng, zone)
            if _fits(candidate, zone, placed):
                placed.append(candidate)
                break
    return tuple(placed)


def _draw_one(rng: np.random.Generator, zone: KeepOut) -> Distractor:
    shape = _SHAPES[int(rng.integers(len(_SHAPES)))]
    if shape == "box":
        size = (rng.uniform(0.015, 0.04), rng.uniform(0.015, 0.04), rng.uniform(0.015, 0.05))
    elif shape == "cylinder":
        size = (rng.uniform(0.015, 0.035), rng.uniform(0.02, 0.06), 0.0)
    else:
        size = (rng.uniform(0.012, 0.025), rng.uniform(0.02, 0.05), 0.0)
    radius = rng.uniform(0.0, SPREAD_M)
    angle = rng.uniform(0.0, 2 * np.pi)
    cx, cy = zone.center_xy_m
    return Distractor(
        shape=shape,
        size_m=(float(size[0]), float(size[1]), float(size[2])),
        xy_m=(float(cx + radius * np.cos(angle)), float(cy + radius * np.sin(angle))),
        yaw_rad=float(rng.uniform(-np.pi, np.pi)),
        rgba=(*(float(c) for c in rng.uniform(0.05, 0.95, 3)), 1.0),  # type: ignore[arg-type]
        density_kg_per_m3=float(rng.uniform(300.0, 1200.0)),
        friction=float(rng.uniform(0.5, 1.0)),
    )


def _fits(d: Distractor, zone: KeepOut, placed: list[Distractor]) -> bool:
    r = d.footprint_radius_m
    p = np.array(d.xy_m)
    half_x, half_y = TABLE_HALF_SIZE_M[0], TABLE_HALF_SIZE_M[1]
    on_table = abs(p[0] - TABLE_CENTER_X_M) <= half_x - r and abs(p[1]) <= half_y - r
    if not on_table or np.linalg.norm(p) < BASE_RADIUS_M + r:
        return False
    for x, y, rbound in zone.circles:
        if np.hypot(p[0] - x, p[1] - y) < rbound + CLEARANCE_M + r:
            return False
    if zone.grasp_xy_m is not None:
        end = np.array(zone.grasp_xy_m)
        t = float(np.clip(p @ end / (end @ end), 0.0, 1.0))
        if np.linalg.norm(p - t * end) < CORRIDOR_HALF_WIDTH_M + r:
            return False
    return all(
        np.hypot(p[0] - o.xy_m[0], p[1] - o.xy_m[1]) >= r + o.footprint_radius_m + GAP_M
        for o in placed
    )
