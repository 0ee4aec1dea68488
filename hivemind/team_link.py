"""The robot's link to its team: the peer layer driven from the robot's own cycle.

The robot's 10 Hz loop calls ``service(now)`` every cycle: datagrams that have
arrived are fed to the peer core, the core is ticked (it broadcasts once per
period, default 1 s, every shared value whether it changed or not), and
membership events (a teammate joined, died, rejoined after a reboot) are
logged and returned so the control system can react. No thread: the network
is read without waiting, so time moves only as the robot's clock says.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

from hivemind import events
from hivemind.drivers.net import Transport
from hivemind.peer.awareness import Died, HearsMe, Joined, MembershipEvent, Rejoined
from hivemind.peer.catalog import peer_comm_77
from hivemind.peer.core import PeerConfig, PeerCore
from hivemind.peer.incarnation import next_incarnation

log = logging.getLogger("hivemind.team")

DRAIN_LIMIT = 1000  # datagrams per cycle at most (a flood must not starve control)
_TEAMMATE_STATES: dict[type, str] = {Joined: "joined", Died: "dead", Rejoined: "rejoined"}


def describe(event: MembershipEvent) -> str:
    if isinstance(event, Joined):
        return f"robot {event.robot} joined the team"
    if isinstance(event, Died):
        return f"robot {event.robot} is silent: marked dead (last heard at {event.last_heard:.1f})"
    if isinstance(event, Rejoined):
        how = "after a reboot" if event.rebooted else "after a silence"
        return f"robot {event.robot} is back {how}"
    if isinstance(event, HearsMe):
        return f"robot {event.robot} {'hears' if event.hears else 'no longer hears'} me"
    return str(event)


class TeamLink:
    def __init__(self, robot_id: int, transport: Transport, now: float, *,
                 period: float = 1.0, timeout: float = 10.0, max_team: int = 10,
                 team_key: bytes | None = None, incarnation: int | None = None,
                 landmarks: int = 11) -> None:
        definition = peer_comm_77(robot_id, landmarks)
        config = PeerConfig(robot_id=robot_id, max_team=max_team, period=period,
                            timeout=timeout, team_key=team_key)
        # A larger incarnation every boot: teammates take a rebooted robot back although its
        # sequence numbers restarted, and never take back a replay of an earlier boot.
        incarnation = incarnation if incarnation is not None else next_incarnation(robot_id)
        self.robot_id = robot_id
        self.landmarks = landmarks  # rows of the shared matrices
        self.core = PeerCore(definition.schema, config, incarnation=incarnation, now=now)
        self.transport = transport
        self.sent = 0

    def set_values(self, values: Mapping[str, Any]) -> None:
        self.core.set_values(values)

    def service(self, now: float) -> list[MembershipEvent]:
        for _ in range(DRAIN_LIMIT):
            data = self.transport.recv(0.0)
            if data is None:
                break
            self.core.receive(data, now)
        for datagram in self.core.tick(now):
            if self.sent == 0:
                log.info("robot %d: first team broadcast (%d bytes)", self.robot_id,
                         len(datagram))
                events.emit("first_broadcast", bytes=len(datagram))
            self.transport.send(datagram)
            self.sent += 1
        happened = self.core.events()
        for event in happened:
            log.warning("robot %d: %s", self.robot_id, describe(event))
            state = _TEAMMATE_STATES.get(type(event))
            if state is not None:
                events.emit("teammate", teammate=event.robot, state=state,
                            **({"rebooted": event.rebooted} if isinstance(event, Rejoined)
                               else {}))
        return happened

    def joint(self, name: str) -> Any:
        return self.core.joint(name)

    @property
    def alive(self) -> frozenset[int]:
        return self.core.alive()

    def close(self) -> None:
        self.transport.close()
