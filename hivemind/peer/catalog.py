"""Ready-made value sets: the team of section 7.7, and demo values for it.

The robots of chapter 7 share eight values (seed, section 7.7)::

    role_bindings       bindings         set_alist_bindings  (robots send #f; the console binds)
    searched            corridor matrix  merge_matrices      (corridors searched, 11 landmarks)
    self_know_location  role predicate   set_team_know_location
    role_locations      role function    set_locations       (two nearest landmarks, see below)
    source_node         small int        no_op               \\
    dest_node           small int        no_op                } for the console's map
    base_x, base_y      small int (mm)   no_op               /

The console (id 0) shares the same values but combines them differently: it
ignores the bindings (it is their source) and collects the last four into
per-robot vectors for its map display. Both have the same schema id.

``role_locations`` gives, per role, the two landmarks nearest the object bound
to it, packed as ``landmark_pair(a, b) = a << 8 | b``.
"""

from __future__ import annotations

from typing import Any

from hivemind.peer.kinds import (
    ROLES,
    ValueDecl,
    bindings,
    corridor_matrix,
    role_function,
    role_predicate,
    small_int,
)
from hivemind.peer.schema import PeerDefinition, define_default_peer

LANDMARKS_77 = 11
MAX_LANDMARKS = 64  # a corridor-matrix row is one bit per landmark


def landmark_slots(map_landmarks: int | None) -> int:
    """The size of the team's shared tables (the ``searched`` matrix, a row per landmark):
    one slot per landmark of the world everyone was given, or the seed's 11 for robots given
    no map. Robots, console and testbed all size them with this, so they always agree."""
    if map_landmarks is None:
        return LANDMARKS_77
    if not 1 <= map_landmarks <= MAX_LANDMARKS:
        raise ValueError(f"the team's shared tables hold 1 to {MAX_LANDMARKS} landmarks, "
                         f"the map has {map_landmarks}")
    return map_landmarks


def peervals_77(landmarks: int = LANDMARKS_77) -> list[ValueDecl]:
    return [
        bindings("role_bindings"),
        corridor_matrix("searched", landmarks),
        role_predicate("self_know_location"),
        role_function("role_locations", numeric="int"),
        small_int("source_node"),
        small_int("dest_node"),
        small_int("base_x"),
        small_int("base_y"),
    ]


ROBOT_HANDLERS_77 = [
    "set_alist_bindings",
    "merge_matrices",
    "set_team_know_location",
    "set_locations",
    "no_op",
    "no_op",
    "no_op",
    "no_op",
]

CONSOLE_HANDLERS_77 = [
    "no_op",
    "merge_matrices",
    "set_team_know_location",
    "set_locations",
    "set_robot_source_vect",
    "set_robot_dest_vect",
    "set_robot_x_vect",
    "set_robot_y_vect",
]


def peer_comm_77(bot_id: int, landmarks: int = LANDMARKS_77) -> PeerDefinition:
    """The section 7.7 ``peer-comm`` of a robot, or of the console when ``bot_id`` is 0."""
    handlers = CONSOLE_HANDLERS_77 if bot_id == 0 else ROBOT_HANDLERS_77
    return define_default_peer("peer-comm", bot_id, handlers, peervals_77(landmarks))


def landmark_pair(a: int, b: int) -> int:
    return a << 8 | b


def split_landmark_pair(code: int) -> tuple[int, int]:
    return code >> 8, code & 0xFF


FIND_GREEN = (("find", 1 << 14), ("green", 1 << 4))  # the seed's alist for "find green"


def demo_values_77(
    bot_id: int, cycle: int, *, roles_known: int = 4, landmarks: int = LANDMARKS_77
) -> dict[str, Any]:
    """Plausible values for a robot touring the landmarks (console: the bindings only)."""
    if bot_id == 0:
        return {"role_bindings": FIND_GREEN}
    here = (bot_id + cycle) % landmarks
    there = (here + 1) % landmarks
    rows = [0] * landmarks
    for step in range(min(cycle, landmarks * landmarks)):
        a = (bot_id + step) % landmarks
        rows[a] |= 1 << ((a + 1) % landmarks)
    known = min(roles_known, ROLES)
    locations: list[int | None] = [None] * ROLES
    for r in range(known):
        locations[r] = landmark_pair((r + cycle) % landmarks, (r + cycle + 1) % landmarks)
    return {
        "role_bindings": None,
        "searched": tuple(rows),
        "self_know_location": (1 << known) - 1,
        "role_locations": tuple(locations),
        "source_node": here,
        "dest_node": there,
        "base_x": 1000 * bot_id + 137 * cycle % 40000,
        "base_y": -2500 + 71 * cycle % 30000,
    }
