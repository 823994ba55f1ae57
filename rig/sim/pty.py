"""Simulators behind real serial ports: a pty pair per device.

:class:`PtyServer` opens a pseudo-terminal pair (:func:`os.openpty`), runs the device's
protocol loop on the master side in a thread, and exposes a stable path (a symlink to
the slave ``/dev/pts/N``) that pyserial opens like any serial port. A disconnect fault
closes the master (the host's reads and writes fail with EIO, as on a pulled USB
adapter), then opens a new pair and points the same path at it, so the host's
reconnect (reopen by name) works as it would on hardware.

Example
-------
>>> from rig.sim.sim_fw102c import SimFW102C
>>> with PtyServer(SimFW102C()) as server:    # doctest: +SKIP
...     t = open_transport(server.port, eol=b"\\r")
"""

from __future__ import annotations

import errno
import logging
import os
import select
import shutil
import tempfile
import threading
import time
import tty
from pathlib import Path

from rig.sim.faults import FaultInjector, FaultPlan

log = logging.getLogger("rig.sim")


class SimDevice:
    """Base of the protocol simulators: splits input into commands and answers them.

    Subclasses implement :meth:`handle` (execute and return the reply bytes) and
    :meth:`reject` (the reply of a refused command); they may override :meth:`feed`
    for protocols that are not line-based.
    """

    #: bytes that end a command (any of them)
    terminators: bytes = b"\r\n"

    def __init__(self):
        self._buffer = b""

    def feed(self, data: bytes) -> list[str]:
        """Add received bytes; return the complete commands (terminators stripped, no empties)."""
        self._buffer += data
        commands = []
        while True:
            cut = [i for i in (self._buffer.find(bytes([t])) for t in self.terminators) if i >= 0]
            if not cut:
                return commands
            i = min(cut)
            line, self._buffer = self._buffer[:i], self._buffer[i + 1:]
            if line:
                commands.append(line.decode("ascii", errors="replace"))

    def reset_input(self) -> None:
        """Forget a half-received command (after a disconnect)."""
        self._buffer = b""

    def handle(self, command: str) -> bytes:  # pragma: no cover - abstract
        raise NotImplementedError

    def reject(self, command: str) -> bytes:  # pragma: no cover - abstract
        raise NotImplementedError

    def arm_limit(self) -> None:
        """Make the next move stop on a limit switch (only stages have them)."""


class PtyServer:
    """Serve a :class:`SimDevice` on a pty; :attr:`port` is the path pyserial opens.

    Parameters
    ----------
    device : SimDevice
    faults : FaultPlan or FaultInjector, optional
    name : str
        File name of the port symlink (in a private temporary directory).
    """

    def __init__(self, device: SimDevice, faults: FaultPlan | FaultInjector | None = None,
                 name: str = "ttySIM0"):
        self.device = device
        self.faults = faults if isinstance(faults, FaultInjector) else FaultInjector(faults)
        self._dir = Path(tempfile.mkdtemp(prefix="rigsim-"))
        self.port = str(self._dir / name)
        self._master = self._slave = -1
        self._running = False
        self._thread: threading.Thread | None = None
        self.disconnects = 0

    # -- lifecycle ---------------------------------------------------------------------
    def start(self) -> PtyServer:
        self._open_pair()
        self._running = True
        self._thread = threading.Thread(target=self._loop, name=f"sim-{type(self.device).__name__}",
                                        daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._running = False
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self._close_pair()
        shutil.rmtree(self._dir, ignore_errors=True)

    def __enter__(self) -> PtyServer:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def _open_pair(self) -> None:
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)  # no echo, no line editing: bytes pass through untouched
        tmp = self.port + ".new"
        os.symlink(os.ttyname(self._slave), tmp)
        os.replace(tmp, self.port)  # atomic: the path always names a live or a dead pty

    def _close_pair(self) -> None:
        for fd in (self._master, self._slave):
            if fd >= 0:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self._master = self._slave = -1

    def disconnect(self, downtime_s: float | None = None) -> None:
        """Pull the cable: the host port fails now; a new pty appears behind :attr:`port` later."""
        self._close_pair()
        self.disconnects += 1
        log.info("%s: disconnected", self.port)
        time.sleep(self.faults.plan.downtime_s if downtime_s is None else downtime_s)
        self.device.reset_input()
        self._open_pair()

    # -- protocol loop -------------------------------------------------------------------
    def _loop(self) -> None:
        while self._running:
            try:
                ready, _, _ = select.select([self._master], [], [], 0.02)
                if not ready:
                    continue
                data = os.read(self._master, 4096)
            except OSError as exc:
                if exc.errno not in (errno.EIO, errno.EBADF):
                    raise
                time.sleep(0.005)
                continue
            for command in self.device.feed(data):
                if not self._serve(command):
                    break  # the port went away: the rest of the input is lost

    def _serve(self, command: str) -> bool:
        """Execute one command under the fault plan; False when the port was dropped."""
        fault = self.faults.decide(command)
        if fault == "disconnect":
            self.disconnect()
            return False
        if fault == "ignore":
            return True
        if fault == "limit":
            self.device.arm_limit()
        reply = self.device.reject(command) if fault == "ng" else self.device.handle(command)
        if fault == "disconnect_after":
            self.disconnect()
            return False
        if fault == "drop" or not reply:
            return True
        if fault == "garble":
            reply = self.faults.garble(reply)
        elif fault == "corrupt":
            reply = self.faults.corrupt(reply)
        self._write(reply)
        return True

    def _write(self, data: bytes) -> None:
        try:
            os.write(self._master, data)
        except OSError as exc:
            log.info("%s: reply lost (%s)", self.port, exc)
