"""The robot-side base driver (hivemind.drivers.base) against the emulated base over a real pty.

The first half uses the emulator's ``IdealHardware`` (exact encoders); the
second half puts the base on a robot in the pybullet ``World``. Everything runs
in lockstep (``hil.testing.rflex.Lockstep``) on a ``ManualClock``: no sleeps.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from dataclasses import dataclass, field

import pytest

from firmware_emu import events as ev
from firmware_emu.controller import BaseConfig, BaseController
from firmware_emu.hardware import IdealHardware
from firmware_emu.pty_host import PtyHost
from hil.testing.rflex import Lockstep
from hivemind.drivers.base import (
    SONAR_BEARINGS,
    BasePortError,
    BaseSilentError,
    RflexBase,
)
from hivemind.drivers.clock import ManualClock


@dataclass
class Rig:
    clock: ManualClock
    hw: IdealHardware
    controller: BaseController
    host: PtyHost
    driver: RflexBase
    ls: Lockstep
    received: list[str] = field(default_factory=list)

    def run_until(self, cond: object, limit_s: float = 10.0) -> float:
        """Step until ``cond()`` holds; returns the simulated seconds it took."""
        t0 = self.ls.now
        while not cond():  # type: ignore[operator]
            assert self.ls.now - t0 < limit_s, "condition not met in time"
            self.ls.step()
        return self.ls.now - t0


@pytest.fixture
def rig() -> Iterator[Rig]:
    clock = ManualClock()
    hw = IdealHardware(voltage=24.5)
    c = BaseController(BaseConfig(), hw)
    received: list[str] = []

    def sink(e: ev.Event) -> None:
        if isinstance(e, ev.MessageReceived):
            received.append(e.message.name)

    host = PtyHost(c, event_sink=sink)
    driver = RflexBase(host.path, clock=clock)
    try:
        driver.start()
        yield Rig(clock, hw, c, host, driver, Lockstep([host], [driver], clock), received)
    finally:
        driver.close()
        host.close()


def test_start_up_sequence_and_first_reports(rig: Rig) -> None:
    rig.run_until(lambda: rig.driver.ready)
    assert rig.received[:8] == [
        "MOT_SYSTEM_REPORT_REQ", "DIO_REPORTS_REQ", "MOT_SET_DEFAULTS", "MOT_BRAKE_RELEASE",
        "MOT_AXIS_SET_DIR", "MOT_AXIS_SET_DIR", "SONAR_RUN", "SYS_STATUS_REQ"]
    rig.run_until(lambda: rig.driver.battery_voltage is not None)
    assert rig.driver.battery_voltage == pytest.approx(24.5)
    assert rig.driver.brake_engaged is False
    assert not rig.controller.brake_engaged and rig.controller.odometry_period == 0.1
    assert rig.controller.sonar_running


def test_velocity_gives_odometry(rig: Rig) -> None:
    rig.run_until(lambda: rig.driver.ready)  # motion before the first report is not counted
    rig.driver.set_velocity(0.5, 0.0)
    rig.run_until(lambda: rig.hw.trans >= 1.0)
    rig.driver.stop()
    rig.run_until(lambda: rig.hw.v == 0.0)
    rig.ls.run(0.3)
    o = rig.driver.odometry
    assert o.x == pytest.approx(rig.hw.trans, abs=1e-4) and abs(o.y) < 1e-6
    rig.driver.set_velocity(0.0, 1.0)
    rig.run_until(lambda: rig.hw.rot >= math.pi / 2)
    rig.driver.stop()
    rig.ls.run(1.0)
    o = rig.driver.odometry
    assert o.theta == pytest.approx(rig.hw.rot, abs=1e-3)
    x1, heading = rig.hw.trans, rig.hw.rot
    rig.driver.set_velocity(0.4, 0.0)  # now drive along (about) +y
    rig.ls.run(1.0)
    rig.driver.stop()
    rig.ls.run(1.0)
    o = rig.driver.odometry
    leg = rig.hw.trans - x1
    assert leg > 0.3
    assert o.x == pytest.approx(x1 + leg * math.cos(heading), abs=1e-3)
    assert o.y == pytest.approx(leg * math.sin(heading), abs=1e-3)
    assert o.v == 0.0 and o.w == 0.0


def test_velocity_is_resent_at_10hz_while_moving_and_not_when_stopped(rig: Rig) -> None:
    rig.run_until(lambda: rig.driver.ready)
    rig.driver.set_velocity(0.3, 0.0)
    before = rig.received.count("MOT_AXIS_SET_DIR")
    rig.ls.run(2.0)
    sent = rig.received.count("MOT_AXIS_SET_DIR") - before
    assert 38 <= sent <= 42  # 2 frames x 10 Hz x 2 s
    assert rig.controller.counters.watchdog_stops == 0
    rig.driver.stop()
    rig.ls.run(0.05)
    before = rig.received.count("MOT_AXIS_SET_DIR")
    rig.ls.run(2.0)
    assert rig.received.count("MOT_AXIS_SET_DIR") == before


def test_watchdog_stops_a_robot_whose_driver_went_quiet(rig: Rig) -> None:
    rig.driver.set_velocity(0.5, 0.0)
    rig.ls.run(1.0)
    assert rig.hw.v == pytest.approx(0.5, rel=1e-4)
    # The robot's software hangs: its driver no longer runs; the base keeps ticking.
    for i in range(300):
        rig.host.service(rig.ls.now + (i + 1) * 0.01)
    assert rig.controller.counters.watchdog_stops == 1
    assert rig.hw.v == 0.0


def test_brake_holds_the_robot(rig: Rig) -> None:
    rig.run_until(lambda: rig.driver.ready)
    rig.driver.set_brake(True)
    rig.driver.set_velocity(0.5, 0.5)
    rig.ls.run(1.0)
    assert rig.hw.trans == 0.0 and rig.hw.rot == 0.0
    rig.driver.request_status()
    rig.ls.run(0.1)
    assert rig.driver.brake_engaged is True
    rig.driver.set_brake(False)
    rig.ls.run(1.0)
    assert rig.hw.trans > 0.1


def test_sonar_ranges_and_bearings(rig: Rig) -> None:
    rig.hw.ranges = [0.3 + 0.1 * k for k in range(16)]
    rig.hw.ranges[7] = math.nan
    rig.run_until(lambda: all(not math.isnan(s) for s in rig.driver.sonar.stamps), 2.0)
    scan = rig.driver.sonar
    for k in range(16):
        if k == 7:
            assert math.isnan(scan.ranges[k])
        else:
            assert scan.ranges[k] == pytest.approx(0.3 + 0.1 * k, abs=1 / 1475)
    assert scan.bearings == SONAR_BEARINGS
    assert math.degrees(scan.bearings[11]) == pytest.approx(0.0)
    rig.driver.set_sonar(False)
    rig.ls.run(0.1)
    assert not rig.controller.sonar_running


def test_bumpers(rig: Rig) -> None:
    rig.run_until(lambda: rig.driver.ready)
    rig.hw.pressed[10] = rig.hw.pressed[11] = True
    rig.ls.run(0.2)
    assert [k for k, b in enumerate(rig.driver.bumpers) if b] == [10, 11]
    rig.hw.pressed[10] = rig.hw.pressed[11] = False
    rig.ls.run(0.2)
    assert not any(rig.driver.bumpers)


def test_base_reset_is_recovered(rig: Rig) -> None:
    rig.driver.set_velocity(0.4, 0.0)
    rig.ls.run(1.5)
    x_before = rig.driver.odometry.x
    rig.controller.reset()  # power-on state: brake on, reports off, counters at 0
    took = rig.run_until(lambda: rig.driver.silent)
    assert took <= 0.7
    rig.run_until(lambda: not rig.driver.silent, 2.0)
    assert rig.driver.stats.recoveries == 1 and rig.driver.stats.rebaselines >= 1
    assert not rig.controller.brake_engaged and rig.controller.sonar_running
    rig.ls.run(1.0)
    # The robot drives on; odometry did not jump back to the base's new zero.
    assert rig.driver.odometry.x > x_before + 0.2
    assert rig.hw.v == pytest.approx(0.4, rel=1e-4)


def test_base_hang_is_noticed_and_survived(rig: Rig) -> None:
    rig.run_until(lambda: rig.driver.ready)
    rig.driver.set_velocity(0.4, 0.0)
    rig.ls.run(1.0)
    rig.controller.hang(1.0)
    rig.run_until(lambda: rig.driver.silent)
    rig.run_until(lambda: not rig.driver.silent, 3.0)
    rig.ls.run(1.0)
    assert rig.hw.v == pytest.approx(0.4, rel=1e-4)
    assert rig.driver.odometry.x == pytest.approx(rig.hw.trans, abs=0.01)


def test_line_noise_is_counted_and_survived(rig: Rig) -> None:
    rig.run_until(lambda: rig.driver.ready)
    rig.controller.set_line_noise(0.002, seed=3, direction="out")
    rig.driver.set_velocity(0.3, 0.0)
    rig.ls.run(5.0)
    s = rig.driver.stats
    assert s.bad_frames + s.resyncs > 0
    assert abs(rig.driver.odometry.x - rig.hw.trans) < 0.1  # lost reports only delay it


def test_absent_port_is_a_clear_error() -> None:
    with pytest.raises(BasePortError, match="/dev/nonexistent-rflex"):
        RflexBase("/dev/nonexistent-rflex").open()


def test_silent_port_is_a_clear_error() -> None:
    master, slave = os.openpty()
    try:
        driver = RflexBase(os.ttyname(slave), clock=ManualClock(), open_timeout_s=0.05)
        with pytest.raises(BaseSilentError, match="no rFLEX odometry report"):
            driver.open()
    finally:
        os.close(slave)
        os.close(master)


def test_loop_url_transport() -> None:
    """pyserial's loop:// hands our commands straight back: the reader parses
    them (as packets it does not use), and the base never answers."""
    driver = RflexBase("loop://", clock=ManualClock(), open_timeout_s=0.02)
    with pytest.raises(BaseSilentError):
        driver.open()
    driver.start()
    driver.update()
    assert driver.stats.other_packets >= 8 and driver.stats.bad_frames == 0
    driver.close()
