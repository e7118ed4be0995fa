"""An ATI F/T sensor on a CAN bus (Net/CAN OEM board), through python-can.

The board answers requests; it does not stream. A poll thread asks for the raw strain gauges
at ``rate_hz`` and turns each answer into a wrench with the active calibration's 6×6 matrix
and counts per unit (read from the board at connect, or configured). Frame layouts are in
``can_protocol``.

Bad input never stops the poll thread. Frames on our identifiers with the wrong length or an
unexpected opcode, a second gauge frame without its first (out of order), answers that arrive
after their request timed out (late), requests left unanswered (no_response) and nonzero
status words are dropped and counted by reason (``dropped``). A silent sensor shows up to
readers as DeviceTimeoutError.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Mapping, Sequence
from typing import Annotated, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import Field, PlainValidator, Strict

from drivers.ati import can_protocol as proto
from drivers.ati._stream import StreamedSensor, WrenchStream
from drivers.ati.calibration import check_calibration_matrix
from drivers.config import ConfigError, Transform
from drivers.errors import DeviceConnectionError
from drivers.schema import Finite, Integer, limits, validated

_SETUP_TRIES = 3
_SETUP_TIMEOUT_S = 0.1


_INTERFACE = Field(min_length=1, description="a python-can interface name, e.g. socketcan")


def _channel(value: object) -> str | int:
    if isinstance(value, bool) or not isinstance(value, str | int):
        raise ValueError(f"expected a channel name, got {value!r}")
    return value


def _calibration(value: object) -> NDArray[np.float64]:
    return check_calibration_matrix("", value)


class AtiCanSensor(StreamedSensor):
    """Args:
    interface: python-can interface name (``socketcan``, ``pcan``, ``kvaser``, ``virtual``…).
    channel: The interface's channel (``can0`` for socketcan).
    bitrate: Bus bit rate [bit/s], as set on the board.
    base_id: The board's 7-bit CAN base identifier.
    calibration_index: Which of the board's calibrations to activate (0–15).
    calibration_matrix: Gauge-to-wrench matrix (6, 6), rows Fx..Tz; None reads it from the board.
    counts_per_force, counts_per_torque: Counts per N and per N·m; None reads them from the board.
    rate_hz: Gauge requests per second [Hz].
    response_timeout_s: How long one request waits for its answer [s].
    connect_timeout_s: How long ``connect`` waits for the first wrench [s].
    flange_to_sensor: Sensor frame (4, 4) in flange coordinates.
    bus_options: Further keywords for ``can.Bus`` (e.g. ``receive_own_messages``).
    """

    backend = "ati_can"

    @validated(ConfigError)
    def __init__(
        self,
        interface: Annotated[str, Strict(), _INTERFACE] = "socketcan",
        channel: Annotated[str | int, PlainValidator(_channel)] = "can0",
        bitrate: Annotated[Integer, limits(10_000, 1_000_000, "bit/s")] = 1_000_000,
        base_id: Annotated[Integer, limits(0, 0x7F)] = 0x7F,
        calibration_index: Annotated[Integer, limits(0, 15)] = 0,
        calibration_matrix: Annotated[ArrayLike, PlainValidator(_calibration)] | None = None,
        counts_per_force: Annotated[Finite, limits(1e-6, 1e12, "counts/N")] | None = None,
        counts_per_torque: Annotated[Finite, limits(1e-6, 1e12, "counts/Nm")] | None = None,
        rate_hz: Annotated[Finite, limits(1.0, 2000.0, "Hz")] = 500.0,
        response_timeout_s: Annotated[Finite, limits(1e-4, 1.0, "s")] = 0.005,
        connect_timeout_s: Annotated[Finite, limits(0.0, 60.0, "s")] = 1.0,
        flange_to_sensor: Transform | None = None,
        bus_options: Mapping[str, Any] | None = None,
    ) -> None:
        super().__init__()
        self._interface = interface
        self._channel = channel
        self._bitrate = bitrate
        self._base = base_id
        self._cal_index = calibration_index
        self._matrix_cfg = None if calibration_matrix is None else np.asarray(calibration_matrix)
        if (counts_per_force is None) != (counts_per_torque is None):
            raise ConfigError(
                "counts_per_torque" if counts_per_torque is None else "counts_per_force",
                "counts per unit come as a pair: give both or neither",
            )
        self._counts_cfg = (
            None
            if counts_per_force is None or counts_per_torque is None
            else (counts_per_force, counts_per_torque)
        )
        self._rate = rate_hz
        self._response_timeout = response_timeout_s
        self._connect_timeout = connect_timeout_s
        self._flange_to_sensor = (
            np.eye(4) if flange_to_sensor is None else np.asarray(flange_to_sensor)
        )
        self._bus_options = dict(bus_options or {})
        self._describe = f"ATI CAN sensor 0x{self._base:02x} on {interface}:{channel}"
        self._stream = WrenchStream(self._describe)
        self._bus: Any = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._matrix = np.eye(6)
        self._scale = np.ones(6)
        self.serial_number = ""

    # -- interface --------------------------------------------------------------------------
    @property
    def calibration_matrix(self) -> NDArray[np.float64]:
        """The gauge-to-wrench matrix in use (6, 6)."""
        return self._matrix.copy()

    @property
    def counts_per_unit(self) -> tuple[float, float]:
        """(counts per N, counts per N·m) in use."""
        return float(self._scale[0]), float(self._scale[3])

    # -- lifecycle --------------------------------------------------------------------------
    def _connect(self) -> None:
        try:
            import can  # noqa: PLC0415 - optional dependency
        except ImportError as exc:
            raise DeviceConnectionError(
                f"python-can is not available ({exc}); pip install -e '.[real]'"
            ) from None
        self._can = can
        mask = {"can_id": self._base << 4, "can_mask": 0x7F0, "extended": False}
        try:
            self._bus = can.Bus(
                interface=self._interface,
                channel=self._channel,
                bitrate=self._bitrate,
                can_filters=[mask],
                **self._bus_options,
            )
        except Exception as exc:  # python-can raises CanError, OSError or ImportError per interface
            raise DeviceConnectionError(
                f"cannot open CAN {self._interface}:{self._channel}: {exc}"
            ) from None
        self._stream = WrenchStream(self._describe)
        try:
            self._read_calibration()
        except Exception:
            self._shutdown_bus()
            raise
        self._stop.clear()
        self._thread = threading.Thread(
            target=self._poll, name=f"ati-can-{self._base:02x}", daemon=True
        )
        self._thread.start()
        try:
            self._stream.newest(self._connect_timeout)
        except Exception as exc:
            self._close()
            raise DeviceConnectionError(
                f"{self._describe} gave no wrench within {self._connect_timeout:g} s ({exc})"
            ) from None

    def _close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None
        self._shutdown_bus()

    def _shutdown_bus(self) -> None:
        bus, self._bus = self._bus, None
        if bus is not None:
            bus.shutdown()

    def _read_calibration(self) -> None:
        got = self._setup(
            proto.Opcode.SET_CALIBRATION,
            bytes([self._cal_index]),
            (proto.Opcode.SET_CALIBRATION,),
            "set calibration",
        )
        if len(got[0]) != 1 or got[0][0] != self._cal_index:
            raise DeviceConnectionError(
                f"{self._describe} did not activate calibration {self._cal_index} "
                f"(answered {got[0].hex()})"
            )
        serial = self._setup(
            proto.Opcode.READ_SERIAL, b"", (proto.Opcode.READ_SERIAL,), "read serial number"
        )
        self.serial_number = serial[0].decode("ascii", errors="replace").strip("\x00 ")
        if self._matrix_cfg is not None:
            self._matrix = self._matrix_cfg
        else:
            rows = []
            for axis in range(6):
                parts = self._setup(
                    proto.Opcode.READ_MATRIX,
                    bytes([axis]),
                    (
                        proto.Opcode.READ_MATRIX,
                        proto.Opcode.READ_MATRIX_B,
                        proto.Opcode.READ_MATRIX_C,
                    ),
                    f"read calibration matrix row {axis}",
                )
                rows.append(
                    [x for part in parts for x in self._decode(proto.parse_float_pair, part)]
                )
            self._matrix = check_calibration_matrix(f"{self._describe} calibration matrix", rows)
        if self._counts_cfg is not None:
            cpf, cpt = self._counts_cfg
        else:
            data = self._setup(
                proto.Opcode.READ_COUNTS_PER_UNIT,
                b"",
                (proto.Opcode.READ_COUNTS_PER_UNIT,),
                "read counts per unit",
            )
            cpf, cpt = self._decode(proto.parse_counts, data[0])
            if cpf <= 0 or cpt <= 0:
                raise DeviceConnectionError(
                    f"{self._describe} reported counts per unit {cpf}, {cpt}"
                )
            units = self._setup(
                proto.Opcode.READ_UNIT_CODES,
                b"",
                (proto.Opcode.READ_UNIT_CODES,),
                "read unit codes",
            )[0]
            if len(units) != 2 or (units[0], units[1]) != (
                proto.FORCE_UNIT_N,
                proto.TORQUE_UNIT_NM,
            ):
                raise DeviceConnectionError(
                    f"{self._describe} reports unit codes {tuple(units)}; expected (2, 3) for N "
                    "and N·m: select an SI calibration, or give counts_per_force/counts_per_torque"
                )
        self._scale = np.array([float(cpf)] * 3 + [float(cpt)] * 3)

    def _decode(self, parse: Any, data: bytes) -> Any:
        try:
            return parse(data)
        except proto.BadFrameError as exc:
            raise DeviceConnectionError(f"{self._describe}: {exc}") from None

    def _setup(
        self, opcode: proto.Opcode, payload: bytes, expect: Sequence[proto.Opcode], what: str
    ) -> list[bytes]:
        for _ in range(_SETUP_TRIES):
            self._drain()
            frames = self._exchange(opcode, payload, expect, _SETUP_TIMEOUT_S)
            if frames is not None:
                return frames
        raise DeviceConnectionError(
            f"{self._describe} did not answer '{what}' ({_SETUP_TRIES} tries of "
            f"{_SETUP_TIMEOUT_S:g} s; dropped: {dict(self._stream.dropped) or 'none'}): check "
            f"power, bitrate {self._bitrate}, base_id 0x{self._base:02x} and termination"
        )

    # -- bus traffic ------------------------------------------------------------------------
    def _exchange(
        self, opcode: int, payload: bytes, expect: Sequence[int], timeout_s: float
    ) -> list[bytes] | None:
        """Send one request and collect its answer frames in order, or None on a timeout."""
        can = self._can
        self._bus.send(
            can.Message(
                arbitration_id=proto.can_id(self._base, opcode), data=payload, is_extended_id=False
            )
        )
        deadline = time.monotonic() + timeout_s
        got: list[bytes] = []
        while len(got) < len(expect):
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                if got:
                    self._stream.drop("incomplete")
                return None
            msg = self._bus.recv(timeout=remaining)
            if msg is None:
                continue
            reason = self._foreign(msg)
            if reason:
                self._stream.drop(reason)
                continue
            _, op = proto.split_id(msg.arbitration_id)
            if op == expect[len(got)]:
                got.append(bytes(msg.data))
            elif op == expect[0]:
                self._stream.drop("out_of_order")  # a new first frame: start over from it
                got = [bytes(msg.data)]
            else:
                self._stream.drop("out_of_order" if op in expect else "unexpected_opcode")
        return got

    def _foreign(self, msg: Any) -> str:
        """Why a received frame is not one of our sensor's data frames ('' if it is)."""
        if msg.is_error_frame:
            return "error_frame"
        if msg.is_remote_frame:
            return "remote_frame"
        if msg.is_extended_id or proto.split_id(msg.arbitration_id)[0] != self._base:
            return "foreign_id"
        return ""

    def _drain(self) -> None:
        """Drop answers that arrived after their request timed out, so they cannot be paired
        with the next one."""
        while (msg := self._bus.recv(timeout=0.0)) is not None:
            self._stream.drop("late" if not self._foreign(msg) else self._foreign(msg))

    def _poll(self) -> None:
        can = self._can
        period = 1.0 / self._rate
        next_at = time.monotonic()
        sequence = 0
        while not self._stop.is_set():
            try:
                self._drain()
                frames = self._exchange(
                    proto.Opcode.READ_SG,
                    b"",
                    (proto.Opcode.READ_SG, proto.Opcode.READ_SG_B),
                    self._response_timeout,
                )
            except can.CanError:
                if self._stop.is_set():
                    return
                self._stream.drop("bus_error")
                frames = None
            if frames is None:
                self._stream.drop("no_response")
            else:
                sequence += 1
                self._accept(frames, sequence)
            next_at += period
            delay = next_at - time.monotonic()
            if delay > 0:
                self._stop.wait(delay)
            else:
                next_at = time.monotonic()  # fell behind: do not burst to catch up

    def _accept(self, frames: list[bytes], sequence: int) -> None:
        try:
            a = proto.parse_sg_a(frames[0])
            b = proto.parse_sg_b(frames[1])
        except proto.BadFrameError as bad:
            self._stream.drop(bad.reason)
            return
        if a[0] != 0:
            self._stream.drop(f"status_0x{a[0]:04x}")
            return
        wrench = (self._matrix @ proto.gauges(a, b)) / self._scale
        self._stream.publish(wrench, sequence, time.monotonic())
