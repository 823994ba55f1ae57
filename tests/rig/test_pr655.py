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


SPECTRUM = HEADER + spectrum_bytes()
M5, D5, PHOTO = b"M5\r", b"D5\r", b"PHOTO"


def test_remote_mode_and_measurement(scripted):
    none = b"00013,1,0.000e+000,0.000e+00,0.000e+00\r\n"   # D5 before any measurement
    drv = meter(scripted, [(PHOTO, b" REMOTE MODE\r\n"), (D5, none), (D5, none),
                           (M5, SPECTRUM), (D5, SPECTRUM), (b"Q", None)])
    drv.enter_remote()
    wl, values, status = drv.measure_spectrum()
    np.testing.assert_array_equal(wl, np.arange(380.0, 781.0, 4.0))
    assert values.shape == (101,) and np.all(values == 1e-3)
    assert status.ok and status.peak_nm == 556.0 and status.units == 1
    drv.exit_remote()


def test_pr670_has_201_samples(scripted):
    reply = HEADER + spectrum_bytes(2.0)
    drv = meter(scripted, [(M5, reply), (D5, reply)], model="PR-670")
    assert drv.measure_spectrum()[0].size == 201


def test_one_read_when_confirmation_is_off(scripted):
    t, _ = scripted([(M5, SPECTRUM)], eol=b"\r", read_eol=b"\r\n")
    drv = PR655(t, query_timeout_s=0.01, measure_timeout_s=0.01, confirm_reads=1)
    assert drv.measure_spectrum()[2].ok


def test_error_status_raises_with_code(scripted):
    low = b"00018,1,0.000e+000,0.000e+00,0.000e+00\r\n"
    drv = meter(scripted, [(M5, low), (D5, low)])
    with pytest.raises(MeasurementError, match="low light") as info:
        drv.measure_spectrum()
    assert info.value.code == 18 and info.value.sent == b"M5\r"


def test_garbled_spectrum_is_fetched_again_with_d5_not_remeasured(scripted):
    body = spectrum_bytes()
    bad = body.replace(b"400,", b"4\xb00,", 1)
    drv = meter(scripted, [(M5, HEADER + bad), (D5, HEADER + body), (D5, HEADER + body)])
    wl, values, status = drv.measure_spectrum()
    assert wl.size == 101 and status.ok


def corrupted(reply: bytes, old: bytes, new: bytes) -> bytes:
    assert old in reply
    return reply.replace(old, new, 1)


@pytest.mark.parametrize("where", ["value", "header", "status"])
def test_a_corrupted_digit_is_caught_by_reading_twice_and_logged(scripted, where):
    """A digit changed into another digit parses: only a second reading can tell."""
    old, new = {"value": (b"400,1.0000e-03", b"400,1.0700e-03"),
                "header": (b"1.234e-01", b"1.284e-01"),
                "status": (b"00000,", b"00010,")}[where]
    bad = corrupted(SPECTRUM, old, new)
    before = corrupted(SPECTRUM, b"1.234e-01", b"2.345e-01")       # the previous pose
    # a header read as a failure leaves the spectral lines behind: the next D5 reads them
    # as a bad header, and the flush takes its reply too
    extra = [(D5, SPECTRUM)] if where == "status" else []
    t, port = scripted([(M5, before), (D5, before), (M5, bad), *extra, (D5, SPECTRUM),
                        (D5, SPECTRUM)], eol=b"\r", read_eol=b"\r\n")
    drv = PR655(t, query_timeout_s=0.01, measure_timeout_s=0.01)
    drv.measure_spectrum()
    wl, values, status = drv.measure_spectrum()
    assert np.all(values == 1e-3) and status.integrated == 0.1234 and status.ok
    assert [e for e in t.history if e.direction == "retry"], "the re-read is not logged"
    assert t.stats.retries >= 1
    port.assert_done()


def test_a_lost_m5_reply_is_recovered_with_d5_without_measuring_again(scripted):
    """Silence after M5: PHOTO, then D5; a spectrum other than the previous one is this
    measurement (taking a second one would change the noise and cost an integration)."""
    other = corrupted(SPECTRUM, b"1.234e-01", b"2.345e-01")
    t, port = scripted([(M5, SPECTRUM), (D5, SPECTRUM),                   # the previous pose
                        (M5, None), (PHOTO, b" REMOTE MODE\r\n"), (D5, other), (D5, other)],
                       eol=b"\r", read_eol=b"\r\n")
    drv = PR655(t, query_timeout_s=0.01, measure_timeout_s=0.01)
    drv.measure_spectrum()
    assert drv.measure_spectrum()[2].integrated == 0.2345
    port.assert_done()


def test_an_m5_that_did_not_measure_is_sent_again(scripted):
    """Silence, and D5 repeats the previous spectrum: the M5 never arrived; measure again."""
    new = corrupted(SPECTRUM, b"1.234e-01", b"2.345e-01")
    t, port = scripted([(M5, SPECTRUM), (D5, SPECTRUM),
                        (M5, None), (PHOTO, b" REMOTE MODE\r\n"), (D5, SPECTRUM),
                        (D5, SPECTRUM), (M5, new), (D5, new)], eol=b"\r", read_eol=b"\r\n")
    drv = PR655(t, query_timeout_s=0.01, measure_timeout_s=0.01)
    drv.measure_spectrum()
    assert drv.measure_spectrum()[2].integrated == 0.2345
    assert any(b"M5 again" in e.data for e in t.history if e.direction == "retry")
    port.assert_done()


def test_the_first_lost_reply_of_a_session_is_measured_again(scripted):
    """With no previous reading, D5 could hold a spectrum of another session: not taken."""
    drv = meter(scripted, [(M5, None), (PHOTO, b" REMOTE MODE\r\n"), (D5, SPECTRUM),
                           (D5, SPECTRUM), (M5, SPECTRUM), (D5, SPECTRUM)])
    assert drv.measure_spectrum()[2].ok


def test_a_refused_m5_is_not_confused_with_the_previous_spectrum(scripted):
    """Sync lost (status 8) then D5 answers the previous pose: measure again, never
    record the previous spectrum as this pose."""
    sync = b"00008,1,0.000e+000,0.000e+00,0.000e+00\r\n"
    new = corrupted(SPECTRUM, b"1.234e-01", b"2.345e-01")
    drv = meter(scripted, [(M5, SPECTRUM), (D5, SPECTRUM), (M5, sync), (D5, SPECTRUM),
                           (D5, SPECTRUM), (M5, new), (D5, new)])
    drv.measure_spectrum()
    assert drv.measure_spectrum()[2].integrated == 0.2345


def test_silence_re_enters_remote_mode(scripted):
    drv = meter(scripted, [(M5, None), (PHOTO, b" REMOTE MODE\r\n"), (D5, None),
                           (D5, None), (D5, None), (D5, None), (D5, None),
                           (M5, SPECTRUM), (D5, SPECTRUM)])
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
