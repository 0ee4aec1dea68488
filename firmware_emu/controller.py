"""The Magellan's rFLEX base controller as a sans-IO state machine.

Theory of operation
===================

``BaseController`` is the firmware of the base. It owns no descriptors and
reads no clock: the host hands it the bytes that arrived
(``receive_data``), lets time pass (``tick(dt)``, which returns the bytes that
have left the UART by then) and collects what happened (``events()``). It
drives and senses a ``Hardware`` (motors, encoders, sonar, bumpers, battery).

Rules (the state table; spec sections 4-6)
------------------------------------------

Power-on (also after ``reset()``): brake engaged (configurable), both axes
stopped, every report off, odometry counters at 0, timestamps from 0, ID 0.

==================  =======================================================
client sends        the base does
==================  =======================================================
SYS_STATUS_REQ      reply SYS_STATUS (timestamp, volts x 100, brake)
MOT_AXIS_SET_DIR    axis target = velocity x direction, ramp = accel
                    (0: the default); feeds the watchdog
MOT_AXIS_SET_POS    move to the absolute position at up to velocity
                    (velocity 0: stop); feeds the watchdog
MOT_SET_DEFAULTS    both axes ramp to 0 at the default acceleration
MOT_BRAKE_SET       brake on: both axes held at 0, targets cleared
MOT_BRAKE_RELEASE   brake off: axes follow their targets
MOT_SYSTEM_REPORT_  period > 0 and mask: every period (>= 10 ms) one
  REQ               MOT_SYSTEM_REPORT per axis in the mask, axis 0 first;
                    otherwise reports stop
SONAR_RUN           mode != 0: one ping slot = echo + ping delay; at the
                    end of each slot one SONAR_REPORT with the transducer
                    just fired (client order 0..15 = ids 0-7, 16-23), plus
                    the set delay after each sweep; mode 0: stop
SONAR_DIO_OFF_...   (the clients' misdirected DIO off) ignored
SONAR_GET_UPDATE    one SONAR_REPORT with all 16 ranges now
DIO_REPORTS_REQ     reply DIO_ACK; period > 0: a DIO_REPORT for each bumper
                    address whose bits changed, bursts >= period apart
DIO_GET_UPDATE      DIO_UPDATE_COUNT, then a DIO_UPDATE per address
DIO_SET             reply DIO_SET_ACK
IR_RUN              mode != 0: an IR_REPORT every 100 ms; else stop
JSTK_GET_STATE      silent, or JSTK_STATE of zeros if configured
MOT_GET_*           ignored (counted)
anything else       counted as an unknown opcode and ignored
bad frame           counted, dropped, no reply
==================  =======================================================

Motion (spec 6): each tick every axis moves its setpoint toward its target by
at most accel x dt (held at 0 while braked) and hands both setpoints to the
hardware. The watchdog: when no motion command came for ``watchdog_s`` while
an axis had a non-zero target, both targets become 0 (the axes ramp down at
their last acceleration) and odometry keeps flowing.

Output goes through ``wire.Transmitter`` (115200 baud pacing, 10 ms gaps
between bursts) and is encoded in the configured ``OutputMode``.

Faults for the fault-injection tools: ``reset()`` (back to power-on; reports
stop until the client asks again), ``hang()`` (stops answering: input
ignored, nothing sent, motors stopped or held), ``set_line_noise()``.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field

from firmware_emu import events as ev
from firmware_emu.codec import (
    BadFrame,
    Frame,
    FrameParser,
    OutputMode,
    ParseEvent,
    Skipped,
    choose_seq,
    encode_frame,
    next_seq,
)
from firmware_emu.errors import BadLengthError, LocalProtocolError, UnknownMessageError
from firmware_emu.hardware import BUMPER_COUNT, SONAR_COUNT, Hardware, IdealHardware
from firmware_emu.line_noise import KINDS, LineNoise
from firmware_emu.messages import TABLE, Direction, Message, decode, spec
from firmware_emu.wire import Transmitter

log = logging.getLogger(__name__)

NO_ECHO = 32766  # raw sonar range meaning "no echo" (0x7FFE)
MAX_RANGE_RAW = NO_ECHO - 1
BUMPER_BASE_ADDRESS = 0x40
# rFLEX sonar ids of the Magellan Pro's two boards of 8: client index k -> id.
SONAR_IDS = tuple((k // 8) * 16 + k % 8 for k in range(SONAR_COUNT))
IR_PERIOD = 0.1  # s; unknown on the real base
IR_BANK_BYTES = 13
MIN_PING_SLOT = 0.005  # s
_I32 = 1 << 32


@dataclass(frozen=True)
class BaseConfig:
    """Settings of one emulated base. Units per the spec's section 7; the
    defaults are a Magellan Pro's."""

    trans_units_per_m: float = 31271.8
    rot_units_per_rad: float = 4752.6
    sonar_units_per_m: float = 1475.0
    output_mode: OutputMode = OutputMode.AVOID
    brake_at_power_on: bool = True
    watchdog_s: float | None = 1.0
    bumper_style: str = "bit"  # "bit" (0x40/0x41, a bit per bumper) or "addr" (0x40 + k//4)
    joystick_replies: bool = False
    ir_banks: int = 2
    voltage_offset: float = 0.0  # volts = raw/100 + offset on the client side
    baud: int = 115200
    burst_gap_s: float = 0.010
    min_report_period_s: float = 0.010
    default_trans_accel: float = 1.0  # m/s^2, for SET_DEFAULTS and accel 0
    default_rot_accel: float = 2.0  # rad/s^2
    rx_frame_timeout_s: float = 0.1  # a partial frame older than this is dropped
    bumper_poll_s: float = 0.01
    event_backlog: int = 10000

    def __post_init__(self) -> None:
        if self.bumper_style not in ("bit", "addr"):
            raise LocalProtocolError(f"bumper_style {self.bumper_style!r}: 'bit' or 'addr'")
        if self.watchdog_s is not None and self.watchdog_s <= 0:
            raise LocalProtocolError("watchdog_s must be positive (or None for no watchdog)")


@dataclass(frozen=True)
class Counters:
    """A snapshot of the controller's counters.

    ``frames_ok`` counts every frame with good framing and checksum; of those,
    ``unknown_opcodes`` and ``bad_length`` were not acted on. ``resyncs``
    counts runs of bytes skipped to find a frame start."""

    frames_ok: int = 0
    bad_checksum: int = 0
    framing_errors: int = 0
    truncated: int = 0
    bad_length: int = 0
    resyncs: int = 0
    skipped_bytes: int = 0
    unknown_opcodes: int = 0
    ignored: int = 0
    watchdog_stops: int = 0
    frames_sent: int = 0
    bytes_sent: int = 0
    bytes_received: int = 0
    avoid_fallbacks: int = 0
    resets: int = 0
    hung_bytes_ignored: int = 0
    noise_dropped: int = 0
    noise_flipped: int = 0
    noise_inserted: int = 0
    events_dropped: int = 0
    braked_commands: int = 0  # motion commands that could not move a braked base

    @property
    def bad_frames(self) -> int:
        return self.bad_checksum + self.framing_errors + self.truncated + self.bad_length

    def asdict(self) -> dict[str, int]:
        return asdict(self)


@dataclass
class _Tally:
    bad_length: int = 0
    unknown_opcodes: int = 0
    ignored: int = 0
    watchdog_stops: int = 0
    frames_sent: int = 0
    bytes_sent: int = 0
    bytes_received: int = 0
    avoid_fallbacks: int = 0
    resets: int = 0
    hung_bytes_ignored: int = 0
    events_dropped: int = 0
    braked_commands: int = 0


@dataclass
class _Axis:
    target: float = 0.0  # units/s, signed
    accel: float = 0.0  # units/s^2
    torque: int = 0
    speed: float = 0.0  # current setpoint, units/s
    goal: float | None = None  # position mode: target position (units)
    goal_speed: float = 0.0

    def stop(self) -> None:
        self.target = 0.0
        self.goal = None


@dataclass
class _Periodic:
    period: float | None = None  # s; None = off
    next_due: float = math.inf

    def start(self, now: float, period: float) -> None:
        self.period = period
        self.next_due = now + period

    def stop(self) -> None:
        self.period = None
        self.next_due = math.inf

    def due(self, now: float) -> bool:
        """Whether a period ended by ``now``; missed periods are skipped."""
        if self.period is None or self.next_due > now:
            return False
        self.next_due += self.period * max(1, math.ceil((now - self.next_due) / self.period))
        if self.next_due <= now:
            self.next_due += self.period
        return True


@dataclass
class _State:
    """Everything a reset puts back to power-on."""

    boot: float
    brake: bool
    axes: tuple[_Axis, _Axis]
    origin: tuple[float, float]  # hardware odometry at power-on (m, rad)
    told_braked: bool = False  # BrakeHeld was said since the brake was last engaged
    seq: int = 0
    odometry: _Periodic = field(default_factory=_Periodic)
    odometry_mask: int = 0
    sonar: _Periodic = field(default_factory=_Periodic)
    sonar_next_k: int = 0
    sonar_set_delay: float = 0.0
    sonar_latest: list[int] = field(default_factory=lambda: [NO_ECHO] * SONAR_COUNT)
    dio_period: float | None = None
    dio_last_report: float = -math.inf
    dio_last_poll: float = -math.inf
    dio_reported: dict[int, int] = field(default_factory=dict)
    ir: _Periodic = field(default_factory=_Periodic)
    last_motion_cmd: float = -math.inf


class BaseController:
    """One emulated rFLEX base controller (see the module docstring)."""

    def __init__(self, config: BaseConfig | None = None, hardware: Hardware | None = None) -> None:
        self.config = config or BaseConfig()
        self.hardware: Hardware = hardware if hardware is not None else IdealHardware()
        self._now = 0.0
        self._parser = FrameParser(accept_stuffed=True)
        self._tx = Transmitter(self.config.baud, self.config.burst_gap_s)
        self._events: deque[ev.Event] = deque()
        self._tally = _Tally()
        # Messages whose avoid-mode fallback was logged: a position in a 0x1Bxxxx range
        # stays there for thousands of reports, and one line says it (the tally counts).
        self._fallbacks_logged: set[str] = set()
        self._last_rx = -math.inf
        self._hung = False
        self._hung_until: float | None = None
        self._hang_holds_motors = False
        self._noise_in: LineNoise | None = None
        self._noise_out: LineNoise | None = None
        self._noise_totals = [0, 0, 0]  # of noise models already replaced
        self._handlers: dict[str, Callable[[Message], None]] = {
            name: getattr(self, "_on_" + name.lower()) for name in _HANDLED}
        self._s = self._power_on_state()

    # -- the sans-IO interface ------------------------------------------------------------------
    @property
    def now(self) -> float:
        """Seconds of controller time (the sum of the ticks)."""
        return self._now

    def receive_data(self, data: bytes) -> None:
        """Bytes that arrived from the client."""
        self._tally.bytes_received += len(data)
        if self._hung:
            self._tally.hung_bytes_ignored += len(data)
            return
        if self._noise_in is not None:
            data = self._noise_in.apply(data)
        if data:
            self._last_rx = self._now
            self._handle_parse(self._parser.feed(data))

    def events(self) -> list[ev.Event]:
        """What happened since the last call (oldest first)."""
        out = list(self._events)
        self._events.clear()
        return out

    def tick(self, dt: float) -> bytes:
        """Let ``dt`` seconds pass; return the bytes that left the UART meanwhile."""
        if dt < 0 or not math.isfinite(dt):
            raise LocalProtocolError(f"tick({dt}): time must move forward by a finite amount")
        self._now += dt
        now = self._now
        if self._hung and self._hung_until is not None and now >= self._hung_until:
            self.resume()
        if self._hung:
            if self._hang_holds_motors:
                a, b = self._s.axes
                self._drive(a.speed, b.speed, dt)
            else:
                self._drive(0.0, 0.0, dt)
            return b""
        if (self._parser.pending and now - self._last_rx >= self.config.rx_frame_timeout_s):
            self._handle_parse(self._parser.expire())
        self._watchdog(now)
        self._move(dt)
        self._reports(now)
        frames = self._tx.pop_due(now)
        self._tally.frames_sent += len(frames)
        out = b"".join(frames)
        if out:
            if self._noise_out is not None:
                out = self._noise_out.apply(out)
            self._tally.bytes_sent += len(out)
        return out

    def next_deadline(self) -> float | None:
        """Seconds until ``tick`` next has something to do (None: nothing
        scheduled). The host may tick more often; it should not tick later."""
        s = self._s
        times = [self._tx.next_release(), s.odometry.next_due, s.sonar.next_due, s.ir.next_due]
        if self._hung:
            times = [self._hung_until]
        else:
            if s.dio_period is not None:
                times.append(s.dio_last_poll + self.config.bumper_poll_s)
            if self._parser.pending:
                times.append(self._last_rx + self.config.rx_frame_timeout_s)
            if self.config.watchdog_s is not None and self._moving_targets():
                times.append(s.last_motion_cmd + self.config.watchdog_s)
            if any(a.speed != a.target or a.goal is not None for a in s.axes):
                times.append(self._now + 0.01)  # ramping: keep the motors updated
        finite = [t for t in times if t is not None and math.isfinite(t)]
        return max(0.0, min(finite) - self._now) if finite else None

    # -- inspection -----------------------------------------------------------------------------
    @property
    def bytes_received(self) -> int:
        """Bytes the client has sent so far (``counters.bytes_received`` without building
        the whole snapshot: lockstep asks it every cycle)."""
        return self._tally.bytes_received

    @property
    def counters(self) -> Counters:
        p, t = self._parser.stats, self._tally  # (the tally's fields are Counters' too)
        noise = list(self._noise_totals)
        for model in (self._noise_in, self._noise_out):
            if model is not None:
                noise[0] += model.stats.dropped
                noise[1] += model.stats.flipped
                noise[2] += model.stats.inserted
        return Counters(
            frames_ok=p.frames, bad_checksum=p.bad_checksum, framing_errors=p.framing,
            truncated=p.truncated, resyncs=p.resyncs, skipped_bytes=p.skipped_bytes,
            noise_dropped=noise[0], noise_flipped=noise[1], noise_inserted=noise[2],
            **asdict(t))

    def log_counters(self, level: int = logging.INFO) -> None:
        log.log(level, "rFLEX counters: %s", self.counters.asdict())

    @property
    def brake_engaged(self) -> bool:
        return self._s.brake

    @property
    def hung(self) -> bool:
        return self._hung

    def setpoints(self) -> tuple[float, float]:
        """Current (translation, rotation) setpoints in m/s and rad/s."""
        a, b = self._s.axes
        return (a.speed / self.config.trans_units_per_m, b.speed / self.config.rot_units_per_rad)

    def targets(self) -> tuple[float, float]:
        """Commanded (translation, rotation) targets in units/s."""
        a, b = self._s.axes
        return (a.target, b.target)

    @property
    def odometry_period(self) -> float | None:
        return self._s.odometry.period

    @property
    def sonar_running(self) -> bool:
        return self._s.sonar.period is not None

    @property
    def dio_period(self) -> float | None:
        return self._s.dio_period

    def position_units(self) -> tuple[int, int]:
        """The odometry counters the base would report now (before nudging)."""
        trans, rot = self.hardware.odometry()
        o = self._s.origin
        return (_wrap_i32(round((trans - o[0]) * self.config.trans_units_per_m)),
                _wrap_i32(round((rot - o[1]) * self.config.rot_units_per_rad)))

    # -- faults ---------------------------------------------------------------------------------
    def reset(self) -> None:
        """A firmware reset: back to the power-on state; reports stop until asked for."""
        self._s = self._power_on_state()
        self._tx.clear()
        self._parser = FrameParser(accept_stuffed=True, stats=self._parser.stats)
        self._hung = False
        self._tally.resets += 1
        log.info("rFLEX reset")
        self._emit(ev.FirmwareReset())

    def hang(self, duration: float | None = None, *, motors: str = "stop") -> None:
        """Stop answering for ``duration`` s (None: until ``resume()``). The
        motors stop (``motors="stop"``) or keep their setpoints (``"hold"``)."""
        if motors not in ("stop", "hold"):
            raise LocalProtocolError(f"motors={motors!r}: 'stop' or 'hold'")
        self._hung = True
        self._hung_until = None if duration is None else self._now + duration
        self._hang_holds_motors = motors == "hold"
        self._tx.clear()
        if not self._hang_holds_motors:
            for a in self._s.axes:
                a.speed = 0.0
                a.stop()
        log.info("rFLEX hung (%s)", "until resumed" if duration is None else f"{duration} s")
        self._emit(ev.FirmwareHung(duration))

    def resume(self) -> None:
        if not self._hung:
            return
        self._hung = False
        self._hung_until = None
        s, now = self._s, self._now
        for p in (s.odometry, s.sonar, s.ir):
            if p.period is not None:
                p.next_due = now + p.period
        s.last_motion_cmd = now
        log.info("rFLEX resumed")
        self._emit(ev.FirmwareResumed())

    def set_line_noise(self, rate: float, *, seed: int = 0, direction: str = "both",
                       kinds: Iterable[str] = KINDS) -> None:
        """Damage bytes on the line (``direction``: ``in``, ``out`` or ``both``);
        rate 0 turns the noise off."""
        if direction not in ("in", "out", "both"):
            raise LocalProtocolError(f"direction {direction!r}: 'in', 'out' or 'both'")
        for model in (self._noise_in, self._noise_out):
            if model is not None:
                self._noise_totals[0] += model.stats.dropped
                self._noise_totals[1] += model.stats.flipped
                self._noise_totals[2] += model.stats.inserted
        kinds = tuple(kinds)
        on = rate > 0
        self._noise_in = LineNoise(rate, seed, kinds) if on and direction != "out" else None
        self._noise_out = LineNoise(rate, seed + 1, kinds) if on and direction != "in" else None

    # -- internals: input -----------------------------------------------------------------------
    def _power_on_state(self) -> _State:
        return _State(boot=self._now, brake=self.config.brake_at_power_on,
                      axes=(_Axis(accel=self._default_accel(0)),
                            _Axis(accel=self._default_accel(1))),
                      origin=self.hardware.odometry())

    def _default_accel(self, axis: int) -> float:
        c = self.config
        return (c.default_trans_accel * c.trans_units_per_m if axis == 0
                else c.default_rot_accel * c.rot_units_per_rad)

    def _emit(self, event: ev.Event) -> None:
        if len(self._events) >= self.config.event_backlog:
            self._events.popleft()
            self._tally.events_dropped += 1
        self._events.append(event)

    def _handle_parse(self, parsed: list[ParseEvent]) -> None:
        for item in parsed:
            if isinstance(item, Frame):
                self._handle_frame(item)
            elif isinstance(item, BadFrame):
                log.debug("bad frame (%s): %s", item.reason, item.raw.hex(" "))
                self._emit(ev.FrameRejected(item.reason, item.raw))
            elif isinstance(item, Skipped):
                self._emit(ev.GarbageSkipped(item.count))

    def _handle_frame(self, frame: Frame) -> None:
        try:
            msg = decode(frame, Direction.TO_BASE)
        except UnknownMessageError:
            self._tally.unknown_opcodes += 1
            log.debug("unknown opcode: port %d opcode %d len %d", frame.port, frame.opcode,
                      len(frame.data))
            self._emit(ev.UnknownOpcode(frame.port, frame.opcode, len(frame.data)))
            return
        except BadLengthError as e:
            self._tally.bad_length += 1
            log.debug("%s", e)
            self._emit(ev.FrameRejected("bad-length", frame.header() + frame.data))
            return
        self._handlers[msg.name](msg)
        self._emit(ev.MessageReceived(msg))

    # -- internals: handlers (one per client-to-base message of the table) ----------------------
    def _on_sys_status_req(self, msg: Message) -> None:
        volts = self.hardware.battery_voltage() - self.config.voltage_offset
        self._send("SYS_STATUS", {"timestamp": self._timestamp(),
                                  "voltage": max(0, min(0xFFFFFFFF, round(volts * 100))),
                                  "brake": int(self._s.brake)})

    def _ignore(self, msg: Message) -> None:
        self._tally.ignored += 1

    _on_mot_get_system = _on_mot_get_model = _on_mot_get_target = _on_mot_get_mode = _ignore
    _on_sonar_dio_off_mistake = _ignore

    def _on_mot_axis_set_dir(self, msg: Message) -> None:
        axis = msg["axis"]
        if axis > 1:
            self._tally.ignored += 1  # axes 2 and 3 are not wired on a Magellan
            return
        a = self._s.axes[axis]
        if self._s.brake and msg["velocity"]:
            self._tally.braked_commands += 1
            if not self._s.told_braked:  # once per engagement: clients resend at 10 Hz
                self._s.told_braked = True
                self._emit(ev.BrakeHeld(axis, msg["velocity"]))
        a.goal = None
        a.target = msg["velocity"] * (1.0 if msg["direction"] else -1.0)
        a.accel = float(msg["accel"]) or self._default_accel(axis)
        a.torque = msg["torque"]
        self._s.last_motion_cmd = self._now

    def _on_mot_axis_set_pos(self, msg: Message) -> None:
        axis = msg["axis"]
        if axis > 1:
            self._tally.ignored += 1
            return
        a = self._s.axes[axis]
        a.accel = float(msg["accel"]) or self._default_accel(axis)
        a.torque = msg["torque"]
        if msg["velocity"] == 0:
            a.stop()
        else:
            a.goal = float(msg["position"])
            a.goal_speed = float(msg["velocity"])
        self._s.last_motion_cmd = self._now

    def _on_mot_set_defaults(self, msg: Message) -> None:
        for i, a in enumerate(self._s.axes):
            a.stop()
            a.accel = self._default_accel(i)

    def _on_mot_brake_set(self, msg: Message) -> None:
        self._s.brake = True
        self._s.told_braked = False
        for a in self._s.axes:
            a.stop()
            a.speed = 0.0

    def _on_mot_brake_release(self, msg: Message) -> None:
        self._s.brake = False

    def _on_mot_system_report_req(self, msg: Message) -> None:
        s = self._s
        period, mask = msg["period"], msg["mask"] & 0x3
        if period == 0 or mask == 0:
            s.odometry.stop()
            s.odometry_mask = 0
        else:
            s.odometry.start(self._now, max(period / 1e6, self.config.min_report_period_s))
            s.odometry_mask = mask

    def _on_jstk_get_state(self, msg: Message) -> None:
        if self.config.joystick_replies:
            self._send("JSTK_STATE", {"timestamp": self._timestamp(), "x": 0, "y": 0,
                                      "buttons": 0})

    def _on_sonar_run(self, msg: Message) -> None:
        s = self._s
        if msg["mode"] == 0:
            s.sonar.stop()
            return
        slot = max((msg["echo_delay"] + msg["ping_delay"]) / 1e6, MIN_PING_SLOT)
        s.sonar.start(self._now, slot)
        s.sonar_set_delay = msg["set_delay"] / 1e6
        s.sonar_next_k = 0

    def _on_sonar_get_update(self, msg: Message) -> None:
        ranges = self.hardware.sonar(range(SONAR_COUNT))
        for k, r in enumerate(ranges):
            self._s.sonar_latest[k] = self._sonar_raw(r)
        self._send("SONAR_REPORT", {"retval": 0, "timestamp": self._timestamp()},
                   [(SONAR_IDS[k], self._s.sonar_latest[k]) for k in range(SONAR_COUNT)])

    def _on_dio_reports_req(self, msg: Message) -> None:
        s = self._s
        period = msg["period"]
        self._send("DIO_ACK", {"retval": 0, "timestamp": self._timestamp()})
        if period == 0:
            s.dio_period = None
            return
        s.dio_period = max(period / 1e6, self.config.min_report_period_s)
        s.dio_reported = dict.fromkeys(self._bumper_addresses(), 0)
        s.dio_last_report = -math.inf
        s.dio_last_poll = -math.inf

    def _on_dio_get_update(self, msg: Message) -> None:
        states = self._bumper_states(self.hardware.bumpers())
        ts = self._timestamp()
        self._send("DIO_UPDATE_COUNT", {"retval": 0, "timestamp": ts, "count": len(states)})
        for address, state in states.items():
            self._send("DIO_UPDATE", {"timestamp": ts, "address": address, "offset": 0,
                                      "state": state})

    def _on_dio_set(self, msg: Message) -> None:
        self._send("DIO_SET_ACK", {"retval": 0, "timestamp": self._timestamp()})

    def _on_ir_run(self, msg: Message) -> None:
        if msg["mode"] == 0:
            self._s.ir.stop()
        else:
            self._s.ir.start(self._now, IR_PERIOD)

    # -- internals: motion ----------------------------------------------------------------------
    def _moving_targets(self) -> bool:
        return any(a.target != 0.0 or a.goal is not None for a in self._s.axes)

    def _watchdog(self, now: float) -> None:
        wd = self.config.watchdog_s
        s = self._s
        if wd is None or not self._moving_targets() or now - s.last_motion_cmd < wd:
            return
        for a in s.axes:
            a.stop()  # ramp down at the last acceleration
        self._tally.watchdog_stops += 1
        silent = now - s.last_motion_cmd
        log.info("rFLEX watchdog: no motion command for %.2f s, stopping", silent)
        self._emit(ev.WatchdogStopped(silent))

    def _move(self, dt: float) -> None:
        s = self._s
        if s.brake:
            for a in s.axes:
                a.speed = 0.0
        else:
            pos = self.position_units() if any(a.goal is not None for a in s.axes) else (0, 0)
            for i, a in enumerate(s.axes):
                if a.goal is not None:
                    err = a.goal - pos[i]
                    if abs(err) <= max(1.0, abs(a.speed) * dt):
                        a.stop()
                    else:
                        a.target = math.copysign(
                            min(a.goal_speed, math.sqrt(2 * a.accel * abs(err))), err)
                step = a.accel * dt
                a.speed = min(a.target, a.speed + step) if a.target > a.speed \
                    else max(a.target, a.speed - step)
        a, b = s.axes
        self._drive(a.speed, b.speed, dt)

    def _drive(self, trans_ups: float, rot_ups: float, dt: float) -> None:
        c = self.config
        self.hardware.run(trans_ups / c.trans_units_per_m, rot_ups / c.rot_units_per_rad, dt)

    # -- internals: reports ---------------------------------------------------------------------
    def _reports(self, now: float) -> None:
        s = self._s
        if s.odometry.due(now):
            self._odometry_report()
        slots = 0
        while s.sonar.period is not None and s.sonar.next_due <= now and slots < SONAR_COUNT:
            self._sonar_slot()
            slots += 1
        if s.sonar.period is not None and s.sonar.next_due <= now:
            s.sonar.due(now)  # fell a whole sweep behind: skip ahead
        if s.ir.due(now):
            banks = [(bytes(IR_BANK_BYTES),)] * self.config.ir_banks
            self._send("IR_REPORT", {"banks": self.config.ir_banks,
                                     "timestamp": self._timestamp()}, banks)
        if s.dio_period is not None and now - s.dio_last_poll >= self.config.bumper_poll_s:
            s.dio_last_poll = now
            self._dio_changes(now)

    def _odometry_report(self) -> None:
        c, s = self.config, self._s
        positions = self.position_units()
        v, w = self.hardware.velocity()
        velocities = (_clamp_i32(round(v * c.trans_units_per_m)),
                      _clamp_i32(round(w * c.rot_units_per_rad)))
        ts = self._timestamp()
        for axis in (0, 1):
            if s.odometry_mask & (1 << axis):
                a = s.axes[axis]
                self._send("MOT_SYSTEM_REPORT", {
                    "retval": 0, "timestamp": ts, "axis": axis, "position": positions[axis],
                    "velocity": velocities[axis], "accel": min(0xFFFFFFFF, round(a.accel)),
                    "torque": min(0xFFFFFFFF, a.torque)})

    def _sonar_raw(self, metres: float) -> int:
        if not math.isfinite(metres) or metres < 0:
            return NO_ECHO
        return min(MAX_RANGE_RAW, round(metres * self.config.sonar_units_per_m))

    def _sonar_slot(self) -> None:
        s = self._s
        k = s.sonar_next_k
        raw = self._sonar_raw(float(self.hardware.sonar([k])[0]))
        s.sonar_latest[k] = raw
        self._send("SONAR_REPORT", {"retval": 0, "timestamp": self._timestamp()},
                   [(SONAR_IDS[k], raw)], ready=s.sonar.next_due)
        assert s.sonar.period is not None
        s.sonar.next_due += s.sonar.period
        s.sonar_next_k = (k + 1) % SONAR_COUNT
        if s.sonar_next_k == 0:
            s.sonar.next_due += s.sonar_set_delay

    def _bumper_addresses(self) -> list[int]:
        per = 8 if self.config.bumper_style == "bit" else 4
        return [BUMPER_BASE_ADDRESS + i for i in range(BUMPER_COUNT // per)]

    def _bumper_states(self, pressed: Sequence[bool]) -> dict[int, int]:
        per = 8 if self.config.bumper_style == "bit" else 4
        states = dict.fromkeys(self._bumper_addresses(), 0)
        for k, down in enumerate(pressed[:BUMPER_COUNT]):
            if down:
                states[BUMPER_BASE_ADDRESS + k // per] |= 1 << (k % per)
        return states

    def _dio_changes(self, now: float) -> None:
        s = self._s
        assert s.dio_period is not None
        states = self._bumper_states(self.hardware.bumpers())
        changed = [a for a, st in states.items() if s.dio_reported.get(a) != st]
        if not changed or now - s.dio_last_report < s.dio_period:
            return
        ts = self._timestamp()
        for address in changed:
            self._send("DIO_REPORT", {"timestamp": ts, "address": address, "offset": 0,
                                      "state": states[address]})
            s.dio_reported[address] = states[address]
        s.dio_last_report = now

    # -- internals: output ----------------------------------------------------------------------
    def _timestamp(self) -> int:
        return int((self._now - self._s.boot) * 1000) & 0xFFFFFFFF

    def _send(self, name: str, values: Mapping[str, int | bytes],
              items: Sequence[Sequence[int | bytes]] = (), ready: float | None = None) -> None:
        m = spec(name)
        mode = self.config.output_mode
        data, clean = m.pack(values, items, avoid=mode is OutputMode.AVOID)
        if mode is OutputMode.AVOID and not clean:
            mode = OutputMode.STUFF
            data, _ = m.pack(values, items)
            self._tally.avoid_fallbacks += 1
            if name not in self._fallbacks_logged:
                self._fallbacks_logged.add(name)
                log.warning("%s cannot avoid 0x1B in avoid mode (%r); sent stuffed (further "
                            "ones are counted as avoid_fallbacks, not logged)", name, values)
            self._emit(ev.AvoidFallback(name))
        frame = Frame(int(m.port), self._s.seq, m.opcode, data)
        if mode is OutputMode.AVOID:
            frame = Frame(frame.port, choose_seq(frame), frame.opcode, frame.data)
        self._s.seq = next_seq(frame.seq)
        self._tx.send(encode_frame(frame, mode), self._now if ready is None else ready)


def _wrap_i32(v: int) -> int:
    v &= _I32 - 1
    return v - _I32 if v >= 1 << 31 else v


def _clamp_i32(v: int) -> int:
    return max(-(1 << 31), min((1 << 31) - 1, v))


# One handler per client-to-base message of the table (rule 1 of messages.py).
_HANDLED = [m.name for m in TABLE if m.direction is Direction.TO_BASE]
_missing = [n for n in _HANDLED if not hasattr(BaseController, "_on_" + n.lower())]
if _missing:
    raise LocalProtocolError(f"BaseController has no handler for {_missing}")
