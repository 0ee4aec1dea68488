"""Errors split by blame, h11-style, and the reasons a datagram is dropped.

* ``PeerMisuse`` is *our* fault: the program that embeds the peer declared an
  impossible schema, set a value of the wrong shape, or asked for a name that
  does not exist. It is raised, because a bug should stop the program.
* ``Malformed`` is *the sender's* fault: garbage on the wire. It never escapes
  the peer core; the datagram is dropped and counted under its ``Drop`` reason,
  because a robot must survive whatever arrives over the radio.
"""

from __future__ import annotations

import enum


class PeerMisuse(Exception):
    """The local program used the peer layer wrongly (a bug on our side)."""


class Drop(enum.Enum):
    """Why an incoming datagram was not used. Values are the counter names."""

    SHORT = "short"  # shorter than the fixed header
    TOO_LONG = "too_long"  # longer than the 1024 bytes a datagram may have
    BAD_MAGIC = "bad_magic"
    BAD_VERSION = "bad_version"
    BAD_FLAGS = "bad_flags"  # reserved flag bits set, or not exactly one check (tag, CRC)
    BAD_LENGTH = "bad_length"  # payload length field disagrees with the datagram size
    BAD_CRC = "bad_crc"  # the CRC-32 of an untagged datagram does not match: corrupted
    MISSING_TAG = "missing_tag"  # team key configured, datagram carries no tag
    BAD_TAG = "bad_tag"  # tag does not verify under the team key
    BAD_SENDER = "bad_sender"  # sender id >= max_team
    BAD_FRAGMENT = "bad_fragment"  # count 0, index >= count, counts disagree
    SCHEMA = "schema"  # sender shares a different value set
    OWN = "own"  # our own broadcast looped back (not an error)
    ID_CONFLICT = "id_conflict"  # another live process uses our robot id
    STALE = "stale"  # duplicate or older sequence number of the current incarnation
    OLD_INCARNATION = "old_incarnation"  # an older incarnation than the live current one
    DUPLICATE_FRAGMENT = "duplicate_fragment"
    INCOMPLETE = "incomplete"  # fragment set expired or superseded before completion
    MALFORMED = "malformed"  # body does not decode against the schema


class Malformed(Exception):
    """A datagram that cannot be used; carries the ``Drop`` reason."""

    def __init__(self, reason: Drop, detail: str = "") -> None:
        super().__init__(f"{reason.value}: {detail}" if detail else reason.value)
        self.reason = reason
        self.detail = detail
