"""An Intel RealSense (D435i) through ``pyrealsense2``: colour and depth, depth aligned to colour.

At connect the backend finds the device (by serial, or the only one attached), starts colour
(RGB8) and depth (Z16) streams, and reads the colour stream's intrinsics and the depth
sensor's depth scale from the device: after alignment both images share the colour camera's
pinhole model. ``playback_file`` replays a RealSense recording (``.db3``/``.bag``) instead of a
live device, with the same code path.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np
from numpy.typing import NDArray
from pydantic import AfterValidator, Strict

from drivers.camera import CameraIntrinsics, RgbdCamera, RgbdFrame
from drivers.config import ConfigError, Transform
from drivers.errors import DeviceConnectionError, DeviceTimeoutError
from drivers.schema import Integer, limits, validated

#: The D435i's colour modes at 30 Hz (width, height); depth runs at the same size.
_RESOLUTIONS = ((320, 240), (424, 240), (640, 360), (640, 480), (848, 480), (1280, 720))
_FPS = (6, 15, 30, 60)


def _realsense() -> Any:
    try:
        import pyrealsense2 as rs  # noqa: PLC0415 - optional dependency with a native library
    except ImportError as exc:
        raise DeviceConnectionError(
            f"pyrealsense2 is not available ({exc}); pip install -e '.[real]' and "
            "apt-get install -y libusb-1.0-0"
        ) from None
    return rs


def _serial(value: str) -> str:
    if not value.strip():
        raise ValueError(f"expected the camera's serial number, got {value!r}")
    return value


class RealSenseCamera(RgbdCamera):
    """Args:
    serial: Serial number of the camera to open; None opens the only one attached.
    width, height: Colour (and aligned depth) image size [px].
    fps: Frame rate [Hz].
    flange_to_camera: Colour optical frame (4, 4) in flange coordinates (hand-eye calibration).
    playback_file: Replay this recording instead of a live device.
    """

    backend = "realsense"

    @validated(ConfigError)
    def __init__(
        self,
        serial: Annotated[str, Strict(), AfterValidator(_serial)] | None = None,
        width: Annotated[Integer, limits(1, 4096, "px")] = 640,
        height: Annotated[Integer, limits(1, 4096, "px")] = 480,
        fps: Annotated[Integer, limits(1, 300, "Hz")] = 30,
        flange_to_camera: Transform | None = None,
        playback_file: str | Path | None = None,
    ) -> None:
        super().__init__()
        self._serial = serial
        self._width = width
        self._height = height
        if playback_file is None and (self._width, self._height) not in _RESOLUTIONS:
            raise ConfigError(
                "width",
                f"{width}×{height} is not a D435i colour mode; valid: "
                + ", ".join(f"{w}×{h}" for w, h in _RESOLUTIONS),
            )
        self._fps = fps
        if playback_file is None and self._fps not in _FPS:
            raise ConfigError(
                "fps", f"{fps} is not a D435i rate; valid: {', '.join(map(str, _FPS))}"
            )
        self._flange_to_camera = (
            np.eye(4) if flange_to_camera is None else np.asarray(flange_to_camera)
        )
        self._playback = None if playback_file is None else Path(playback_file)
        self._pipeline: Any = None
        self._align: Any = None
        self._intrinsics: CameraIntrinsics | None = None
        self.device_name = ""
        self.device_serial = ""

    @property
    def intrinsics(self) -> CameraIntrinsics:
        self._require_connected()
        assert self._intrinsics is not None
        return self._intrinsics

    @property
    def rate_hz(self) -> float:
        return float(self._fps)

    @property
    def flange_to_camera(self) -> NDArray[np.float64]:
        return self._flange_to_camera.copy()

    def _connect(self) -> None:
        rs = _realsense()
        config = rs.config()
        if self._playback is not None:
            if not self._playback.is_file():
                raise DeviceConnectionError(f"RealSense recording {self._playback} does not exist")
            config.enable_device_from_file(str(self._playback), repeat_playback=False)
            # A recording holds the sizes it was made with: 0 lets it choose.
            config.enable_stream(rs.stream.color, 0, 0, rs.format.rgb8, 0)
            config.enable_stream(rs.stream.depth, 0, 0, rs.format.z16, 0)
        else:
            self._find_device(rs)
            if self._serial is not None:
                config.enable_device(self._serial)
            config.enable_stream(
                rs.stream.color, self._width, self._height, rs.format.rgb8, self._fps
            )
            config.enable_stream(
                rs.stream.depth, self._width, self._height, rs.format.z16, self._fps
            )
        pipeline = rs.pipeline()
        try:
            profile = pipeline.start(config)
        except RuntimeError as exc:
            raise DeviceConnectionError(f"cannot start the RealSense streams: {exc}") from None
        try:
            device = profile.get_device()
            if self._playback is not None:
                # Hand out every recorded frame in order instead of dropping to keep wall time.
                device.as_playback().set_real_time(False)
            self.device_name = device.get_info(rs.camera_info.name)
            self.device_serial = device.get_info(rs.camera_info.serial_number)
            depth_scale = float(device.first_depth_sensor().get_depth_scale())
            lens = profile.get_stream(rs.stream.color).as_video_stream_profile().get_intrinsics()
        except RuntimeError as exc:
            pipeline.stop()
            raise DeviceConnectionError(f"cannot read the RealSense calibration: {exc}") from None
        coeffs = [float(c) for c in lens.coeffs][:5]
        self._intrinsics = CameraIntrinsics(
            width=int(lens.width),
            height=int(lens.height),
            fx=float(lens.fx),
            fy=float(lens.fy),
            cx=float(lens.ppx),
            cy=float(lens.ppy),
            depth_scale_m=depth_scale,
            distortion=(coeffs[0], coeffs[1], coeffs[2], coeffs[3], coeffs[4]),
        )
        self._pipeline = pipeline
        self._align = rs.align(rs.stream.color)

    def _find_device(self, rs: Any) -> None:
        serials = [d.get_info(rs.camera_info.serial_number) for d in rs.context().query_devices()]
        if not serials:
            raise DeviceConnectionError(
                "no RealSense camera found: check the USB 3 cable and port, and the udev rules "
                "(99-realsense-libusb.rules) if it works only as root"
            )
        if self._serial is None and len(serials) > 1:
            raise DeviceConnectionError(
                f"several RealSense cameras attached ({', '.join(serials)}); set serial"
            )
        if self._serial is not None and self._serial not in serials:
            raise DeviceConnectionError(
                f"no RealSense camera with serial {self._serial}; attached: {', '.join(serials)}"
            )

    def _close(self) -> None:
        pipeline, self._pipeline = self._pipeline, None
        if pipeline is not None:
            try:
                pipeline.stop()
            except RuntimeError:
                pass  # already stopped (a device unplugged)

    def _read(self, timeout_s: float) -> RgbdFrame:
        try:
            frames = self._pipeline.wait_for_frames(max(1, round(timeout_s * 1000)))
        except RuntimeError as exc:
            raise DeviceTimeoutError(f"no RealSense frame within {timeout_s:g} s ({exc})") from None
        aligned = self._align.process(frames)
        color, depth = aligned.get_color_frame(), aligned.get_depth_frame()
        if not color or not depth:
            raise DeviceTimeoutError("RealSense frame set lacks colour or depth")
        intr = self.intrinsics
        color_img = np.asanyarray(color.get_data()).reshape(intr.height, intr.width, 3).copy()
        depth_img = np.asanyarray(depth.get_data()).reshape(intr.height, intr.width).copy()
        return RgbdFrame(
            time_s=float(color.get_timestamp()) / 1000.0,
            sequence=int(color.get_frame_number()),
            color=color_img,
            depth=depth_img,
            intrinsics=intr,
        )
