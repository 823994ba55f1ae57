"""Fault injection for the simulators: configurable, seeded, logged.

A :class:`FaultPlan` says which faults happen: random ones with a probability per
received command, and scripted ones (the n-th command, or the first command starting
with a prefix). The :class:`PtyServer` asks the :class:`FaultInjector` once per command
what to do with it.

Faults (names used in plans and in :attr:`FaultInjector.injected`):

``drop``
    the command is executed but its reply is lost (the host times out).
``ignore``
    the command is neither executed nor answered.
``garble``
    the command is executed and its reply is corrupted (bytes flipped to non-ASCII).
``corrupt``
    the command is executed and one digit of its reply becomes another digit: still
    valid ASCII, undetectable by parsing (caught by reading twice).
``ng``
    the device rejects the command (not executed; Sigma Koki ``NG``, Thorlabs
    ``Command error``, PR-655 error status).
``disconnect``
    the port vanishes before the command is executed and comes back (new pty behind the
    same path) after ``downtime_s``.
``disconnect_after``
    the command is executed, then the port vanishes before the reply.
``limit``
    (stages) the next move stops early on a limit switch.
Lamp drift is not a per-command fault: see :class:`LampDrift`, used by ``SimWorld``.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

FAULTS = ("drop", "ignore", "garble", "corrupt", "ng", "disconnect", "disconnect_after",
          "limit")


@dataclass
class FaultPlan:
    """What goes wrong, and how often.

    Parameters
    ----------
    seed : int
        Seed of the random faults.
    rates : mapping of fault name -> probability per command
        e.g. ``{"garble": 0.05, "drop": 0.02}``.
    at_command : mapping of int -> fault name
        Scripted faults by 0-based index of the command received by the device.
    on_prefix : mapping of str -> fault name
        Scripted fault the first time a command starting with the prefix arrives
        (``{"G:": "drop"}``); each prefix fires once.
    downtime_s : float
        Wall-clock seconds a disconnected port stays away.
    spare : tuple of str
        Command prefixes never hit by random faults (scripted ones still apply).
    """

    seed: int = 0
    rates: Mapping[str, float] = field(default_factory=dict)
    at_command: Mapping[int, str] = field(default_factory=dict)
    on_prefix: Mapping[str, str] = field(default_factory=dict)
    downtime_s: float = 0.05
    spare: tuple[str, ...] = ()

    def __post_init__(self):
        names = set(self.rates) | set(self.at_command.values()) | set(self.on_prefix.values())
        unknown = names - set(FAULTS)
        if unknown:
            raise ValueError(f"unknown faults {sorted(unknown)}; known: {FAULTS}")


class FaultInjector:
    """Decides, per received command, which fault (if any) to inject; thread-safe."""

    def __init__(self, plan: FaultPlan | None = None):
        self.plan = plan or FaultPlan()
        self._rng = np.random.default_rng(self.plan.seed)
        self._count = 0
        self._fired: set[str] = set()
        self._lock = threading.Lock()
        #: (command index, command, fault) of every injected fault
        self.injected: list[tuple[int, str, str]] = []

    def decide(self, command: str) -> str | None:
        """Fault to apply to ``command`` (the next one received), or None."""
        with self._lock:
            index, self._count = self._count, self._count + 1
            fault = self._scripted(index, command) or self._random(command)
            if fault:
                self.injected.append((index, command, fault))
            return fault

    def _scripted(self, index: int, command: str) -> str | None:
        if index in self.plan.at_command:
            return self.plan.at_command[index]
        for prefix, fault in self.plan.on_prefix.items():
            if prefix not in self._fired and command.startswith(prefix):
                self._fired.add(prefix)
                return fault
        return None

    def _random(self, command: str) -> str | None:
        if any(command.startswith(p) for p in self.plan.spare):
            return None
        for fault, rate in self.plan.rates.items():
            if rate > 0 and self._rng.random() < rate:
                return fault
        return None

    def garble(self, reply: bytes) -> bytes:
        """Corrupt a reply: flip the high bit of one to three bytes (never yields clean ASCII)."""
        if not reply:
            return b"\xff"
        data = bytearray(reply)
        with self._lock:
            n = int(self._rng.integers(1, min(3, len(data)) + 1))
            idx = self._rng.choice(len(data), size=n, replace=False)
        for i in idx:
            data[i] |= 0x80
        return bytes(data)


    def corrupt(self, reply: bytes) -> bytes:
        """Change one digit of a reply into another digit (garble when there is none)."""
        digits = [i for i, b in enumerate(reply) if 0x30 <= b <= 0x39]
        if not digits:
            return self.garble(reply)
        data = bytearray(reply)
        with self._lock:
            i = digits[int(self._rng.integers(len(digits)))]
            data[i] = 0x30 + (data[i] - 0x30 + int(self._rng.integers(1, 10))) % 10
        return bytes(data)


@dataclass(frozen=True)
class LampDrift:
    """Lamp output factor over simulated time: linear drift plus a seeded slow wander.

    factor(t) = 1 + rate_per_hour · t/3600 + wander · sin(2π t / period_s + phase)
    """

    rate_per_hour: float = 0.0
    wander: float = 0.0
    period_s: float = 1800.0
    seed: int = 0

    def factor(self, t: float) -> float:
        phase = float(np.random.default_rng(self.seed).uniform(0, 2 * np.pi))
        w = self.wander * np.sin(2 * np.pi * t / self.period_s + phase)
        return float(1.0 + self.rate_per_hour * t / 3600.0 + w)
