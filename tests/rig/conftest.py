"""Fixtures of the rig tests: a fast simulated world (time accelerated)."""

from __future__ import annotations

import pytest

from rig.sim.timing import SimClock
from rig.sim.world import SimWorld

#: simulated seconds per wall-clock second in tests
ACCELERATION = 2000.0


def stop_after(steps: int):
    """A ``runner_hook`` for :func:`rig.simulate.run_simulated` that aborts the run once
    ``steps`` steps are done (the runner's own progress reports still reach their callback)."""
    def hook(runner):
        report = runner.on_progress

        def progress(p):
            if p.steps_done >= steps:
                runner.abort()
            if report is not None:
                report(p)
        runner.on_progress = progress

    return hook


@pytest.fixture
def world() -> SimWorld:
    return SimWorld(clock=SimClock(ACCELERATION))


class ScriptedPort:
    """A pyserial stand-in that replays an expected byte exchange.

    ``script`` is a list of ``(expected_tx, reply)`` pairs: each write must equal the next
    ``expected_tx`` (bytes), after which ``reply`` (bytes, or None for silence) becomes
    readable. :meth:`assert_done` checks the script was used to the end.
    """

    def __init__(self, script):
        self.script = list(script)
        self.used = 0
        self.rx = b""
        self.timeout = None
        self.is_open = True

    def write(self, data: bytes) -> int:
        assert self.used < len(self.script), f"unexpected write {data!r} after the script"
        expected, reply = self.script[self.used]
        assert data == expected, f"step {self.used}: sent {data!r}, script expects {expected!r}"
        self.used += 1
        self.rx += reply or b""
        return len(data)

    def flush(self) -> None:
        pass

    def read_until(self, marker: bytes = b"\n", size=None) -> bytes:
        i = self.rx.find(marker)
        end = len(self.rx) if i < 0 else i + len(marker)
        data, self.rx = self.rx[:end], self.rx[end:]
        return data

    @property
    def in_waiting(self) -> int:
        return len(self.rx)

    def read(self, n: int = 1) -> bytes:
        data, self.rx = self.rx[:n], self.rx[n:]
        return data

    def reset_input_buffer(self) -> None:
        self.rx = b""

    def close(self) -> None:
        self.is_open = False

    def assert_done(self) -> None:
        assert self.used == len(self.script), f"script used {self.used}/{len(self.script)} steps"


@pytest.fixture
def scripted():
    """scripted(script, eol=...) -> (Transport on a ScriptedPort, port); checks full use."""
    from rig.transport import Transport

    ports = []

    def make(script, eol=b"\r\n", read_eol=None):
        port = ScriptedPort(script)
        ports.append(port)
        return Transport("scripted", eol=eol, read_eol=read_eol, timeout=0.01,
                         opener=lambda: port), port

    yield make
    for port in ports:
        port.assert_done()
