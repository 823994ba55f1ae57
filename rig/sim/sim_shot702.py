"""Simulated Sigma Koki SHOT-702 / SHOT-302GS two-axis stage controller.

Speaks the controller's command set byte for byte (CR LF terminated, see docs/rig.md):
``Q:``, ``!:``, ``M:``, ``A:``, ``G:``, ``H:``, ``R:``, ``L:``, ``D:``, ``?:N``; replies
``OK``/``NG``. Each axis drives one axis of the :class:`SimWorld`; positions move along
the timing model's trapezoidal profile in simulated time, so ``!:`` answers ``B`` while
a move lasts and every command except ``Q:``, ``!:`` and ``L:`` answers ``NG`` meanwhile.
"""

from __future__ import annotations

import re

from rig.sim.pty import SimDevice
from rig.sim.world import SimWorld

_SETUP = re.compile(r"^([MA]):([12W])((?:[+-]P\d+){1,2})$")
_MOVE = re.compile(r"([+-])P(\d+)")
_SPEED = re.compile(r"S(\d+)F(\d+)R(\d+)")
_LIMIT_FLAGS = {(False, False): "K", (True, False): "L", (False, True): "M", (True, True): "W"}


def format_position(pulses: int) -> str:
    """10-character position field of ``Q:``: sign column, then the magnitude right-aligned."""
    return ("-" if pulses < 0 else " ") + f"{abs(int(pulses)):9d}"


class SimShot702(SimDevice):
    """A SHOT-702 driving two world axes.

    Parameters
    ----------
    world : SimWorld
    axes : names of the world axes driven by controller axes 1 and 2.
    pulses_per_degree : per axis.
    limits_deg : per axis (low, high) physical positions of the limit switches.
    model : "SHOT-702" or "SHOT-302GS" (answer of ``?:N``).
    """

    terminators = b"\r\n"

    def __init__(self, world: SimWorld, axes: tuple[str, str] = ("arm", "yaw"),
                 pulses_per_degree: tuple[float, float] = (400.0, 400.0),
                 limits_deg: tuple[tuple[float, float], ...] = ((-200.0, 200.0), (-200.0, 200.0)),
                 model: str = "SHOT-702"):
        super().__init__()
        self.world, self.axes, self.model = world, tuple(axes), model
        self.ppd = tuple(float(p) for p in pulses_per_degree)
        self.limits = tuple(limits_deg)
        self.offset = [0, 0]            # logical zero (R:) in physical pulses
        t = world.timing
        self.speeds = [[t.stage_start_pps, t.stage_speed_pps, t.stage_accel_s] for _ in range(2)]
        self.pending: list[int | None] | None = None  # absolute physical targets set up
        self.limit_hit = [False, False]
        self.command_error = False
        self._arm_limit = False

    # -- state --------------------------------------------------------------------------
    def physical_pulses(self, k: int) -> int:
        return int(round(self.world.stage()[self.axes[k]] * self.ppd[k]))

    def logical_pulses(self, k: int) -> int:
        return self.physical_pulses(k) - self.offset[k]

    def busy(self) -> bool:
        now = self.world.clock.now()
        return any(self.world.motion_end(a) > now for a in self.axes)

    def _indices(self, axis: str) -> tuple[int, ...]:
        return (0, 1) if axis == "W" else (int(axis) - 1,)

    # -- protocol -----------------------------------------------------------------------
    def reject(self, command: str) -> bytes:
        return b"NG\r\n"

    def arm_limit(self) -> None:
        self._arm_limit = True

    def handle(self, command: str) -> bytes:
        cmd = command.strip()
        if cmd == "Q:":
            return self._status().encode() + b"\r\n"
        if cmd == "!:":
            return self._ready()
        if cmd == "?:N":
            return self.model.encode() + b"\r\n"
        if cmd.startswith("L:"):
            return self._stop(cmd[2:])
        if self.busy():
            return self.reject(cmd)  # the controller refuses everything else while moving
        ok = self._dispatch(cmd)
        self.command_error = not ok
        return b"OK\r\n" if ok else self.reject(cmd)

    def _dispatch(self, cmd: str) -> bool:
        if m := _SETUP.match(cmd):
            return self._setup(m.group(1), m.group(2), m.group(3))
        if cmd == "G:":
            return self._go()
        if cmd[:2] in ("H:", "R:") and cmd[2:] in ("1", "2", "W"):
            action = self._home if cmd[0] == "H" else self._zero
            for k in self._indices(cmd[2:]):
                action(k)
            return True
        if cmd.startswith("D:") and cmd[2:3] in ("1", "2", "W"):
            return self._speed(cmd[2], cmd[3:])
        return False

    def _status(self) -> str:
        pos = ",".join(format_position(self.logical_pulses(k)) for k in range(2))
        ack1 = "X" if self.command_error else "K"
        ack2 = _LIMIT_FLAGS[tuple(self.limit_hit)]
        return f"{pos},{ack1},{ack2},{'B' if self.busy() else 'R'}"

    def _ready(self) -> bytes:
        if self.world.clock.virtual and self.busy():
            # a poll of a virtual clock waits for the motion to end at no wall-clock cost
            self.world.clock.advance_to(max(self.world.motion_end(a) for a in self.axes))
        return b"B\r\n" if self.busy() else b"R\r\n"

    def _setup(self, kind: str, axis: str, moves: str) -> bool:
        idx = self._indices(axis)
        values = [(-1 if s == "-" else 1) * int(p) for s, p in _MOVE.findall(moves)]
        if len(values) != len(idx):
            return False
        targets: list[int | None] = [None, None]
        for k, v in zip(idx, values, strict=True):
            targets[k] = self.physical_pulses(k) + v if kind == "M" else v + self.offset[k]
        self.pending = targets
        return True

    def _go(self) -> bool:
        if self.pending is None:
            return False
        targets, self.pending = self.pending, None
        for k, target in enumerate(targets):
            if target is not None:
                self._start_move(k, target)
        self._arm_limit = False
        return True

    def _start_move(self, k: int, target: int) -> None:
        here = self.physical_pulses(k)
        lo, hi = (int(round(v * self.ppd[k])) for v in self.limits[k])
        stop = min(max(target, lo), hi)
        if self._arm_limit:
            stop = here + (target - here) // 2  # an obstacle trips the switch half way
        self.limit_hit[k] = stop != target
        s, f, r = self.speeds[k]
        duration = self.world.timing.move_pulses_time(stop - here, s, f, r)
        self.world.move_stage(self.axes[k], stop / self.ppd[k], duration)

    def _home(self, k: int) -> None:
        here = self.world.stage()[self.axes[k]]
        self.offset[k], self.limit_hit[k] = 0, False
        duration = self.world.timing.home_time(here, self.ppd[k])
        self.world.move_stage(self.axes[k], 0.0, duration)

    def _zero(self, k: int) -> None:
        self.offset[k] = self.physical_pulses(k)

    def _speed(self, axis: str, text: str) -> bool:
        groups = _SPEED.findall(text)
        idx = self._indices(axis)
        if len(groups) != len(idx) or "".join(f"S{s}F{f}R{r}" for s, f, r in groups) != text:
            return False
        for k, (s, f, r) in zip(idx, groups, strict=True):
            if not 0 < int(s) <= int(f):
                return False
            self.speeds[k] = [float(s), float(f), int(r) / 1000.0]
        return True

    def _stop(self, arg: str) -> bytes:
        if arg not in ("1", "2", "W", "E"):
            return self.reject("L:" + arg)
        for k in self._indices("W" if arg == "E" else arg):
            self.world.stop_stage(self.axes[k])
        self.pending = None
        return b"OK\r\n"
