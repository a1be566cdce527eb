"""The bond between a lifecycle node and nav2's lifecycle manager: bondcpp's state machine.

Pure Python, no ROS import: the node publishes and receives the ``bond/msg/Status`` messages
and calls this machine with them and with the time; the unit tests drive it directly.

nav2_util's ``LifecycleNode::createBond`` (what nav2_amcl calls on activation) makes a bond on
topic ``bond`` whose id is the node's name, heartbeat period ``bond_heartbeat_period`` (0.1 s)
and heartbeat timeout 4 s; ``destroyBond`` (on deactivation) breaks it. The lifecycle manager
makes the other end after activating the node, with its ``bond_timeout`` (4 s) as heartbeat
timeout, and waits up to half of that for the bond to form; then it checks every 200 ms and
resets the whole stack when one is broken. Each end publishes ``active = true`` every heartbeat
period until it dies.

The states and transitions are bondcpp's (``BondSM_sm.cpp``, ``bond.cpp``):

- *waiting for sister*: the sister's first ``active`` status forms the bond (*alive*); no
  status within the connect timeout (10 s), or a ``die``, is *dead*.
- *alive*: each sister status restarts the heartbeat timeout; its expiry is *dead*
  ("broken"). ``die`` (this end breaks the bond) → *awaiting sister death*, publishing
  ``active = false`` every heartbeat period (bondcpp: every 0.05 s). A sister's
  ``active = false`` is *dead*, acknowledged with one ``active = false``.
- *awaiting sister death*: the sister's ``active = false``, or the disconnect timeout (2 s),
  is *dead*.
- *dead*: final; nothing is published any more.

Times are seconds of a monotonic clock (bondcpp's timers are wall timers).
"""

from __future__ import annotations

import enum
import uuid
from dataclasses import dataclass

__all__ = [
    "CONNECT_TIMEOUT",
    "DISCONNECT_TIMEOUT",
    "HEARTBEAT_TIMEOUT",
    "TOPIC",
    "Bond",
    "BondState",
]

#: The topic of nav2's bonds (relative: in the node's namespace).
TOPIC = "bond"
#: bond/msg/Constants: DEFAULT_CONNECT_TIMEOUT, DEFAULT_DISCONNECT_TIMEOUT [s]; nav2_util's
#: heartbeat timeout (``setHeartbeatTimeout(4.0)``).
CONNECT_TIMEOUT = 10.0
DISCONNECT_TIMEOUT = 2.0
HEARTBEAT_TIMEOUT = 4.0


class BondState(enum.Enum):
    """bondcpp's four states."""

    WAITING_FOR_SISTER = "waiting for sister"
    ALIVE = "alive"
    AWAITING_SISTER_DEATH = "awaiting sister death"
    DEAD = "dead"


@dataclass
class Bond:
    """One end of a bond (see the module docstring).

    ``bond_id``: the bond's id (the node's name); ``heartbeat_period``, ``heartbeat_timeout``
    [s] > 0; ``disable_heartbeat_timeout``: bondcpp's ``bond_disable_heartbeat_timeout``
    (the heartbeat timeout never breaks the bond). ``instance_id`` is a fresh UUID.
    """

    bond_id: str
    heartbeat_period: float = 0.1
    heartbeat_timeout: float = HEARTBEAT_TIMEOUT
    disable_heartbeat_timeout: bool = False
    connect_timeout: float = CONNECT_TIMEOUT
    disconnect_timeout: float = DISCONNECT_TIMEOUT

    def __post_init__(self) -> None:
        for name in ("heartbeat_period", "heartbeat_timeout", "connect_timeout"):
            v = getattr(self, name)
            if not v > 0:
                raise ValueError(f"{name}: expected a duration > 0 [s], got {v}")
        self.instance_id = str(uuid.uuid4())
        self.state = BondState.WAITING_FOR_SISTER
        self.sister_instance_id = ""
        #: Why the bond died ("" while it lives).
        self.reason = ""
        self._started_at: float | None = None
        self._last_heard = 0.0
        self._dying_since = 0.0
        self._ack = False

    @property
    def formed(self) -> bool:
        """Whether the sister was ever heard (the bond left *waiting for sister*)."""
        return self.sister_instance_id != "" or self.state in (
            BondState.ALIVE,
            BondState.AWAITING_SISTER_DEATH,
        )

    @property
    def broken(self) -> bool:
        """Whether the bond is *dead*."""
        return self.state is BondState.DEAD

    def start(self, now: float) -> None:
        """Starts waiting for the sister (``Bond::start``)."""
        self._started_at = now

    def _dead(self, reason: str) -> None:
        if self.state is not BondState.DEAD:
            self.state = BondState.DEAD
            self.reason = reason

    def on_status(self, bond_id: str, instance_id: str, active: bool, now: float) -> None:
        """A ``bond/msg/Status`` received on the bond's topic (ours and other bonds' are
        ignored, as bondcpp filters them)."""
        if self._started_at is None or bond_id != self.bond_id:
            return
        if instance_id == self.instance_id:
            return
        if not self.sister_instance_id:
            self.sister_instance_id = instance_id
        s = self.state
        if active:
            if s is BondState.WAITING_FOR_SISTER or s is BondState.ALIVE:
                self.state = BondState.ALIVE
                self._last_heard = now
            return
        # The sister is dying.
        if s is BondState.WAITING_FOR_SISTER or s is BondState.ALIVE:
            self._ack = True  # bondcpp's immediate acknowledgement of the sister's death
            self._dead("the other end broke the bond")
        elif s is BondState.AWAITING_SISTER_DEATH:
            self._dead("broken by this end")

    def die(self, now: float) -> bool:
        """Breaks the bond from this end (``Bond::breakBond``); whether to publish
        ``active = false`` now (bondcpp does, unless the bond is dead already)."""
        if self.state is BondState.ALIVE:
            self.state = BondState.AWAITING_SISTER_DEATH
            self._dying_since = now
            return True
        if self.state is BondState.WAITING_FOR_SISTER:
            self._dead("broken by this end before it formed")
            return True
        return False

    def tick(self, now: float) -> bool | None:
        """Advances the timeouts to ``now``; what to publish now: ``True`` (a heartbeat),
        ``False`` (``active = false``) or ``None`` (nothing). Called every heartbeat period,
        as bondcpp's publishing timer runs."""
        if self._started_at is None:
            return None
        s = self.state
        if s is BondState.WAITING_FOR_SISTER and now - self._started_at >= self.connect_timeout:
            self._dead(f"no status from the other end within {self.connect_timeout:g} s")
        elif (
            s is BondState.ALIVE
            and not self.disable_heartbeat_timeout
            and now - self._last_heard >= self.heartbeat_timeout
        ):
            self._dead(f"no heartbeat from the other end for {self.heartbeat_timeout:g} s")
        elif (
            s is BondState.AWAITING_SISTER_DEATH
            and now - self._dying_since >= self.disconnect_timeout
        ):
            self._dead("the other end did not acknowledge the break")
        if self._ack:
            self._ack = False
            return False
        if self.state is BondState.DEAD:
            return None
        return self.state is not BondState.AWAITING_SISTER_DEATH
