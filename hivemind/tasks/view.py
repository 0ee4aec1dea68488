"""What one robot believes about its team this cycle: the joint beliefs of section 7.7.

``TeamView`` is a snapshot taken from the peer core once per control cycle, so
every rule of the cycle reads the same beliefs. It holds the aggregated values
(the console's bindings, the corridors the team has searched, the roles whose
object some live robot sees, the locations reported for them) and, for task
allocation and ``all-see``, each live robot's own report (what it sees, the
landmark it left and the one it heads for).

The corridor matrix doubles as the team's visited-landmark set: bit ``i`` of
row ``i`` (a corridor from a landmark to itself cannot exist) says that
landmark ``i`` has been announced by the town crier. ``searched_by`` is each robot's
own matrix as last heard (its claim), so a teammate that takes a claim back is seen
to (``TeamSearch.hear``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from hivemind.console.lexicon import Command, read_bindings
from hivemind.peer.catalog import split_landmark_pair
from hivemind.roles import Role

Bindings = tuple[tuple[str, int], ...]


def matrix_bit(rows: tuple[int, ...], a: int, b: int) -> bool:
    """Bit ``b`` of row ``a`` of a shared landmark matrix (False past its last row)."""
    return a < len(rows) and bool(rows[a] >> b & 1)


@dataclass(frozen=True)
class TeamView:
    me: int
    alive: frozenset[int] = frozenset()  # live robots, this one included (the console not)
    bindings: Bindings | None = None
    searched: tuple[int, ...] = ()  # rows of the joint corridor matrix
    know: int = 0  # roleset: some live robot sees (knows where) the object bound to the role
    locations: tuple[Any, ...] = ()  # per role: landmark pair code, or None
    sees: Mapping[int, int] = field(default_factory=dict)  # robot -> its see-object roleset
    places: Mapping[int, tuple[int | None, int | None]] = field(default_factory=dict)
    # robot -> its own ``searched`` broadcast (its claim; empty: only the joint is known)
    searched_by: Mapping[int, tuple[int, ...]] = field(default_factory=dict)
    lives: Mapping[int, int] = field(default_factory=dict)  # robot -> its incarnation (boot)

    @property
    def command(self) -> Command | None:
        return read_bindings(self.bindings) if self.bindings else None

    def all_see(self, mine: int | None = None) -> int:
        """all-see(X): the roles whose object every live robot sees; ``mine`` stands for
        this robot's own (what it sees now rather than what it last broadcast)."""
        out = (1 << 32) - 1
        for robot in self.alive:
            out &= mine if robot == self.me and mine is not None else self.sees.get(robot, 0)
        return out if self.alive else 0

    def placed(self) -> frozenset[int]:
        """The live robots that say where they stand (this one among them): a rebooted
        robot finding where it is reports no place (``TeamProgram.shared_values``), and is
        at work on no task till it does."""
        return frozenset(r for r in self.alive if r == self.me
                         or any(p is not None for p in self.places.get(r, (None, None))))

    def location(self, r: Role) -> tuple[int, int] | None:
        code = self.locations[r] if r < len(self.locations) else None
        return split_landmark_pair(int(code)) if code is not None else None

    def corridor_searched(self, a: int, b: int) -> bool:
        return matrix_bit(self.searched, a, b)

    def visited(self, landmark: int) -> bool:
        return self.corridor_searched(landmark, landmark)

    @classmethod
    def from_core(cls, core: Any, me: int) -> TeamView:
        """The snapshot from a ``hivemind.peer.core.PeerCore`` (or a robot's ``TeamLink``)."""
        alive = frozenset(r for r in core.alive() if r != 0) | {me}
        sees_v = core.storage("self_know_location")
        src_v = core.storage("source_node")
        dst_v = core.storage("dest_node")
        sees = {r: int(sees_v[r] or 0) for r in alive if r < len(sees_v)}
        places = {r: (src_v[r], dst_v[r]) for r in alive if r < len(src_v)}
        claims = core.storage("searched")
        searched_by = {r: tuple(v) for r, v in enumerate(claims) if r != 0 and v is not None}
        lives = {r: int(n) for r in alive if (n := core.incarnation_of(r)) is not None}
        return cls(me=me, alive=alive, bindings=core.joint("role_bindings") or None,
                   searched=tuple(core.joint("searched") or ()),
                   know=int(core.joint("self_know_location") or 0),
                   locations=tuple(core.joint("role_locations") or ()),
                   sees=sees, places=places, searched_by=searched_by,
                   lives=lives)
