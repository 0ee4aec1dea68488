"""Errors, split by blame (as h11 does).

* ``LocalProtocolError``: *we* misused the core — encoding a value that does not
  fit its field, naming a message the table does not have, asking for a frame
  that cannot be sent in the chosen output mode. A bug in the caller; raised.
* ``RemoteProtocolError``: the *peer* sent garbage — a frame of the wrong length
  for its opcode, a bad checksum. The strict helpers (``messages.decode``)
  raise it; the base controller never lets it escape: it counts the frame,
  reports an event and carries on, as firmware must.
"""

from __future__ import annotations


class RflexError(Exception):
    """Base of the errors of ``firmware_emu``."""


class LocalProtocolError(RflexError):
    """Our side misused the protocol core (a bug in the caller)."""


class RemoteProtocolError(RflexError):
    """The peer sent something the protocol does not allow."""


class UnknownMessageError(RemoteProtocolError):
    """A frame whose (port, opcode) the message table does not list."""


class BadLengthError(RemoteProtocolError):
    """A known (port, opcode) with a data length its layout does not allow."""
