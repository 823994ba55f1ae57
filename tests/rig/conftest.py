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


class BufferedPort:
    """The reading side of a pyserial stand-in: bytes a subclass's ``write`` queued in
    ``rx`` are read back as pyserial does (``read_until``, ``read``, ``in_waiting``)."""

    def __init__(self):
        self.rx = b""
        self.timeout = None
        self.is_open = True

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


class ScriptedPort(BufferedPort):
    """A pyserial stand-in that replays an expected byte exchange.

    ``script`` is a list of ``(expected_tx, reply)`` pairs: each write must equal the next
    ``expected_tx`` (bytes), after which ``reply`` (bytes, or None for silence) becomes
    readable. :meth:`assert_done` checks the script was used to the end.
    """

    def __init__(self, script):
        super().__init__()
        self.script = list(script)
        self.used = 0

    def write(self, data: bytes) -> int:
        assert self.used < len(self.script), f"unexpected write {data!r} after the script"
        expected, reply = self.script[self.used]
        assert data == expected, f"step {self.used}: sent {data!r}, script expects {expected!r}"
        self.used += 1
        self.rx += reply or b""
        return len(data)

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


class PromptOperator:
    """The operator at the hardware path's target prompts (``input``): puts the white
    reference under the spectroradiometer when asked, else the sample. ``at_prompt(n)`` runs
    before the n-th answer; ``stop_after = n`` raises ``stop`` at the (n + 1)-th prompt."""

    def __init__(self, world, sample, white, stop=KeyboardInterrupt):
        self.world, self.sample, self.white, self.stop = world, sample, white, stop
        self.prompts, self.stop_after = 0, None
        self.at_prompt = lambda n: None

    def __call__(self, prompt):
        if self.stop_after is not None and self.prompts >= self.stop_after:
            raise self.stop("operator stopped the run")
        self.at_prompt(self.prompts)
        self.prompts += 1
        self.world.sample = self.white if "white reference" in prompt else self.sample
        return ""


def spectro_rig(tmp_path, monkeypatch, stop=KeyboardInterrupt):
    """Generator of (rig.toml path, :class:`PromptOperator`): the pty simulators (stages and
    a PR-655 on a virtual clock) on the configured ports, for a fixture to ``yield from``."""
    import math

    from rig.sim.rig import SimRig
    from rig.sim.samples import sample_from_spec, spectralon

    virtual, white = sample_from_spec("plastic"), spectralon()
    world = SimWorld(virtual, clock=SimClock(math.inf))
    with SimRig(virtual, world=world, seed=1) as sim:
        cfg = tmp_path / "rig.toml"
        cfg.write_text(f'[stages.light]\nport = "{sim.ports["light"]}"\n[stages.sample]\n'
                       f'port = "{sim.ports["sample"]}"\n[spectroradiometer]\n'
                       f'port = "{sim.ports["spectro"]}"\n')
        operator = PromptOperator(world, virtual, white, stop)
        monkeypatch.setattr("builtins.input", operator)
        yield cfg, operator
