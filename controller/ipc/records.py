"""The fixed-size records the loop process and the I/O process exchange through
``controller.ipc.ring`` (docs/architecture.md, "Processes").

- ``STATE``: one per tick, written by the loop: what ``state``, ``wrench`` and ``tf`` are
  published from, plus the loop's mode and skill, so the I/O process answers ``info`` and
  ``time`` without asking the loop.
- ``SKILL``: an ECE skill's live state (``skill``), at most once per tick.
- ``GRIPPER``: each state the gripper's poller reads (``gripper``).
- ``COMMAND``: a streamed command decoded and checked by the I/O process (``cmd/twist``,
  ``cmd/stop``; one ring each), read by the loop.
- ``frame_dtype(h, w)``: an RGB-D frame, from the camera's own process (a child of the
  loop process) to the camera publisher of the I/O process.

Strings are UTF-8 in fixed byte fields, cut at a character boundary where too long.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

#: The loop's modes, in the order of their codes in ``STATE["mode"]``.
MODES = ("idle", "hold", "teach", "twist", "skill", "stopped")
#: The most PFO particles a ``SKILL`` record carries (a skill's filter keeps 100).
MAX_PARTICLES = 256

STATE = np.dtype(
    [
        # The numbers, one float64 block, then one int64 pair: ``state_record`` fills them
        # in one compiled call.
        ("time_s", "<f8"),
        ("q", "<f8", (7,)),
        ("dq", "<f8", (7,)),
        ("tau_j", "<f8", (7,)),
        ("tau_ext", "<f8", (7,)),
        ("ee_pose", "<f8", (4, 4)),
        ("ee_twist", "<f8", (6,)),
        ("wrench_base", "<f8", (6,)),
        ("gripper_width_m", "<f8"),
        ("ft_time_s", "<f8"),
        ("ft_force_n", "<f8", (3,)),  # the F/T sample: raw, in the sensor frame
        ("ft_torque_nm", "<f8", (3,)),
        ("ft_sequence", "<i8"),
        ("events", "<u8"),  # the events the loop had sent when it wrote the record
        ("world", "<u4"),  # how many times the devices' state changed under the loop
        ("mode", "u1"),
        ("ft_valid", "u1"),  # the F/T fields above hold a sample
        ("active_skill", "S64"),
        ("errors", "S512"),  # the arm's and the safety layer's, joined by "\n"
    ]
)


class StateValues(NamedTuple):
    """A ``STATE`` record's fields as plain values, copied out in one call:
    ``StateValues._make(record.item())``. Read one by one, a structured record's fields
    cost some 1.5 µs each (2.5 as arrays); ``item()`` takes all 19 in about 7 µs."""

    time_s: float
    q: NDArray[np.float64]
    dq: NDArray[np.float64]
    tau_j: NDArray[np.float64]
    tau_ext: NDArray[np.float64]
    ee_pose: NDArray[np.float64]
    ee_twist: NDArray[np.float64]
    wrench_base: NDArray[np.float64]
    gripper_width_m: float
    ft_time_s: float
    ft_force_n: NDArray[np.float64]
    ft_torque_nm: NDArray[np.float64]
    ft_sequence: int
    events: int
    world: int
    mode: int
    ft_valid: int
    active_skill: bytes
    errors: bytes


if StateValues._fields != STATE.names:
    raise TypeError("StateValues must list STATE's fields in their order")

SKILL = np.dtype(
    [
        ("time_s", "<f8"),
        ("id", "S64"),
        ("type", "S64"),
        ("ece", "<u4"),
        ("motion", "<f8", (3,)),
        ("force", "<f8", (3,)),
        ("direction", "<f8", (3,)),
        ("trials", "<u4"),
        ("particle_values", "<u4"),
        ("particles", "<f4", (MAX_PARTICLES * 3,)),
    ]
)

GRIPPER = np.dtype(
    [
        ("time_s", "<f8"),
        ("width_m", "<f8"),
        ("max_width_m", "<f8"),
        ("is_grasped", "u1"),
        ("is_moving", "u1"),
    ]
)

COMMAND = np.dtype(
    [
        ("refused", "u1"),  # a stop that did not decode: it stops all the same
        ("client", "S96"),
        ("sender", "S96"),  # the key's last part (the certificate's name, with TLS)
        ("seq", "<u8"),
        ("stamp_ns", "<i8"),
        ("deadline_s", "<f8"),
        ("twist", "<f8", (6,)),
        ("field", "S64"),  # what was wrong with a refused stop
        ("text", "S2048"),  # a stop's reason (500 characters at most), or a refusal's
    ]
)


def frame_dtype(height: int, width: int) -> np.dtype:
    """An RGB-D frame of ``height`` × ``width`` px (``drivers.camera.RgbdFrame``), with the
    camera's pose on the flange (known once the camera is connected)."""
    return np.dtype(
        [
            ("time_s", "<f8"),
            ("sequence", "<i8"),
            ("color", "u1", (height, width, 3)),
            ("depth", "<u2", (height, width)),
            ("flange_to_camera", "<f8", (4, 4)),
        ]
    )


def put_text(value: str, size: int) -> bytes:
    """``value`` as UTF-8 in at most ``size`` bytes, cut at a character boundary."""
    data = value.encode()
    if len(data) <= size:
        return data
    return data[:size].decode(errors="ignore").encode()


def get_text(value: bytes) -> str:
    return bytes(value).decode(errors="replace")
