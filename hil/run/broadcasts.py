"""What the robots said to each other: every datagram a robot put on the air, decoded as a
teammate decodes it, by a listener that never transmits.

The judges ask this, not the ground truth, when the question is what a robot's own software
reported: a robot *reports* the target from the first datagram whose ``self_know_location``
(the roles whose object it sees, seed 7.7) holds the target's role. The listener is a
``hivemind.peer.PeerCore`` on the team's own schema, so fragments, team keys and stale
incarnations are handled exactly as a robot handles them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from hivemind.peer import PeerConfig, PeerCore
from hivemind.peer.catalog import peer_comm_77

REPORTED = "self_know_location"


@dataclass
class Reports:
    """When each robot first reported each role (a bit of its ``self_know_location``)."""

    first: dict[tuple[int, int], float] = field(default_factory=dict)  # (robot, bit) -> t

    def note(self, robot: int, roles: int, t: float) -> None:
        """Robot ``robot`` reported ``roles`` (a roleset) at ``t``."""
        bit = 1
        while roles:
            if roles & 1:
                self.first.setdefault((robot, bit), t)
            roles >>= 1
            bit <<= 1

    def first_report(self, role_bit: int, robots: set[int] | None = None) -> float | None:
        times = [t for (robot, bit), t in self.first.items()
                 if bit == role_bit and (robots is None or robot in robots)]
        return min(times, default=None)

    def reporters(self, role_bit: int) -> set[int]:
        return {robot for robot, bit in self.first if bit == role_bit}


class TeamListener:
    """Decodes what every robot broadcasts (hand it each datagram with ``heard``)."""

    def __init__(self, landmarks: int, max_team: int, *, period: float = 1.0,
                 timeout: float = 10.0, team_key: bytes | None = None,
                 reports: Reports | None = None) -> None:
        me = max_team  # an id no robot has: the listener never sends
        config = PeerConfig(robot_id=me, max_team=max_team + 1, period=period,
                            timeout=timeout, team_key=team_key)
        self.core = PeerCore(peer_comm_77(1, landmarks).schema, config, incarnation=0, now=0.0)
        self.reports = reports if reports is not None else Reports()

    def heard(self, t: float, sender: int, data: bytes) -> None:
        if self.core.receive(data, t) is not None:
            return
        storage = self.core.storage(REPORTED)
        if sender >= len(storage):
            return
        self.reports.note(sender, int(storage[sender] or 0), t)
