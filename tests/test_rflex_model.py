"""A stateful hypothesis test: the base controller against a plain model of the spec."""

from __future__ import annotations

import math

from hypothesis import settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, rule

from firmware_emu.codec import Frame, FrameParser, encode_frame
from firmware_emu.controller import BaseConfig, BaseController
from firmware_emu.hardware import IdealHardware
from firmware_emu.messages import Direction, decode, spec

WATCHDOG = 1.0
GRACE = 0.05  # output queued before a change may still leave the wire after it


class Model:
    """What the spec says the base's state is, with nothing but dicts and floats."""

    def __init__(self) -> None:
        self.now = 0.0
        self.brake = True
        self.targets = [0.0, 0.0]
        self.last_motion = -math.inf
        self.odometry_on_since: float | None = None
        self.odometry_off_at = -math.inf
        self.sonar_on_since: float | None = None
        self.sonar_off_at = -math.inf
        self.status_brakes: list[int] = []  # brake flag each pending status reply must carry
        self.frames_ok = 0
        self.unknown = 0
        self.bad_checksum = 0
        self.resyncs = 0
        self.watchdog_stops = 0


class ControllerVsModel(RuleBasedStateMachine):
    def __init__(self) -> None:
        super().__init__()
        self.hw = IdealHardware()
        self.c = BaseController(BaseConfig(watchdog_s=WATCHDOG), self.hw)
        self.m = Model()
        self.parser = FrameParser()

    def _send(self, name: str, **values: int) -> None:
        self.c.receive_data(encode_frame(spec(name).frame(values)))
        self.m.frames_ok += 1

    @rule(axis=st.integers(0, 1), velocity=st.integers(0, 60000), forward=st.booleans())
    def velocity(self, axis: int, velocity: int, forward: bool) -> None:
        self._send("MOT_AXIS_SET_DIR", axis=axis, velocity=velocity, accel=200000,
                   torque=30000, direction=int(forward))
        self.m.targets[axis] = velocity * (1.0 if forward else -1.0)
        self.m.last_motion = self.m.now

    @rule()
    def brake_set(self) -> None:
        self._send("MOT_BRAKE_SET")
        self.m.brake = True
        self.m.targets = [0.0, 0.0]

    @rule()
    def brake_release(self) -> None:
        self._send("MOT_BRAKE_RELEASE")
        self.m.brake = False

    @rule()
    def set_defaults(self) -> None:
        self._send("MOT_SET_DEFAULTS")
        self.m.targets = [0.0, 0.0]

    @rule(period=st.sampled_from([0, 20000, 50000, 100000]), mask=st.sampled_from([0, 3]))
    def odometry(self, period: int, mask: int) -> None:
        self._send("MOT_SYSTEM_REPORT_REQ", period=period, mask=mask)
        on = period > 0 and mask > 0
        if on and self.m.odometry_on_since is None:
            self.m.odometry_on_since = self.m.now
        if not on and self.m.odometry_on_since is not None:
            self.m.odometry_on_since = None
            self.m.odometry_off_at = self.m.now

    @rule(on=st.booleans())
    def sonar(self, on: bool) -> None:
        self._send("SONAR_RUN", echo_delay=30000 if on else 0, ping_delay=1250 if on else 0,
                   set_delay=0, mode=2 if on else 0)
        if on and self.m.sonar_on_since is None:
            self.m.sonar_on_since = self.m.now
        if not on and self.m.sonar_on_since is not None:
            self.m.sonar_on_since = None
            self.m.sonar_off_at = self.m.now

    @rule()
    def status(self) -> None:
        self._send("SYS_STATUS_REQ")
        self.m.status_brakes.append(int(self.m.brake))

    @rule(opcode=st.sampled_from([3, 4, 5, 6, 65, 80, 99]))
    def unknown_opcode(self, opcode: int) -> None:
        self.c.receive_data(encode_frame(Frame(2, 0, opcode, b"\x00\x01")))
        self.m.frames_ok += 1
        self.m.unknown += 1

    @rule()
    def bad_checksum(self) -> None:
        wire = bytearray(encode_frame(spec("SYS_STATUS_REQ").frame()))
        wire[-3] ^= 0x55
        self.c.receive_data(bytes(wire))
        self.m.bad_checksum += 1
        self.m.resyncs += 1  # the bytes after the rejected STX are skipped

    @rule(junk=st.binary(min_size=1, max_size=40).filter(lambda b: 0x1B not in b))
    def garbage(self, junk: bytes) -> None:
        self.c.receive_data(junk)
        self.m.resyncs += 1

    @rule(dt=st.floats(0.001, 0.3))
    def tick(self, dt: float) -> None:
        m = self.m
        m.now += dt
        out = self.c.tick(dt)
        if any(m.targets) and m.now - m.last_motion >= WATCHDOG:
            m.targets = [0.0, 0.0]
            m.watchdog_stops += 1
        for f in self.parser.feed(out):
            assert isinstance(f, Frame), f
            msg = decode(f, Direction.FROM_BASE)
            if msg.name == "MOT_SYSTEM_REPORT":
                assert m.odometry_on_since is not None or m.now - m.odometry_off_at < GRACE + dt
            elif msg.name == "SONAR_REPORT":
                assert m.sonar_on_since is not None or m.now - m.sonar_off_at < GRACE + dt
            elif msg.name == "SYS_STATUS":
                assert m.status_brakes, "a status reply nobody asked for"
                assert msg["brake"] == m.status_brakes.pop(0)
            else:
                raise AssertionError(f"unexpected {msg}")

    @invariant()
    def counters_match(self) -> None:
        c = self.c.counters
        m = self.m
        assert (c.frames_ok, c.unknown_opcodes, c.bad_checksum, c.resyncs, c.watchdog_stops) == \
            (m.frames_ok, m.unknown, m.bad_checksum, m.resyncs, m.watchdog_stops)
        assert c.framing_errors == c.truncated == c.bad_length == 0

    @invariant()
    def motion_matches(self) -> None:
        assert self.c.brake_engaged == self.m.brake
        assert list(self.c.targets()) == self.m.targets
        if self.m.brake:
            assert self.c.setpoints() == (0.0, 0.0)

    def teardown(self) -> None:
        self.tick(0.1)  # replies queued behind the pacing leave within one tick of 0.1 s
        assert self.m.status_brakes == []


ControllerVsModel.TestCase.settings = settings(max_examples=60, stateful_step_count=40,
                                               deadline=None)
test_controller_against_model = ControllerVsModel.TestCase
