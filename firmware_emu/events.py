"""Events the base controller reports through ``BaseController.events()``.

Frozen dataclasses, as in h11: what happened on the line or inside the
firmware, for the testbed to log, count or react to. None of them needs an
answer; the controller has already done whatever the firmware does.
"""

from __future__ import annotations

from dataclasses import dataclass

from firmware_emu.messages import Message


@dataclass(frozen=True)
class MessageReceived:
    """A well-formed client command, already acted on."""

    message: Message


@dataclass(frozen=True)
class FrameRejected:
    """A bad frame from the client, dropped without a reply. ``reason``:
    ``bad-checksum``, ``framing``, ``truncated`` or ``bad-length``."""

    reason: str
    raw: bytes


@dataclass(frozen=True)
class GarbageSkipped:
    """Bytes outside any frame, skipped to find the next ``1B 02``."""

    count: int


@dataclass(frozen=True)
class UnknownOpcode:
    port: int
    opcode: int
    length: int


@dataclass(frozen=True)
class WatchdogStopped:
    """No motion command for the watchdog interval: both axes ramp to zero."""

    silent_for: float


@dataclass(frozen=True)
class BrakeHeld:
    """A motion command arrived while the brake is engaged: the base does not move until the
    client sends MOT_BRAKE_RELEASE (said once per engagement; ``braked_commands`` counts)."""

    axis: int
    velocity: int


@dataclass(frozen=True)
class AvoidFallback:
    """``avoid`` mode could not keep 0x1B out of a frame; it went out stuffed."""

    message: str


@dataclass(frozen=True)
class FirmwareReset:
    pass


@dataclass(frozen=True)
class FirmwareHung:
    duration: float | None


@dataclass(frozen=True)
class FirmwareResumed:
    pass


Event = (MessageReceived | FrameRejected | GarbageSkipped | UnknownOpcode | WatchdogStopped
         | BrakeHeld | AvoidFallback | FirmwareReset | FirmwareHung | FirmwareResumed)
