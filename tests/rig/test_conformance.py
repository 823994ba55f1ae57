"""One conformance test body, run against every serial simulator through a real pty.

pyserial opens the pty slave path exactly as it would open /dev/ttyUSB0, so this is the
real driver code path; the world state the simulator writes must match what the driver
reads back.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from rig.drivers import photoresearch_pr655, sigmakoki_shot702, thorlabs_fw102c
from rig.errors import RigError
from rig.sim.pty import PtyServer
from rig.sim.sim_fw102c import SimFW102C
from rig.sim.sim_pr655 import SimPR655
from rig.sim.sim_shot702 import SimShot702


@dataclass
class Case:
    make_sim: Callable
    connect: Callable[[str], Any]
    identify: Callable[[Any], str]
    act: Callable[[Any, Any], Any]            # command a target
    read_back: Callable[[Any], Any]           # what the driver reads back
    world_value: Callable[[Any], Any]         # what the simulator wrote to the world
    targets: tuple
    bad: Callable[[Any], Any]                 # must raise a RigError carrying `sent`


def _pr_bad(drv):
    drv.t.write_line("X9")  # unknown command: an error status header
    drv._read_spectrum(0.5)  # private on purpose: the driver sends no raw command publicly


CASES = {
    "shot702": Case(
        make_sim=lambda w: SimShot702(w, ("arm", "yaw")),
        connect=lambda port: sigmakoki_shot702.connect(port, (400, 400)),
        identify=lambda d: d.name(),
        act=lambda d, t: d.move_and_confirm("W", t),
        read_back=lambda d: d.status().positions_deg,
        world_value=lambda w: (w.stage()["arm"], w.stage()["yaw"]),
        targets=((30.0, -12.5), (0.25, 90.0), (-45.0, 0.0)),
        bad=lambda d: d._command("Z:1"),  # unknown command: NG (private: no public raw command)
    ),
    "fw102c": Case(
        make_sim=lambda w: SimFW102C(w, 16),
        connect=lambda port: thorlabs_fw102c.connect(port, 16),
        identify=lambda d: d.identify(),
        act=lambda d, t: d.set_position(t),
        read_back=lambda d: d.position(),
        world_value=lambda w: w.filter_slot,
        targets=(5, 16, 1, 9),
        bad=lambda d: d.exchange("pos=99"),
    ),
    "pr655": Case(
        make_sim=lambda w: SimPR655(w, "PR-655", noise=0.0, floor=0.0),
        connect=lambda port: photoresearch_pr655.connect(port),
        identify=lambda d: d.identify(),
        act=lambda d, _target: d.measure_spectrum(),
        read_back=lambda d: round(float(d.last_spectrum()[1].max()), 6),  # D5: the last one
        world_value=lambda w: round(float(w.radiance(np.arange(380.0, 781.0, 4.0)).max()), 6),
        targets=(None, None),
        bad=lambda d: _pr_bad(d),
    ),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_driver_conforms_to_simulator_through_pty(name, world):
    case = CASES[name]
    with PtyServer(case.make_sim(world)) as server:
        drv = case.connect(server.port)
        try:
            assert case.identify(drv)
            for target in case.targets:
                case.act(drv, target)
                got, truth = case.read_back(drv), case.world_value(world)
                np.testing.assert_allclose(got, truth, rtol=1e-9, atol=1e-9)
                if target is not None:
                    np.testing.assert_allclose(got, target)
            with pytest.raises(RigError) as info:
                case.bad(drv)
            assert info.value.sent
            directions = {ex.direction for ex in drv.t.history}
            assert {"tx", "rx"} <= directions  # every exchange went through the choke point
        finally:
            drv.t.close()
