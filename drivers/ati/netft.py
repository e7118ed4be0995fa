"""An ATI F/T sensor behind a Net F/T box, streaming RDT over UDP (see ``rdt`` for the layout).

A receiver thread asks the box for an endless real-time stream and turns each record into a
wrench in N and N·m (counts / counts-per-unit, from the configuration or read from the box).
It never raises on bad input: a datagram that is short or oversize, a record whose
``rdt_sequence`` is not ahead of the last one (a repeat or out of order), a record with a
nonzero status, or one with an implausibly large wrench (garbage of the right length) is
dropped and counted by reason (``dropped``). If the box reboots its sequence restarts; a run
of consecutive records behind the old sequence is taken as that restart. When the stream goes
quiet the receiver asks again; readers meanwhile get DeviceTimeoutError.

RDT carries no timestamp: ``WrenchSample.time_s`` is the host's monotonic clock at receipt.
"""

from __future__ import annotations

import socket
import threading
import time
from typing import Annotated

import numpy as np

from drivers.ati import rdt
from drivers.ati._stream import StreamedSensor, WrenchStream
from drivers.ati.calibration import NetFtSettings, fetch_netft_settings
from drivers.config import ConfigError, Host, Port, Transform
from drivers.errors import DeviceConnectionError
from drivers.schema import Finite, Flag, limits, validated

#: The Net F/T's factory address.
DEFAULT_SENSOR_IP = "192.168.1.1"
#: Consecutive records behind the old sequence that mean the box restarted its count.
_RESYNC_RUN = 5


class NetFtSensor(StreamedSensor):
    """Args:
    sensor_ip: Address of the Net F/T box.
    port: Its RDT UDP port.
    rate_hz: The RDT output rate set on the box (web page "Communications") [Hz]; used for
        timeouts. Read from the box instead when ``counts_from_device``.
    counts_per_force: Counts per N (web page "Configuration", or the calibration sheet).
    counts_per_torque: Counts per N·m.
    counts_from_device: Read counts per unit and the RDT rate from the box's
        ``netftapi2.xml`` at connect, overriding the three values above.
    http_port: The box's web server port (for ``counts_from_device``).
    flange_to_sensor: Sensor frame (4, 4) in flange coordinates.
    connect_timeout_s: How long ``connect`` waits for the first record [s].
    restart_after_s: Silence after which the receiver asks the box to stream again [s].
    reject_status: Drop records whose status word is nonzero (a sensor fault or saturation).
    max_force_n, max_torque_nm: Plausibility bounds per axis; a record beyond them is garbage.
    """

    backend = "netft"

    @validated(ConfigError)
    def __init__(
        self,
        sensor_ip: Host = DEFAULT_SENSOR_IP,
        port: Port = rdt.RDT_PORT,
        rate_hz: Annotated[Finite, limits(1.0, 10_000.0, "Hz")] = 1000.0,
        counts_per_force: Annotated[Finite, limits(1e-6, 1e12, "counts/N")] = 1_000_000.0,
        counts_per_torque: Annotated[Finite, limits(1e-6, 1e12, "counts/Nm")] = 1_000_000.0,
        counts_from_device: Flag = False,
        http_port: Port = 80,
        flange_to_sensor: Transform | None = None,
        connect_timeout_s: Annotated[Finite, limits(0.0, 60.0, "s")] = 1.0,
        restart_after_s: Annotated[Finite, limits(0.001, 60.0, "s")] = 0.25,
        reject_status: Flag = True,
        max_force_n: Annotated[Finite, limits(0.0, 1e6, "N")] = 5000.0,
        max_torque_nm: Annotated[Finite, limits(0.0, 1e6, "Nm")] = 500.0,
    ) -> None:
        super().__init__()
        self._ip = sensor_ip
        self._port = port
        self._rate = rate_hz
        self._settings = NetFtSettings(counts_per_force, counts_per_torque, self._rate)
        self._from_device = counts_from_device
        self._http_port = http_port
        self._flange_to_sensor = (
            np.eye(4) if flange_to_sensor is None else np.asarray(flange_to_sensor)
        )
        self._connect_timeout = connect_timeout_s
        self._restart_after = restart_after_s
        self._reject_status = reject_status
        self._max = np.array([max_force_n] * 3 + [max_torque_nm] * 3)
        self._stream = WrenchStream(f"Net F/T at {self._ip}:{self._port}")
        self._sock: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()

    # -- interface --------------------------------------------------------------------------
    @property
    def settings(self) -> NetFtSettings:
        """Counts per unit and rate in use."""
        return self._settings

    # -- lifecycle --------------------------------------------------------------------------
    def _connect(self) -> None:
        if self._from_device:
            settings = fetch_netft_settings(self._ip, self._http_port)
            self._settings = settings
            self._rate = settings.rdt_rate_hz or self._rate
        self._scale = self._settings.scale()
        self._stream = WrenchStream(f"Net F/T at {self._ip}:{self._port}")
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            # connect() makes the kernel drop datagrams from anyone but the box.
            sock.connect((self._ip, self._port))
        except OSError as exc:
            sock.close()
            raise DeviceConnectionError(
                f"cannot open UDP to the Net F/T at {self._ip}:{self._port}: {exc}"
            ) from None
        sock.settimeout(min(0.05, self._restart_after))
        self._sock = sock
        self._stop.clear()
        self._thread = threading.Thread(target=self._receive, name=f"netft-{self._ip}", daemon=True)
        self._thread.start()
        try:
            self._stream.newest(self._connect_timeout)
        except Exception as exc:
            self._close()
            raise DeviceConnectionError(
                f"no RDT data from the Net F/T at {self._ip}:{self._port} within "
                f"{self._connect_timeout:g} s ({exc}); is it powered, is the IP right, and is "
                "RDT enabled on its Communications page?"
            ) from None

    def _close(self) -> None:
        self._stop.set()
        sock, self._sock = self._sock, None
        if sock is not None:
            try:
                sock.send(rdt.request(rdt.RdtCommand.STOP))
            except OSError:
                pass  # closing anyway
            sock.close()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None

    # -- receiver thread --------------------------------------------------------------------
    def _receive(self) -> None:
        sock = self._sock
        assert sock is not None
        order = _SequenceCheck()
        asked = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if now - max(asked, self._stream.last_received_at) >= self._restart_after:
                asked = now
                try:
                    sock.send(rdt.request(rdt.RdtCommand.START_REALTIME, 0))
                except OSError:
                    pass  # an unreachable box shows up as silence to the readers
            try:
                data = sock.recv(2048)
            except (TimeoutError, ConnectionRefusedError):
                continue  # refused: ICMP port unreachable after our request; nobody there yet
            except OSError as exc:
                if not self._stop.is_set():
                    self._stream.fail(f"socket error: {exc}")
                return
            try:
                record = rdt.parse_record(data)
            except rdt.MalformedPacketError as bad:
                self._stream.drop(bad.reason)
                continue
            verdict, lost = order.check(record.rdt_sequence)
            if lost:
                self._stream.drop("lost", lost)
            if verdict:
                self._stream.drop(verdict)
            if verdict != "out_of_order" and self._accept(record):
                order.accept(record.rdt_sequence)

    def _accept(self, record: rdt.RdtRecord) -> bool:
        if record.status != 0 and self._reject_status:
            self._stream.drop(f"status_0x{record.status:08x}")
            return False
        wrench = np.array(record.counts, dtype=np.float64) / self._scale
        if (np.abs(wrench) > self._max).any():
            self._stream.drop("implausible")
            return False
        self._stream.publish(wrench, record.rdt_sequence, time.monotonic())
        return True


class _SequenceCheck:
    """Orders records by ``rdt_sequence``: a record must be ahead of the last accepted one,
    except that ``_RESYNC_RUN`` consecutive records behind it mean the box restarted."""

    def __init__(self) -> None:
        self._last: int | None = None
        self._candidate: int | None = None
        self._run = 0

    def check(self, sequence: int) -> tuple[str, int]:
        """(verdict, lost): verdict '' (take it), 'out_of_order' (drop it) or
        'sequence_restart' (take it: the count restarted); lost = records skipped."""
        if self._last is None:
            return "", 0
        ahead = rdt.sequence_ahead(sequence, self._last)
        if ahead > 0:
            self._candidate, self._run = None, 0
            return "", ahead - 1
        follows = self._candidate is not None and rdt.sequence_ahead(sequence, self._candidate) == 1
        self._run = self._run + 1 if follows else 1
        self._candidate = sequence
        if self._run < _RESYNC_RUN:
            return "out_of_order", 0
        self._candidate, self._run = None, 0
        return "sequence_restart", 0

    def accept(self, sequence: int) -> None:
        self._last = sequence
