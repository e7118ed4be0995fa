"""Randomised trial scenes: a named instance's spec with the trial's pose offset, rotation,
friction and grasp, written as a spec file the daemon loads like a user's own.

The trial conditions are the ones the papers' robot met: the mechanism placed anew each
trial (±1 cm on the table, ±3° about the vertical), and the hand's grasp on the knob never
quite the same (±3 mm along the knob, ±5° about it: the scene's ``[grasp]``, which puts the
hand there physically; no policy is told). Friction varies too. Every draw comes from the
trial's seed, so a trial is reproduced by its seed alone.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from sim.mechanisms.spec import CABINET_SCENES, load_spec

#: Pose jitter of every trial: ±1 cm on the table, ±3° of yaw (placement as a person does it).
POSITION_JITTER_M = 0.01
YAW_JITTER_DEG = 3.0
#: Grasp jitter of every trial: along the knob's axis [m] and about it [deg].
GRASP_ALONG_JITTER_M = 0.003
GRASP_ABOUT_JITTER_DEG = 5.0
#: Friction varies by this factor up and down (surfaces differ from day to day).
FRICTION_SPREAD = 1.25
#: The cabinet's three grasp locations along each handle [m] (RA-L Sec. VII-E).
GRASP_OFFSETS_M = (-0.03, 0.0, 0.03)


@dataclass(frozen=True)
class TrialScene:
    """What was drawn for a trial, and the spec file that holds it."""

    instance: str
    path: Path
    dx_m: float
    dy_m: float
    yaw_deg: float
    friction_scale: float
    grasp_offset_m: float
    grasp_along_m: float = 0.0
    grasp_about_deg: float = 0.0

    def describe(self) -> dict[str, Any]:
        return {
            "instance": self.instance,
            "dx_m": round(self.dx_m, 4),
            "dy_m": round(self.dy_m, 4),
            "yaw_deg": round(self.yaw_deg, 2),
            "friction_scale": round(self.friction_scale, 3),
            "grasp_offset_m": self.grasp_offset_m,
            "grasp_along_m": round(self.grasp_along_m, 4),
            "grasp_about_deg": round(self.grasp_about_deg, 2),
        }


def _scale_friction(table: dict[str, Any], factor: float) -> None:
    """Scale every ``friction`` and ``*_friction_*`` entry, in place, nested tables too."""
    for key, value in table.items():
        if isinstance(value, dict):
            _scale_friction(value, factor)
        elif "friction" in key and isinstance(value, int | float) and not isinstance(value, bool):
            table[key] = float(value) * factor


def trial_scene(
    instance: str, seed: int, out_dir: Path, yaw_offset_deg: float = 0.0, grasp: int | None = None
) -> TrialScene:
    """Write ``instance``'s spec, randomised from ``seed``, into ``out_dir``.

    Args:
        yaw_offset_deg: Extra rotation about the vertical (the orientation experiment).
        grasp: Index into GRASP_OFFSETS_M for the cabinet's handles (None: the middle).
    """
    spec = load_spec(instance)  # validates the name
    rng = np.random.default_rng([seed, 7])
    table = tomllib.loads(spec.source.read_text())
    if instance in CABINET_SCENES:
        table["target"] = CABINET_SCENES[instance]
    base = load_spec(instance).params.pose
    dx, dy = rng.uniform(-POSITION_JITTER_M, POSITION_JITTER_M, 2)
    yaw = base.yaw_deg + yaw_offset_deg + rng.uniform(-YAW_JITTER_DEG, YAW_JITTER_DEG)
    table["pose"] = {
        **table.get("pose", {}),
        "x_m": base.x_m + dx,
        "y_m": base.y_m + dy,
        "yaw_deg": yaw,
    }
    scale = float(np.exp(rng.uniform(-np.log(FRICTION_SPREAD), np.log(FRICTION_SPREAD))))
    _scale_friction(table, scale)
    along = float(rng.uniform(-GRASP_ALONG_JITTER_M, GRASP_ALONG_JITTER_M))
    about = float(rng.uniform(-GRASP_ABOUT_JITTER_DEG, GRASP_ABOUT_JITTER_DEG))
    own = spec.params.grasp  # a spec's own grasp, if it has one, is where the draw centres
    table["grasp"] = {"along_m": own.along_m + along, "about_deg": own.about_deg + about}
    offset = GRASP_OFFSETS_M[1 if grasp is None else grasp] if spec.type == "cabinet" else 0.0
    if spec.type == "cabinet":
        for handle in ("drawer_handle", "door_handle"):
            table[handle] = {**table.get(handle, {}), "offset_m": offset}
        lever = load_spec(instance).params.lever
        table["lever"] = {
            **table.get("lever", {}),
            "lever_length_m": lever.lever_length_m + offset / 2,
        }
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"{spec.name}-{seed}.toml"
    path.write_text(tomli_w.dumps(table))
    load_spec(path)  # the draw must still be a valid mechanism
    return TrialScene(
        spec.name,
        path,
        float(dx),
        float(dy),
        float(yaw - base.yaw_deg),
        scale,
        offset,
        along,
        about,
    )
