"""Emulated RWI Magellan base controller speaking the rFLEX serial protocol.

Layers, bottom up (each imports only those below it):

* ``codec``: frames <-> bytes (LEN-based parsing with resync, XOR checksum,
  the ``avoid`` / ``stuff`` / ``raw`` output modes).
* ``messages``: the one message table (port, opcode, direction, name, field
  layout) that drives encoding, decoding, dispatch and ``docs/rflex.md``.
* ``wire``: 115200-baud output pacing; ``line_noise``: a seeded bad serial cable;
  ``hardware``: what the controller drives and senses; ``events``.
* ``controller``: ``BaseController``, the sans-IO firmware state machine:
  ``receive_data(bytes)``, ``tick(dt) -> bytes``, ``events()``, counters and
  the reset / hang / noise faults.
* ``pty_host``: ``PtyHost`` serves a controller on a pseudo-terminal; the only
  module here that touches file descriptors.

The testbed wires a controller to a pybullet body in ``hil.devices.rflex_base``.
"""

from firmware_emu.codec import Frame, FrameParser, OutputMode, encode_frame
from firmware_emu.controller import BaseConfig, BaseController, Counters
from firmware_emu.errors import LocalProtocolError, RemoteProtocolError, RflexError
from firmware_emu.hardware import Hardware, IdealHardware
from firmware_emu.messages import TABLE, Direction, Message, MessageSpec, Port, decode, spec

__all__ = [
    "TABLE",
    "BaseConfig",
    "BaseController",
    "Counters",
    "Direction",
    "Frame",
    "FrameParser",
    "Hardware",
    "IdealHardware",
    "LocalProtocolError",
    "Message",
    "MessageSpec",
    "OutputMode",
    "Port",
    "RemoteProtocolError",
    "RflexError",
    "decode",
    "encode_frame",
    "spec",
]
