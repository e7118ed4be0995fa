"""Camera frames into the ring the I/O process publishes them from (``RingCamera``).

A ``drivers.camera.FrameSink``: picklable, so that a camera making its frames in a process
of its own writes them there, straight into shared memory, and the pixels never pass
through the loop process' interpreter (docs/architecture.md, "Processes").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from controller.ipc import records
from controller.ipc.ring import RecordRing
from drivers.camera import FrameWriter, RgbdCamera


@dataclass(frozen=True)
class RingFrameSink:
    """Args:
    ring: The name of the frame ring (``records.frame_dtype(height, width)``).
    height, width: The frame's size [px].
    flange_to_camera: The camera's pose on the flange, row-major (16 numbers).
    """

    ring: str
    height: int
    width: int
    flange_to_camera: tuple[float, ...]

    @classmethod
    def for_camera(cls, ring: str, camera: RgbdCamera) -> RingFrameSink:
        """The sink of the connected ``camera``'s frames: its size and its pose now."""
        i = camera.intrinsics
        pose = tuple(float(x) for x in camera.flange_to_camera.ravel())
        return cls(ring, i.height, i.width, pose)

    def __call__(self) -> FrameWriter:
        ring = RecordRing.attach(self.ring, records.frame_dtype(self.height, self.width))
        pose = np.array(self.flange_to_camera, dtype=np.float64).reshape(4, 4)

        def write(
            time_s: float, sequence: int, color: NDArray[np.uint8], depth: NDArray[np.uint16]
        ) -> None:
            with ring.writing() as slot:  # each frame copied once, in place
                slot["time_s"] = time_s
                slot["sequence"] = sequence
                slot["color"] = color
                slot["depth"] = depth
                slot["flange_to_camera"] = pose

        return write
