"""Opt-in tests on real devices: read-only exchanges (no motion).

Set ``SPECTRACAD_DEVICE_PORTS="shot702=/dev/ttyUSB0,fw102c=/dev/ttyUSB1,pr655=/dev/ttyACM0"``
(any subset) to run them; they are skipped otherwise.
"""

from __future__ import annotations

import os

import pytest

from rig.drivers import photoresearch_pr655, sigmakoki_shot702, thorlabs_fw102c

pytestmark = pytest.mark.hardware

PORTS = dict(item.split("=", 1) for item in os.environ.get("SPECTRACAD_DEVICE_PORTS", "").split(",")
             if "=" in item)


def port(name: str) -> str:
    if name not in PORTS:
        pytest.skip(f"no {name} port in SPECTRACAD_DEVICE_PORTS")
    return PORTS[name]


def test_shot702_answers_status_and_name():
    drv = sigmakoki_shot702.connect(port("shot702"))
    assert drv.name().startswith("SHOT")
    st = drv.status()
    assert st.raw and len(st.positions_pulses) == 2
    drv.t.close()


def test_fw102c_reports_count_and_keeps_its_position():
    drv = thorlabs_fw102c.connect(port("fw102c"), positions=12)
    assert drv.count() in (6, 12)
    drv.positions = drv.count()
    here = drv.position()
    assert drv.set_position(here) == here
    drv.t.close()


def test_pr655_enters_and_leaves_remote_mode():
    drv = photoresearch_pr655.connect(port("pr655"), model=None)
    assert drv.model in photoresearch_pr655.N_SAMPLES
    drv.exit_remote()
    drv.t.close()
