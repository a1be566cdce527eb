"""The bond's state machine (sievemcl_ros.bond), without ROS: bondcpp's transitions, driven
with the times and messages nav2's lifecycle manager would send."""

from __future__ import annotations

import pytest

from sievemcl_ros.bond import HEARTBEAT_TIMEOUT, Bond, BondState

SISTER = "manager-instance"


def alive(now: float = 0.0, **kw: object) -> Bond:
    b = Bond("amcl", **kw)  # type: ignore[arg-type]
    b.start(now)
    b.on_status("amcl", SISTER, True, now)
    return b


def test_a_heartbeat_every_period_while_waiting_and_alive() -> None:
    b = Bond("amcl", heartbeat_period=0.1)
    assert b.tick(0.0) is None  # not started
    b.start(0.0)
    assert b.state is BondState.WAITING_FOR_SISTER and not b.formed
    assert [b.tick(0.1 * i) for i in range(5)] == [True] * 5
    b.on_status("amcl", SISTER, True, 0.5)
    assert b.state is BondState.ALIVE and b.formed and b.sister_instance_id == SISTER
    assert b.tick(0.6) is True


def test_statuses_of_other_bonds_and_of_itself_are_ignored() -> None:
    b = Bond("amcl")
    b.start(0.0)
    b.on_status("map_server", SISTER, True, 0.1)
    b.on_status("amcl", b.instance_id, True, 0.1)
    assert b.state is BondState.WAITING_FOR_SISTER


def test_no_sister_within_the_connect_timeout_is_dead() -> None:
    b = Bond("amcl", connect_timeout=10.0)
    b.start(0.0)
    assert b.tick(9.9) is True
    assert b.tick(10.0) is None and b.broken and "within 10 s" in b.reason


def test_the_heartbeat_timeout_breaks_an_alive_bond_and_heartbeats_keep_it() -> None:
    b = alive()
    for i in range(1, 80):  # 8 s of heartbeats every 0.1 s
        b.on_status("amcl", SISTER, True, 0.1 * i)
        b.tick(0.1 * i)
    assert b.state is BondState.ALIVE
    assert b.tick(7.9 + HEARTBEAT_TIMEOUT - 0.01) is True
    assert b.tick(7.9 + HEARTBEAT_TIMEOUT) is None
    assert b.broken and "no heartbeat" in b.reason


def test_bond_disable_heartbeat_timeout() -> None:
    b = alive(disable_heartbeat_timeout=True)
    assert b.tick(100.0) is True and b.state is BondState.ALIVE


def test_breaking_publishes_false_until_the_sister_acknowledges() -> None:
    b = alive()
    assert b.die(1.0) is True
    assert b.state is BondState.AWAITING_SISTER_DEATH
    assert b.tick(1.1) is False  # active = false each period
    b.on_status("amcl", SISTER, True, 1.15)  # a heartbeat in flight changes nothing
    assert b.state is BondState.AWAITING_SISTER_DEATH
    b.on_status("amcl", SISTER, False, 1.2)
    assert b.broken and b.tick(1.3) is None
    assert b.die(1.4) is False  # dead already: nothing more to say


def test_breaking_without_acknowledgement_ends_after_the_disconnect_timeout() -> None:
    b = alive()
    b.die(0.0)
    assert b.tick(1.9) is False
    assert b.tick(2.0) is None and b.broken


def test_the_sisters_break_is_acknowledged_once() -> None:
    b = alive()
    b.on_status("amcl", SISTER, False, 1.0)
    assert b.broken and "other end" in b.reason
    assert b.tick(1.0) is False  # the acknowledgement
    assert b.tick(1.1) is None


@pytest.mark.parametrize("name", ["heartbeat_period", "heartbeat_timeout", "connect_timeout"])
def test_durations_must_be_positive(name: str) -> None:
    with pytest.raises(ValueError, match=name):
        Bond("amcl", **{name: 0.0})  # type: ignore[arg-type]
