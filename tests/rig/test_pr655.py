"""PR-655 driver: scripted byte exchanges, status codes, model sampling."""

from __future__ import annotations

import numpy as np
import pytest

from rig.drivers.photoresearch_pr655 import PR655, parse_header
from rig.errors import DeviceTimeout, MeasurementError, ProtocolError
from rig.sim.pty import PtyServer
from rig.sim.sim_pr655 import SimPR655, exp3

HEADER = b"00000,1,5.560e+002,1.234e-01,5.000e+17\r\n"


def spectrum_bytes(step=4.0, value=1e-3) -> bytes:
    return b"".join(f"{int(w)},{value:.4e}\r\n".encode() for w in np.arange(380, 781, step))


def meter(scripted, script, model="PR-655"):
    t, _ = scripted(script, eol=b"\r", read_eol=b"\r\n")
    return PR655(t, model, query_timeout_s=0.01, measure_timeout_s=0.01)


def test_remote_mode_and_measurement(scripted):
    drv = meter(scripted, [(b"PHOTO", b" REMOTE MODE\r\n"),
                           (b"M5\r", HEADER + spectrum_bytes()), (b"Q", None)])
    drv.enter_remote()
    wl, values, status = drv.measure_spectrum()
    np.testing.assert_array_equal(wl, np.arange(380.0, 781.0, 4.0))
    assert values.shape == (101,) and np.all(values == 1e-3)
    assert status.ok and status.peak_nm == 556.0 and status.units == 1
    drv.exit_remote()


def test_pr670_has_201_samples(scripted):
    drv = meter(scripted, [(b"M5\r", HEADER + spectrum_bytes(2.0))], model="PR-670")
    assert drv.measure_spectrum()[0].size == 201


def test_error_status_raises_with_code(scripted):
    drv = meter(scripted, [(b"M5\r", b"00018,1,0.000e+000,0.000e+00,0.000e+00\r\n")])
    with pytest.raises(MeasurementError, match="low light") as info:
        drv.measure_spectrum()
    assert info.value.code == 18 and info.value.sent == b"M5\r"


def test_garbled_spectrum_is_fetched_again_with_d5_not_remeasured(scripted):
    body = spectrum_bytes()
    bad = body.replace(b"400,", b"4\xb00,", 1)
    drv = meter(scripted, [(b"M5\r", HEADER + bad), (b"D5\r", HEADER + body)])
    wl, values, status = drv.measure_spectrum()
    assert wl.size == 101 and status.ok


def test_silence_re_enters_remote_mode(scripted):
    drv = meter(scripted, [(b"M5\r", None), (b"PHOTO", b" REMOTE MODE\r\n"),
                           (b"M5\r", HEADER + spectrum_bytes())])
    assert drv.measure_spectrum()[2].ok


def test_unexpected_photo_reply_is_retried_then_raises(scripted):
    drv = meter(scripted, [(b"PHOTO", b"?\r\n")] * 3)
    with pytest.raises(ProtocolError, match="REMOTE MODE"):
        drv.enter_remote()


@pytest.mark.parametrize("line", ["", "0,1,2,3,4", "00000,1,x,0,0", "00000,1,5.5e+002,1"])
def test_bad_header_raises(line):
    with pytest.raises(ProtocolError):
        parse_header(line)


def test_three_digit_exponent_format():
    assert exp3(556.0) == "5.560e+002"
    assert exp3(9.9996) == "1.000e+001"
    assert float(exp3(1.23e-5)) == pytest.approx(1.23e-5)


def test_simulator_ignores_commands_outside_remote_mode(world):
    from rig.drivers.photoresearch_pr655 import PR655 as Driver
    from rig.transport import open_transport

    sim = SimPR655(world, "PR-670", noise=0.0, floor=0.0)
    with PtyServer(sim) as server:
        t = open_transport(server.port, eol=b"\r", read_eol=b"\r\n", timeout=0.1)
        drv = Driver(t, None, query_timeout_s=0.1)
        t.write_line("M5")
        with pytest.raises(DeviceTimeout):
            t.read_line(0.05)
        assert sim.measurements == 0
        drv.enter_remote()
        assert drv.model == "PR-670"  # asked with D111
        wl, radiance, status = drv.measure_spectrum()
        np.testing.assert_allclose(radiance, world.radiance(wl), rtol=1e-3, atol=1e-8)
        world.lamp_on = False
        with pytest.raises(MeasurementError) as info:
            drv.measure_spectrum()
        assert info.value.code == 18
        t.close()
