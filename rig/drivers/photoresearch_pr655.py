"""Driver of the Photo Research PR-655 / PR-670 spectroradiometer (remote mode).

Protocol (docs/rig.md): ``PHOTO`` without terminator enters remote mode (reply
`` REMOTE MODE``); commands end with CR; ``M5`` measures and returns a header
``qqqqq,U,peak,integrated,photon`` then one ``wavelength,value`` line per sample
(101 lines at 4 nm for the PR-655, 201 at 2 nm for the PR-670); ``D5`` re-sends the
last spectrum; ``Q`` leaves remote mode. Status 0 is success; other codes raise
:class:`MeasurementError` with the code.

Recovery: a garbled or truncated spectrum after ``M5`` is fetched again with ``D5``
(the measurement is not repeated); silence is taken as "not in remote mode" and
``PHOTO`` is sent again; a lost port is reopened and remote mode re-entered; transient
status codes (sync lost, adaptive integration too long) are measured again.
"""

from __future__ import annotations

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
    """

    def __init__(self, transport: Transport, model: str | None = "PR-655", *, retries: int = 3,
                 query_timeout_s: float = 1.0, measure_timeout_s: float = 30.0):
        self.t, self.retries = transport, retries
        self.query_timeout_s, self.measure_timeout_s = query_timeout_s, measure_timeout_s
        self.model = model
        if model is not None and model not in N_SAMPLES:
            raise RigError(f"model must be one of {sorted(N_SAMPLES)}, got {model!r}")

    # -- remote mode --------------------------------------------------------------------
    def enter_remote(self) -> None:
        """``PHOTO`` -> `` REMOTE MODE`` (retried; a lost port is reopened)."""
        def once() -> None:
            self.t.write(b"PHOTO")
            reply = self.t.read_line(self.query_timeout_s)
            if "REMOTE MODE" not in reply:
                raise ProtocolError(f"PHOTO: expected ' REMOTE MODE', got {reply!r}",
                                    sent=b"PHOTO", received=reply.encode())
        with_retries(once, self.t, attempts=self.retries)
        if self.model is None:
            self.model = self.identify()

    def exit_remote(self) -> None:
        """``Q``: back to local operation (no reply)."""
        self.t.write(b"Q")

    def identify(self) -> str:
        """Model name (``D111``)."""
        line = with_retries(lambda: self.t.query("D111", self.query_timeout_s), self.t,
                            attempts=self.retries)
        return line.split(",")[-1].strip()

    # -- spectra ------------------------------------------------------------------------
    def _read_spectrum(self, timeout: float) -> tuple[np.ndarray, np.ndarray, PRStatus]:
        status = parse_header(self.t.read_line(timeout))
        if not status.ok:
            raise MeasurementError(f"measurement failed: {status.message}", code=status.code,
                                   sent=self.t.last_sent, received=status.raw.encode())
        n = N_SAMPLES[self.model or "PR-655"]
        rows = [self.t.read_line(self.query_timeout_s).split(",") for _ in range(n)]
        try:
            data = np.array([[float(a), float(b)] for a, b in rows])
        except ValueError as exc:
            raise ProtocolError("unparsable spectral line", sent=self.t.last_sent,
                                received=repr(rows).encode()) from exc
        if np.any(np.diff(data[:, 0]) <= 0):
            raise ProtocolError("spectral wavelengths not increasing", sent=self.t.last_sent)
        return data[:, 0], data[:, 1], status

    def measure_spectrum(self, timeout: float | None = None):
        """Measure (``M5``) and return ``(wavelengths nm (K,), radiance (K,), PRStatus)``.

        Radiance is in W sr⁻¹ m⁻² nm⁻¹ (units code 1).

        Raises
        ------
        MeasurementError
            Status code other than 0 (low light, overload, sync...), with ``.code``.
        """
        timeout = self.measure_timeout_s if timeout is None else timeout
        for attempt in range(self.retries):
            try:
                self.t.write_line("M5")
                return self._read_spectrum(timeout)
            except MeasurementError as exc:
                if exc.code not in TRANSIENT or attempt + 1 == self.retries:
                    raise
                self.t.stats.retries += 1
            except ProtocolError:
                self.t.flush(0.05)
                return self.last_spectrum()  # measured, only the transfer failed
            except DeviceTimeout as exc:
                if exc.received:  # a truncated spectrum: the measurement exists
                    self.t.flush(0.05)
                    return self.last_spectrum()
                self._reenter()  # silence: the instrument may have left remote mode
            except PortLost:
                self.t.reconnect()
                self._reenter()
        raise DeviceTimeout(f"M5: no spectrum after {self.retries} attempts", sent=b"M5\r",
                            timeout_s=timeout)

    def _reenter(self) -> None:
        self.t.stats.retries += 1
        self.enter_remote()

    def last_spectrum(self):
        """Re-send the last spectrum (``D5``), retried on garbled transfers."""
        def once():
            self.t.write_line("D5")
            return self._read_spectrum(self.query_timeout_s)
        return with_retries(once, self.t, attempts=self.retries)


def connect(port: str, model: str | None = "PR-655", *, timeout: float = 1.0,
            **driver_kwargs) -> PR655:
    """Open ``port`` with the instrument's serial settings and enter remote mode."""
    from rig.transport import open_transport

    transport = open_transport(port, eol=EOL, read_eol=b"\r\n", timeout=timeout,
                               **SERIAL_SETTINGS)
    driver = PR655(transport, model, query_timeout_s=timeout, **driver_kwargs)
    driver.enter_remote()
    return driver
