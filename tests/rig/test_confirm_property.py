"""Read-twice confirmation under any sequence of corrupted replies (hypothesis): the value
returned is the first one read twice, within the bounded budget, else a ProtocolError;
a value read once is never taken."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from rig.drivers.sigmakoki_shot702 import Shot702
from rig.drivers.thorlabs_fw102c import EOL, FW102C
from rig.errors import ProtocolError
from rig.sim.sim_shot702 import format_position
from rig.transport import Transport
from tests.rig.conftest import BufferedPort

#: readings a confirmation may take: 1 + confirm_reads (2) + retries (3)
BUDGET = 6


class Replay(BufferedPort):
    """A pyserial stand-in answering each write with the next reply of a list."""

    def __init__(self, replies: list[bytes]):
        super().__init__()
        self.replies, self.used = list(replies), 0

    def write(self, data: bytes) -> int:
        self.rx += self.replies[self.used]
        self.used += 1
        return len(data)


def first_read_twice(seq: list[int]):
    for k in range(min(len(seq), BUDGET)):
        if seq[: k + 1].count(seq[k]) >= 2:
            return seq[k], k + 1
    return None, BUDGET


readings = st.lists(st.integers(0, 3), min_size=BUDGET, max_size=BUDGET)


@settings(max_examples=150, deadline=None)
@given(readings)
def test_stage_status_is_the_first_position_read_twice(seq):
    positions = [(400, 0), (480, 0), (401, 0), (400, 9)]     # the truth and three corruptions
    replies = [f"{format_position(a)},{format_position(b)},K,K,R\r\n".encode()
               for a, b in (positions[i] for i in seq)]
    port = Replay(replies)
    drv = Shot702(Transport("replay", timeout=0.01, opener=lambda: port), (400, 400),
                  poll_s=0.0, query_timeout_s=0.01)
    want, reads = first_read_twice(seq)
    try:
        got = drv.confirmed_status().positions_pulses
    except ProtocolError:
        got = None
    assert got == (None if want is None else positions[want])
    assert port.used == reads


@settings(max_examples=150, deadline=None)
@given(readings)
def test_filter_slot_is_the_first_slot_read_twice(seq):
    slots = [7, 3, 1, 9]
    port = Replay([f"pos?\r{slots[i]}\r> ".encode() for i in seq])
    drv = FW102C(Transport("replay", eol=EOL, timeout=0.01, opener=lambda: port), 16,
                 query_timeout_s=0.01)
    want, reads = first_read_twice(seq)
    try:
        got = drv.confirmed_position()
    except ProtocolError:
        got = None
    assert got == (None if want is None else slots[want])
    assert port.used == reads
