"""Driver of the Sigma Koki (OptoSigma) SHOT-702 / SHOT-302GS two-axis stage controller.

Protocol (RS-232, 8N1, RTS/CTS, CR LF terminators; docs/rig.md has the full table):
set-up ``M:`` (relative) or ``A:`` (absolute) then ``G:`` (go); ``H:`` home, ``R:`` logical
zero, ``L:`` stop, ``L:E`` emergency stop, ``D:`` speeds; ``Q:`` status
``<pos1>,<pos2>,<K|X>,<K|L|M|W>,<B|R>``; ``!:`` busy (``B``) or ready (``R``); ``OK``/``NG``.

The driver only speaks the protocol: pulses per degree come from the rig configuration.
Every move is confirmed with ``Q:`` (:meth:`Shot702.move_and_confirm`,
:meth:`MoveStatus.wait`). Garbled or missing replies to idempotent commands are
retried after a flush; a ``G:`` whose reply was lost is never repeated blindly: the
driver re-reads the position and, if the move did not start, sends an *absolute*
set-up to the original target (so a relative move cannot be executed twice).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from rig.errors import (
    DeviceBusy,
    DeviceRejected,
    DeviceTimeout,
    LimitSwitchError,
    PortLost,
    PositionMismatch,
    ProtocolError,
    RigError,
)
from rig.transport import Transport, with_retries

#: pyserial settings of the controller (baud rate as set on its DIP switches)
SERIAL_SETTINGS = {"baudrate": 38400, "bytesize": 8, "parity": "N", "stopbits": 1, "rtscts": True}
EOL = b"\r\n"

Axis = int | str  # 1, 2 or "W" (both)


@dataclass(frozen=True)
class StageStatus:
    """One ``Q:`` reply, decoded.

    Attributes
    ----------
    positions_pulses : (int, int) logical positions of axes 1 and 2.
    positions_deg : (float, float) the same in degrees.
    command_error : bool, ACK1 = X (the last command was not accepted).
    limits : (bool, bool), ACK2: axis 1 / axis 2 stopped on a limit switch.
    busy : bool, ACK3 = B.
    raw : str, the reply line.
    """

    positions_pulses: tuple[int, int]
    positions_deg: tuple[float, float]
    command_error: bool
    limits: tuple[bool, bool]
    busy: bool
    raw: str


_LIMITS = {"K": (False, False), "L": (True, False), "M": (False, True), "W": (True, True)}


def parse_status(line: str, pulses_per_degree: tuple[float, float]) -> StageStatus:
    """Decode a ``Q:`` reply; raises :class:`ProtocolError` when it does not parse."""
    parts = [p.strip() for p in line.split(",")]
    try:
        if len(parts) != 5 or parts[2] not in "KX" or parts[4] not in "BR":
            raise ValueError(line)
        pulses = tuple(int(p.replace(" ", "")) for p in parts[:2])
        limits = _LIMITS[parts[3]]
    except (ValueError, KeyError) as exc:
        raise ProtocolError(f"unexpected Q: reply {line!r}", sent=b"Q:\r\n",
                            received=line.encode(errors="replace")) from exc
    deg = tuple(p / ppd for p, ppd in zip(pulses, pulses_per_degree, strict=True))
    return StageStatus(pulses, deg, parts[2] == "X", limits, parts[4] == "B", line)


def _signed(pulses: int) -> str:
    return f"{'-' if pulses < 0 else '+'}P{abs(int(pulses))}"


class Shot702:
    """SHOT-702 / SHOT-302GS controller on an injected :class:`Transport`.

    Parameters
    ----------
    transport : Transport (CR LF terminators).
    pulses_per_degree : (float, float), from the rig configuration.
    retries : int, bounded attempts for garbled / missing replies.
    query_timeout_s : float, timeout of one status exchange.
    poll_s : float, interval of ``!:`` polls while waiting.
    tolerance_pulses : int, accepted |reported − commanded| after a move.
    confirm_reads : int, agreeing ``Q:`` readings that confirm a move (2: a
        reply corrupted into other valid digits, which RS-232 cannot detect, is caught).
    """

    def __init__(self, transport: Transport, pulses_per_degree: tuple[float, float] = (400, 400),
                 *, retries: int = 3, query_timeout_s: float = 0.5, poll_s: float = 0.01,
                 tolerance_pulses: int = 0, confirm_reads: int = 2):
        if len(pulses_per_degree) != 2 or min(pulses_per_degree) <= 0:
            raise RigError("pulses_per_degree must be two positive numbers, "
                           f"got {pulses_per_degree}")
        self.t = transport
        self.ppd = tuple(float(p) for p in pulses_per_degree)
        self.retries, self.query_timeout_s, self.poll_s = retries, query_timeout_s, poll_s
        self.tolerance_pulses = tolerance_pulses
        self.confirm_reads = max(int(confirm_reads), 1)

    # -- exchanges ----------------------------------------------------------------------
    def _query(self, command: str) -> str:
        return with_retries(lambda: self.t.query(command, self.query_timeout_s), self.t,
                            attempts=self.retries)

    def _command(self, command: str) -> None:
        """An idempotent command that must answer OK (set-up, home, zero, speed, stop)."""
        def once() -> None:
            reply = self.t.query(command, self.query_timeout_s)
            if reply == "NG":
                raise DeviceRejected(f"{command} refused", sent=self.t.last_sent, received=b"NG")
            if reply != "OK":
                raise ProtocolError(f"{command}: expected OK/NG, got {reply!r}",
                                    sent=self.t.last_sent, received=reply.encode())
        try:
            with_retries(once, self.t, attempts=self.retries,
                         retry_on=(ProtocolError, DeviceTimeout))
        except DeviceRejected as exc:
            if self.is_busy():
                raise DeviceBusy(f"{command} refused: stage moving", sent=exc.sent,
                                 received=exc.received) from exc
            raise

    # -- status -------------------------------------------------------------------------
    def status(self) -> StageStatus:
        """Positions, limit flags and busy flag (``Q:``), retried on garbled replies."""
        return with_retries(lambda: parse_status(self.t.query("Q:", self.query_timeout_s),
                                                 self.ppd), self.t, attempts=self.retries)

    def is_busy(self) -> bool:
        """``!:``: True while a motion is in progress."""
        def once() -> bool:
            reply = self.t.query("!:", self.query_timeout_s)
            if reply not in ("B", "R"):
                raise ProtocolError(f"!: expected B or R, got {reply!r}", sent=b"!:\r\n",
                                    received=reply.encode())
            return reply == "B"
        return with_retries(once, self.t, attempts=self.retries)

    def confirmed_status(self) -> StageStatus:
        """``Q:`` until ``confirm_reads`` readings agree on positions and limit flags
        (bounded). The stage is at rest, so the readings need not be consecutive: with
        corrupted replies, A B A confirms A."""
        readings: list[StageStatus] = []
        budget = 1 + self.confirm_reads + self.retries
        for k in range(budget):
            readings.append(self.status())
            last = (readings[-1].positions_pulses, readings[-1].limits)
            if sum((r.positions_pulses, r.limits) == last for r in readings) >= \
                    self.confirm_reads:
                return readings[-1]
            if len(readings) >= self.confirm_reads and k + 1 < budget:
                self.t.log_retry(f"Q: readings disagree {[r.raw for r in readings]}")
        raise ProtocolError(f"Q: readings disagree: {[r.raw for r in readings]}", sent=b"Q:\r\n",
                            received=readings[-1].raw.encode())

    def wait_until_ready(self, timeout: float = 60.0) -> StageStatus:
        """Poll ``!:`` until ready, then return the confirmed ``Q:`` status
        (:meth:`confirmed_status`).

        Raises
        ------
        DeviceTimeout
            When the stage is still busy after ``timeout`` wall-clock seconds.
        """
        deadline = time.monotonic() + timeout
        while self._poll_busy():
            if time.monotonic() > deadline:
                raise DeviceTimeout(f"stage still busy after {timeout:g} s", sent=b"!:\r\n",
                                    received=b"B", timeout_s=timeout)
            time.sleep(self.poll_s)
        return self.confirmed_status()

    def _poll_busy(self) -> bool:
        try:
            return self.is_busy()
        except PortLost:
            self.t.reconnect()  # the controller keeps moving without the host; ask again
            return self.is_busy()

    # -- motion -------------------------------------------------------------------------
    def _pulses(self, axis: Axis, deg) -> list[int]:
        values = tuple(np.atleast_1d(np.asarray(deg, dtype=float))) if axis == "W" else (deg,)
        k = (0, 1) if axis == "W" else (int(axis) - 1,) if axis in (1, 2) else ()
        if not k or len(values) != len(k):
            raise RigError(f"axis must be 1, 2 or 'W' with two angles, got {axis!r}, {deg!r}")
        return [int(round(v * self.ppd[i])) for v, i in zip(values, k, strict=True)]

    def move_absolute_deg(self, axis: Axis, deg) -> MoveStatus:
        """Start an absolute move (``A:`` + ``G:``); ``deg`` is a pair for axis "W"."""
        target = self._pulses(axis, deg)
        self._go(f"A:{axis}" + "".join(_signed(p) for p in target), axis, target)
        return MoveStatus(self, axis, target)

    def move_relative_deg(self, axis: Axis, delta_deg) -> MoveStatus:
        """Start a relative move (``M:`` + ``G:``) from the position read with ``Q:`` first."""
        delta = self._pulses(axis, delta_deg)
        here = self.status().positions_pulses
        start = [here[0], here[1]] if axis == "W" else [here[int(axis) - 1]]
        target = [s + d for s, d in zip(start, delta, strict=True)]
        self._go(f"M:{axis}" + "".join(_signed(p) for p in delta), axis, target)
        return MoveStatus(self, axis, target)

    def _go(self, setup: str, axis: Axis, target: list[int]) -> None:
        """Set up then go. A lost or garbled ``G:`` reply is resolved by reading the
        controller back; a refused or unexecuted ``G:`` is re-issued as an absolute move."""
        self._command(setup)
        for _ in range(self.retries):
            try:
                reply = self.t.query("G:", self.query_timeout_s)
            except PortLost:
                self.t.reconnect()
                reply = None
            except (DeviceTimeout, ProtocolError):
                self.t.flush(0.01)
                reply = None
            if reply == "OK":
                return
            st = self.status()
            if reply != "NG" and (st.busy or self._at(st, axis, target)):
                return  # the G: was executed; only its reply was lost
            if st.busy:
                self.wait_until_ready()  # refused because another motion was running
            self.t.log_retry(f"G: not executed (reply {reply!r}): absolute set-up again")
            # not started: absolute set-up to the original target, safe to repeat
            self._command(f"A:{axis}" + "".join(_signed(p) for p in target))
        raise DeviceRejected(f"G: not executed after {self.retries} attempts", sent=b"G:\r\n",
                             received=None if reply is None else reply.encode())

    def _at(self, st: StageStatus, axis: Axis, target: list[int]) -> bool:
        got = list(st.positions_pulses) if axis == "W" else [st.positions_pulses[int(axis) - 1]]
        return all(abs(g - t) <= self.tolerance_pulses for g, t in zip(got, target, strict=True))

    def move_and_confirm(self, axis: Axis, deg, timeout: float = 60.0) -> StageStatus:
        """Absolute move, wait, and confirm the reported position (raises if it differs)."""
        return self.move_absolute_deg(axis, deg).wait(timeout)

    def home(self, axis: Axis = "W", timeout: float = 120.0) -> StageStatus:
        """Seek the mechanical origin (``H:``) and wait; confirms position 0."""
        self._command(f"H:{axis}")
        return MoveStatus(self, axis, [0, 0] if axis == "W" else [0]).wait(timeout)

    def zero(self, axis: Axis = "W") -> None:
        """Make the current position the logical origin (``R:``)."""
        self._command(f"R:{axis}")

    def stop(self, axis: Axis = "W") -> None:
        """Decelerate and stop (``L:``)."""
        self._command(f"L:{axis}")

    def emergency_stop(self) -> None:
        """Stop every axis at once (``L:E``)."""
        self._command("L:E")

    def set_speed(self, axis: Axis, slow_pps: int, fast_pps: int, accel_ms: int) -> None:
        """Speed profile (``D:``): start speed S, top speed F (pulses/s), ramp R (ms)."""
        if not 0 < slow_pps <= fast_pps or accel_ms < 0:
            raise RigError(f"speeds need 0 < S <= F and R >= 0, got S={slow_pps} F={fast_pps} "
                           f"R={accel_ms}")
        group = f"S{int(slow_pps)}F{int(fast_pps)}R{int(accel_ms)}"
        self._command(f"D:{axis}" + group * (2 if axis == "W" else 1))

    def name(self) -> str:
        """Controller model (``?:N``)."""
        return self._query("?:N")


class MoveStatus:
    """A move in progress: :meth:`done` polls, :meth:`wait` waits and confirms with ``Q:``."""

    def __init__(self, driver: Shot702, axis: Axis, target_pulses: list[int]):
        self.driver, self.axis, self.target = driver, axis, list(target_pulses)

    @property
    def target_deg(self) -> tuple[float, ...]:
        k = (0, 1) if self.axis == "W" else (int(self.axis) - 1,)
        return tuple(p / self.driver.ppd[i] for p, i in zip(self.target, k, strict=True))

    def done(self) -> bool:
        return not self.driver._poll_busy()

    def wait(self, timeout: float = 60.0) -> StageStatus:
        """Wait for the end of the move, then check the position; returns the status.

        Raises
        ------
        LimitSwitchError
            The stage stopped on a limit switch.
        PositionMismatch
            The reported position differs from the target by more than the tolerance.
        """
        st = self.driver.wait_until_ready(timeout)
        if self.driver._at(st, self.axis, self.target):
            return st
        k = [0, 1] if self.axis == "W" else [int(self.axis) - 1]
        got = [st.positions_pulses[i] for i in k]
        for i, g, t in zip(k, got, self.target, strict=True):
            if st.limits[i] and g != t:
                raise LimitSwitchError(f"axis {i + 1} stopped on a limit switch", axis=i + 1,
                                       target_deg=t / self.driver.ppd[i],
                                       reached_deg=g / self.driver.ppd[i], sent=b"Q:\r\n",
                                       received=st.raw.encode())
        raise PositionMismatch(f"stage position after move (axis {self.axis})",
                               expected=tuple(self.target), actual=tuple(got), sent=b"Q:\r\n",
                               received=st.raw.encode())


def connect(port: str, pulses_per_degree: tuple[float, float] = (400, 400), *,
            timeout: float = 0.5, **driver_kwargs) -> Shot702:
    """Open ``port`` (name or pyserial URL) with the controller's serial settings."""
    from rig.transport import open_transport

    transport = open_transport(port, eol=EOL, timeout=timeout, **SERIAL_SETTINGS)
    return Shot702(transport, pulses_per_degree, query_timeout_s=timeout, **driver_kwargs)
