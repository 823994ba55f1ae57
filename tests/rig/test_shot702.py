"""SHOT-702 driver: scripted byte exchanges, and limits on the simulator."""

from __future__ import annotations

import pytest

from rig.drivers.sigmakoki_shot702 import Shot702, parse_status
from rig.errors import (
    DeviceBusy,
    DeviceRejected,
    LimitSwitchError,
    PositionMismatch,
    ProtocolError,
    RigError,
)
from rig.sim.pty import PtyServer
from rig.sim.sim_shot702 import SimShot702, format_position

READY = b"R\r\n"


def q(p1: int, p2: int, flags: str = "K,K,R") -> bytes:
    return f"{format_position(p1)},{format_position(p2)},{flags}\r\n".encode()


def driver(scripted, script, ppd=(400, 400), confirm_reads=1):
    t, port = scripted(script)
    return Shot702(t, ppd, poll_s=0.0, query_timeout_s=0.01, confirm_reads=confirm_reads), port


def test_status_parses_positions_flags_and_busy():
    st = parse_status("-      2200,     12000,X,M,B", (400, 200))
    assert st.positions_pulses == (-2200, 12000)
    assert st.positions_deg == (-5.5, 60.0)
    assert st.command_error and st.limits == (False, True) and st.busy


@pytest.mark.parametrize("line", ["", "1,2,K,K", "a,0,K,K,R", "0,0,K,Q,R", "0,0,K,K,Z"])
def test_bad_status_raises_protocol_error(line):
    with pytest.raises(ProtocolError):
        parse_status(line, (400, 400))


def test_absolute_move_is_set_up_executed_and_confirmed(scripted):
    drv, _ = driver(scripted, [
        (b"A:1+P4000\r\n", b"OK\r\n"), (b"G:\r\n", b"OK\r\n"),
        (b"!:\r\n", b"B\r\n"), (b"!:\r\n", READY), (b"Q:\r\n", q(4000, 0)),
    ])
    st = drv.move_and_confirm(1, 10.0)
    assert st.positions_deg == (10.0, 0.0)


def test_pulses_per_degree_come_from_configuration(scripted):
    drv, _ = driver(scripted, [
        (b"A:W-P500+P1000\r\n", b"OK\r\n"), (b"G:\r\n", b"OK\r\n"),
        (b"!:\r\n", READY), (b"Q:\r\n", q(-500, 1000)),
    ], ppd=(100, 50))
    assert drv.move_and_confirm("W", (-5.0, 20.0)).positions_deg == (-5.0, 20.0)


def test_relative_move_reads_position_first(scripted):
    drv, _ = driver(scripted, [
        (b"Q:\r\n", q(800, 0)), (b"M:2-P400\r\n", b"OK\r\n"), (b"G:\r\n", b"OK\r\n"),
        (b"!:\r\n", READY), (b"Q:\r\n", q(800, -400)),
    ])
    move = drv.move_relative_deg(2, -1.0)
    assert move.target == [-400] and move.target_deg == (-1.0,)
    move.wait()


def test_confirmation_reads_until_two_readings_agree(scripted):
    drv, _ = driver(scripted, [
        (b"A:1+P400\r\n", b"OK\r\n"), (b"G:\r\n", b"OK\r\n"), (b"!:\r\n", READY),
        (b"Q:\r\n", q(460, 0)), (b"Q:\r\n", q(400, 0)), (b"Q:\r\n", q(400, 0)),
    ], confirm_reads=2)
    assert drv.move_and_confirm(1, 1.0).positions_pulses == (400, 0)


def test_a_corrupted_status_after_the_step_is_out_voted_and_logged(scripted):
    """The runner's after-step Q: (confirmed_status): one digit changed is read again."""
    drv, port = driver(scripted, [(b"Q:\r\n", q(400, 0)), (b"Q:\r\n", q(480, 0)),
                                  (b"Q:\r\n", q(400, 0))], confirm_reads=2)
    assert drv.confirmed_status().positions_pulses == (400, 0)   # A B A: A, the stage is at rest
    retries = [e.data for e in drv.t.history if e.direction == "retry"]
    assert len(retries) == 1 and b"Q: readings disagree" in retries[0]
    assert drv.t.stats.retries == 1
    port.assert_done()


def test_readings_that_never_agree_raise(scripted):
    drv, _ = driver(scripted, [(b"Q:\r\n", q(k, 0)) for k in range(1 + 2 + 3)], confirm_reads=2)
    drv.retries = 3
    with pytest.raises(ProtocolError, match="disagree"):
        drv.confirmed_status()


def test_wrong_reported_position_raises(scripted):
    drv, _ = driver(scripted, [
        (b"A:1+P400\r\n", b"OK\r\n"), (b"G:\r\n", b"OK\r\n"),
        (b"!:\r\n", READY), (b"Q:\r\n", q(399, 0)),
    ])
    with pytest.raises(PositionMismatch) as info:
        drv.move_and_confirm(1, 1.0)
    assert info.value.expected == (400,) and info.value.actual == (399,)
    assert info.value.received.startswith(b"       399")


def test_limit_switch_raises(scripted):
    drv, _ = driver(scripted, [
        (b"A:2+P4000\r\n", b"OK\r\n"), (b"G:\r\n", b"OK\r\n"),
        (b"!:\r\n", READY), (b"Q:\r\n", q(0, 1200, "K,M,R")),
    ])
    with pytest.raises(LimitSwitchError) as info:
        drv.move_and_confirm(2, 10.0)
    assert info.value.axis == 2 and info.value.reached_deg == 3.0


def test_ng_while_busy_is_device_busy(scripted):
    drv, _ = driver(scripted, [(b"A:1+P400\r\n", b"NG\r\n")] * 3 + [(b"!:\r\n", b"B\r\n")])
    with pytest.raises(DeviceBusy):
        drv.move_absolute_deg(1, 1.0)


def test_ng_is_retried_then_accepted(scripted):
    drv, _ = driver(scripted, [
        (b"H:W\r\n", b"NG\r\n"), (b"H:W\r\n", b"OK\r\n"),
        (b"!:\r\n", READY), (b"Q:\r\n", q(0, 0)),
    ])
    assert drv.home().positions_pulses == (0, 0)


def test_unknown_command_raises_rejected_with_sent(scripted):
    drv, _ = driver(scripted, [(b"R:1\r\n", b"NG\r\n")] * 3 + [(b"!:\r\n", READY)])
    with pytest.raises(DeviceRejected) as info:
        drv.zero(1)
    assert info.value.sent == b"R:1\r\n"


def test_lost_go_reply_is_not_repeated_when_the_move_started(scripted):
    drv, _ = driver(scripted, [
        (b"Q:\r\n", q(0, 0)), (b"M:1+P400\r\n", b"OK\r\n"), (b"G:\r\n", None),
        (b"Q:\r\n", q(120, 0, "K,K,B")),  # moving: the G: was executed
        (b"!:\r\n", READY), (b"Q:\r\n", q(400, 0)),
    ])
    drv.move_relative_deg(1, 1.0).wait()


def test_lost_go_that_did_not_start_is_reissued_absolute(scripted):
    drv, _ = driver(scripted, [
        (b"Q:\r\n", q(400, 0)), (b"M:1+P400\r\n", b"OK\r\n"), (b"G:\r\n", b"O\xcb\r\n"),
        (b"Q:\r\n", q(400, 0)),                     # not moved: re-issue as absolute
        (b"A:1+P800\r\n", b"OK\r\n"), (b"G:\r\n", b"OK\r\n"),
        (b"!:\r\n", READY), (b"Q:\r\n", q(800, 0)),
    ])
    drv.move_relative_deg(1, 1.0).wait()


def test_speed_stop_and_emergency_commands(scripted):
    drv, _ = driver(scripted, [
        (b"D:WS500F4000R200S500F4000R200\r\n", b"OK\r\n"), (b"D:2S100F200R0\r\n", b"OK\r\n"),
        (b"L:1\r\n", b"OK\r\n"), (b"L:E\r\n", b"OK\r\n"), (b"?:N\r\n", b"SHOT-702\r\n"),
    ])
    drv.set_speed("W", 500, 4000, 200)
    drv.set_speed(2, 100, 200, 0)
    drv.stop(1)
    drv.emergency_stop()
    assert drv.name() == "SHOT-702"


@pytest.mark.parametrize("bad", [dict(axis=3, deg=1.0), dict(axis="W", deg=1.0)])
def test_bad_axis_arguments_raise_before_sending(scripted, bad):
    drv, _ = driver(scripted, [])
    with pytest.raises(RigError):
        drv.move_absolute_deg(bad["axis"], bad["deg"])


def test_bad_speeds_and_ppd_raise(scripted):
    drv, _ = driver(scripted, [])
    with pytest.raises(RigError):
        drv.set_speed(1, 500, 100, 10)
    with pytest.raises(RigError):
        Shot702(drv.t, (400, 0))


# -- against the simulator: busy, limits ---------------------------------------------------

@pytest.fixture
def sim_stage(world):
    from rig.drivers.sigmakoki_shot702 import connect

    sim = SimShot702(world, ("arm", "yaw"), limits_deg=((-10.0, 10.0), (-90.0, 90.0)))
    with PtyServer(sim) as server:
        drv = connect(server.port, (400, 400), timeout=0.2)
        yield drv, sim, world
        drv.t.close()


def test_simulator_refuses_commands_while_busy(sim_stage):
    drv, sim, world = sim_stage
    world.clock.acceleration = 1.0  # slow: a 9 degree move lasts about a second
    drv.move_absolute_deg(1, 9.0)
    assert drv.is_busy() and drv.status().busy
    assert drv.t.query("A:1+P0") == "NG"
    drv.stop(1)
    world.clock.acceleration = 2000.0
    st = drv.wait_until_ready(2.0)
    assert 0 < st.positions_deg[0] < 9.0
    assert st.positions_pulses[0] == round(world.stage()["arm"] * 400)


def test_simulator_limit_switch_stops_the_move(sim_stage):
    drv, _, world = sim_stage
    with pytest.raises(LimitSwitchError) as info:
        drv.move_and_confirm(1, 30.0, timeout=2.0)
    assert info.value.reached_deg == pytest.approx(10.0)
    assert world.stage()["arm"] == pytest.approx(10.0)
    assert drv.status().limits == (True, False)
    assert drv.move_and_confirm(1, 0.0, timeout=2.0).limits == (False, False)


def test_simulator_zero_and_home(sim_stage):
    drv, _, world = sim_stage
    drv.move_and_confirm("W", (5.0, 45.0), timeout=2.0)
    drv.zero(2)
    assert drv.status().positions_deg == (5.0, 0.0)
    assert world.stage()["yaw"] == pytest.approx(45.0)  # logical zero, physical unchanged
    drv.home("W", timeout=2.0)
    assert world.stage()["arm"] == 0.0 and world.stage()["yaw"] == 0.0
