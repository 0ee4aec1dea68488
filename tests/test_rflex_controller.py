"""The emulated base controller's state machine (firmware_emu.controller), sans I/O."""

from __future__ import annotations

import logging
import math

import pytest

from firmware_emu import events as ev
from firmware_emu.codec import Frame, FrameParser, OutputMode, encode_frame
from firmware_emu.controller import NO_ECHO, SONAR_IDS, BaseConfig, BaseController
from firmware_emu.errors import LocalProtocolError
from firmware_emu.hardware import IdealHardware
from firmware_emu.messages import Direction, Message, decode, spec

TU = 31271.8  # translation units per metre
RU = 4752.6


class Rig:
    """A controller, a client that sends table messages, and a decoded log of
    what came back with the time each frame left the wire."""

    def __init__(self, **config: object) -> None:
        self.hw = IdealHardware()
        self.c = BaseController(BaseConfig(**config), self.hw)  # type: ignore[arg-type]
        self.parser = FrameParser()
        self.log: list[tuple[float, Message]] = []
        self.rejected: list[object] = []

    def send(self, name: str, **values: int) -> None:
        self.c.receive_data(encode_frame(spec(name).frame(values)))

    def run(self, seconds: float, dt: float = 0.001) -> list[tuple[float, Message]]:
        start = len(self.log)
        for _ in range(round(seconds / dt)):
            out = self.c.tick(dt)
            for f in self.parser.feed(out):
                if isinstance(f, Frame):
                    self.log.append((self.c.now, decode(f, Direction.FROM_BASE)))
                else:
                    self.rejected.append(f)
        return self.log[start:]

    def named(self, name: str, since: int = 0) -> list[tuple[float, Message]]:
        return [(t, m) for t, m in self.log[since:] if m.name == name]

    def drive(self, v_units: int, w_units: int = 0, accel: int = 10 * 31272) -> None:
        for axis, v in ((0, v_units), (1, w_units)):
            self.send("MOT_AXIS_SET_DIR", axis=axis, velocity=abs(v), accel=accel,
                      torque=30000, direction=int(v >= 0))


def test_status_reply_has_voltage_and_brake() -> None:
    r = Rig()
    r.hw.voltage = 24.37
    r.send("SYS_STATUS_REQ")
    (_, m), = r.run(0.01)
    assert m.name == "SYS_STATUS" and m["voltage"] == 2437 and m["brake"] == 1
    r.send("MOT_BRAKE_RELEASE")
    r.send("SYS_STATUS_REQ")
    (_, m), = r.run(0.02)
    assert m["brake"] == 0


def test_odometry_reports_two_frames_per_period_translation_first() -> None:
    r = Rig(brake_at_power_on=False)
    r.send("MOT_SYSTEM_REPORT_REQ", period=100000, mask=3)
    r.drive(31272)  # 1 m/s, reached in 0.1 s at 10 m/s^2
    got = r.run(1.01)
    assert len(got) == 20
    axes = [m["axis"] for _, m in got]
    assert axes == [0, 1] * 10
    times = [t for t, _ in got]
    assert all(abs((b - a) - 0.1) < 0.002 for a, b in zip(times[::2], times[2::2], strict=False))
    assert times[1] - times[0] < 0.004  # back to back: one 34-byte frame is 2.95 ms
    steady = [m for _, m in got[4:-2:2]]  # axis 0, up to speed, before the watchdog at 1 s
    assert all(abs(m["velocity"] - 31272) <= 1 for m in steady)
    steps = [b["position"] - a["position"] for a, b in zip(steady, steady[1:], strict=False)]
    assert all(abs(d - 3127) <= 2 for d in steps)  # 1 m/s x 0.1 s
    r.send("MOT_SYSTEM_REPORT_REQ", period=0, mask=0)
    assert r.run(0.5) == []


def test_report_period_is_clamped() -> None:
    r = Rig()
    r.send("MOT_SYSTEM_REPORT_REQ", period=1, mask=1)  # 1 µs: clamped to 10 ms
    assert 45 <= len(r.run(0.5)) <= 51


def test_brake_engaged_at_power_on_holds_the_robot() -> None:
    r = Rig()
    r.drive(31272)
    r.run(0.5)
    assert r.hw.trans == 0.0 and r.c.brake_engaged
    r.send("MOT_BRAKE_RELEASE")
    r.drive(31272)
    r.run(0.5)
    assert r.hw.trans > 0.3
    r.send("MOT_BRAKE_SET")
    moved = r.hw.trans
    r.drive(31272)
    r.run(0.5)
    assert r.hw.trans == moved and r.c.setpoints() == (0.0, 0.0)


def test_brake_initial_state_is_configurable() -> None:
    r = Rig(brake_at_power_on=False)
    r.drive(31272)
    r.run(0.2)
    assert r.hw.trans > 0.05


def test_velocity_ramps_at_the_commanded_accel_and_direction_sets_sign() -> None:
    r = Rig(brake_at_power_on=False)
    r.drive(-15636, 4753, accel=31272)  # -0.5 m/s at 1 m/s^2; +1 rad/s
    r.run(0.25)
    v, w = r.c.setpoints()
    assert v == pytest.approx(-0.25, abs=0.002)
    assert w == pytest.approx(4753 / RU, abs=0.01)  # rotation accel 10 m/s^2 worth of units
    r.run(0.5)
    assert r.c.setpoints()[0] == pytest.approx(-15636 / TU, abs=1e-9)


def test_watchdog_ramps_to_zero_and_odometry_keeps_flowing() -> None:
    r = Rig(brake_at_power_on=False)
    r.send("MOT_SYSTEM_REPORT_REQ", period=100000, mask=3)
    r.drive(31272, accel=31272)  # 1 m/s at 1 m/s^2
    r.run(0.9)
    assert r.c.counters.watchdog_stops == 0
    r.run(0.2)  # 1.1 s since the command
    assert r.c.counters.watchdog_stops == 1
    assert any(isinstance(e, ev.WatchdogStopped) for e in r.c.events())
    v_at_trip = r.c.setpoints()[0]
    assert 0.8 < v_at_trip < 1.0  # ramping down at 1 m/s^2, not stopped dead
    reports = r.run(2.0)
    assert r.c.setpoints() == (0.0, 0.0)
    assert len(reports) == 40  # odometry keeps flowing
    assert r.c.counters.watchdog_stops == 1


def test_commands_every_100ms_keep_the_watchdog_quiet() -> None:
    r = Rig(brake_at_power_on=False)
    for _ in range(30):
        r.drive(31272)
        r.run(0.1)
    assert r.c.counters.watchdog_stops == 0 and r.c.setpoints()[0] > 0.99


def test_set_defaults_and_position_move() -> None:
    r = Rig(brake_at_power_on=False)
    r.send("MOT_AXIS_SET_POS", axis=0, velocity=31272, accel=31272, torque=30000,
           position=15636)  # to 0.5 m
    r.run(3.0)
    assert r.hw.trans == pytest.approx(0.5, abs=0.002) and r.c.setpoints() == (0.0, 0.0)
    r.send("MOT_AXIS_SET_POS", axis=0, velocity=0, accel=0, torque=0, position=0)  # "reset"
    r.drive(31272)
    r.run(0.2)
    r.send("MOT_SET_DEFAULTS")
    r.run(2.0)
    assert r.c.setpoints() == (0.0, 0.0)


def test_sonar_one_report_per_ping_slot_in_magellan_order() -> None:
    r = Rig()
    r.hw.ranges = [1.0 + 0.1 * k for k in range(16)]
    r.hw.ranges[3] = math.nan
    r.send("SONAR_RUN", echo_delay=30000, ping_delay=1250, set_delay=0, mode=2)
    got = r.run(1.002)
    assert len(got) == 32
    ids = [m.items[0][0] for _, m in got]
    assert ids == list(SONAR_IDS) * 2
    assert ids[:16] == [0, 1, 2, 3, 4, 5, 6, 7, 16, 17, 18, 19, 20, 21, 22, 23]
    ranges = [m.items[0][1] for _, m in got[:16]]
    assert ranges[3] == NO_ECHO
    assert ranges[0] == round(1.0 * 1475) and ranges[15] == round(2.5 * 1475)
    times = [t for t, _ in got]
    assert all(abs((b - a) - 0.03125) < 0.0015 for a, b in zip(times, times[1:], strict=False))
    r.send("SONAR_RUN", echo_delay=0, ping_delay=0, set_delay=0, mode=0)
    r.run(0.05)
    assert r.run(0.5) == []


def test_sonar_get_update_and_the_mistaken_dio_off() -> None:
    r = Rig()
    r.send("SONAR_GET_UPDATE", arg=1)
    (_, m), = r.run(0.02)
    assert len(m.items) == 16 and all(rng == NO_ECHO for _, rng in m.items)
    # CARMEN/RHD "digital I/O off" arrives on the sonar port: accepted and ignored.
    r.c.receive_data(encode_frame(Frame(4, 4, 0, bytes(4))))
    r.run(0.1)
    c = r.c.counters
    assert c.ignored == 1 and c.unknown_opcodes == 0 and c.bad_frames == 0


@pytest.mark.parametrize("style", ["bit", "addr"])
def test_bumper_reports_on_change(style: str) -> None:
    r = Rig(bumper_style=style)
    r.send("DIO_REPORTS_REQ", period=100000)
    (_, ack), = r.run(0.05)
    assert ack.name == "DIO_ACK"
    r.hw.pressed[11] = True  # front
    r.hw.pressed[12] = True
    got = r.run(0.05)
    reports = [(m["address"], m["offset"], m["state"]) for _, m in got if m.name == "DIO_REPORT"]
    if style == "bit":
        assert reports == [(0x41, 0, 0b11000)]  # bumpers 8 + 3 and 8 + 4
    else:
        assert reports == [(0x42, 0, 0b1000), (0x43, 0, 0b0001)]  # panels of four
    assert r.run(1.0) == []  # no change, no report
    r.hw.pressed[11] = r.hw.pressed[12] = False
    got = r.run(0.2)
    assert got and all(m["state"] == 0 for _, m in got)  # release clears


def test_dio_get_update_and_set() -> None:
    r = Rig()
    r.hw.pressed[0] = True
    r.send("DIO_GET_UPDATE", arg=1)
    r.send("DIO_SET", address=0x10, offset=0, state=1, mask=1)
    names = [m.name for _, m in r.run(0.05)]
    assert names == ["DIO_UPDATE_COUNT", "DIO_UPDATE", "DIO_UPDATE", "DIO_SET_ACK"]
    assert r.named("DIO_UPDATE")[0][1]["state"] == 1


def test_ir_and_joystick() -> None:
    r = Rig()
    r.send("IR_RUN", p0=0, p1=70, p2=10, p3=20, p4=150, mode=2)
    got = r.run(0.51)
    assert len(got) == 5 and all(m.name == "IR_REPORT" and len(m.items) == 2 for _, m in got)
    r.send("IR_RUN", p0=0, p1=0, p2=0, p3=0, p4=0, mode=0)
    r.send("JSTK_GET_STATE")
    assert r.run(0.3) == []  # a Magellan has no joystick: silent
    r = Rig(joystick_replies=True)
    r.send("JSTK_GET_STATE")
    (_, m), = r.run(0.02)
    assert m.name == "JSTK_STATE" and m["buttons"] == 0


def test_unknown_opcodes_and_bad_lengths_are_counted_and_ignored() -> None:
    r = Rig()
    r.c.receive_data(encode_frame(Frame(2, 0, 99, b"")) + encode_frame(Frame(7, 0, 1, b""))
                     + encode_frame(Frame(2, 0, 7, b"\x00")))
    r.send("SYS_STATUS_REQ")
    assert [m.name for _, m in r.run(0.02)] == ["SYS_STATUS"]
    c = r.c.counters
    assert c.unknown_opcodes == 2 and c.bad_length == 1 and c.frames_ok == 4
    kinds = [type(e) for e in r.c.events()]
    assert kinds.count(ev.UnknownOpcode) == 2 and ev.FrameRejected in kinds


def test_wire_pacing_byte_rate_and_gaps_between_bursts() -> None:
    r = Rig()
    r.send("MOT_SYSTEM_REPORT_REQ", period=100000, mask=3)
    r.send("SONAR_RUN", echo_delay=30000, ping_delay=1250, set_delay=0, mode=2)
    log: list[tuple[float, int]] = []
    for _ in range(20000):  # 2 s in 0.1 ms ticks
        out = r.c.tick(0.0001)
        for f in r.parser.feed(out):
            assert isinstance(f, Frame)
            log.append((r.c.now, len(f.data) + 9))
    byte = 10 / 115200
    bursts: list[list[tuple[float, int]]] = [[log[0]]]
    for (t0, _), (t1, n1) in zip(log, log[1:], strict=False):
        if t1 - t0 <= n1 * byte + 0.00015:
            bursts[-1].append((t1, n1))
        else:
            # (times are tick ends: 0.1 ms of slack)
            assert t1 - t0 - n1 * byte >= 0.010 - 0.00011, "bursts must be >= 10 ms apart"
            bursts.append([(t1, n1)])
    assert any(len(b) >= 2 for b in bursts)  # the odometry pair
    total = sum(n for _, n in log)
    assert r.c.counters.bytes_sent == total


def test_reset_returns_to_power_on_and_reports_stop() -> None:
    r = Rig(brake_at_power_on=False)
    r.send("MOT_SYSTEM_REPORT_REQ", period=100000, mask=3)
    r.send("SONAR_RUN", echo_delay=30000, ping_delay=1250, set_delay=0, mode=2)
    r.drive(31272)
    r.run(1.0)
    assert r.c.position_units()[0] > 10000
    r.c.reset()
    assert [type(e) for e in r.c.events()][-1] is ev.FirmwareReset
    assert r.run(0.5) == []  # reports stop until requested again
    assert r.c.brake_engaged is False and r.c.position_units() == (0, 0)
    r.send("MOT_SYSTEM_REPORT_REQ", period=100000, mask=3)
    first = r.run(0.2)[0][1]
    assert first["position"] == 0 and 600 <= first["timestamp"] < 700  # ms since the reset
    assert r.c.counters.resets == 1


def test_hang_stops_answering_until_resumed() -> None:
    r = Rig(brake_at_power_on=False)
    r.send("MOT_SYSTEM_REPORT_REQ", period=100000, mask=3)
    r.drive(31272)
    r.run(0.3)
    r.c.hang(0.5)
    r.send("SYS_STATUS_REQ")
    assert r.run(0.45) == []
    assert r.c.hung and r.c.setpoints() == (0.0, 0.0)
    assert r.c.counters.hung_bytes_ignored > 0
    got = r.run(0.3)
    assert not r.c.hung and got  # reports resume; the status request was never heard
    assert not r.named("SYS_STATUS")
    r.c.hang(motors="hold")
    with pytest.raises(LocalProtocolError):
        r.c.hang(motors="coast")


def test_line_noise_is_seeded_and_counted() -> None:
    def noisy_run(seed: int) -> tuple[dict[str, int], int]:
        r = Rig()
        r.c.set_line_noise(0.01, seed=seed)
        r.send("MOT_SYSTEM_REPORT_REQ", period=20000, mask=3)
        for _ in range(200):
            r.send("SYS_STATUS_REQ")
            r.run(0.01)
        return r.c.counters.asdict(), len(r.log)

    (a, na), (b, nb) = noisy_run(7), noisy_run(7)
    assert (a, na) == (b, nb)
    assert a["noise_dropped"] + a["noise_flipped"] + a["noise_inserted"] > 0
    assert a["bad_checksum"] + a["framing_errors"] + a["truncated"] + a["resyncs"] > 0


def test_tick_rejects_time_running_backwards() -> None:
    with pytest.raises(LocalProtocolError):
        BaseController().tick(-0.1)


def test_avoid_mode_falls_back_to_stuffing_when_a_high_byte_is_1b() -> None:
    r = Rig(brake_at_power_on=False)
    r.hw.trans = 0x001B8000 / TU  # the position counter's second byte is 0x1B
    r.c.reset()
    r.hw.trans += 0x001B8000 / TU
    r.send("MOT_SYSTEM_REPORT_REQ", period=100000, mask=1)
    (_, m), = r.run(0.11)
    assert m["position"] == 0x001B8000
    c = r.c.counters
    assert c.avoid_fallbacks == 1
    assert any(isinstance(e, ev.AvoidFallback) for e in r.c.events())


def test_a_run_of_fallbacks_is_logged_once_and_counted_in_full(
    caplog: pytest.LogCaptureFixture,
) -> None:
    r = Rig(brake_at_power_on=False)
    r.hw.trans = 0x001B8000 / TU
    r.c.reset()
    r.hw.trans += 0x001B8000 / TU  # and it stays in the 0x1Bxxxx range while reports go out
    r.send("MOT_SYSTEM_REPORT_REQ", period=100000, mask=1)
    with caplog.at_level(logging.WARNING, logger="firmware_emu.controller"):
        reports = r.run(0.45)
    assert len(reports) >= 4
    assert r.c.counters.avoid_fallbacks == len(reports)
    lines = [rec for rec in caplog.records if "cannot avoid 0x1B" in rec.getMessage()]
    assert len(lines) == 1


def test_modes_differ_only_in_escaping() -> None:
    outs = {}
    for mode in OutputMode:
        r = Rig(output_mode=mode, brake_at_power_on=False)
        r.hw.voltage = 0x1B1B / 100
        r.send("SYS_STATUS_REQ")
        (_, m), = r.run(0.02)
        outs[mode] = m["voltage"]
    assert outs[OutputMode.RAW] == outs[OutputMode.STUFF] == 0x1B1B
    assert abs(outs[OutputMode.AVOID] - 0x1B1B) <= 128 and outs[OutputMode.AVOID] != 0x1B1B


def player_stock_start_up(r: Rig, units_per_m: float) -> None:
    """What Player's rflex driver does with its stock magellan.cfg (spec section 8): reports
    on, set-defaults, then one velocity command, 0.3 m/s in its own units; no brake release
    (it waits for a motor-power request), no resend until a new command."""
    r.send("MOT_SYSTEM_REPORT_REQ", period=100000, mask=3)
    r.send("MOT_SET_DEFAULTS")
    r.drive(round(0.3 * units_per_m), accel=round(1.0 * units_per_m))


def test_the_player_profile_is_what_players_stock_config_expects() -> None:
    from firmware_emu.profiles import PROFILES

    r = Rig(**PROFILES["player"].settings)
    player_stock_start_up(r, 31387.0)  # magellan.cfg's odo_distance_conversion
    reports = r.run(3.0)
    assert r.hw.v == pytest.approx(0.3, abs=1e-4)  # its units are the base's: still cruising
    assert r.c.counters.watchdog_stops == 0
    trans = [m for _, m in reports if m.name == "MOT_SYSTEM_REPORT" and m["axis"] == 0]
    assert trans[-1]["velocity"] / 31387.0 == pytest.approx(0.3, abs=1e-3)  # Player reads
    step = (trans[-1]["position"] - trans[-2]["position"]) / 31387.0  # 0.3 m/s: 3 cm a report
    assert step == pytest.approx(0.03, abs=1e-3)


def test_the_default_base_stops_players_stock_start_up() -> None:
    """The same client against the Magellan Pro's own settings: the brake holds it, and with
    the brake released the 1 s watchdog stops its single command (what docs/rflex.md warns of)."""
    held = Rig()
    player_stock_start_up(held, 31387.0)
    held.run(3.0)
    assert held.hw.trans == 0.0 and held.c.counters.braked_commands == 1
    said = [e for e in held.c.events() if isinstance(e, ev.BrakeHeld)]
    assert said == [ev.BrakeHeld(0, round(0.3 * 31387.0))]  # why it does not move, once
    released = Rig(brake_at_power_on=False)
    player_stock_start_up(released, 31387.0)
    released.run(3.0)
    assert released.c.counters.watchdog_stops == 1 and released.hw.v == 0.0
