"""The simulated display bench: a six-primary display and a PR-655 behind a pty.

Like :mod:`rig.simulate` for the rig, the one entry point outside ``rig/sim`` to the
display simulators: the display (:class:`rig.sim.sim_display.SimDisplay`) and the
spectroradiometer (:class:`rig.sim.sim_pr655.SimPR655`) share a
:class:`rig.sim.sim_display.DisplayWorld`, and :meth:`SimDisplayBench.connect` returns
the real PR-655 driver on the simulator's serial port.

>>> with SimDisplayBench(seed=1) as bench:          # doctest: +SKIP
...     meter = bench.connect()
...     cal = calibrate(bench.screen, meter, n_patches=60)
"""

from __future__ import annotations

import math

from rig.drivers import photoresearch_pr655
from rig.sim.pty import PtyServer
from rig.sim.sim_display import CHANNELS, WIRING, DisplayWorld, SimDisplay
from rig.sim.sim_pr655 import SimPR655
from rig.sim.timing import SimClock

__all__ = ["SimDisplayBench", "CHANNELS", "WIRING"]


class SimDisplayBench:
    """Start the simulated PR-655 on a pty, looking at a simulated display.

    Parameters
    ----------
    seed : the display's hidden parameters and the measurement noise.
    acceleration : simulated seconds per wall second (``math.inf``: a virtual clock).
    noise : relative noise of each spectral value of the PR-655.
    display_kwargs : passed to :class:`SimDisplay` (e.g. ``loss``, ``crosstalk``).
    """

    def __init__(self, seed: int = 0, *, acceleration: float = math.inf, noise: float = 0.003,
                 display_kwargs: dict | None = None):
        self.display = SimDisplay(seed, **(display_kwargs or {}))
        self.world = DisplayWorld(self.display, clock=SimClock(acceleration))
        self.server = PtyServer(SimPR655(self.world, noise=noise, seed=seed), name="ttyPR655")
        self._drivers: list = []

    @property
    def port(self) -> str:
        """Serial port path of the simulated PR-655."""
        return self.server.port

    @property
    def screen(self) -> SimDisplay:
        """What patches are shown on (``show(signals)``)."""
        return self.display

    def connect(self, timeout: float = 1.0) -> photoresearch_pr655.PR655:
        """The real driver on the simulator's port, in remote mode (closed by :meth:`stop`)."""
        driver = photoresearch_pr655.connect(self.port, timeout=timeout)
        self._drivers.append(driver)
        return driver

    def age(self, hours: float) -> None:
        """Let the display age by ``hours`` of use (its slow drift)."""
        self.display.age(hours)

    def start(self) -> SimDisplayBench:
        self.server.start()
        return self

    def stop(self) -> None:
        for d in self._drivers:
            d.t.close()
        self.server.stop()

    def __enter__(self) -> SimDisplayBench:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
