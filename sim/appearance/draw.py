"""A randomized look drawn from a seed, for training a detector that must ignore what is
not the task (the augmentation paper, Sec. IV: locks whose backbones differ, distractors).

Each part draws from a generator of its own (the seed and the part's name), so choosing
other parts, or more distractors, leaves a part's draw as it was. The ranges stay within
what a lab could show: ordinary colours and patterns, one to three lights from above, the
D435's noise from half to twice its model.
"""

from __future__ import annotations

import dataclasses
import zlib

import numpy as np

from sim.appearance.distractors import KeepOut, draw_distractors, keep_out
from sim.appearance.knob import DIAMETER_RANGE_M, MAX_SHIFT_M, RADIUS_RANGE_M, require_knob
from sim.appearance.look import (
    AppearanceOptions,
    Background,
    CameraNoise,
    KnobShape,
    Light,
    Lighting,
    Look,
    MechanismLook,
    Rgb,
)
from sim.appearance.textures import PATTERNS, Finish
from sim.scenes import Scene

#: The knob is the detector's task-relevant feature, shared by the paper's locks: its colour
#: only varies in brightness, as under other light, so the feature the detector learns stays.
KNOB_GAIN_RANGE = (0.85, 1.15)
#: At least this much light (the brightest diffuse channel of all lights plus ambient).
MIN_LIGHT = 0.6


def draw_look(options: AppearanceOptions, zone: KeepOut) -> Look:
    """The look ``options`` ask for (``randomize`` must be set), around ``zone``."""
    parts = set(options.parts)

    def rng(stream: str) -> np.random.Generator:
        return np.random.default_rng([options.seed, zlib.crc32(stream.encode())])

    table = _surface(rng("table"), uniform=True) if "table" in parts else None
    knob = _knob(rng("knob")) if "knob" in parts else None
    if knob is not None:  # the lock moves by up to this much: its distractors stay as far
        circles = tuple((x, y, r + MAX_SHIFT_M) for x, y, r in zone.circles)
        zone = dataclasses.replace(zone, circles=circles)
    return Look(
        seed=options.seed,
        table=table[0] if table else None,
        table_rgb=table[1] if table else None,
        mechanism=_mechanism(rng("mechanism")) if "mechanism" in parts else None,
        background=_background(rng("background")) if "background" in parts else None,
        lighting=_lighting(rng("lighting"), zone.center_xy_m) if "lighting" in parts else None,
        camera=_camera(rng("camera")) if "camera" in parts else None,
        distractors=draw_distractors(rng("distractors"), options.distractors, zone),
        knob=knob,
        handle_rgb=_handle(rng("handle")) if "handle" in parts else None,
    )


def look_for(scene: Scene, options: AppearanceOptions) -> Look | None:
    """The look ``options`` ask of ``scene``; None for its own. Raises ValueError if the
    ``knob`` part is asked of a scene without a latch lock's knob."""
    if not options.randomize:
        return None
    if "knob" in options.parts:
        require_knob(scene.own or scene)
    return draw_look(options, keep_out(scene))


#: The grasped part's colour drawn for the ``handle`` part: a grey from near black to near
#: white (drawer 2's handle is 0.15, drawer 1's 0.7), tinted a little.
HANDLE_GREY_RANGE = (0.08, 0.9)
HANDLE_TINT = 0.08


def _handle(rng: np.random.Generator) -> Rgb:
    grey = rng.uniform(*HANDLE_GREY_RANGE)
    r, g, b = np.clip(grey + rng.uniform(-HANDLE_TINT, HANDLE_TINT, 3), 0.0, 1.0)
    return (float(r), float(g), float(b))


def _knob(rng: np.random.Generator) -> KnobShape:
    return KnobShape(
        radius_m=float(rng.uniform(*RADIUS_RANGE_M)),
        diameter_m=float(rng.uniform(*DIAMETER_RANGE_M)),
    )


def _colour(rng: np.random.Generator, lo: float = 0.08, hi: float = 0.92) -> Rgb:
    r, g, b = rng.uniform(lo, hi, 3)
    return (float(r), float(g), float(b))


def _surface(rng: np.random.Generator, uniform: bool) -> tuple[Finish, Rgb]:
    """A patterned surface in two shades of one colour, or two colours for a checker."""
    pattern = PATTERNS[int(rng.integers(len(PATTERNS)))]
    base = np.array(_colour(rng))
    other = np.array(_colour(rng)) if pattern == "checker" else base * rng.uniform(0.45, 0.8)
    finish = Finish(
        pattern,
        dark_rgb=tuple(float(c) for c in other),  # type: ignore[arg-type]
        light_rgb=tuple(float(c) for c in base),  # type: ignore[arg-type]
        repeat=float(rng.uniform(2.0, 8.0)),
        uniform=uniform,
        specular=float(rng.uniform(0.0, 0.5)),
        shininess=float(rng.uniform(0.0, 0.6)),
        seed=int(rng.integers(2**31)),
    )
    return finish, (float(base[0]), float(base[1]), float(base[2]))


def _mechanism(rng: np.random.Generator) -> MechanismLook:
    pattern = PATTERNS[int(rng.integers(len(PATTERNS)))]
    finish = Finish(
        pattern,
        dark_rgb=(0.55, 0.55, 0.55),  # shades of the body colour (the geoms tint it)
        repeat=float(rng.uniform(6.0, 16.0)),
        specular=float(rng.uniform(0.1, 0.9)),
        shininess=float(rng.uniform(0.1, 0.9)),
        seed=int(rng.integers(2**31)),
    )
    return MechanismLook(
        body_rgb=_colour(rng),
        body_finish=finish,
        moving_rgb=_colour(rng, 0.3, 0.95),
        knob_gain=float(rng.uniform(*KNOB_GAIN_RANGE)),
    )


def _background(rng: np.random.Generator) -> Background:
    floor, floor_rgb = _surface(rng, uniform=True)
    walls, walls_rgb = _surface(rng, uniform=True)
    return Background(
        floor=floor,
        floor_rgb=floor_rgb,
        walls=walls,
        walls_rgb=walls_rgb,
        wall_distance_m=float(rng.uniform(1.6, 3.0)),
        sky_top_rgb=_colour(rng, 0.2, 0.9),
        sky_bottom_rgb=_colour(rng, 0.0, 0.4),
    )


def _lighting(rng: np.random.Generator, center_xy_m: tuple[float, float]) -> Lighting:
    lights = []
    for _ in range(int(rng.integers(1, 4))):
        azimuth = rng.uniform(0.0, 2 * np.pi)
        elevation = rng.uniform(np.deg2rad(35.0), np.deg2rad(90.0))
        flat = np.cos(elevation)
        toward = -np.array([flat * np.cos(azimuth), flat * np.sin(azimuth), np.sin(elevation)])
        pos = np.array([*center_xy_m, 0.0]) - 2.0 * toward
        tint = rng.uniform(0.9, 1.1, 3)
        diffuse = np.clip(rng.uniform(0.25, 0.8) * tint, 0.0, 1.0)
        lights.append(
            Light(
                pos_m=(float(pos[0]), float(pos[1]), float(pos[2])),
                dir=(float(toward[0]), float(toward[1]), float(toward[2])),
                diffuse=(float(diffuse[0]), float(diffuse[1]), float(diffuse[2])),
                specular=(float(rng.uniform(0.0, 0.3)),) * 3,
                directional=bool(rng.integers(2)),
            )
        )
    ambient = float(rng.uniform(0.0, 0.3))
    total = sum(max(x.diffuse) for x in lights) + ambient
    if total < MIN_LIGHT:  # a scene too dark to see anything teaches nothing
        ambient += MIN_LIGHT - total
    return Lighting(
        lights=tuple(lights),
        ambient=(ambient, ambient, ambient),
        headlight_diffuse=(float(rng.uniform(0.0, 0.3)),) * 3,
    )


def _camera(rng: np.random.Generator) -> CameraNoise:
    return CameraNoise(
        color_std=float(rng.uniform(0.5, 6.0)), depth_scale=float(rng.uniform(0.5, 2.0))
    )
