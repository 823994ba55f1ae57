"""Serial transports: one object per port, and the single choke point through which
every byte sent to or received from a device passes (and is logged).

A :class:`Transport` wraps a pyserial object opened from a port name (``/dev/ttyUSB0``,
``COM3``) or any pyserial URL (``loop://``, ``socket://host:port``, ``rfc2217://...``)
through :func:`serial.serial_for_url`. Drivers take a transport injected and only
format commands and parse replies; timeouts are given per operation, lost ports are
reopened by :meth:`Transport.reconnect`.

Example
-------
>>> t = open_transport("loop://", timeout=0.1)
>>> t.query("hello")
'hello'
"""

from __future__ import annotations

import collections
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TypeVar

import serial

from rig.errors import DeviceTimeout, PortLost, ProtocolError, RigError

try:  # POSIX: tcdrain on a vanished pty / USB adapter raises termios.error, not OSError
    from termios import error as _TermiosError
except ImportError:  # pragma: no cover - Windows
    _TermiosError = OSError

log = logging.getLogger("rig.transport")

#: what pyserial raises when the device behind an open port vanished (TypeError: select()
#: on a descriptor closed under it)
PORT_ERRORS = (serial.SerialException, OSError, TypeError, _TermiosError)

T = TypeVar("T")

#: Default per-operation timeout (s) when neither the call nor the transport gives one.
DEFAULT_TIMEOUT_S = 0.5


@dataclass(frozen=True)
class Exchange:
    """One logged event on a port: ``direction`` is "tx", "rx", "flush", "reconnect" or
    "retry" (``data``: why an exchange is repeated, e.g. ``b"Q: readings disagree"``)."""

    time: float
    port: str
    direction: str
    data: bytes


@dataclass
class TransportStats:
    """Counters of recoverable events, for the status display and the fault tests."""

    retries: int = 0
    reconnects: int = 0
    timeouts: int = 0
    flushed_bytes: int = 0
    listeners: list = field(default_factory=list, repr=False)


class Transport:
    """A serial port with line-oriented I/O, per-operation timeouts and an exchange log.

    Parameters
    ----------
    url : str
        Port name or pyserial URL.
    settings : dict
        Keyword arguments for :func:`serial.serial_for_url` (``baudrate``, ``rtscts``...).
    eol : bytes
        Line terminator written after each :meth:`write_line` (``b"\\r\\n"`` for Sigma Koki,
        ``b"\\r"`` for Thorlabs and Photo Research).
    read_eol : bytes, optional
        Terminator of received lines (:meth:`read_line`), default ``eol``
        (the PR-655 takes CR and answers CR LF).
    timeout : float
        Default read timeout (s) of an operation.
    reconnect_attempts, reconnect_delay_s : int, float
        Bounds of :meth:`reconnect`.
    history : int
        Number of exchanges kept in :attr:`history`.
    opener : callable() -> pyserial-like object, optional
        Replaces ``serial.serial_for_url`` (scripted ports in tests, custom adapters).
    """

    def __init__(self, url: str, settings: dict | None = None, *, eol: bytes = b"\r\n",
                 read_eol: bytes | None = None, timeout: float = DEFAULT_TIMEOUT_S,
                 reconnect_attempts: int = 20, reconnect_delay_s: float = 0.05,
                 history: int = 2000, opener=None):
        self.url = url
        self.settings = dict(settings or {})
        self.eol = eol
        self.read_eol = eol if read_eol is None else read_eol
        self.timeout = timeout
        self.reconnect_attempts = reconnect_attempts
        self.reconnect_delay_s = reconnect_delay_s
        self.history: collections.deque[Exchange] = collections.deque(maxlen=history)
        self.stats = TransportStats()
        self.last_sent: bytes | None = None
        self._opener = opener or (
            lambda: serial.serial_for_url(self.url, timeout=self.timeout, **self.settings))
        self._ser: serial.SerialBase | None = None
        self.open()

    # -- lifecycle ---------------------------------------------------------------------
    def open(self) -> None:
        """Open the port (again); raises :class:`PortLost` if it cannot be opened."""
        try:
            self._ser = self._opener()
        except (serial.SerialException, OSError, ValueError) as exc:
            raise PortLost(f"cannot open {self.url}: {exc}") from exc

    def close(self) -> None:
        if self._ser is not None:
            try:
                self._ser.close()
            except PORT_ERRORS:
                pass  # closing a port that already vanished is not an error
            self._ser = None

    @property
    def is_open(self) -> bool:
        return self._ser is not None and self._ser.is_open

    def reconnect(self) -> None:
        """Close and reopen the port, retrying a bounded number of times.

        Raises
        ------
        PortLost
            When the port could not be reopened after ``reconnect_attempts`` tries.
        """
        self.close()
        last: Exception | None = None
        for _ in range(self.reconnect_attempts):
            try:
                self.open()
            except PortLost as exc:
                last = exc
                time.sleep(self.reconnect_delay_s)
                continue
            self.stats.reconnects += 1
            self._log("reconnect", b"")
            log.warning("%s: port reopened", self.url)
            return
        raise PortLost(f"{self.url}: could not reopen after {self.reconnect_attempts} attempts",
                       sent=self.last_sent) from last

    def __enter__(self) -> Transport:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- the choke point -------------------------------------------------------------
    def _log(self, direction: str, data: bytes) -> None:
        ex = Exchange(time.monotonic(), self.url, direction, data)
        self.history.append(ex)
        log.debug("%s %s %r", self.url, direction, data)
        for listener in self.stats.listeners:
            listener(ex)

    def log_retry(self, reason: str) -> None:
        """Count and log a repeated exchange (``retry`` in :attr:`history`, with its reason)."""
        self.stats.retries += 1
        self._log("retry", reason.encode("ascii", errors="replace"))
        log.warning("%s: retry: %s", self.url, reason)

    def _port(self) -> serial.SerialBase:
        if self._ser is None:
            raise PortLost(f"{self.url} is closed", sent=self.last_sent)
        return self._ser

    def write(self, data: bytes) -> None:
        """Send raw bytes; a vanished port raises :class:`PortLost`."""
        self.last_sent = data
        self._log("tx", data)
        try:
            self._port().write(data)
            self._port().flush()
        except PORT_ERRORS as exc:
            raise PortLost(f"{self.url}: write failed: {exc}", sent=data) from exc

    def read_until(self, marker: bytes, timeout: float | None = None) -> bytes:
        """Read until ``marker`` (included) arrives or ``timeout`` (s) expires.

        Raises
        ------
        DeviceTimeout
            With the partial reply in ``received`` when the marker did not arrive.
        PortLost
            When the port vanished.
        """
        port = self._port()
        limit = self.timeout if timeout is None else timeout
        try:
            if port.timeout != limit:  # pyserial re-applies termios on every timeout change
                port.timeout = limit
            data = port.read_until(marker)
        except PORT_ERRORS as exc:
            raise PortLost(f"{self.url}: read failed: {exc}", sent=self.last_sent) from exc
        self._log("rx", data)
        if not data.endswith(marker):
            self.stats.timeouts += 1
            raise DeviceTimeout(f"{self.url}: no complete reply within {limit:g} s",
                                sent=self.last_sent, received=data, timeout_s=limit)
        return data

    def flush(self, settle_s: float = 0.0) -> bytes:
        """Discard pending input (after a garbled reply), logged; returns what was dropped."""
        port = self._port()
        if settle_s:
            time.sleep(settle_s)
        try:
            dropped = port.read(port.in_waiting) if port.in_waiting else b""
            port.reset_input_buffer()
        except PORT_ERRORS as exc:
            raise PortLost(f"{self.url}: flush failed: {exc}", sent=self.last_sent) from exc
        self.stats.flushed_bytes += len(dropped)
        self._log("flush", dropped)
        return dropped

    # -- line helpers ------------------------------------------------------------------
    def write_line(self, text: str) -> None:
        """Send ``text`` (ASCII) followed by the terminator."""
        self.write(text.encode("ascii") + self.eol)

    def read_line(self, timeout: float | None = None) -> str:
        """Read one line; returns it decoded without the terminator.

        Raises
        ------
        ProtocolError
            When the line holds bytes that are not printable ASCII (garbled on the wire).
        """
        raw = self.read_until(self.read_eol, timeout)
        return decode_ascii(raw[: -len(self.read_eol)], sent=self.last_sent, received=raw)

    def query(self, text: str, timeout: float | None = None) -> str:
        """Send one line and read one line back."""
        self.write_line(text)
        return self.read_line(timeout)


def decode_ascii(raw: bytes, *, sent: bytes | None, received: bytes | None = None) -> str:
    """Decode printable ASCII (plus CR/LF/TAB); anything else is a :class:`ProtocolError`."""
    if any((b < 0x20 and b not in (9, 10, 13)) or b > 0x7E for b in raw):
        raise ProtocolError("garbled reply (non-ASCII bytes)", sent=sent,
                            received=raw if received is None else received)
    return raw.decode("ascii")


def with_retries(op: Callable[[], T], transport: Transport, *, attempts: int = 3,
                 retry_on: tuple[type[RigError], ...] = (ProtocolError, DeviceTimeout),
                 never: tuple[type[RigError], ...] = (), settle_s: float = 0.01) -> T:
    """Run an idempotent exchange, flushing and retrying on garbled or missing replies.

    Only use it for operations that are safe to repeat (queries, absolute set-ups).
    A lost port is reopened once per attempt; errors in ``never`` are raised at once.
    The last error is raised when every attempt failed.
    """
    last: RigError = RigError("no attempt made")
    for attempt in range(max(attempts, 1)):
        try:
            return op()
        except never:
            raise
        except PortLost as exc:
            last = exc
            transport.reconnect()
        except retry_on as exc:
            last = exc
            transport.flush(settle_s)
        if attempt + 1 < attempts:
            transport.log_retry(f"attempt {attempt + 2}/{attempts} after {type(last).__name__}: "
                                f"{last}")
    raise last


def open_transport(port_or_url: str, *, eol: bytes = b"\r\n", read_eol: bytes | None = None,
                   timeout: float = DEFAULT_TIMEOUT_S, reconnect_attempts: int = 20,
                   **serial_settings) -> Transport:
    """Open a :class:`Transport` from a port name or a pyserial URL.

    Parameters
    ----------
    port_or_url : str
        ``/dev/ttyUSB0``, ``COM3``, ``loop://``, ``socket://host:port``, a simulator's pty path.
    eol, read_eol, timeout, reconnect_attempts
        See :class:`Transport`.
    **serial_settings
        pyserial settings (``baudrate``, ``rtscts``, ``bytesize``, ``parity``, ``stopbits``);
        each driver module exports its device's defaults as ``SERIAL_SETTINGS``.
    """
    return Transport(port_or_url, serial_settings, eol=eol, read_eol=read_eol, timeout=timeout,
                     reconnect_attempts=reconnect_attempts)
