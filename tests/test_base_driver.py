"""The robot-side base driver (hivemind.drivers.rflex_base) against the emulated base, over a
real pty.

The first half uses the emulator's ``IdealHardware`` (exact encoders); the
second half puts the base on a robot in the pybullet ``World``. Everything runs
in lockstep (``hil.testing.rflex.Lockstep``) on a ``ManualClock``: no sleeps.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from firmware_emu import events as ev
from firmware_emu.controller import BaseConfig, BaseController
from firmware_emu.hardware import IdealHardware
from firmware_emu.pty_host import PtyHost
from hil.devices.rflex_base import EmulatedBase
from hil.testing.rflex import Lockstep
from hil.world.magellan import MagellanBody
from hil.world.pybullet_world import World
from hil.world.sensors import RING_RADIUS, SonarConfig
from hivemind.drivers.clock import ManualClock
from hivemind.drivers.rflex_base import (
    SONAR_BEARINGS,
    BasePortError,
    BaseSilentError,
    RflexBase,
)
from hivemind.worldfile import load_world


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


# -- on a robot in the pybullet world ---------------------------------------------------------

WORLDS = Path(__file__).resolve().parent.parent / "worlds"


@dataclass
class WorldRig:
    world: World
    base: EmulatedBase
    driver: RflexBase
    ls: Lockstep

    @property
    def body(self) -> MagellanBody:
        return self.world.robot(1)

    def run_until(self, cond: object, limit_s: float = 10.0) -> None:
        t0 = self.ls.now
        while not cond():  # type: ignore[operator]
            assert self.ls.now - t0 < limit_s, "condition not met in time"
            self.ls.step()


@pytest.fixture
def world_rig() -> Iterator[WorldRig]:
    spec = load_world(WORLDS / "nu-3west.toml")
    world = World(spec, 1, seed=7)
    base = EmulatedBase(world, 1)
    clock = ManualClock(world.time)
    driver = RflexBase(base.path, clock=clock)
    try:
        # The long east-west corridor (lynn - brian - pinku), facing west (+x).
        world.teleport(1, 1.5, 0.0, 0.0)
        driver.start()
        ls = Lockstep([base.host], [driver], clock, world=world)
        rig = WorldRig(world, base, driver, ls)
        rig.run_until(lambda: driver.ready)
        yield rig
    finally:
        driver.close()
        base.close()
        world.close()


def _in_start_frame(start: tuple[float, float, float], pose: tuple[float, float, float]
                    ) -> tuple[float, float, float]:
    dx, dy = pose[0] - start[0], pose[1] - start[1]
    c, s = math.cos(start[2]), math.sin(start[2])
    return (c * dx + s * dy, -s * dx + c * dy, math.remainder(pose[2] - start[2], 2 * math.pi))


def test_world_velocity_gives_odometry_within_the_noise_model(world_rig: WorldRig) -> None:
    r = world_rig
    o0 = r.driver.odometry
    start, odo0 = r.body.pose(), r.body.odometry()
    r.driver.set_velocity(0.5, 0.1)
    r.run_until(lambda: math.dist(r.body.pose()[:2], start[:2]) >= 2.0)
    r.driver.stop()
    r.run_until(lambda: r.body.velocity() == (0.0, 0.0))
    r.ls.run(0.3)
    truth = _in_start_frame(start, r.body.pose())
    o = r.driver.odometry
    est = (o.x - o0.x, o.y - o0.y, o.theta - o0.theta)
    # What the wheels counted (the body's noise model) reaches the driver unchanged ...
    trans, rot = r.body.odometry()
    assert est[2] == pytest.approx(rot - odo0[1], abs=2 / 4752.6)
    assert math.hypot(est[0], est[1]) == pytest.approx(trans - odo0[0], rel=0.01)
    # ... and stays within the noise model of the truth: sigma 0.01 m/sqrt(m), 0.01 rad.
    assert math.dist(est[:2], truth[:2]) < 5 * 0.01 * math.sqrt(2.0) + 0.01
    assert abs(est[2] - truth[2]) < 5 * 0.01 * math.sqrt(2.0 + 0.2 * 0.184)
    assert truth[0] > 1.8 and truth[2] > 0.3


def _ray_to_walls(world: World, x: float, y: float, angle: float) -> float:
    """Distance along a ray to the nearest wall face (walls are boxes around their centre
    lines), computed in the plane without pybullet."""
    half = world.spec.wall_thickness / 2
    dx, dy = math.cos(angle), math.sin(angle)
    best = math.inf
    for wall in world.walls:
        (ax, ay), (bx, by) = wall.a, wall.b
        length = math.hypot(bx - ax, by - ay)
        ux, uy = (bx - ax) / length, (by - ay) / length
        nx, ny = -uy, ux
        corners = [(ax - ux * half + nx * sx * half, ay - uy * half + ny * sx * half)
                   for sx in (1, -1)] + [(bx + ux * half + nx * sx * half,
                                          by + uy * half + ny * sx * half) for sx in (-1, 1)]
        for (px, py), (qx, qy) in zip(corners, corners[1:] + corners[:1], strict=True):
            ex, ey = qx - px, qy - py
            den = dx * ey - dy * ex
            if abs(den) < 1e-12:
                continue
            t = ((px - x) * ey - (py - y) * ex) / den
            u = ((px - x) * dy - (py - y) * dx) / den
            if t > 0 and 0 <= u <= 1:
                best = min(best, t)
    return best


def test_world_sonar_matches_ground_truth_distances(world_rig: WorldRig) -> None:
    r = world_rig
    r.world.teleport(1, 2.5, 0.1, 0.3)
    r.ls.run(0.7)  # one full sweep after the move
    x, y, yaw = r.body.pose()
    cfg: SonarConfig = r.world.sonar_config
    scan = r.driver.sonar
    checked = 0
    for k, bearing in enumerate(scan.bearings):
        a = yaw + bearing
        sx, sy = x + RING_RADIUS * math.cos(a), y + RING_RADIUS * math.sin(a)
        truth = min(_ray_to_walls(r.world, sx, sy, a + off) for off in cfg.ray_offsets())
        if truth > cfg.max_range:
            assert math.isnan(scan.ranges[k]), f"sonar {k}: echo from nothing"
        else:
            assert scan.ranges[k] == pytest.approx(truth, abs=4 * cfg.noise_sigma + 0.002), k
            checked += 1
    assert checked >= 8


def test_world_collision_presses_the_front_bumpers(world_rig: WorldRig) -> None:
    r = world_rig
    r.world.teleport(1, 1.0, 0.0, math.pi / 2)  # facing the corridor's side wall, 0.85 m away
    r.driver.set_velocity(0.3, 0.0)
    r.run_until(lambda: any(r.driver.bumpers), 6.0)
    pressed = [k for k, b in enumerate(r.driver.bumpers) if b]
    assert set(pressed) <= {9, 10, 11, 12, 13} and 11 in pressed
    assert r.body.velocity()[0] < 0.05  # the wall stopped it
    r.driver.set_velocity(-0.3, 0.0)
    r.run_until(lambda: not any(r.driver.bumpers), 3.0)


def test_world_watchdog_stops_a_robot_whose_commands_stop(world_rig: WorldRig) -> None:
    r = world_rig
    r.driver.set_velocity(0.4, 0.0)
    r.ls.run(1.0)
    assert r.body.velocity()[0] == pytest.approx(0.4, abs=0.01)
    clients, r.ls.clients = r.ls.clients, []  # the robot's software hangs
    hosts, r.ls.hosts = r.ls.hosts, []
    for _ in range(round(2.0 / r.world.control_dt)):
        r.base.service(r.world.time + r.world.control_dt)
        r.world.step()
    r.ls.clients, r.ls.hosts = clients, hosts
    assert r.base.counters.watchdog_stops == 1
    assert r.body.velocity() == (0.0, 0.0)


def test_world_brake_holds_the_robot(world_rig: WorldRig) -> None:
    r = world_rig
    r.driver.set_brake(True)
    r.ls.run(0.1)
    start = r.body.pose()
    r.driver.set_velocity(0.5, 0.5)
    r.ls.run(1.5)
    assert math.dist(r.body.pose()[:2], start[:2]) < 1e-6
    assert r.body.pose()[2] == pytest.approx(start[2], abs=1e-6)


def test_world_base_reset_is_recovered(world_rig: WorldRig) -> None:
    r = world_rig
    r.driver.set_velocity(0.4, 0.0)
    r.ls.run(1.0)
    x_at_reset = r.driver.odometry.x
    r.base.controller.reset()  # the base stops, forgets everything, reports nothing
    r.run_until(lambda: r.driver.silent, 2.0)
    r.run_until(lambda: not r.driver.silent, 2.0)
    r.ls.run(0.5)
    assert r.body.velocity()[0] == pytest.approx(0.4, abs=0.01)  # driving again
    x0, odo0 = r.driver.odometry.x, r.body.odometry()[0]
    r.ls.run(1.0)
    # Odometry did not jump to the base's new zero, and counts on as before.
    assert x0 > x_at_reset
    assert r.driver.odometry.x - x0 == pytest.approx(r.body.odometry()[0] - odo0, abs=0.01)
