"""A stand-in ATI Net/CAN OEM board on a python-can ``virtual`` bus, written from the frame
layouts in ``drivers.ati.can_protocol`` (ATI manual 9610-05-1030).

It answers gauge, matrix, counts, unit, serial and calibration requests on its base
identifier. The test sets the gauges it reports and injects faults: silence, a nonzero
status, wrong payload lengths, frames out of order, unexpected opcodes, late duplicates.
The virtual bus works within one process, so the board runs in a thread.
"""

from __future__ import annotations

import threading
import uuid
from collections.abc import Sequence

import can
import numpy as np
from numpy.typing import NDArray

from drivers.ati import can_protocol as proto

#: A plausible Mini40 calibration: each axis mostly from its own gauges [counts per gauge count].
DEFAULT_MATRIX = np.array(
    [
        [0.12, -0.01, 0.30, 25.0, -0.35, -24.5],
        [-0.40, -28.0, 0.20, 14.0, 0.10, 14.5],
        [9.5, 0.20, 9.4, -0.30, 9.6, 0.10],
        [-0.02, -0.17, 0.40, 0.10, -0.41, 0.07],
        [0.47, 0.01, -0.25, -0.14, -0.23, 0.14],
        [0.01, -0.25, 0.02, -0.24, 0.01, -0.25],
    ],
    dtype=np.float32,
).astype(np.float64)

FAULTS = ("bad_length", "swapped", "unexpected_opcode", "duplicate_late", "foreign_id")


class FakeAtiCanBoard:
    """Args: base_id: the board's 7-bit identifier; channel: its virtual bus channel (None:
    a fresh one)."""

    def __init__(
        self,
        base_id: int = 0x7F,
        channel: str | None = None,
        matrix: NDArray[np.float64] = DEFAULT_MATRIX,
        counts_per_force: int = 10_000,
        counts_per_torque: int = 10_000,
        unit_codes: tuple[int, int] = (proto.FORCE_UNIT_N, proto.TORQUE_UNIT_NM),
    ) -> None:
        self.base_id = base_id
        self.channel = channel or f"ati-{uuid.uuid4().hex[:8]}"
        # Store the matrix as float32, as the board sends it.
        self.matrix = np.asarray(matrix, dtype=np.float32).astype(np.float64)
        self.counts = (counts_per_force, counts_per_torque)
        self.unit_codes = unit_codes
        self.serial = b"FT54321\x00"
        self.gauges = np.zeros(6, dtype=np.int64)
        self.status = 0
        self.silent = False
        self.fault: str | None = None
        self.active_calibration = 0
        self.requests = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._bus = can.Bus(interface="virtual", channel=self.channel)
        self._thread = threading.Thread(target=self._run, name="fake-ati-can", daemon=True)

    def __enter__(self) -> FakeAtiCanBoard:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self._bus.shutdown()

    def set_wrench(self, wrench: Sequence[float]) -> NDArray[np.float64]:
        """Report gauges that the calibration maps to ``wrench`` [N, N·m] (to ±1 count);
        returns the wrench those rounded gauges really give."""
        scale = np.array([self.counts[0]] * 3 + [self.counts[1]] * 3, dtype=np.float64)
        sg = np.rint(np.linalg.solve(self.matrix, np.asarray(wrench) * scale)).astype(np.int64)
        if np.abs(sg).max() > 32767:
            raise ValueError("wrench beyond the int16 gauge range")
        with self._lock:
            self.gauges = sg
        wrench_out: NDArray[np.float64] = (self.matrix @ sg) / scale
        return wrench_out

    # -- board ------------------------------------------------------------------------------
    def _send(self, opcode: int, data: bytes, base: int | None = None) -> None:
        self._bus.send(
            can.Message(
                arbitration_id=proto.can_id(self.base_id if base is None else base, opcode),
                data=data,
                is_extended_id=False,
            )
        )

    def _run(self) -> None:
        while not self._stop.is_set():
            msg = self._bus.recv(timeout=0.01)
            if msg is None or msg.is_extended_id:
                continue
            base, opcode = proto.split_id(msg.arbitration_id)
            if base != self.base_id or self.silent:
                continue
            self.requests += 1
            self._answer(opcode, bytes(msg.data))

    def _answer(self, opcode: int, data: bytes) -> None:
        op = proto.Opcode
        if opcode == op.READ_SG:
            self._answer_gauges()
        elif opcode == op.READ_MATRIX and len(data) == 1 and data[0] < 6:
            row = self.matrix[data[0]]
            for k, code in enumerate((op.READ_MATRIX, op.READ_MATRIX_B, op.READ_MATRIX_C)):
                self._send(code, proto.FLOAT_PAIR.pack(row[2 * k], row[2 * k + 1]))
        elif opcode == op.READ_SERIAL:
            self._send(op.READ_SERIAL, self.serial)
        elif opcode == op.SET_CALIBRATION and len(data) == 1:
            self.active_calibration = data[0]
            self._send(op.SET_CALIBRATION, bytes([data[0]]))
        elif opcode == op.READ_COUNTS_PER_UNIT:
            self._send(op.READ_COUNTS_PER_UNIT, proto.COUNTS.pack(*self.counts))
        elif opcode == op.READ_UNIT_CODES:
            self._send(op.READ_UNIT_CODES, bytes(self.unit_codes))
        elif opcode == op.READ_FIRMWARE:
            self._send(op.READ_FIRMWARE, bytes([3, 8]) + (2).to_bytes(2, "big"))

    def _answer_gauges(self) -> None:
        op = proto.Opcode
        with self._lock:
            a, b = proto.encode_sg(self.status, self.gauges)
            fault = self.fault
        if fault == "bad_length":
            self._send(op.READ_SG, a[:5])
            self._send(op.READ_SG_B, b)
        elif fault == "swapped":
            self._send(op.READ_SG_B, b)
            self._send(op.READ_SG, a)
        elif fault == "unexpected_opcode":
            self._send(op.READ_SERIAL, self.serial)
            self._send(op.READ_SG, a)
            self._send(op.READ_SG_B, b)
        elif fault == "duplicate_late":
            self._send(op.READ_SG, a)
            self._send(op.READ_SG_B, b)
            self._send(op.READ_SG_B, b)
        elif fault == "foreign_id":
            self._send(op.READ_SG, a, base=(self.base_id + 1) & 0x7F)
            self._send(op.READ_SG, a)
            self._send(op.READ_SG_B, b)
        else:
            self._send(op.READ_SG, a)
            self._send(op.READ_SG_B, b)
