"""FW102C driver: scripted byte exchanges, chained wheels, simulator specifics."""

from __future__ import annotations

import pytest

from rig.drivers.thorlabs_fw102c import EOL, FW102C, ChainedWheels
from rig.errors import DeviceRejected, PositionMismatch, ProtocolError, RigError
from rig.sim.pty import PtyServer
from rig.sim.sim_fw102c import SimFW102C


def wheel(scripted, script, positions=16):
    t, _ = scripted(script, eol=EOL)
    return FW102C(t, positions, query_timeout_s=0.01, move_timeout_s=0.01)


POS7 = (b"pos?\r", b"pos?\r7\r> ")


def test_set_position_waits_for_prompt_and_confirms_with_two_readings(scripted):
    drv = wheel(scripted, [(b"pos=7\r", b"pos=7\r> "), POS7, POS7])
    assert drv.set_position(7) == 7


def test_a_corrupted_pos_reply_is_read_again_and_logged(scripted):
    """pos? answering 3 for 7 (one digit changed: valid ASCII) is out-voted by re-reads."""
    t, port = scripted([(b"pos=7\r", b"pos=7\r> "), (b"pos?\r", b"pos?\r3\r> "), POS7, POS7],
                       eol=EOL)
    drv = FW102C(t, 16, query_timeout_s=0.01, move_timeout_s=0.01)
    assert drv.set_position(7) == 7
    retries = [e.data for e in t.history if e.direction == "retry"]
    assert retries and b"pos? readings disagree" in retries[0]
    port.assert_done()


def test_a_confirmed_wrong_slot_is_commanded_again(scripted):
    pos1 = (b"pos?\r", b"pos?\r1\r> ")
    t, port = scripted([(b"pos=7\r", b"pos=7\r> "), pos1, pos1,
                        (b"pos=7\r", b"pos=7\r> "), POS7, POS7], eol=EOL)
    drv = FW102C(t, 16, query_timeout_s=0.01, move_timeout_s=0.01)
    assert drv.set_position(7) == 7
    assert any(b"pos= again" in e.data for e in t.history if e.direction == "retry")
    port.assert_done()


def test_queries_strip_echo_and_prompt(scripted):
    idn = b"THORLABS FW102C/FW212C Filter Wheel version 1.07"
    drv = wheel(scripted, [(b"pcount?\r", b"pcount?\r16\r> "),
                           (b"*idn?\r", b"*idn?\r" + idn + b"\r> "),
                           (b"speed=0\r", b"speed=0\r> ")])
    assert drv.count() == 16
    assert drv.identify().startswith("THORLABS FW102C")
    drv.set_speed(False)


def test_command_error_is_retried_then_raised(scripted):
    drv = wheel(scripted, [(b"pos=3\r", b"pos=3\rCommand error CMD_ARG_INVALID\r> ")] * 3)
    with pytest.raises(DeviceRejected, match="CMD_ARG_INVALID") as info:
        drv.set_position(3)
    assert info.value.sent == b"pos=3\r"


def test_garbled_reply_is_flushed_and_retried(scripted):
    drv = wheel(scripted, [(b"pos?\r", b"pos?\r\xb3\r> "), (b"pos?\r", b"pos?\r3\r> ")])
    assert drv.position() == 3
    assert drv.t.stats.retries == 1


def test_a_pos_reply_out_of_range_is_read_again(scripted):
    """pos? = 63 (the digit 3 after a corrupted 1 turned into 6): retried, not a failure."""
    drv = wheel(scripted, [(b"pos?\r", b"pos?\r63\r> "), (b"pos?\r", b"pos?\r3\r> ")])
    assert drv.position() == 3
    assert [e.data for e in drv.t.history if e.direction == "retry"]


def test_missing_echo_is_a_protocol_error(scripted):
    drv = wheel(scripted, [(b"pos?\r", b"3\r> ")] * 3)
    with pytest.raises(ProtocolError, match="echo"):
        drv.position()


def test_wheel_that_did_not_move_raises(scripted):
    drv = wheel(scripted, [(b"pos=2\r", b"pos=2\r> "), (b"pos?\r", b"pos?\r1\r> "),
                           (b"pos?\r", b"pos?\r1\r> ")] * 3)
    with pytest.raises(PositionMismatch):
        drv.set_position(2)


@pytest.mark.parametrize("slot", [0, 17])
def test_slot_out_of_configured_range_raises_before_sending(scripted, slot):
    with pytest.raises(RigError):
        wheel(scripted, []).set_position(slot)


def test_chained_wheels_give_sixteen_filters_never_two_in_beam(scripted):
    a = wheel(scripted, [(b"pos=1\r", b"pos=1\r> "), *[(b"pos?\r", b"pos?\r1\r> ")] * 2],
              positions=12)
    b = wheel(scripted, [(b"pos=3\r", b"pos=3\r> "), *[(b"pos?\r", b"pos?\r3\r> ")] * 2],
              positions=6)
    turret = ChainedWheels(a, b)
    assert turret.positions == 16
    # _split on purpose: the chain's slot mapping at its edges, without a byte script each
    assert turret._split(1) == (2, 1) and turret._split(11) == (12, 1)
    assert turret._split(12) == (1, 2) and turret._split(16) == (1, 6)
    turret.set_position(13)  # wheel A opens first, then B turns to its slot 3


def test_chained_wheels_position_reads_both(scripted):
    a = wheel(scripted, [(b"pos?\r", b"pos?\r1\r> ")], positions=12)
    b = wheel(scripted, [(b"pos?\r", b"pos?\r6\r> ")], positions=6)
    assert ChainedWheels(a, b).position() == 16


def test_simulator_reports_slot_count_and_rejects_unknown(world):
    from rig.drivers.thorlabs_fw102c import connect

    with PtyServer(SimFW102C(world, 12)) as server:
        drv = connect(server.port, 12, timeout=0.3)
        drv.check()
        with pytest.raises(DeviceRejected, match="CMD_NOT_DEFINED"):
            drv.exchange("spin=1")
        before = world.clock.now()
        drv.set_position(7)
        elapsed = world.clock.now() - before
        assert elapsed >= world.timing.filter_time(1, 7)
        drv.t.close()
