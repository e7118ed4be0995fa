"""What a randomized look is made of, and the options it is drawn from.

A ``Look`` is a plain value: everything the scene's build needs to wear it (surfaces,
lights, distractor objects, the camera's noise), drawn from a seed by ``sim.appearance.draw``.
None of it touches the mechanism's physics (distractors are bodies of their own), except the
``knob`` part, asked for by name only: the mechanism rebuilt with another knob, moved on the
table so that its grasp stays where it was (``sim.appearance.knob``). The ``handle`` part,
by name only too, draws the grasped part's own colour (a knob's, a handle's) where the
instances a detector must carry over to differ in it (drawer 1's light handle, drawer 2's
dark one); otherwise that colour is the feature they share, and only its brightness varies.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal, get_args

from pydantic import Field

from drivers.schema import Flag, Model, WholeNumber
from sim.appearance.textures import Finish
from sim.render import COLOR_NOISE_STD

Part = Literal["table", "mechanism", "background", "lighting", "camera", "knob", "handle"]
PARTS: tuple[Part, ...] = get_args(Part)
#: What a look randomizes unless told otherwise: how things look, not the knob's shape nor
#: the grasped part's colour.
LOOK_PARTS: tuple[Part, ...] = ("table", "mechanism", "background", "lighting", "camera")
#: At most this many distractor objects on the table.
MAX_DISTRACTORS = 8
MAX_SEED = 2**63 - 1
Rgb = tuple[float, float, float]
Rgba = tuple[float, float, float, float]
Shape = Literal["box", "cylinder", "capsule"]


class AppearanceOptions(Model):
    """A request for a look: ``randomize`` draws one from ``seed`` for ``parts`` (the rest
    keep the scene's own look) with ``distractors`` objects on the table; without it, the
    scene's own look comes back."""

    seed: Annotated[WholeNumber, Field(ge=0, le=MAX_SEED)] = 0
    randomize: Flag = True
    distractors: Annotated[WholeNumber, Field(ge=0, le=MAX_DISTRACTORS)] = 0
    parts: tuple[Part, ...] = LOOK_PARTS


@dataclass(frozen=True)
class Light:
    """One light: ``dir`` (3,) where it shines, ``pos_m`` (3,) where it hangs (base frame);
    colours are RGB intensities (0–1)."""

    pos_m: tuple[float, float, float]
    dir: tuple[float, float, float]
    diffuse: Rgb
    specular: Rgb
    directional: bool


@dataclass(frozen=True)
class Lighting:
    """The lights, and the renderer's headlight (the ambient light of the whole scene)."""

    lights: tuple[Light, ...]
    ambient: Rgb
    headlight_diffuse: Rgb


@dataclass(frozen=True)
class Background:
    """Floor, walls around the room (visual only, far from anything that moves) and sky."""

    floor: Finish
    floor_rgb: Rgb
    walls: Finish
    walls_rgb: Rgb
    wall_distance_m: float
    sky_top_rgb: Rgb
    sky_bottom_rgb: Rgb


@dataclass(frozen=True)
class MechanismLook:
    """The mechanism's fixed parts and moving parts get new colours and a finish; the knob
    keeps its colour, only brightened or darkened by ``knob_gain``."""

    body_rgb: Rgb
    body_finish: Finish
    moving_rgb: Rgb
    knob_gain: float


@dataclass(frozen=True)
class KnobShape:
    """Another knob for a latch lock: its lever (bolt axis to the grasp) and its thickness
    [m], the spec's ``knob_radius_m`` and ``knob_diameter_m``."""

    radius_m: float
    diameter_m: float


@dataclass(frozen=True)
class Distractor:
    """A loose object resting on the table: ``size_m`` as MuJoCo's geom size (half-extents
    of a box; radius and half-length of a cylinder, upright, or a capsule, lying down),
    ``xy_m`` its centre on the table (base frame), ``yaw_rad`` about the vertical."""

    shape: Shape
    size_m: tuple[float, float, float]
    xy_m: tuple[float, float]
    yaw_rad: float
    rgba: Rgba
    density_kg_per_m3: float
    friction: float

    @property
    def rest_height_m(self) -> float:
        """Its centre's height above the table top when it rests there [m]."""
        if self.shape == "box":
            return self.size_m[2]
        if self.shape == "cylinder":
            return self.size_m[1]
        return self.size_m[0]  # a capsule lies on its side

    @property
    def footprint_radius_m(self) -> float:
        """Radius of a circle about ``xy_m`` that its footprint stays inside [m]."""
        if self.shape == "box":
            return float((self.size_m[0] ** 2 + self.size_m[1] ** 2) ** 0.5)
        if self.shape == "cylinder":
            return self.size_m[0]
        return self.size_m[0] + self.size_m[1]


@dataclass(frozen=True)
class CameraNoise:
    """The wrist camera's noise (sim.render): colour noise std [intensity levels, 0–255]
    and a factor on the D435 depth-noise model."""

    color_std: float = COLOR_NOISE_STD
    depth_scale: float = 1.0


@dataclass(frozen=True)
class Look:
    """A drawn look; a part left as None keeps the scene's own."""

    seed: int
    table: Finish | None = None
    table_rgb: Rgb | None = None
    mechanism: MechanismLook | None = None
    background: Background | None = None
    lighting: Lighting | None = None
    camera: CameraNoise | None = None
    distractors: tuple[Distractor, ...] = ()
    knob: KnobShape | None = None
    #: The grasped part's colour (the ``handle`` part).
    handle_rgb: Rgb | None = None

    @property
    def parts(self) -> tuple[Part, ...]:
        present = {
            "table": self.table,
            "mechanism": self.mechanism,
            "background": self.background,
            "lighting": self.lighting,
            "camera": self.camera,
            "knob": self.knob,
            "handle": self.handle_rgb,
        }
        return tuple(p for p in PARTS if present[p] is not None)

    def summary(self) -> dict[str, str]:
        """What it applied, part by part, in a few words each."""
        out: dict[str, str] = {}
        if self.table is not None and self.table_rgb is not None:
            out["table"] = f"{self.table.pattern} {_rgb(self.table_rgb)}"
        if self.mechanism is not None:
            m = self.mechanism
            out["mechanism"] = (
                f"body {m.body_finish.pattern} {_rgb(m.body_rgb)}, moving {_rgb(m.moving_rgb)},"
                f" knob x{m.knob_gain:.2f}"
            )
        if self.background is not None:
            b = self.background
            out["background"] = (
                f"floor {b.floor.pattern} {_rgb(b.floor_rgb)}, walls {b.walls.pattern}"
                f" {_rgb(b.walls_rgb)} at {b.wall_distance_m:.1f} m, sky {_rgb(b.sky_top_rgb)}"
            )
        if self.lighting is not None:
            lights = self.lighting.lights
            diffuse = ", ".join(f"{max(x.diffuse):.2f}" for x in lights)
            out["lighting"] = (
                f"{len(lights)} lights, diffuse {diffuse}, ambient {max(self.lighting.ambient):.2f}"
            )
        if self.camera is not None:
            out["camera"] = (
                f"colour noise {self.camera.color_std:.1f} levels,"
                f" depth noise x{self.camera.depth_scale:.2f}"
            )
        if self.knob is not None:
            k = self.knob
            out["knob"] = f"lever {1e3 * k.radius_m:.0f} mm, {1e3 * k.diameter_m:.0f} mm thick"
        if self.handle_rgb is not None:
            out["handle"] = _rgb(self.handle_rgb)
        if self.distractors:
            out["distractors"] = ", ".join(
                f"{d.shape} at ({d.xy_m[0]:.2f}, {d.xy_m[1]:.2f}) m" for d in self.distractors
            )
        return out


def _rgb(rgb: Rgb) -> str:
    return "rgb(" + ", ".join(f"{c:.2f}" for c in rgb) + ")"
