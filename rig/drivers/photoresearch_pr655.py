"""Driver of the Photo Research PR-655 / PR-670 spectroradiometer (remote mode).

Protocol (docs/rig.md): ``PHOTO`` without terminator enters remote mode (reply
`` REMOTE MODE``); commands end with CR; ``M5`` measures and returns a header
``qqqqq,U,peak,integrated,photon`` then one ``wavelength,value`` line per sample
(101 lines at 4 nm for the PR-655, 201 at 2 nm for the PR-670); ``D5`` re-sends the
last spectrum; ``Q`` leaves remote mode. Status 0 is success; other codes raise
:class:`MeasurementError` with the code.

Recovery: every ``M5`` reply is confirmed by re-reading it with ``D5`` (two replies
agreeing byte for byte: a corrupted digit is valid ASCII); a garbled, truncated or
unconfirmed spectrum after ``M5`` is fetched again with ``D5`` (the measurement is not
repeated); silence is taken as "not in remote mode" and ``PHOTO`` is sent again, then
``D5`` tells whether the ``M5`` measured (a spectrum other than the previous one); a lost
port is reopened and remote mode re-entered; transient status codes (sync lost, adaptive
integration too long) are measured again. Every repeat is a ``retry`` in the exchange
history (:meth:`rig.transport.Transport.log_retry`).
"""

from __future__ import annotations

import collections
from dataclasses import dataclass

import numpy as np

from rig.errors import DeviceTimeout, MeasurementError, PortLost, ProtocolError, RigError
from rig.transport import Transport, with_retries

SERIAL_SETTINGS = {"baudrate": 9600, "bytesize": 8, "parity": "N", "stopbits": 1, "rtscts": True}
EOL = b"\r"  # commands; replies end with CR LF
N_SAMPLES = {"PR-655": 101, "PR-670": 201}
#: status codes worth measuring again (sync with a flickering source, adaptive timing)
TRANSIENT = frozenset({7, 8, 16})

#: status codes of a measurement (PR-655/670 manual, error code table)
STATUS_MESSAGES = {
    0: "no error", 1: "no EOS signal at start of measurement", 3: "no start signal",
    4: "no EOS signal to start integration time", 5: "DMA failure",
    6: "no EOS after change to SYNC mode", 7: "unable to sync to light source",
    8: "sync lost during measurement", 10: "weak light signal",
    12: "unspecified hardware malfunction", 13: "software error",
    16: "adaptive integration taking too long (variable light source?)",
    17: "main battery low", 18: "low light level", 19: "light level too high (overload)",
    20: "no sync signal", 901: "unknown command (simulator)",
}


@dataclass(frozen=True)
class PRStatus:
    """The header of a spectral reply: status code, units code, peak (nm), integrals."""

    code: int
    units: int
    peak_nm: float
    integrated: float
    photon: float
    raw: str

    @property
    def ok(self) -> bool:
        return self.code == 0

    @property
    def message(self) -> str:
        return STATUS_MESSAGES.get(self.code, f"status {self.code}")


def parse_header(line: str) -> PRStatus:
    parts = line.split(",")
    try:
        if len(parts) != 5 or len(parts[0].strip()) < 4:
            raise ValueError(line)
        return PRStatus(int(parts[0]), int(parts[1]), float(parts[2]), float(parts[3]),
                        float(parts[4]), line)
    except ValueError as exc:
        raise ProtocolError(f"unexpected spectral header {line!r}",
                            received=line.encode()) from exc


class PR655:
    """PR-655 / PR-670 on an injected :class:`Transport` (CR LF replies).

    Parameters
    ----------
    transport : Transport
    model : "PR-655" or "PR-670" (the number of spectral lines), or None to ask ``D111``.
    retries : bounded attempts per exchange.
    query_timeout_s : timeout of a short reply; measure_timeout_s: of ``M5`` (integration
        can take many seconds in low light).
    confirm_reads : agreeing replies that confirm a reading (2: the ``M5`` reply and one
        ``D5`` re-read; 1 takes the ``M5`` reply as it comes).
    """

    def __init__(self, transport: Transport, model: str | None = "PR-655", *, retries: int = 3,
                 query_timeout_s: float = 1.0, measure_timeout_s: float = 30.0,
                 confirm_reads: int = 2):
        self.t, self.retries = transport, retries
        self.confirm_reads = max(int(confirm_reads), 1)
        # readings D5 may repeat when an M5 did not measure: the session's baseline and its
        # recent readings (the instrument's "last" may or may not follow a failed M5)
        self._older: collections.deque[Reading] = collections.deque(maxlen=8)
        self.query_timeout_s, self.measure_timeout_s = query_timeout_s, measure_timeout_s
        self.model = model
        if model is not None and model not in N_SAMPLES:
            raise RigError(f"model must be one of {sorted(N_SAMPLES)}, got {model!r}")

    # -- remote mode --------------------------------------------------------------------
    def enter_remote(self, baseline: bool = True) -> None:
        """``PHOTO`` -> `` REMOTE MODE`` (retried; a lost port is reopened).

        With ``baseline``, the first time, the instrument's last spectrum is read (``D5``)
        so that a later ``D5`` can tell a new measurement from an old one (:meth:`_confirm`).
        """
        def once() -> None:
            self.t.write(b"PHOTO")
            reply = self.t.read_line(self.query_timeout_s)
            if "REMOTE MODE" not in reply:
                raise ProtocolError(f"PHOTO: expected ' REMOTE MODE', got {reply!r}",
                                    sent=b"PHOTO", received=reply.encode())
        with_retries(once, self.t, attempts=self.retries)
        if self.model is None:
            self.model = self.identify()
        if baseline and not self._older and self.confirm_reads > 1:
            if (last := self._baseline()) is not None:
                self._older.append(last)

    def exit_remote(self) -> None:
        """``Q``: back to local operation (no reply)."""
        self.t.write(b"Q")

    def identify(self) -> str:
        """Model name (``D111``)."""
        line = with_retries(lambda: self.t.query("D111", self.query_timeout_s), self.t,
                            attempts=self.retries)
        return line.split(",")[-1].strip()

    # -- spectra ------------------------------------------------------------------------
    def _read_reply(self, timeout: float) -> Reading:
        """One spectral reply (header, then the lines of a successful status)."""
        header = self.t.read_line(timeout)
        status = parse_header(header)
        if not status.ok:
            return Reading(status, None, None, (header,))
        n = N_SAMPLES[self.model or "PR-655"]
        lines = [self.t.read_line(self.query_timeout_s) for _ in range(n)]
        try:
            data = np.array([[float(a), float(b)] for a, b in (ln.split(",") for ln in lines)])
        except ValueError as exc:
            raise ProtocolError("unparsable spectral line", sent=self.t.last_sent,
                                received=repr(lines).encode()) from exc
        if np.any(np.diff(data[:, 0]) <= 0):
            raise ProtocolError("spectral wavelengths not increasing", sent=self.t.last_sent)
        return Reading(status, data[:, 0], data[:, 1], (header, *lines))

    def _read_spectrum(self, timeout: float) -> tuple[np.ndarray, np.ndarray, PRStatus]:
        return self._read_reply(timeout).result(self.t.last_sent)

    def measure_spectrum(self, timeout: float | None = None):
        """Measure (``M5``) and return ``(wavelengths nm (K,), radiance (K,), PRStatus)``.

        Radiance is in W sr⁻¹ m⁻² nm⁻¹ (units code 1). The reply is confirmed by reading
        it again with ``D5`` (:meth:`_confirm`): RS-232 has no checksum, and a digit
        corrupted into another digit parses fine. A lost, garbled or unconfirmed reply is
        recovered with ``D5`` (the measurement is not repeated); ``M5`` is sent again only
        when the instrument did not measure (silence, then ``D5`` repeats the previous
        spectrum) or reported a transient status, at most ``retries`` times. A failure
        status is confirmed by ``D5`` or by a second ``M5`` answering the same.

        Raises
        ------
        MeasurementError
            Status code other than 0 (low light, overload, sync...), with ``.code``.
        """
        timeout = self.measure_timeout_s if timeout is None else timeout
        failures: list[Reading] = []       # failure replies to M5: two alike confirm it
        for attempt in range(self.retries):
            first, answered = self._m5(timeout)
            reading = self._confirm(first, answered)
            if reading is None and first is not None and not first.status.ok:
                reading = first if first in failures else None
                failures.append(first)
                self._older.append(first)
            if reading is None:
                self.t.log_retry("M5: no confirmed reading of this measurement: M5 again")
                continue
            self._older.append(reading)
            if reading.status.code in TRANSIENT and attempt + 1 < self.retries:
                self.t.log_retry(f"M5: transient status {reading.status.code}: M5 again")
                continue
            return reading.result(b"M5\r")     # raises MeasurementError on a status != 0
        raise DeviceTimeout(f"M5: no spectrum after {self.retries} attempts", sent=b"M5\r",
                            timeout_s=timeout)

    def _m5(self, timeout: float) -> tuple[Reading | None, bool]:
        """Send ``M5`` and read its reply: (the reply, or None when it was lost, garbled or
        truncated; whether the instrument answered at all)."""
        try:
            self.t.write_line("M5")
            return self._read_reply(timeout), True
        except ProtocolError as exc:
            self.t.flush(0.05)           # measured, only the transfer failed
            self.t.log_retry(f"M5 reply garbled ({exc}): read again with D5")
            return None, True
        except DeviceTimeout as exc:
            if exc.received:             # a truncated spectrum: the measurement exists
                self.t.flush(0.05)
                self.t.log_retry("M5 reply truncated: read again with D5")
                return None, True
            self._reenter()              # silence: the instrument may have left remote mode
        except PortLost:
            self.t.reconnect()
            self._reenter()
        return None, False

    def _confirm(self, first: Reading | None, answered: bool = True) -> Reading | None:
        """The reading of the last ``M5``, confirmed by ``D5`` re-reads (bounded), or None.

        A reading is confirmed when ``confirm_reads`` replies agree byte for byte. When the
        ``M5`` reply itself is missing or disagrees, an agreed ``D5`` reading is taken only
        if it differs from the recent readings of this session: an older one again means
        this ``M5`` was never executed (a lost command, a refused one) and must not be
        recorded as this pose. A new session's first older reading is the one
        :meth:`enter_remote` read; without one, a ``D5`` reading is taken only after an
        ``M5`` that answered with a spectrum or garbled bytes (the instrument may hold a
        spectrum of another session).
        """
        if self.confirm_reads <= 1 and first is not None:
            return first
        seen = [] if first is None else [first]
        planned = self.confirm_reads - len(seen)
        for i in range(planned + self.retries):
            if i >= planned:
                self.t.log_retry(f"M5 reply not confirmed after {len(seen)} readings: D5 again")
            reading = self._d5()
            if reading is None:
                continue
            seen.append(reading)
            agreed = [r for r in seen if seen.count(r) >= self.confirm_reads]
            if not agreed:
                continue
            if first is not None and agreed[0] == first:
                return first
            if first is not None and not (first.status.ok or agreed[0].status.ok):
                return None      # two failures that disagree: confirmed by M5 again
            measured = bool(self._older) or (answered and (first is None or first.status.ok))
            if measured and agreed[0] not in self._older:
                return agreed[0]
            return None          # D5 repeats an older spectrum: this M5 did not measure
        return None

    def _baseline(self) -> Reading | None:
        """The instrument's last reading, confirmed by agreeing ``D5`` replies, or None."""
        seen: list[Reading] = []
        for _ in range(self.confirm_reads + self.retries):
            if (reading := self._d5()) is not None:
                seen.append(reading)
            agreed = [r for r in seen if seen.count(r) >= self.confirm_reads]
            if agreed:
                return agreed[0]
        return None

    def _d5(self) -> Reading | None:
        """One ``D5`` re-read of the last spectrum; None when lost or garbled."""
        try:
            self.t.write_line("D5")
            return self._read_reply(self.query_timeout_s)
        except (ProtocolError, DeviceTimeout) as exc:
            self.t.flush(0.05)
            self.t.log_retry(f"D5 reply lost or garbled ({type(exc).__name__})")
        except PortLost:
            self.t.reconnect()
            self._reenter()
        return None

    def _reenter(self) -> None:
        self.t.log_retry("PHOTO: re-enter remote mode")
        self.enter_remote(baseline=False)

    def last_spectrum(self):
        """Re-send the last spectrum (``D5``), retried on garbled transfers."""
        def once():
            self.t.write_line("D5")
            return self._read_spectrum(self.query_timeout_s)
        return with_retries(once, self.t, attempts=self.retries)


@dataclass(frozen=True, eq=False)
class Reading:
    """One spectral reply as received: status, wavelengths (K,) nm and values (K,)
    (None for a failed status), and the raw lines (equality: the same bytes)."""

    status: PRStatus
    wavelengths: np.ndarray | None
    values: np.ndarray | None
    lines: tuple[str, ...]

    def __eq__(self, other) -> bool:
        return isinstance(other, Reading) and self.lines == other.lines

    def __hash__(self) -> int:
        return hash(self.lines)

    def result(self, sent: bytes | None):
        """``(wavelengths, values, status)``; raises :class:`MeasurementError` on a failure."""
        if not self.status.ok:
            raise MeasurementError(f"measurement failed: {self.status.message}",
                                   code=self.status.code, sent=sent,
                                   received=self.status.raw.encode())
        return self.wavelengths, self.values, self.status


def connect(port: str, model: str | None = "PR-655", *, timeout: float = 1.0,
            **driver_kwargs) -> PR655:
    """Open ``port`` with the instrument's serial settings and enter remote mode."""
    from rig.transport import open_transport

    transport = open_transport(port, eol=EOL, read_eol=b"\r\n", timeout=timeout,
                               **SERIAL_SETTINGS)
    driver = PR655(transport, model, query_timeout_s=timeout, **driver_kwargs)
    driver.enter_remote()
    return driver
