"""Transport: the logging choke point, per-operation timeouts, bounded retries, reconnect."""

from __future__ import annotations

import pytest

from rig.errors import DeviceTimeout, PortLost, ProtocolError, RigError
from rig.transport import decode_ascii, open_transport, with_retries

TIMEOUT_S = 0.05


def test_loop_url_round_trip_is_logged():
    t = open_transport("loop://", timeout=TIMEOUT_S)
    assert t.query("Q:") == "Q:"
    assert [(e.direction, e.data) for e in t.history] == [("tx", b"Q:\r\n"), ("rx", b"Q:\r\n")]


def test_listener_sees_every_exchange():
    t = open_transport("loop://", timeout=TIMEOUT_S)
    seen = []
    t.stats.listeners.append(seen.append)
    t.write(b"abc")
    t.flush()
    assert [e.direction for e in seen] == ["tx", "flush"]
    assert seen[1].data == b"abc" and t.stats.flushed_bytes == 3


def test_partial_reply_times_out_with_what_arrived():
    t = open_transport("loop://", timeout=TIMEOUT_S)
    t.write(b"half a line")
    with pytest.raises(DeviceTimeout) as info:
        t.read_line(timeout=TIMEOUT_S)
    assert info.value.received == b"half a line"
    assert info.value.sent == b"half a line"
    assert info.value.timeout_s == TIMEOUT_S and t.stats.timeouts == 1


def test_garbled_bytes_are_a_protocol_error():
    with pytest.raises(ProtocolError):
        decode_ascii(b"O\xcbK", sent=b"G:\r\n")
    assert decode_ascii(b"  12,K\t", sent=None) == "  12,K\t"


def test_missing_port_is_port_lost():
    with pytest.raises(PortLost):
        open_transport("/dev/does-not-exist-rig", timeout=TIMEOUT_S)


def test_closed_port_is_port_lost_and_reconnect_reopens():
    t = open_transport("loop://", timeout=TIMEOUT_S)
    t.close()
    with pytest.raises(PortLost):
        t.write(b"x")
    t.reconnect()
    assert t.is_open and t.stats.reconnects == 1
    assert t.history[-1].direction == "reconnect"


def test_reconnect_is_bounded():
    t = open_transport("loop://", timeout=TIMEOUT_S, reconnect_attempts=3)
    t.url = "/dev/does-not-exist-rig"
    t.reconnect_delay_s = 0.0
    with pytest.raises(PortLost, match="3 attempts"):
        t.reconnect()


def test_retries_are_bounded_and_flush_between(scripted):
    t, port = scripted([(b"Q:\r\n", b"\xff\r\n")] * 3)
    with pytest.raises(ProtocolError):
        with_retries(lambda: t.query("Q:"), t, attempts=3)
    assert t.stats.retries == 2
    assert sum(e.direction == "flush" for e in t.history) == 3


def test_a_retry_is_recorded_in_the_exchange_history_with_its_reason(scripted):
    t, _ = scripted([(b"Q:\r\n", b"\xffK\r\n"), (b"Q:\r\n", b"OK\r\n")])
    seen = []
    t.stats.listeners.append(seen.append)
    assert with_retries(lambda: t.query("Q:"), t, attempts=3) == "OK"
    directions = [e.direction for e in t.history]
    assert directions == ["tx", "rx", "flush", "retry", "tx", "rx"]
    retry = t.history[3]
    assert b"attempt 2/3" in retry.data and b"ProtocolError" in retry.data
    assert retry in seen and t.stats.retries == 1


def test_retry_succeeds_after_garbage(scripted):
    t, _ = scripted([(b"Q:\r\n", b"\xffK\r\n"), (b"Q:\r\n", b"OK\r\n")])
    assert with_retries(lambda: t.query("Q:"), t, attempts=3) == "OK"


def test_never_list_is_not_retried(scripted):
    t, _ = scripted([(b"X\r\n", b"NG\r\n")])

    class Refused(RigError):
        pass

    def op():
        t.query("X")
        raise Refused("no")

    with pytest.raises(Refused):
        with_retries(op, t, attempts=5, retry_on=(RigError,), never=(Refused,))
