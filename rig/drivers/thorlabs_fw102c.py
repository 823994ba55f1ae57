"""Driver of the Thorlabs FW102C / FW212C motorised filter wheel (serial command dialect).

Protocol (115200 8N1, no flow control, commands end with CR): the wheel echoes the command,
sends the reply line of a query, then the prompt ``> ``; errors are reply lines
``Command error CMD_NOT_DEFINED`` / ``Command error CMD_ARG_INVALID``. Commands used:
``pos=n``, ``pos?``, ``pcount?``, ``speed=0|1``, ``*idn?``.

Every ``pos=n`` is confirmed with ``pos?``. ``pos=n`` is idempotent, so a garbled, lost or
rejected reply is flushed and the command repeated (a bounded number of times). A ``pos?``
reply is read until ``confirm_reads`` readings agree (a digit corrupted into
another digit parses fine); a confirmed slot other than the commanded one re-commands
``pos=n`` (bounded), then raises :class:`PositionMismatch`.
Sixteen filters on two chained wheels: :class:`ChainedWheels`.
"""

from __future__ import annotations

from rig.errors import DeviceRejected, PositionMismatch, ProtocolError, RigError
from rig.transport import Transport, decode_ascii, with_retries

SERIAL_SETTINGS = {"baudrate": 115200, "bytesize": 8, "parity": "N", "stopbits": 1,
                   "rtscts": False}
EOL = b"\r"
PROMPT = b"> "


class FW102C:
    """Filter wheel on an injected :class:`Transport` (CR terminator).

    Parameters
    ----------
    transport : Transport
    positions : number of slots configured on the rig (6, 12, or 16 for the seed turret).
    retries : bounded attempts for garbled / missing replies.
    query_timeout_s, move_timeout_s : timeouts (wall clock) of a query and of ``pos=n``.
    confirm_reads : agreeing ``pos?`` readings that confirm the slot.
    """

    def __init__(self, transport: Transport, positions: int = 16, *, retries: int = 3,
                 query_timeout_s: float = 0.5, move_timeout_s: float = 5.0,
                 confirm_reads: int = 2):
        if positions < 1:
            raise RigError(f"positions must be >= 1, got {positions}")
        self.t, self.positions, self.retries = transport, int(positions), retries
        self.query_timeout_s, self.move_timeout_s = query_timeout_s, move_timeout_s
        self.confirm_reads = max(int(confirm_reads), 1)

    def _exchange_once(self, command: str, timeout: float | None = None) -> list[str]:
        self.t.write(command.encode("ascii") + EOL)
        raw = self.t.read_until(PROMPT, self.query_timeout_s if timeout is None else timeout)
        lines = [ln for ln in decode_ascii(raw[: -len(PROMPT)], sent=self.t.last_sent,
                                           received=raw).replace("\n", "").split("\r") if ln]
        if not lines or lines[0] != command:
            raise ProtocolError(f"{command}: echo missing", sent=self.t.last_sent, received=raw)
        errors = [ln for ln in lines[1:] if ln.startswith("Command error")]
        if errors:
            raise DeviceRejected(f"{command}: {errors[0]}", sent=self.t.last_sent, received=raw)
        return lines[1:]

    def exchange(self, command: str, timeout: float | None = None) -> list[str]:
        """Send one command; return the reply lines between the echo and the prompt."""
        # a rejection is retried too (bounded): a line hit by noise reads as CMD_NOT_DEFINED
        return with_retries(lambda: self._exchange_once(command, timeout), self.t,
                            attempts=self.retries)

    def _query_int(self, command: str, lo: int | None = None, hi: int | None = None) -> int:
        """An integer query, retried (bounded) when the reply is not an integer in [lo, hi]."""
        def once() -> int:
            lines = self._exchange_once(command)
            try:
                value = int(lines[0])
            except (IndexError, ValueError) as exc:
                raise ProtocolError(f"{command}: expected an integer, got {lines!r}",
                                    sent=self.t.last_sent) from exc
            if (lo is not None and value < lo) or (hi is not None and value > hi):
                raise ProtocolError(f"{command} = {value} outside {lo}..{hi}",
                                    sent=self.t.last_sent)
            return value
        return with_retries(once, self.t, attempts=self.retries)

    def identify(self) -> str:
        return self.exchange("*idn?")[0]

    def count(self) -> int:
        """Number of slots the wheel reports (``pcount?``)."""
        return self._query_int("pcount?")

    def position(self) -> int:
        """Current slot, 1-based (``pos?``)."""
        return self._query_int("pos?", 1, self.positions)  # out of range: a corrupted digit

    def confirmed_position(self) -> int:
        """``pos?`` until ``confirm_reads`` readings agree (bounded; the wheel is at rest,
        so they need not be consecutive).

        Raises
        ------
        ProtocolError
            When no ``confirm_reads`` readings agreed within the budget.
        """
        readings: list[int] = []
        budget = 1 + self.confirm_reads + self.retries
        for k in range(budget):
            readings.append(self.position())
            if readings.count(readings[-1]) >= self.confirm_reads:
                return readings[-1]
            if len(readings) >= self.confirm_reads and k + 1 < budget:
                self.t.log_retry(f"pos? readings disagree {readings}")
        raise ProtocolError(f"pos? readings disagree: {readings}", sent=b"pos?\r")

    def set_position(self, n: int, timeout: float | None = None) -> int:
        """Turn to slot ``n`` (``pos=n``), wait for the prompt, confirm with ``pos?``
        (:meth:`confirmed_position`); another confirmed slot re-commands ``pos=n``,
        at most ``retries`` times."""
        if not 1 <= int(n) <= self.positions:
            raise RigError(f"filter slot must be in 1..{self.positions}, got {n}")
        for attempt in range(max(self.retries, 1)):
            self.exchange(f"pos={int(n)}", self.move_timeout_s if timeout is None else timeout)
            got = self.confirmed_position()
            if got == int(n):
                return got
            if attempt + 1 < self.retries:
                self.t.log_retry(f"pos? confirmed slot {got}, commanded {int(n)}: pos= again")
        raise PositionMismatch("filter wheel position", expected=int(n), actual=got,
                               sent=b"pos?\r")

    def set_speed(self, fast: bool = True) -> None:
        """``speed=1`` (high) or ``speed=0`` (slow)."""
        self.exchange(f"speed={int(bool(fast))}")

    def check(self) -> None:
        """Raise if the wheel's slot count differs from the configured one."""
        if self.count() != self.positions:
            raise RigError(f"filter wheel reports {self.count()} slots, "
                           f"configured {self.positions}")


class ChainedWheels:
    """Two wheels in series as one turret: slot 1 of each wheel is open (no filter).

    Logical slots 1..(na−1) put wheel A at slot+1 and wheel B open; the next (nb−1) slots
    put A open and B at slot−(na−1)+1. A 12-slot FW212C and a 6-slot FW102C give
    11 + 5 = 16 filters. Changes open the other wheel first, so that two filters are
    never in the beam together.
    """

    def __init__(self, wheel_a: FW102C, wheel_b: FW102C):
        self.a, self.b = wheel_a, wheel_b
        self.positions = (wheel_a.positions - 1) + (wheel_b.positions - 1)

    def _split(self, n: int) -> tuple[int, int]:
        if not 1 <= n <= self.positions:
            raise RigError(f"filter slot must be in 1..{self.positions}, got {n}")
        na = self.a.positions - 1
        return (n + 1, 1) if n <= na else (1, n - na + 1)

    def set_position(self, n: int, timeout: float | None = None) -> int:
        pa, pb = self._split(int(n))
        first, second = ((self.b, pb), (self.a, pa)) if pb == 1 else ((self.a, pa), (self.b, pb))
        first[0].set_position(first[1], timeout)
        second[0].set_position(second[1], timeout)
        return int(n)

    def position(self) -> int:
        pa, pb = self.a.position(), self.b.position()
        if pa > 1 and pb > 1:
            raise RigError(f"both wheels hold a filter in the beam (A={pa}, B={pb})")
        return pa - 1 if pa > 1 else (self.a.positions - 1 + pb - 1 if pb > 1 else 0)

    def count(self) -> int:
        return self.positions


def connect(port: str, positions: int = 16, *, timeout: float = 0.5, **driver_kwargs) -> FW102C:
    """Open ``port`` (name or pyserial URL) with the wheel's serial settings."""
    from rig.transport import open_transport

    transport = open_transport(port, eol=EOL, timeout=timeout, **SERIAL_SETTINGS)
    return FW102C(transport, positions, query_timeout_s=timeout, **driver_kwargs)
