"""The testbed: a world, its devices, and the robot processes that use them.

Theory of operation. One process (this one) owns everything physical: the
pybullet ``World``, an emulated rFLEX base per robot on a pty, a camera stream
per robot (shared memory, and MJPEG on 127.0.0.1), the radio relay and the
clock. Each robot is a supervised child process given its devices by URL.

One loop drives it all, a control step (1/60 s of sim time) at a time:

1. serve I/O: clock requests, pty input (velocity commands reach the bases);
2. in lockstep, wait until every live robot sleeps past the step (a robot that
   overruns the wall-clock grace is no longer waited for); in real time, wait
   for the wall clock (sim time = speed x wall time);
3. step the world; fire sonar; render the cameras that are due (10 Hz) and
   publish them; tick the bases, whose reports go out on the ptys;
4. publish the new sim time, which wakes the robots whose time has come.

Ending a run -- by its duration, Ctrl-C, SIGTERM, or an error -- stops the
children (TERM, grace, KILL) and closes every pty, socket and segment.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import logging
import math
import os
import signal
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from hil.devices.camera_stream import FramePublisher, MjpegServer
from hil.devices.radio import RadioMedium, RadioRelay
from hil.devices.rflex_base import EmulatedBase
from hil.devices.sim_clock import SimClockServer
from hil.run.broadcasts import Reports, TeamListener
from hil.run.cameras import Cameras
from hil.run.control_socket import ControlServer
from hil.run.faults import Faults, Image
from hil.run.judges import Judge, SurvivalJudge, TownCrierJudge, Verdict, judge_for
from hil.run.placement import place
from hil.run.record import INTRUDER_BODY, RunRecord
from hil.run.render_workers import RenderWorkers, Setup, default_render_workers
from hil.run.robot_events import RobotEvents
from hil.run.run_dir import RunDir, sweep_cut_off
from hil.run.scenario import Scenario
from hil.run.serial_sync import SerialSync
from hil.run.supervisor import Child, ChildFailed, Supervisor
from hil.run.team_programs import TeamPrograms, team_slots
from hil.world.geometry import start_pose
from hil.world.intruder import Intruder
from hil.world.pybullet_world import World
from hil.world.sensors import CameraConfig
from hil.world.shipped import DEFAULT_WORLD, shipped
from hivemind.peer.catalog import landmark_slots
from hivemind.peer.incarnation import STATE_ENV
from hivemind.perception import DEFAULT_FLOOR, learn_floor
from hivemind.worldfile import WorldSpec, load_world

log = logging.getLogger(__name__)

BOOT_WAIT_S = 30.0  # wall seconds lockstep holds the world for a (re)booting robot
AFTER_VERDICT_S = 2.0  # sim seconds a run goes on once the judge is satisfied (logs, record)


class LiveView(Protocol):
    """A live picture of the run (``hil.view.meshcat_viewer.Viewer`` is one): drawn once,
    updated at the camera rate, told what robots say."""

    @property
    def url(self) -> str: ...

    def draw(self, world: World) -> None: ...

    def update(self, world: World) -> None: ...

    def say(self, robot_id: int, text: str, now: float) -> None: ...

    def set_mode(self, robot_id: int, mode: str | None) -> None: ...

    def close(self) -> None: ...


@dataclass
class RunConfig:
    world: str = field(default_factory=lambda: shipped(DEFAULT_WORLD))
    robots: int = 2
    speed: float | None = 1.0  # sim seconds per wall second; None = as fast as possible
    duration: float | None = 60.0  # sim seconds; None = until stopped
    seed: int = 0
    camera: CameraConfig | None = field(default_factory=CameraConfig)  # None: no cameras
    viewer: Callable[[], LiveView] | None = None  # makes the live view (hil run --viewer)
    runs_root: Path | None = None
    robot_command: list[str] = field(default_factory=lambda: [sys.executable, "-m",
                                                               "hivemind.cli", "robot"])
    robot_args: list[str] = field(default_factory=list)
    grace: float = 2.0  # wall seconds lockstep waits for a robot that does not sleep
    progress: Callable[[str], None] | None = None
    console: bool = True  # run the team's console (peer 0) with its status page
    period: float = 1.0  # team broadcast period (s), robots and console
    dead_timeout: float = 10.0  # a silent teammate is dead after this (s)
    cruise: float = 1.0  # the robots' top speed down a corridor (m/s)
    scenario: Scenario | None = None  # sets world, robots, duration, seed, faults, judge
    record: bool = True  # write RUN/record.sqlite
    # Camera frames drawn by this many worker processes (0: here; None: one a core, at most
    # one a camera, none on one core: hil.run.render_workers.default_render_workers).
    render_workers: int | None = None

    @classmethod
    def from_scenario(cls, scenario: Scenario, **overrides: Any) -> RunConfig:
        base: dict[str, Any] = {"world": scenario.world, "robots": scenario.robots,
                                "duration": scenario.duration, "seed": scenario.seed,
                                "speed": scenario.speed, "scenario": scenario}
        base.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**base)

    @property
    def lockstep(self) -> bool:
        # Real time is what hardware gives; any other speed runs in lockstep so that
        # results do not depend on the machine's load.
        return self.speed is None or self.speed != 1.0


class Testbed:
    __test__ = False  # not a pytest test class, whatever its name
    def __init__(self, config: RunConfig) -> None:
        self.config = config
        self.spec = load_world(config.world)
        if config.scenario is not None:
            scenario, self.spec = place(config.scenario, self.spec)
            self.config = config = dataclasses.replace(config, scenario=scenario)
            if not scenario.objects:
                self.spec = dataclasses.replace(self.spec, objects=[])
        cut_off = sweep_cut_off(config.runs_root)  # runs whose testbed was killed outright
        self.run_dir = RunDir.create(self.spec.name, config.runs_root)
        self._file_log = _log_to(self.run_dir.logs / "testbed.log")
        for run in cut_off:
            log.warning("%s was cut off (its testbed was killed): tidied, see cut_off.json",
                        run.path)
        self.world: World | None = None
        self.clock: SimClockServer | None = None
        self.publishers: dict[int, FramePublisher] = {}
        self.cameras: Cameras | None = None
        self.serial: SerialSync | None = None  # lockstep on the serial lines
        self.mjpeg: MjpegServer | None = None
        self.bases: dict[int, EmulatedBase] = {}
        self.relay: RadioRelay | None = None
        self.viewer: LiveView | None = None
        self.control: ControlServer | None = None
        # Robots keep what survives their reboots (the incarnation counter) in the run.
        self.supervisor = Supervisor(self.run_dir.logs, env={
            **os.environ, STATE_ENV: str(self.run_dir.path / "state")})
        self.deaths: list[dict[str, Any]] = []
        self.started_wall = 0.0
        self.time_offset = 0.0  # sim time when the wall-clock pacing (re)started
        self.frame_every = 1
        self.contact_s: dict[int, float] = {}
        self.camera_filters: dict[int, Callable[[Image], Image]] = {}  # camera faults
        self.events: list[dict[str, Any]] = []  # deaths, faults, notes: the run's timeline
        self.faults = Faults(self, self.config.duration)
        self.intruder: Intruder | None = None
        # What the robots broadcast, decoded as a teammate would (``_start_radio``): the
        # judges' evidence of what a robot's software reported.
        self.reports = Reports()
        self.robot_config: Path | None = None  # RUN/robot.toml, derived from the floor
        self.judge: Judge | None = None
        self.record: RunRecord | None = None
        self._stop_requested = False
        self.stopped_by: str | None = None  # "SIGTERM", "SIGINT": who ended the run early
        self._closed = False
        self.robot_events = RobotEvents(self.run_dir.logs, said=self._robot_said,
                                        mode=self._robot_mode)
        self._booting: dict[int, float] = {}  # robot id -> wall deadline to connect by

    # -- start-up ----------------------------------------------------------------------------
    def start(self) -> Testbed:
        cfg = self.config
        try:
            self.run_dir.mark_live()
            camera = cfg.camera or CameraConfig()
            self.world = World(self.spec, cfg.robots, seed=cfg.seed, camera=camera,
                               control_hz=camera.control_hz())
            self.frame_every = self.world.control_hz // camera.fps
            if self.world.renderer_problem is not None:
                self._say(f"--renderer {camera.renderer}: {self.world.renderer_problem}; the "
                          "cameras are drawn with TinyRenderer")
            elif cfg.camera is not None and camera.renderer != "tiny":
                self._say(f"camera frames drawn with {self.world.renderer}")
            if cfg.record:
                self.record = RunRecord(self.run_dir.path / "record.sqlite")
                self.record.meta(world=self.spec.source, seed=cfg.seed, speed=cfg.speed,
                                 robots=[r.robot_id for r in self.world.robots],
                                 scenario=cfg.scenario.source if cfg.scenario else None)
            self._set_up_scenario()
            self.clock = SimClockServer(self.run_dir.clock_socket, speed=cfg.speed or 0.0,
                                        lockstep=cfg.lockstep, grace=cfg.grace,
                                        name=f"hil-{os.getpid()}-clock")
            self._derive_robot_config()
            self._start_cameras()
            self._start_radio()
            self._start_bases()
            self.run_dir.write_devices(self.devices())
            self._start_control()
            if cfg.viewer is not None:
                self.viewer = cfg.viewer()
                self.viewer.draw(self.world)
                self._say(f"viewer: {self.viewer.url}")
            self._start_robots([r.robot_id for r in self.world.robots])
            self.run_dir.write_devices(self.devices())  # now with the console's page
            if self.console_page:
                self._say(f"console status page: {self.console_page}")
        except BaseException:
            self.close()
            raise
        return self

    def _set_up_scenario(self) -> None:
        scenario, world = self.config.scenario, self.world
        if scenario is None or world is None:
            return
        if scenario.intruder is not None:
            self.intruder = Intruder(world, self.spec, scenario.intruder)
            world.agents.append(self.intruder)
        self.judge = judge_for(scenario.task, self.spec, colour=scenario.colour,
                               converge_m=scenario.converge_m, intruder=self.intruder,
                               alive=self._alive_robots, reports=self.reports,
                               within=scenario.within) or SurvivalJudge(
            [r.robot_id for r in world.robots], self._alive_robots, self.deaths, self.faults.log)
        for fault in scenario.faults:
            if self.config.duration is not None and fault.get("at", 0.0) > self.config.duration:
                self.note(f"fault {fault['do']} at t={fault['at']:g} s skipped: this run "
                          f"ends at {self.config.duration:g} s", "fault_skipped", fault=fault)
                continue
            self.faults.apply(fault)
        for command in scenario.commands:
            self.faults.at(command.at, functools.partial(self.console_command, command.text),
                           "command")

    def _alive_robots(self) -> set[int]:
        """Robots whose program is up: running, and past its READY line (a rebooting robot's
        camera sees, but nobody is looking through it yet)."""
        return {int(name[5:]) for name, c in self.supervisor.children.items()
                if name.startswith("robot") and c.alive and self._ready(c)}

    def _ready(self, child: Child) -> bool:
        try:
            return bool(child.ready_line) or self.supervisor.check_ready(child)
        except ChildFailed:
            return False  # it died in between: the loop reports the death

    def console_command(self, text: str) -> None:
        """Type a line at the team's console (its standard input)."""
        console = self.supervisor.children.get("console")
        delivered = console is not None and console.send_line(text)
        self.note(f"console: > {text}" + ("" if delivered else "  (no console to take it)"),
                  "command", delivered=delivered)

    def _derive_robot_config(self) -> None:
        """The robot configuration a deployment on this floor would be given: its floor as
        the camera sees it, measured as a robot measures it (``learn_floor``) on a view of
        bare floor (looking down at a corridor away from walls and balls), in
        ``RUN/robot.toml``. Only when the floor is not the one robots are configured for by
        default, and not when the user passes a --config."""
        assert self.world is not None
        if (not self.spec.corridors or "--config" in self.config.robot_args
                or self.config.camera is None):
            return
        x, y = _bare_floor(self.spec)
        height = self.world.camera.height_m
        floor = learn_floor(self.world.render_view((x, y, height), (x, y, 0.0), (1.0, 0.0, 0.0)),
                            DEFAULT_FLOOR)
        if floor is None:
            return
        path = self.run_dir.path / "robot.toml"
        path.write_text(f"# {self.spec.name}: the floor as the camera sees it (derived by the "
                        f"testbed)\n[floor]\ny = {floor.y}\nnu = {floor.nu}\nnv = {floor.nv}\n")
        self.robot_config = path
        self.note(f"robots get {path.name}: this floor is Y {floor.y:g} NU {floor.nu:g} "
                  f"NV {floor.nv:g} to their cameras", "robot_config")

    def _start_cameras(self) -> None:
        assert self.world is not None
        cam = self.config.camera
        if cam is None:  # a comms-and-navigation run: nothing to render
            return
        for robot in self.world.robots:
            name = f"hil-{os.getpid()}-cam{robot.robot_id}"
            self.publishers[robot.robot_id] = FramePublisher(name, cam.width, cam.height)
        self.mjpeg = MjpegServer(self.publishers)
        workers = self.config.render_workers
        if workers is None:
            workers = default_render_workers(len(self.publishers))
        pool = None
        if workers:
            world, scenario = self.world, self.config.scenario
            camera = world.camera if world.renderer_problem is None else dataclasses.replace(
                world.camera, renderer="tiny")  # the workers draw as the testbed would
            pool = RenderWorkers(Setup(
                world.spec, world.starts, world.seed, camera, world.physics_hz,
                world.control_hz, scenario.intruder if scenario else None),
                workers, log=self.run_dir.logs / "render-workers.log")
        self.cameras = Cameras(self.publishers, self.camera_filters, pool,
                               self._render_workers_lost)

    @property
    def render_workers(self) -> RenderWorkers | None:
        return self.cameras.workers if self.cameras is not None else None

    def _render_workers_lost(self, error: str) -> None:
        assert self.world is not None
        self.note(f"t={self.world.time:.1f} s: {error}; the testbed draws the frames from now "
                  "on", "render_workers_lost", error=error)

    def _start_radio(self) -> None:
        assert self.world is not None
        world = self.world
        medium = RadioMedium(seed=self.config.seed,
                             positions=lambda: {r.robot_id: r.pose()[:2] for r in world.robots},
                             record_limit=100_000)
        # Served from the loop, not its thread: a datagram a robot sends during its cycle at
        # sim time t is on the socket before that robot asks to sleep, so polling it before
        # the world may step stamps it t exactly, whatever the machine's load.
        self.relay = RadioRelay(medium, clock=_WorldTime(world))
        listener = TeamListener(landmark_slots(len(self.spec.landmarks)),
                                team_slots([r.robot_id for r in world.robots]),
                                period=self.config.period,
                                timeout=self.config.dead_timeout, reports=self.reports)
        self.relay.listeners.append(listener.heard)

    def _start_bases(self) -> None:
        assert self.world is not None
        for robot in self.world.robots:
            rid = robot.robot_id
            self.bases[rid] = EmulatedBase(self.world, rid, link=self.run_dir.tty_link(rid))
        if self.config.lockstep and self.clock is not None:
            self.serial = SerialSync(self.clock, self.bases)

    def _start_control(self) -> None:
        self.control = ControlServer(self.run_dir.control_socket)
        self.control.handle("poses", lambda req: self.poses())
        self.control.handle("devices", lambda req: self.devices())
        self.control.handle("status", lambda req: self.summary())
        self.control.handle("stop", lambda req: self.request_stop())
        self.control.handle("fault", lambda req: self.faults.apply(
            {k: v for k, v in req.items() if k != "cmd"}))

    def poses(self) -> dict[str, Any]:
        """Ground truth: sim time and each robot's (x, y, yaw), whether its program runs
        and its latest task mode; dead robots included."""
        assert self.world is not None
        alive = {name for name, c in self.supervisor.children.items() if c.alive}
        return {"t": self.world.time,
                "robots": {str(r.robot_id): {"pose": list(r.pose()),
                                             "alive": f"robot{r.robot_id}" in alive,
                                             "mode": self.robot_events.modes.get(r.robot_id)}
                           for r in self.world.robots}}

    def robot_argv(self, robot_id: int) -> list[str]:
        """The robot program's command line (``hil.run.team_programs``). Where it stands is
        what an operator tells a robot when switching it on (``start_pose``; after a crash,
        where it stopped)."""
        assert self.world is not None
        base = self.bases[robot_id]
        publisher = self.publishers.get(robot_id)
        return self._programs().robot(
            robot_id, start_pose(self.spec, self.world.robot(robot_id).pose()),
            base=str(base.link or base.path), camera=publisher.url if publisher else None,
            robot_config=self.robot_config)

    def console_argv(self) -> list[str]:
        return self._programs().console(db=self.run_dir.path / "team.db")

    def _programs(self) -> TeamPrograms:
        assert self.clock is not None and self.relay is not None and self.world is not None
        cfg = self.config
        return TeamPrograms(
            world_file=Path(self.spec.source).resolve(), net=self.relay.peer_url(),
            clock=self.clock.url, landmarks=len(self.spec.landmarks),
            robot_ids=[r.robot_id for r in self.world.robots], period=cfg.period,
            dead_timeout=cfg.dead_timeout, cruise=cfg.cruise,
            robot_command=cfg.robot_command, robot_args=cfg.robot_args)

    @property
    def console_page(self) -> str | None:
        child = self.supervisor.children.get("console")
        if child is None or "page=" not in child.ready_line:
            return None
        return child.ready_line.split("page=")[1].split()[0]

    def start_robot(self, robot_id: int) -> None:
        """Start (or restart, after a crash) robot ``robot_id``'s process. It joins the run
        when it first talks to the clock. In lockstep the world waits for it to get there
        (at most ``BOOT_WAIT_S`` of wall time), so a reboot takes the same sim time however
        long the process takes to start on this machine, and a rerun is exact; at real
        time the world goes on, as it would."""
        self.supervisor.launch(f"robot{robot_id}", self.robot_argv(robot_id))
        if self.config.lockstep:
            self._booting[robot_id] = time.monotonic() + BOOT_WAIT_S

    def _still_booting(self) -> bool:
        """Whether a (re)started robot has yet to connect to the clock (lockstep only)."""
        if not self._booting or self.clock is None:
            return False
        connected = {p.robot_id for p in self.clock.participants}
        for rid, deadline in list(self._booting.items()):
            if rid in connected:
                del self._booting[rid]
            elif time.monotonic() > deadline:
                del self._booting[rid]
                self.note(f"robot{rid} did not connect to the clock within {BOOT_WAIT_S:g} s "
                          "of wall time; the world goes on without waiting", "note")
        return bool(self._booting)

    def _start_robots(self, robot_ids: list[int], timeout: float = 60.0) -> None:
        """Launch the robots and run the world until every one is ready.

        Sim time holds at its start until every robot has connected to the clock, so all
        of them boot on the same footing whatever the machine's load."""
        assert self.clock is not None
        for rid in robot_ids:
            self.start_robot(rid)
        children = [self.supervisor.children[f"robot{rid}"] for rid in robot_ids]
        if self.config.console:
            children.append(self.supervisor.launch("console", self.console_argv(),
                                                   stdin_pipe=True))
        deadline = time.monotonic() + timeout
        self.started_wall = time.monotonic()
        while not all(self.supervisor.check_ready(c) for c in children):
            if time.monotonic() > deadline:
                late = [c.name for c in children if not c.ready_line]
                raise ChildFailed(f"not ready within {timeout:g} s: {', '.join(late)} "
                                  f"(see {self.run_dir.logs})")
            connected = [p.robot_id for p in self.clock.participants]
            if set(robot_ids) <= set(connected) and len(connected) >= len(children):
                self._tick()
            else:
                self._serve_io(0.005)
                self.started_wall = time.monotonic()

    def devices(self) -> dict[str, Any]:
        assert self.world is not None and self.clock is not None
        return {
            "world": self.spec.source,
            "speed": self.config.speed,
            "lockstep": self.config.lockstep,
            "clock": self.clock.url,
            "radio": self.relay.peer_url() if self.relay else None,
            "testbed_pid": os.getpid(),
            "console_page": self.console_page,
            "robots": {
                str(rid): {
                    "base": str(self.bases[rid].link or self.bases[rid].path),
                    "tty": self.bases[rid].path,
                    "camera": self.publishers[rid].url if rid in self.publishers else None,
                    "camera_http": self.mjpeg.url(rid) if self.mjpeg else None,
                }
                for rid in sorted(self.bases)
            },
        }

    # -- the loop ----------------------------------------------------------------------------
    def _serve_io(self, timeout: float = 0.0) -> None:
        assert self.clock is not None and self.world is not None
        self.clock.poll(timeout)
        if self.relay is not None:
            self.relay.poll()
        if self.control is not None:
            self.control.poll()
        for base in self.bases.values():
            base.service(self.world.time)

    def _tick(self) -> bool:
        """One pass of the loop: serve I/O, and step the world if the clock allows.
        Returns whether the world stepped."""
        assert self.world is not None and self.clock is not None
        cfg, world, clock = self.config, self.world, self.clock
        self._serve_io()
        t_next = world.time + world.control_dt
        if self._still_booting():
            self._serve_io(0.002)
            if cfg.speed:  # paced: resume from here rather than rush to catch up
                self.started_wall = time.monotonic() - (world.time - self.time_offset) / cfg.speed
            return False
        if not clock.may_advance_to(t_next):
            self._serve_io(0.002)
            return False
        if cfg.speed:
            lag = self.started_wall + (t_next - self.time_offset) / cfg.speed - time.monotonic()
            if lag > 0:
                self._serve_io(min(lag, 0.005))
                return False
        if self.serial is not None:
            self.serial.settle(world.time)
        if self.relay is not None:
            self.relay.transmit_held()  # what the robots sent at this sim time
            self.relay.release_due()
        world.step()
        if world.steps % self.frame_every == 0:
            # Ground truth for the summary, sampled at the camera rate: time spent touching.
            for robot in world.robots:
                if world.bumpers(robot.robot_id).any():
                    self.contact_s[robot.robot_id] = self.contact_s.get(robot.robot_id, 0.0) \
                        + world.control_dt * self.frame_every
            if self.cameras is not None:
                self.cameras.expose(world)
        for base in self.bases.values():
            base.service(world.time)
        if self.relay is not None:
            self.relay.release_due()  # on the robots' sockets before they wake
        self.faults.service()
        if self.judge is not None:
            self.judge.observe(world)
        if self.serial is not None:
            self.serial.deliver()
        clock.publish(world.time)  # last: the robots wake to a world that is all there
        if self.cameras is not None:
            self.cameras.draw_begun(world)  # while they think
        if self.record is not None and world.steps % self.frame_every == 0:
            for robot in world.robots:
                self.record.pose(world.time, robot.robot_id, *robot.pose())
            if self.intruder is not None:
                self.record.pose(world.time, INTRUDER_BODY, *self.intruder.position(world), 0.0)
            if self.relay is not None:
                self.record.datagrams_from(self.relay.medium.records)
            self.record.flush(world.time)
        if self.viewer is not None and world.steps % self.frame_every == 0:
            self.viewer.update(world)
        return True

    def run(self) -> dict[str, Any]:
        """Run until the duration is reached or a stop is requested; return the summary."""
        assert self.world is not None
        cfg, world = self.config, self.world
        self.started_wall = time.monotonic()
        self.time_offset = world.time
        next_progress = next_heard = world.time
        previous = {signal.SIGTERM: signal.signal(signal.SIGTERM, self._on_signal)}
        judged_at: float | None = None
        try:
            while not self._stop_requested and (cfg.duration is None
                                                 or world.time < cfg.duration - 1e-9):
                if not self._tick():
                    continue
                if self.judge is not None and self.judge.done:
                    if judged_at is None:
                        judged_at = world.time
                        self.note(f"t={world.time:.1f} s: the judge is satisfied: "
                                  f"{self.judge.verdict().outcome}")
                    elif world.time - judged_at >= AFTER_VERDICT_S:
                        break
                self._watch_children()
                if world.time >= next_heard:
                    self.robot_events.read()
                    next_heard += 1.0
                if world.time >= next_progress:
                    self._progress()
                    next_progress += 5.0
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
        return self.summary()

    def _on_signal(self, signum: int, frame: object) -> None:
        self.stop(signal.Signals(signum).name)

    def stop(self, by: str) -> None:
        """End the run early at the next step, for ``by`` (a signal's name): the verdict says
        the run was stopped, unless the judge had already given it."""
        self.stopped_by = self.stopped_by or by
        self._stop_requested = True

    def verdict(self) -> Verdict | None:
        """The judge's verdict; ``stopped`` (not a failure of the team) if the run was
        stopped before the judge was satisfied."""
        if self.judge is None:
            return None
        verdict = self.judge.verdict()
        if self.stopped_by is not None and not verdict.success:
            verdict = Verdict(verdict.task, "stopped", verdict.times,
                              {**verdict.details, "stopped_by": self.stopped_by})
        return verdict

    def _robot_said(self, t: float, robot: int, text: str) -> None:
        if self.viewer is not None and self.world is not None:
            self.viewer.say(robot, text, self.world.time)
        if isinstance(self.judge, TownCrierJudge):
            self.judge.heard(t, robot, text)

    def _robot_mode(self, t: float, robot: int, mode: str) -> None:
        if self.record is not None:
            self.record.event(t, "mode", robot=robot, mode=mode)
        if self.viewer is not None:
            self.viewer.set_mode(robot, mode)

    def request_stop(self) -> None:
        self._stop_requested = True

    def _watch_children(self) -> None:
        assert self.world is not None
        for child in self.supervisor.poll():
            self.deaths.append({"name": child.name, "t": round(self.world.time, 3),
                                "exit_code": child.exit_code})
            self.note(f"t={self.world.time:.1f} s: {child.name} died (exit code "
                      f"{child.exit_code}); the run goes on", "death", robot=child.name,
                      exit_code=child.exit_code)

    def _progress(self) -> None:
        assert self.world is not None
        wall = max(time.monotonic() - self.started_wall, 1e-9)
        alive = sum(c.alive for name, c in self.supervisor.children.items()
                    if name.startswith("robot"))
        poses = "  ".join(f"{r.robot_id}:({r.pose()[0]:.1f},{r.pose()[1]:.1f})"
                          for r in self.world.robots)
        self._say(f"t={self.world.time:6.1f} s  x{self.world.time / wall:5.2f}  "
                  f"robots alive {alive}/{len(self.world.robots)}  {poses}")

    def note(self, line: str, kind: str = "note", **data: Any) -> None:
        """A timeline entry: shown with the progress, kept for the summary and the record."""
        t = self.world.time if self.world is not None else 0.0
        self.events.append({"t": round(t, 3), "note": line})
        if self.record is not None:
            self.record.event(t, kind, text=line, **data)
        self._say(line)

    def _say(self, line: str) -> None:
        log.info("%s", line)
        if self.config.progress:
            self.config.progress(line)

    def summary(self) -> dict[str, Any]:
        assert self.world is not None
        self.robot_events.read()
        wall = max(time.monotonic() - self.started_wall, 1e-9)
        return {
            "run_dir": str(self.run_dir.path),
            "world": self.spec.name,
            "sim_seconds": round(self.world.time, 3),
            "wall_seconds": round(wall, 3),
            "sim_speed": round(self.world.time / wall, 3),
            "lockstep": self.config.lockstep,
            "camera_frames": self.cameras.published if self.cameras else 0,
            "console_page": self.console_page,
            "deaths": self.deaths,
            "faults": self.faults.log,
            "spoken": {"lines": len(self.robot_events.spoken),
                       "last": self.robot_events.spoken[-10:]},
            "membership": self.robot_events.membership,
            "stopped_by": self.stopped_by,
            "verdict": verdict.asdict() if (verdict := self.verdict()) is not None else None,
            "robots": {
                str(r.robot_id): {
                    "pose": [round(v, 3) for v in r.pose()],
                    "contact_s": round(self.contact_s.get(r.robot_id, 0.0), 3),
                    "base": self.bases[r.robot_id].counters.asdict()
                    if r.robot_id in self.bases else None,
                    "alive": self.supervisor.children.get(f"robot{r.robot_id}") is not None
                    and self.supervisor.children[f"robot{r.robot_id}"].alive,
                    **self._sent(r.robot_id),
                }
                for r in self.world.robots
            },
            "radio": _radio_summary(self.relay),
        }

    def _sent(self, robot_id: int) -> dict[str, int]:
        count, size = self.relay.medium.sent_by.get(robot_id, (0, 0)) if self.relay else (0, 0)
        return {"datagrams_sent": count, "bytes_sent": size}

    # -- shutdown ----------------------------------------------------------------------------
    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self.record is not None:
            try:
                if self.judge is not None and self.world is not None:
                    self.robot_events.read()
                    verdict = self.verdict()
                    assert verdict is not None
                    self.record.verdict(verdict.task, verdict.asdict())
                if self.relay is not None:
                    self.record.datagrams_from(self.relay.medium.records)
                self.record.close()
            except Exception:  # noqa: BLE001 - the rest must close whatever the disk does
                log.exception("while closing the run record")
        # Closing the clock first wakes every sleeping robot with ClockStopped, so they
        # shut down cleanly (stop their base) while their devices still exist.
        if self.clock is not None:
            self.clock.close()
        self.supervisor.stop_all(grace=self.config.grace)
        for closer in ([self.viewer.close] if self.viewer else []) + \
                ([self.control.close] if self.control else []) + \
                [b.close for b in self.bases.values()] + \
                ([self.relay.stop] if self.relay else []) + \
                ([self.mjpeg.close] if self.mjpeg else []) + \
                ([self.cameras.close] if self.cameras else []) + \
                [p.close for p in self.publishers.values()] + \
                ([self.world.close] if self.world else []):
            try:
                closer()
            except Exception:  # noqa: BLE001 - close the rest whatever one of them does
                log.exception("while closing the testbed")
        self.run_dir.mark_ended()
        logging.getLogger().removeHandler(self._file_log)
        self._file_log.close()

    def __enter__(self) -> Testbed:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _radio_summary(relay: RadioRelay | None) -> dict[str, Any] | None:
    if relay is None:
        return None
    totals = relay.medium.totals()
    return {"relay": vars(relay.stats).copy(),
            "links": {k: v for k, v in vars(totals).items() if isinstance(v, int | float)}}


class _WorldTime:
    """The world's sim time as a clock, for the testbed's own parts (the radio)."""

    def __init__(self, world: World) -> None:
        self.world = world

    def now(self) -> float:
        return self.world.time

    def sleep_until(self, t: float) -> None:
        raise RuntimeError("the testbed's own clock is advanced by its loop, not slept on")


def _bare_floor(spec: WorldSpec) -> tuple[float, float]:
    """A point of floor with nothing on it: on a corridor's centre line, away from its ends
    (robots stand at landmarks) and from the balls."""
    for c in spec.corridors:
        a, b = spec.landmarks[c.a].xy, spec.landmarks[c.b].xy
        for f in (0.3, 0.7, 0.5):
            p = (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]))
            if all(math.dist(p, (o.x, o.y)) > 1.0 for o in spec.objects) and \
                    all(math.dist(p, (r.x, r.y)) > 1.0 for r in spec.robots):
                return p
    a = spec.landmarks[spec.corridors[0].a].xy
    return a


def _log_to(path: Path) -> logging.Handler:
    handler = logging.FileHandler(path)
    handler.setFormatter(logging.Formatter("%(asctime)s %(name)s %(levelname)s: %(message)s"))
    handler.setLevel(logging.INFO)
    root = logging.getLogger()
    root.addHandler(handler)
    if root.level > logging.INFO or root.level == logging.NOTSET:
        root.setLevel(logging.INFO)
    return handler


def dump_summary(summary: dict[str, Any]) -> str:
    return json.dumps(summary, indent=2)


def describe_summary(summary: dict[str, Any]) -> str:
    """The closing summary for people: outcome and times, then a line per robot."""
    lines = [f"run: {summary['sim_seconds']:.1f} s sim in {summary['wall_seconds']:.1f} s wall "
             f"(x{summary['sim_speed']:.2f}), world {summary['world']}"]
    verdict = summary.get("verdict")
    if verdict:
        times = ", ".join(f"{k.replace('_', ' ')} {v:.1f} s" for k, v in verdict["times"].items()
                          if v is not None)
        lines.append(f"outcome: {verdict['outcome']} ({verdict['task']})"
                     + (f": {times}" if times else ""))
    for rid, r in summary["robots"].items():
        base = r.get("base") or {}
        lines.append(f"  robot {rid}: {'alive' if r['alive'] else 'dead'}, "
                     f"{r['datagrams_sent']} datagrams ({r['bytes_sent']} bytes) sent, base "
                     f"{base.get('frames_ok', 0)} frames ok / {base.get('bad_checksum', 0)} bad "
                     f"checksums / {base.get('resets', 0)} resets, {r['contact_s']:.1f} s "
                     "touching")
    spoken = summary.get("spoken") or {}
    for line in spoken.get("last", [])[-3:]:
        lines.append(f"  said at {line['t']:.1f} s by robot {line['robot']}: {line['text']}")
    deaths = summary.get("deaths") or []
    reboots = [f for f in summary.get("faults") or [] if f.get("fault") == "reboot"]
    seen = summary.get("membership") or []
    noticed = [f"robot {e['by']} saw robot {e['robot']} "
               f"{'die' if e['event'] == 'dead' else 'rejoin'} at {e['t']:.1f} s" for e in seen]
    lines.append(f"deaths {len(deaths)}"
                 + (" (" + ", ".join(f"{d['name']} at {d['t']:.1f} s" for d in deaths) + ")"
                    if deaths else "")
                 + f", reboots {len(reboots)}" + ("; " + "; ".join(noticed) if noticed else ""))
    radio = summary.get("radio")
    if radio:
        links = radio["links"]
        lines.append("radio: " + ", ".join(f"{k} {v}" for k, v in links.items() if v))
    if summary.get("console_page"):
        lines.append(f"console page was {summary['console_page']}")
    lines.append(f"run directory: {summary['run_dir']}")
    return "\n".join(lines)
