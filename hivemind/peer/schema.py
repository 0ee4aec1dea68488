"""Schemas: the ordered shared values of a team member, as ``define-default-peer``.

The seed configures a HIVEMind peer with a macro taking the robot id, a list of
aggregation functions and a list of shared values, one function per value::

    (define-default-peer peer-comm 1
      (set-alist-bindings merge-matrices ...)     ; handlers
      (#f (source (searched? ...)) ...))          ; peervals

``define_default_peer`` is the same thing here::

    define_default_peer("peer-comm", 1,
        handlers=["set_alist_bindings", "merge_matrices", ...],
        peervals=[bindings("role_bindings"), corridor_matrix("searched", 11), ...])

Team members may combine the same values differently (the console's handlers
differ from the robots'), so the *schema id* on the wire covers only what
decoding needs: the kinds and their parameters, in order.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from hivemind.peer.aggregate import Aggregator, AggregatorInfo, get_aggregator
from hivemind.peer.errors import PeerMisuse
from hivemind.peer.kinds import ValueDecl


@dataclass(frozen=True)
class ValueSpec:
    """A shared value with the aggregation function that forms its joint belief."""

    decl: ValueDecl
    aggregator: AggregatorInfo

    @property
    def name(self) -> str:
        return self.decl.name

    @property
    def aggregate(self) -> Aggregator:
        return self.aggregator.fn


class Schema:
    """The ordered list of shared values; index i is value i on the wire."""

    def __init__(self, specs: Iterable[ValueSpec]) -> None:
        self.specs: tuple[ValueSpec, ...] = tuple(specs)
        if not self.specs:
            raise PeerMisuse("a peer shares at least one value")
        if len(self.specs) > 255:
            raise PeerMisuse("at most 255 shared values")
        names = [s.name for s in self.specs]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise PeerMisuse(f"shared value names repeat: {', '.join(dupes)}")
        for s in self.specs:
            if s.decl.kind not in s.aggregator.kinds:
                raise PeerMisuse(
                    f"{s.name}: aggregation function {s.aggregator.name} does not take "
                    f"{s.decl.kind.value} values"
                )
        self.decls: tuple[ValueDecl, ...] = tuple(s.decl for s in self.specs)
        self.index: dict[str, int] = {n: i for i, n in enumerate(names)}
        self.signature = ";".join(d.signature() for d in self.decls)
        self.schema_id = int.from_bytes(hashlib.sha256(self.signature.encode()).digest()[:4], "big")

    def __len__(self) -> int:
        return len(self.specs)

    def position(self, name: str) -> int:
        try:
            return self.index[name]
        except KeyError:
            raise PeerMisuse(f"no shared value named {name!r}; have {list(self.index)}") from None

    def __repr__(self) -> str:
        return f"Schema({[s.name for s in self.specs]}, id={self.schema_id:#010x})"


@dataclass(frozen=True)
class PeerDefinition:
    """What ``define-default-peer`` produces: a name, a robot id and a schema."""

    name: str
    bot_id: int
    schema: Schema


def make_schema(handlers: Sequence[str | AggregatorInfo], peervals: Sequence[ValueDecl]) -> Schema:
    if len(handlers) != len(peervals):
        raise PeerMisuse(
            f"{len(handlers)} aggregation functions for {len(peervals)} shared values; "
            "the numbers must be the same"
        )
    specs = []
    for h, decl in zip(handlers, peervals, strict=True):
        info = h if isinstance(h, AggregatorInfo) else get_aggregator(h)
        specs.append(ValueSpec(decl, info))
    return Schema(specs)


def define_default_peer(
    name: str,
    bot_id: int,
    handlers: Sequence[str | AggregatorInfo],
    peervals: Sequence[ValueDecl],
) -> PeerDefinition:
    if bot_id < 0:
        raise PeerMisuse("robot ids are >= 0 (the console is 0)")
    return PeerDefinition(name, bot_id, make_schema(handlers, peervals))
