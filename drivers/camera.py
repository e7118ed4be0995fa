"""The RGB-D camera interface (RealSense D435i class), colour and depth aligned.

Images follow the pinhole model of ``CameraIntrinsics`` in the camera's optical frame
(x right, y down, z forward). Depth is z-depth (distance along the optical axis), as
RealSense reports it, stored as uint16 counts of ``depth_scale_m``; 0 means no data.
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar, Protocol

import numpy as np
from numpy.typing import NDArray

from drivers.device import Device
from drivers.validation import finite_scalar


@dataclass(frozen=True, slots=True)
class CameraIntrinsics:
    """Pinhole intrinsics [px] of the aligned colour/depth image, plus the depth unit.

    ``distortion`` holds Brown–Conrady coefficients (k1, k2, p1, p2, k3), as pyrealsense2
    reports them.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    depth_scale_m: float = 0.001
    distortion: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)

    @property
    def matrix(self) -> NDArray[np.float64]:
        """The 3×3 camera matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def scaled(self, width: int, height: int) -> CameraIntrinsics:
        """The same lens at another resolution."""
        sx, sy = width / self.width, height / self.height
        return CameraIntrinsics(
            width,
            height,
            self.fx * sx,
            self.fy * sy,
            (self.cx + 0.5) * sx - 0.5,
            (self.cy + 0.5) * sy - 0.5,
            self.depth_scale_m,
            self.distortion,
        )


#: A D435i's colour stream at 640×480 (typical factory calibration).
D435I_640X480 = CameraIntrinsics(640, 480, 615.0, 615.0, 319.5, 239.5)


@dataclass(frozen=True, slots=True)
class RgbdFrame:
    """Attributes:
    time_s: Device clock at exposure [s].
    sequence: Frame counter.
    color: (H, W, 3) uint8 RGB.
    depth: (H, W) uint16 depth in units of ``intrinsics.depth_scale_m``; 0 = no data.
    intrinsics: Calibration of both images (depth is aligned to colour).
    """

    time_s: float
    sequence: int
    color: NDArray[np.uint8]
    depth: NDArray[np.uint16]
    intrinsics: CameraIntrinsics

    def depth_m(self) -> NDArray[np.float64]:
        """Depth in metres (H, W); NaN where there is no data."""
        out = self.depth.astype(np.float64) * self.intrinsics.depth_scale_m
        out[self.depth == 0] = np.nan
        return out


#: Writes one frame: capture time [s] on the device clock, sequence number, colour
#: (H, W, 3) uint8 and depth (H, W) uint16 counts.
FrameWriter = Callable[[float, int, NDArray[np.uint8], NDArray[np.uint16]], None]


class FrameSink(Protocol):
    """Where a camera that makes its frames in a process of its own (a renderer, a capture
    process) writes them from that process, so that the pixels never pass through the
    interpreter of the process holding the device: the 1 kHz loop's
    (docs/architecture.md, "Processes"). Picklable, as it is sent to that process; called
    there once, it returns the function each frame is written with."""

    def __call__(self) -> FrameWriter: ...


class RgbdCamera(Device):
    """A streaming RGB-D camera. Backends implement the ``_``-prefixed hooks."""

    #: Whether the driver can be built again from its ``DeviceConfig`` in a process of its
    #: own (``drivers.camera_process``): a real camera's can; one that makes its frames from
    #: the holding process' own state cannot.
    portable: ClassVar[bool] = True

    @property
    @abstractmethod
    def intrinsics(self) -> CameraIntrinsics: ...

    @property
    @abstractmethod
    def rate_hz(self) -> float:
        """Frame rate [Hz]."""

    @property
    @abstractmethod
    def flange_to_camera(self) -> NDArray[np.float64]:
        """Optical frame (4, 4) in flange coordinates (the hand-eye calibration)."""

    def read(self, timeout_s: float = 1.0) -> RgbdFrame:
        """Wait for the next frame. Raises DeviceTimeoutError after ``timeout_s``."""
        self._require_connected()
        finite_scalar("timeout_s", timeout_s, 0.0, 3600.0, "s")
        return self._read(timeout_s)

    @abstractmethod
    def _read(self, timeout_s: float) -> RgbdFrame: ...

    def stream_into(self, sink: FrameSink) -> bool:
        """Have the process that makes the frames write every later one into ``sink``,
        instead of delivering them through ``read``. Returns False where the frames are
        made in this process (``read`` is the only way to them); ``wait_stream`` then
        says nothing."""
        self._require_connected()
        return self._stream_into(sink)

    def _stream_into(self, sink: FrameSink) -> bool:
        return False

    def wait_stream(self, timeout_s: float) -> None:
        """While streaming into a sink: return within ``timeout_s`` [s] while the stream
        lives; raise DriverError, naming why, once it has died."""
        finite_scalar("timeout_s", timeout_s, 0.0, 3600.0, "s")
        self._wait_stream(timeout_s)

    def _wait_stream(self, timeout_s: float) -> None:
        raise NotImplementedError(f"{type(self).__name__} does not stream into a sink")
