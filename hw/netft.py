"""ATI Net F/T force-torque sensor over UDP (the RDT protocol), and a loopback responder.

The protocol, as the Net F/T box speaks it on UDP port 49152 (all fields big-endian):

- request, 8 bytes: ``uint16 header = 0x1234``, ``uint16 command``, ``uint32 sample count``
  (0 = stream until told to stop). Commands: 0 stop streaming, 2 start high-speed real-time
  streaming, 0x42 set the software bias (the box zeroes its output at the current load).
- response record, 36 bytes: ``uint32 rdt_sequence`` (one per packet sent),
  ``uint32 ft_sequence`` (one per internal sample), ``uint32 status`` (0 = healthy), then
  ``int32 Fx, Fy, Fz, Tx, Ty, Tz`` in counts. Buffered modes pack several records in a packet.
- force = counts / counts_per_force (N), torque = counts / counts_per_torque (N·m); both depend
  on the box's calibration (read them from its web page); 1,000,000 is a common default.

:class:`NetFT` keeps a receive thread, the latest wrench, a bias (local or on the box), loss
accounting from ``rdt_sequence`` gaps and a measured rate; :meth:`NetFT.read` raises
:class:`bus.errors.DeviceError` when no data arrived within the timeout. :class:`Responder` is
a small fake box on loopback that follows the same protocol, for tests and the benchmark.

Over 500 lines because both ends of the RDT protocol live here: the request and record codecs,
the driver that sends requests and decodes records, and the responder that does the reverse.
Kept together, a change of the wire format is made, read and tested in one place.
"""

from __future__ import annotations

import collections
import logging
import socket
import struct
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from enum import IntEnum
from types import TracebackType

import numpy as np

from bus.errors import ConfigError, DeviceError, InputError
from bus.messages import Wrench

log = logging.getLogger(__name__)

RDT_PORT = 49152
RDT_HEADER = 0x1234
REQUEST = struct.Struct(">HHI")
RECORD = struct.Struct(">III6i")
_SEQ_MOD = 1 << 32


class RdtCommand(IntEnum):
    """RDT request commands."""

    STOP = 0x0000
    START_REALTIME = 0x0002
    SET_SOFTWARE_BIAS = 0x0042


def encode_request(command: RdtCommand | int, sample_count: int = 0) -> bytes:
    """The 8-byte RDT request for ``command`` (``sample_count`` 0 = stream forever)."""
    if not 0 <= sample_count < _SEQ_MOD:
        raise InputError(f"RDT sample count must fit in uint32, got {sample_count}")
    return REQUEST.pack(RDT_HEADER, int(command), sample_count)


def decode_request(data: bytes) -> tuple[int, int]:
    """(command, sample count) of an RDT request.

    Raises:
        bus.errors.InputError: wrong length or header.
    """
    if len(data) != REQUEST.size:
        raise InputError(f"RDT request must be {REQUEST.size} bytes, got {len(data)}")
    header, command, count = REQUEST.unpack(data)
    if header != RDT_HEADER:
        raise InputError(f"RDT request header must be 0x{RDT_HEADER:04x}, got 0x{header:04x}")
    return command, count


@dataclass(frozen=True)
class RdtRecord:
    """One decoded RDT record.

    Attributes:
        rdt_sequence: packet counter of the box.
        ft_sequence: internal sample counter of the box.
        status: status word (0 = healthy).
        counts: (6,) int64 Fx, Fy, Fz, Tx, Ty, Tz in counts.
    """

    rdt_sequence: int
    ft_sequence: int
    status: int
    counts: np.ndarray

    def encode(self) -> bytes:
        """The 36-byte wire form."""
        return RECORD.pack(
            self.rdt_sequence, self.ft_sequence, self.status, *(int(c) for c in self.counts)
        )


def decode_records(data: bytes) -> list[RdtRecord]:
    """The records of one RDT response packet (one, or several in buffered modes).

    Raises:
        bus.errors.InputError: the packet length is not a positive multiple of 36 bytes.
    """
    if len(data) == 0 or len(data) % RECORD.size:
        raise InputError(f"RDT response must be a multiple of {RECORD.size} bytes, got {len(data)}")
    out = []
    for off in range(0, len(data), RECORD.size):
        rdt, ft, status, *counts = RECORD.unpack_from(data, off)
        out.append(RdtRecord(rdt, ft, status, np.array(counts, dtype=np.int64)))
    return out


@dataclass(frozen=True)
class NetFTConfig:
    """Connection and conversion settings of a Net F/T box.

    Attributes:
        host: the box's address (name or IP).
        port: its RDT port.
        counts_per_force: counts per newton.
        counts_per_torque: counts per newton-metre.
        timeout_s: a reading older than this (or none at all) means the sensor stopped
            answering, seconds.
        device_bias: :meth:`NetFT.bias` sends the box's software-bias command instead of
            zeroing locally.
        bias_samples: how many recent samples a local bias averages.
        restart_s: while no data arrives, re-send the start command this often, seconds.
    """

    host: str
    port: int = RDT_PORT
    counts_per_force: float = 1_000_000.0
    counts_per_torque: float = 1_000_000.0
    timeout_s: float = 0.5
    device_bias: bool = False
    bias_samples: int = 10
    restart_s: float = 1.0

    def __post_init__(self) -> None:
        if not self.host:
            raise ConfigError("netft: host must not be empty")
        if not 0 < self.port < 65536:
            raise ConfigError(f"netft: port must be in 1…65535, got {self.port}")
        if not (self.counts_per_force > 0 and self.counts_per_torque > 0):
            raise ConfigError(
                f"netft: counts per force/torque must be > 0, got {self.counts_per_force}, "
                f"{self.counts_per_torque}"
            )
        if not self.timeout_s > 0:
            raise ConfigError(f"netft: timeout_s must be > 0, got {self.timeout_s}")
        if self.bias_samples < 1:
            raise ConfigError(f"netft: bias_samples must be >= 1, got {self.bias_samples}")


@dataclass(frozen=True)
class NetFTStats:
    """Streaming health of a Net F/T connection.

    Attributes:
        received: records received.
        lost: records missing according to ``rdt_sequence`` gaps.
        out_of_order: records that arrived with an older sequence number (dropped).
        malformed: packets that were not RDT responses (dropped).
        rate_hz: measured receive rate over the recent records, Hz (0 until two arrived).
        last_status: status word of the latest record.
        age_s: time since the latest record, seconds (inf before the first).
    """

    received: int
    lost: int
    out_of_order: int
    malformed: int
    rate_hz: float
    last_status: int
    age_s: float


class NetFT:
    """An ATI Net F/T box streaming over RDT: a :class:`hw.interfaces.ForceTorque`.

    Use as a context manager, or call :meth:`start` / :meth:`close`. The receive thread starts
    streaming, keeps the latest sample and re-sends the start command while the box is silent.
    """

    def __init__(self, config: NetFTConfig) -> None:
        self.config = config
        self.name = f"netft {config.host}:{config.port}"
        self._lock = threading.Lock()
        self._sock: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._first = threading.Event()
        self._scale = np.array(
            [config.counts_per_force] * 3 + [config.counts_per_torque] * 3, dtype=np.float64
        )
        self._latest = np.zeros(6)
        self._latest_t = -np.inf
        self._latest_wall = 0.0
        self._recent: collections.deque[np.ndarray] = collections.deque(maxlen=config.bias_samples)
        self._stamps: collections.deque[float] = collections.deque(maxlen=256)
        self._bias = np.zeros(6)
        self._last_seq: int | None = None
        self._received = 0
        self._lost = 0
        self._out_of_order = 0
        self._malformed = 0
        self._status = 0
        self._error = ""
        self._listeners: list[Callable[[RdtRecord, float], None]] = []

    # lifecycle -------------------------------------------------------------------------------
    def start(self) -> NetFT:
        """Open the socket, ask the box to stream and start the receive thread.

        Raises:
            bus.errors.DeviceError: the host cannot be resolved or the socket not opened.
        """
        if self._thread is not None:
            return self
        try:
            addr = socket.getaddrinfo(self.config.host, self.config.port, type=socket.SOCK_DGRAM)
        except OSError as exc:
            raise DeviceError(f"{self.name}: cannot resolve host ({exc})") from exc
        family, _type, _proto, _canon, sockaddr = addr[0]
        try:
            sock = socket.socket(family, socket.SOCK_DGRAM)
            sock.connect(sockaddr)
            sock.settimeout(min(0.1, self.config.timeout_s / 2))
        except OSError as exc:
            raise DeviceError(f"{self.name}: cannot open UDP socket ({exc})") from exc
        self._sock = sock
        self._stop.clear()
        self._send(RdtCommand.START_REALTIME)
        self._thread = threading.Thread(target=self._run, name=self.name, daemon=True)
        self._thread.start()
        log.info("%s: streaming requested", self.name)
        return self

    def __enter__(self) -> NetFT:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        """Ask the box to stop streaming, stop the thread and close the socket."""
        if self._thread is None:
            return
        self._send(RdtCommand.STOP)
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._thread = None
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def wait_for_data(self, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` for the first record; whether one arrived."""
        return self._first.wait(timeout_s)

    def add_listener(self, callback: Callable[[RdtRecord, float], None]) -> None:
        """Call ``callback(record, receive_time_s)`` on the receive thread for every record."""
        self._listeners.append(callback)

    # ForceTorque -----------------------------------------------------------------------------
    def read(self) -> Wrench:
        """The latest wrench, bias removed (waits up to ``timeout_s`` for the first sample).

        Raises:
            bus.errors.DeviceError: not started, or no data within ``timeout_s``.
        """
        if self._thread is None:
            raise DeviceError(f"{self.name}: not started")
        self._first.wait(self.config.timeout_s)
        with self._lock:
            age = time.monotonic() - self._latest_t
            raw = self._latest.copy()
            bias = self._bias.copy()
            stamp = self._latest_wall
            error = self._error
        if not age <= self.config.timeout_s:
            what = "no data yet" if not np.isfinite(age) else f"no data for {age:.2f} s"
            hint = f"; last socket error: {error}" if error else ""
            raise DeviceError(
                f"{self.name}: {what} (timeout {self.config.timeout_s:g} s): the sensor is not "
                f"answering — check power, cable and address{hint}"
            )
        w = raw - bias
        return Wrench(force_N=w[:3], torque_Nm=w[3:], stamp_s=stamp)

    def bias(self) -> None:
        """Take the current load as zero.

        With ``device_bias`` the box is told to bias itself (RDT command 0x42); otherwise the
        mean of the latest ``bias_samples`` readings is subtracted locally.

        Raises:
            bus.errors.DeviceError: no recent data to bias on.
        """
        self.read()  # raises when the sensor is silent
        if self.config.device_bias:
            with self._lock:
                self._bias = np.zeros(6)
            self._send(RdtCommand.SET_SOFTWARE_BIAS)
            log.info("%s: software bias sent to the box", self.name)
            return
        with self._lock:
            self._bias = np.mean(np.stack(self._recent), axis=0)
        log.info("%s: local bias %s", self.name, np.round(self._bias, 4).tolist())

    def stats(self) -> NetFTStats:
        """Counters, rate and age of the stream."""
        with self._lock:
            stamps = list(self._stamps)
            rate = (len(stamps) - 1) / (stamps[-1] - stamps[0]) if len(stamps) > 2 else 0.0
            return NetFTStats(
                received=self._received,
                lost=self._lost,
                out_of_order=self._out_of_order,
                malformed=self._malformed,
                rate_hz=float(rate),
                last_status=self._status,
                age_s=float(time.monotonic() - self._latest_t),
            )

    # internals -------------------------------------------------------------------------------
    def _send(self, command: RdtCommand) -> None:
        sock = self._sock
        if sock is None:
            return
        try:
            sock.send(encode_request(command))
        except OSError as exc:
            with self._lock:
                self._error = str(exc)
            log.warning("%s: sending %s failed: %s", self.name, command.name, exc)

    def _run(self) -> None:
        sock = self._sock
        assert sock is not None
        last_start = time.monotonic()
        while not self._stop.is_set():
            try:
                data = sock.recv(65536)
            except TimeoutError:
                data = b""
            except OSError as exc:  # e.g. ICMP port unreachable on a connected socket
                with self._lock:
                    self._error = str(exc)
                data = b""
                if self._stop.wait(0.05):
                    break
            now = time.monotonic()
            if data:
                self._handle(data, now)
            elif (
                now - self._latest_t > self.config.timeout_s
                and now - last_start > self.config.restart_s
            ):
                # Silent box (rebooted, cable re-plugged, started before it was up): ask again.
                self._send(RdtCommand.START_REALTIME)
                last_start = now

    def _handle(self, data: bytes, now: float) -> None:
        try:
            records = decode_records(data)
        except InputError as exc:
            with self._lock:
                self._malformed += 1
            log.warning("%s: dropped packet: %s", self.name, exc)
            return
        wall = time.time()
        for rec in records:
            with self._lock:
                if self._last_seq is not None:
                    gap = (rec.rdt_sequence - self._last_seq) % _SEQ_MOD
                    if gap == 0 or gap > _SEQ_MOD // 2:
                        self._out_of_order += 1
                        continue
                    self._lost += gap - 1
                self._last_seq = rec.rdt_sequence
                if rec.status != self._status and rec.status:
                    log.warning("%s: status word 0x%08x", self.name, rec.status)
                self._status = rec.status
                value = rec.counts.astype(np.float64) / self._scale
                self._latest = value
                self._recent.append(value)
                self._latest_t = now
                self._latest_wall = wall
                self._stamps.append(now)
                self._received += 1
                self._error = ""
            for listener in self._listeners:
                listener(rec, wall)
        self._first.set()


def open_netft(
    host: str,
    port: int = RDT_PORT,
    *,
    counts_per_force: float = 1_000_000.0,
    counts_per_torque: float = 1_000_000.0,
    timeout_s: float = 0.5,
    device_bias: bool = False,
    connect_timeout_s: float = 2.0,
) -> NetFT:
    """Connect to a Net F/T box and start streaming (the ``serve ft --driver netft`` factory).

    Args:
        host: the box's address.
        port: its RDT port.
        counts_per_force: counts per newton (the box's calibration).
        counts_per_torque: counts per newton-metre.
        timeout_s: a reading older than this means the sensor stopped answering, seconds.
        device_bias: bias on the box (RDT 0x42) instead of locally.
        connect_timeout_s: how long to wait for the first record before giving up, seconds
            (0 returns at once without checking).

    Raises:
        bus.errors.ConfigError: invalid settings.
        bus.errors.DeviceError: the host cannot be resolved, or the box sent nothing within
            ``connect_timeout_s``.
    """
    cfg = NetFTConfig(
        host=host,
        port=port,
        counts_per_force=counts_per_force,
        counts_per_torque=counts_per_torque,
        timeout_s=timeout_s,
        device_bias=device_bias,
    )
    sensor = NetFT(cfg).start()
    if connect_timeout_s > 0 and not sensor.wait_for_data(connect_timeout_s):
        sensor.close()
        raise DeviceError(
            f"{sensor.name}: no answer to the start command within {connect_timeout_s:g} s "
            "(is the box powered, at this address, and UDP 49152 allowed through?)"
        )
    return sensor


class Responder:
    """A fake Net F/T box on loopback that follows the RDT protocol.

    It answers start (2) by streaming records at ``rate_hz`` to the requester (``sample count``
    records, or until stop), stop (0) by stopping, and software bias (0x42) by zeroing its
    output at the current load. Tests steer it with :meth:`set_wrench`, :meth:`skip` (lose
    packets), :meth:`silence` / :meth:`resume` (stop answering) and :meth:`send_raw`.

    Args:
        counts_per_force: counts per newton it encodes with.
        counts_per_torque: counts per newton-metre.
        rate_hz: streaming rate, Hz.
        host: address to bind (loopback by default; port chosen by the OS).
        keep_send_times: remember when each record was sent (``sent_times``, for latency).
    """

    def __init__(
        self,
        counts_per_force: float = 1_000_000.0,
        counts_per_torque: float = 1_000_000.0,
        rate_hz: float = 500.0,
        host: str = "127.0.0.1",
        keep_send_times: bool = False,
    ) -> None:
        self._keep_send_times = keep_send_times
        self._scale = np.array([counts_per_force] * 3 + [counts_per_torque] * 3)
        self.rate_hz = rate_hz
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind((host, 0))
        self._sock.settimeout(0.02)
        self.host, self.port = self._sock.getsockname()[:2]
        self._lock = threading.Lock()
        self._wrench = np.zeros(6)
        self._device_bias = np.zeros(6, dtype=np.int64)
        self._peer: tuple[str, int] | None = None
        self._remaining = 0  # < 0: forever
        self._rdt_seq = 0
        self._ft_seq = 0
        self._skip = 0
        self._silent = False
        self.status = 0
        self.commands: list[int] = []
        self.sent_times: dict[int, float] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="netft-responder", daemon=True)

    def __enter__(self) -> Responder:
        self._thread.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        """Stop the responder and free its port."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self._sock.close()

    def set_wrench(self, force_N: np.ndarray, torque_Nm: np.ndarray) -> None:
        """The load the fake box measures from now on (sensor frame)."""
        with self._lock:
            self._wrench = np.concatenate(
                [np.asarray(force_N, float), np.asarray(torque_Nm, float)]
            )

    def skip(self, n: int) -> None:
        """Lose the next ``n`` records (their sequence numbers are used, nothing is sent)."""
        with self._lock:
            self._skip += n

    def silence(self) -> None:
        """Stop answering: ignore requests and send nothing (a box that died)."""
        with self._lock:
            self._silent = True

    def resume(self) -> None:
        """Answer requests again (streaming restarts on the next start command)."""
        with self._lock:
            self._silent = False

    def send_raw(self, data: bytes) -> None:
        """Send arbitrary bytes to the current client (malformed-packet tests)."""
        with self._lock:
            peer = self._peer
        if peer is not None:
            self._sock.sendto(data, peer)

    @property
    def pending_skips(self) -> int:
        """Records still to be lost (see :meth:`skip`)."""
        with self._lock:
            return self._skip

    @property
    def streaming(self) -> bool:
        """Whether records are being sent."""
        with self._lock:
            return self._peer is not None and self._remaining != 0 and not self._silent

    def _counts(self) -> np.ndarray:
        raw = np.round(self._wrench * self._scale).astype(np.int64)
        out: np.ndarray = np.clip(raw - self._device_bias, -(2**31), 2**31 - 1)
        return out

    def _on_request(self, data: bytes, peer: tuple[str, int]) -> None:
        try:
            command, count = decode_request(data)
        except InputError as exc:
            log.warning("responder: ignored request: %s", exc)
            return
        with self._lock:
            if self._silent:
                return
            self.commands.append(command)
            if command == RdtCommand.START_REALTIME:
                self._peer = peer
                self._remaining = count if count > 0 else -1
            elif command == RdtCommand.STOP:
                self._remaining = 0
            elif command == RdtCommand.SET_SOFTWARE_BIAS:
                self._device_bias = np.round(self._wrench * self._scale).astype(np.int64)

    def _run(self) -> None:
        period = 1.0 / self.rate_hz
        next_t = time.monotonic()
        while not self._stop.is_set():
            timeout = max(0.0, min(0.02, next_t - time.monotonic()))
            self._sock.settimeout(timeout if timeout > 0 else 1e-4)
            try:
                data, peer = self._sock.recvfrom(64)
                self._on_request(data, peer)
                continue
            except (TimeoutError, BlockingIOError):
                pass
            except OSError:
                if self._stop.is_set():
                    break
            now = time.monotonic()
            # Send every record that is due: keeps the average rate through scheduling
            # hiccups (up to 50 ms of backlog; beyond that the schedule restarts).
            next_t = max(next_t, now - 0.05)
            while next_t <= now:
                self._send_one()
                next_t += period

    def _send_one(self) -> None:
        with self._lock:
            if self._peer is None or self._remaining == 0 or self._silent:
                return
            self._rdt_seq = (self._rdt_seq + 1) % _SEQ_MOD
            self._ft_seq = (self._ft_seq + 4) % _SEQ_MOD
            if self._remaining > 0:
                self._remaining -= 1
            if self._skip > 0:
                self._skip -= 1
                return
            rec = RdtRecord(self._rdt_seq, self._ft_seq, self.status, self._counts())
            peer = self._peer
            seq = self._rdt_seq
        try:
            if self._keep_send_times:
                self.sent_times[seq] = time.time()
            self._sock.sendto(rec.encode(), peer)
        except OSError as exc:
            log.debug("responder: send failed: %s", exc)


@contextmanager
def loopback_netft(
    counts_per_force: float = 1_000_000.0,
    counts_per_torque: float = 1_000_000.0,
    rate_hz: float = 500.0,
    timeout_s: float = 1.0,
) -> Iterator[tuple[NetFT, Responder]]:
    """A started :class:`NetFT` streaming from a :class:`Responder` on loopback.

    For tests, contract tests and trying the driver without a box::

        with loopback_netft() as (sensor, box):
            box.set_wrench(np.array([0.0, 0.0, 5.0]), np.zeros(3))
            sensor.read()
    """
    with Responder(counts_per_force, counts_per_torque, rate_hz) as box:
        cfg = NetFTConfig(
            host=box.host,
            port=box.port,
            counts_per_force=counts_per_force,
            counts_per_torque=counts_per_torque,
            timeout_s=timeout_s,
        )
        with NetFT(cfg) as sensor:
            sensor.read()  # the stream is up
            yield sensor, box
