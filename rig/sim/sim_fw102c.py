"""Simulated Thorlabs FW102C / FW212C motorised filter wheel (serial command dialect).

Commands end with CR. The wheel echoes each command (with its CR), then the reply line
(queries only, CR terminated), then the prompt ``> ``. ``pos=n`` answers after the wheel
has arrived (the timing model's filter change time). Errors:
``Command error CMD_NOT_DEFINED`` (unknown command) and ``Command error CMD_ARG_INVALID``
(argument out of range). The current slot is written to the :class:`SimWorld`.
"""

from __future__ import annotations

from rig.sim.pty import SimDevice
from rig.sim.world import SimWorld

IDN = "THORLABS FW102C/FW212C Filter Wheel version 1.07"
NOT_DEFINED = "Command error CMD_NOT_DEFINED"
ARG_INVALID = "Command error CMD_ARG_INVALID"
SLOW_FACTOR = 1.6  # speed=0 takes this much longer than speed=1


class SimFW102C(SimDevice):
    """A filter wheel with ``positions`` slots (6 or 12 for the real models; 16 for the seed
    rig's turret), writing its slot to ``world``."""

    terminators = b"\r"

    def __init__(self, world: SimWorld, positions: int = 16):
        super().__init__()
        self.world, self.positions = world, int(positions)
        self.settings = {"speed": 1, "sensors": 0, "trig": 0}
        world.set_filter(1)

    def _reply(self, command: str, *lines: str) -> bytes:
        return (command + "\r" + "".join(line + "\r" for line in lines) + "> ").encode()

    def reject(self, command: str) -> bytes:
        return self._reply(command, NOT_DEFINED)

    def handle(self, command: str) -> bytes:
        cmd = command.strip("\n")
        name, eq, arg = cmd.partition("=")
        if cmd == "*idn?":
            return self._reply(cmd, IDN)
        if cmd == "pos?":
            return self._reply(cmd, str(self.world.filter_slot))
        if cmd == "pcount?":
            return self._reply(cmd, str(self.positions))
        if cmd.endswith("?") and cmd[:-1] in self.settings:
            return self._reply(cmd, str(self.settings[cmd[:-1]]))
        if cmd == "save":
            return self._reply(cmd)
        if eq and name == "pos":
            return self._move(cmd, arg)
        if eq and name in self.settings:
            if arg not in ("0", "1"):
                return self._reply(cmd, ARG_INVALID)
            self.settings[name] = int(arg)
            return self._reply(cmd)
        return self.reject(cmd)

    def _move(self, cmd: str, arg: str) -> bytes:
        if not arg.isdigit() or not 1 <= int(arg) <= self.positions:
            return self._reply(cmd, ARG_INVALID)
        target = int(arg)
        t = self.world.timing
        duration = t.filter_time(self.world.filter_slot, target)
        self.world.clock.sleep(duration * (1.0 if self.settings["speed"] else SLOW_FACTOR))
        self.world.set_filter(target)
        return self._reply(cmd)
