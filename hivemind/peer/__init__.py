"""The HIVEMind peer layer: broadcast-and-aggregate with failure awareness.

Layers, bottom up (each module imports only those above it in this list):

``errors``      blame-split errors and the ``Drop`` reasons
``kinds``       value kinds, declarations and their wire encodings
``aggregate``   the aggregation toolkit (section 5.2) and its registry
``schema``      ordered shared values: ``define_default_peer``
``wire``        datagram framing, tags, the body (TFA block + values)
``reassembly``  fragments back into bodies
``storage``     storage vectors, one slot per robot id
``awareness``   freshness, RFA, TFA and membership events
``core``        ``PeerCore``: the sans-IO peer (feed datagrams and time, get datagrams)
``host``        ``Peer``: a core on a transport (``hivemind.drivers.net``) and a clock
``catalog``     the section 7.7 value set
``command``     ``hivemind peer``
"""

from hivemind.peer.aggregate import (
    AggregatorInfo,
    aggregator_names,
    get_aggregator,
    register_aggregator,
    value_by_index,
)
from hivemind.peer.awareness import Died, HearsMe, Joined, MembershipEvent, Rejoined
from hivemind.peer.core import PeerConfig, PeerCore, PeerStats
from hivemind.peer.errors import Drop, Malformed, PeerMisuse
from hivemind.peer.host import Peer
from hivemind.peer.kinds import (
    ROLES,
    Kind,
    ValueDecl,
    bindings,
    corridor_matrix,
    landmark_set,
    raw_bytes,
    role_function,
    role_predicate,
    small_int,
)
from hivemind.peer.schema import PeerDefinition, Schema, ValueSpec, define_default_peer, make_schema

__all__ = [
    "ROLES",
    "AggregatorInfo",
    "Died",
    "Drop",
    "HearsMe",
    "Joined",
    "Kind",
    "Malformed",
    "MembershipEvent",
    "Peer",
    "PeerConfig",
    "PeerCore",
    "PeerDefinition",
    "PeerMisuse",
    "PeerStats",
    "Rejoined",
    "Schema",
    "ValueDecl",
    "ValueSpec",
    "aggregator_names",
    "bindings",
    "corridor_matrix",
    "define_default_peer",
    "get_aggregator",
    "landmark_set",
    "make_schema",
    "raw_bytes",
    "register_aggregator",
    "role_function",
    "role_predicate",
    "small_int",
    "value_by_index",
]
