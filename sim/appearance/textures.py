"""Procedural surface patterns as MuJoCo textures and materials.

A pattern is a (H, W) image of shades in [0, 1]; a material shows it between two colours.
Where a geom keeps its own rgba (a mechanism's parts), the two colours are greys near white
and the geom's colour tints the pattern, as MuJoCo multiplies a texture by the geom's colour.
Patterns come from a seed, so a look is the same every time it is built.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

import mujoco
import numpy as np
from numpy.typing import NDArray

Pattern = Literal["plain", "grain", "brushed", "speckle", "checker", "marble"]
PATTERNS: tuple[Pattern, ...] = get_args(Pattern)
#: Texture size [px]; repeated over the surface (``Finish.repeat``).
TEXTURE_PX = 128
#: MuJoCo's texture role of the base colour (mjTEXROLE_RGB) among its mjNTEXROLE roles.
_ROLE_RGB, _N_ROLES = 1, 10

Rgb = tuple[float, float, float]


@dataclass(frozen=True)
class Finish:
    """A surface: a pattern between two colours (RGB, 0–1), how often it repeats per metre
    (or per face where ``uniform`` is off) and the material's light response (0–1)."""

    pattern: Pattern = "plain"
    dark_rgb: Rgb = (0.8, 0.8, 0.8)
    light_rgb: Rgb = (1.0, 1.0, 1.0)
    repeat: float = 4.0
    uniform: bool = True
    specular: float = 0.3
    shininess: float = 0.3
    reflectance: float = 0.0
    seed: int = 0


def pattern_image(pattern: Pattern, seed: int, size_px: int = TEXTURE_PX) -> NDArray[np.float64]:
    """Shades (size_px, size_px) in [0, 1] that tile seamlessly (periodic in both axes)."""
    rng = np.random.default_rng(seed)
    u = np.linspace(0.0, 2 * np.pi, size_px, endpoint=False)
    x, y = np.meshgrid(u, u)
    if pattern == "plain":
        return np.ones((size_px, size_px))
    if pattern == "checker":
        return ((np.sin(x * 2) > 0) ^ (np.sin(y * 2) > 0)).astype(np.float64)
    if pattern == "speckle":
        return _normalise(_smooth_noise(rng, size_px, 48) + 0.6 * _smooth_noise(rng, size_px, 96))
    if pattern == "brushed":  # long streaks along x, fine across
        streaks = _smooth_noise(rng, size_px, (2, 96))
        return 0.55 + 0.45 * _normalise(streaks)
    if pattern == "grain":  # wood: wavy rings across y, disturbed by low-frequency noise
        warp = 1.5 * _smooth_noise(rng, size_px, 4)
        rings = np.sin(6 * y + 2 * np.sin(x) + warp)
        return 0.45 + 0.55 * _normalise(rings + 0.3 * _smooth_noise(rng, size_px, (4, 64)))
    if pattern == "marble":
        veins = np.abs(np.sin(3 * x + 2 * y + 3.0 * _smooth_noise(rng, size_px, 6)))
        return 0.35 + 0.65 * veins**0.3
    raise ValueError(f"pattern: {pattern!r} is not one of {', '.join(PATTERNS)}")


def add_material(spec: mujoco.MjSpec, name: str, finish: Finish) -> str:
    """Add a texture and a material showing ``finish`` to ``spec``; returns the material's
    name. A plain finish adds no texture (the colours stay the geom's)."""
    material = spec.add_material(
        name=name,
        specular=finish.specular,
        shininess=finish.shininess,
        reflectance=finish.reflectance,
        texrepeat=[finish.repeat, finish.repeat],
        texuniform=finish.uniform,
    )
    if finish.pattern == "plain":
        material.rgba = [*finish.light_rgb, 1.0]
        return name
    shades = pattern_image(finish.pattern, finish.seed)[..., None]
    dark, light = np.asarray(finish.dark_rgb), np.asarray(finish.light_rgb)
    rgb = np.rint(255 * np.clip(dark + shades * (light - dark), 0.0, 1.0)).astype(np.uint8)
    texture = spec.add_texture(
        name=f"{name}_texture",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        width=rgb.shape[1],
        height=rgb.shape[0],
        nchannel=3,
    )
    texture.data = rgb.tobytes()
    roles = [""] * _N_ROLES
    roles[_ROLE_RGB] = texture.name
    material.textures = roles
    return name


def _smooth_noise(
    rng: np.random.Generator, size_px: int, cycles: int | tuple[int, int]
) -> NDArray[np.float64]:
    """Periodic noise with detail up to ``cycles`` per image (along x, y): white noise
    low-passed in the Fourier domain, so it tiles."""
    cx, cy = (cycles, cycles) if isinstance(cycles, int) else cycles
    spectrum = np.fft.fft2(rng.standard_normal((size_px, size_px)))
    fy = np.abs(np.fft.fftfreq(size_px) * size_px)[:, None]
    fx = np.abs(np.fft.fftfreq(size_px) * size_px)[None, :]
    spectrum[(fx > cx) | (fy > cy)] = 0.0
    return np.real(np.fft.ifft2(spectrum))


def _normalise(values: NDArray[np.float64]) -> NDArray[np.float64]:
    lo, hi = float(values.min()), float(values.max())
    return (values - lo) / (hi - lo) if hi > lo else np.zeros_like(values)
