"""The console with real robot processes over real UDP broadcast (127.255.255.255, a free
port): the status page in headless Chromium and over its websocket, a SIGKILLed robot
vanishing within the dead timeout, the memory across a restart, a joining robot learning
the team's knowledge within one period, and commands piped in by a script.

Robots are ``hivemind peer`` processes with fixed beliefs (``--value``). Every wait
polls a process's output or the page's websocket under a hang guard; nothing sleeps.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import queue
import select
import signal
import sqlite3
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
from tornado.websocket import websocket_connect

from hil.testing.browser import chromium_path, screenshot
from hil.testing.net import free_udp_port

REPO = Path(__file__).resolve().parent.parent
WORLD = REPO / "worlds" / "nu-3west.toml"
PERIOD = 0.3
TIMEOUT = 1.5
GUARD = 20.0
# nu-3west landmark indices (file order) and the seed's alist for "find green" in our roles
GAUNTLET, LYNN, PINKU, MING, READER = 0, 1, 4, 5, 6
MING_READER = MING << 8 | READER
FIND_GREEN = [["find", 32], ["green", 4]]
SEARCHED = [1 << LYNN] + [0] * 12  # gauntlet-lynn

Spawn = Callable[..., "Proc"]


class Proc:
    """A child process whose stdout lines are read on a thread and awaited with a guard."""

    def __init__(self, name: str, argv: list[str], log_dir: Path, stdin: bool = False) -> None:
        self.name = name
        self.err_path = log_dir / f"{name}-{time.monotonic_ns()}.err"
        self.err = open(self.err_path, "w")  # noqa: SIM115 - closed in close()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "hivemind.cli", *argv], cwd=REPO,
            env={**os.environ, "PYTHONPATH": str(REPO)}, text=True,
            stdin=subprocess.PIPE if stdin else subprocess.DEVNULL,
            stdout=subprocess.PIPE, stderr=self.err)
        self.lines: queue.Queue[str | None] = queue.Queue()
        self.seen: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.put(line.rstrip("\n"))
        self.lines.put(None)

    def expect(self, match: Callable[[str], bool], what: str, within: float = GUARD) -> str:
        for line in self.seen:
            if match(line):
                return line
        deadline = time.monotonic() + within
        while True:
            try:
                line = self.lines.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                line = None
            if line is None:
                tail = self.err_path.read_text()[-2000:]
                pytest.fail(f"{self.name}: no {what} within {within} s\n{self.seen}\n{tail}")
            self.seen.append(line)
            if match(line):
                return line

    def record(self, event: str, test: Callable[[dict[str, Any]], bool] = lambda r: True
               ) -> dict[str, Any]:
        """The first JSON line (of a ``hivemind peer``) with this event that passes ``test``."""
        def match(line: str) -> bool:
            try:
                rec = json.loads(line.removeprefix("READY "))
            except ValueError:
                return False
            return bool(rec.get("event") == event and test(rec))
        out: dict[str, Any] = json.loads(self.expect(match, event).removeprefix("READY "))
        return out

    def stop(self) -> int:
        self.proc.send_signal(signal.SIGTERM)
        return self.proc.wait(GUARD)

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(GUARD)
        self._reader.join(GUARD)
        for f in (self.proc.stdout, self.proc.stdin):
            if f is not None:
                f.close()
        self.err.close()


@pytest.fixture
def spawn(tmp_path: Path) -> Iterator[Spawn]:
    started: list[Proc] = []

    def start(name: str, argv: list[str], stdin: bool = False) -> Proc:
        p = Proc(name, argv, tmp_path, stdin)
        started.append(p)
        return p

    try:
        yield start
    finally:
        for p in started:
            p.close()


@pytest.fixture
def net() -> str:
    return f"udp-broadcast://127.255.255.255:{free_udp_port()}"


def console(spawn: Spawn, net: str, db: Path, *extra: str) -> tuple[Proc, str]:
    p = spawn("console", ["console", "--net", net, "--map", str(WORLD), "--db", str(db),
                          "--http", "127.0.0.1:0", "--period", str(PERIOD),
                          "--timeout", str(TIMEOUT), "--no-stdin", *extra])
    ready = p.expect(lambda line: line.startswith("READY console"), "READY")
    page = ready.split("page=")[1].split()[0]
    return p, page


def robot(spawn: Spawn, net: str, robot_id: int, *values: str, joint: bool = False) -> Proc:
    argv = ["peer", "--id", str(robot_id), "--net", net, "--landmarks", "13", "--period",
            str(PERIOD), "--timeout", str(TIMEOUT), "--no-demo"]
    for v in values:
        argv += ["--value", v]
    p = spawn(f"robot{robot_id}", argv + (["--joint"] if joint else []))
    p.record("ready")
    return p


def watch(page: str, until: Callable[[dict[str, Any]], bool], within: float = GUARD
          ) -> dict[str, Any]:
    """The first state the page's websocket pushes that satisfies ``until``."""
    async def run() -> dict[str, Any]:
        ws = await websocket_connect(page.replace("http://", "ws://") + "ws")
        try:
            deadline = time.monotonic() + within
            last: dict[str, Any] = {}
            while time.monotonic() < deadline:
                try:
                    text = await asyncio.wait_for(ws.read_message(),
                                                  deadline - time.monotonic())
                except TimeoutError:
                    break
                assert text is not None, "the console closed the websocket"
                msg = json.loads(text)
                if msg["type"] == "state":
                    last = msg
                    if until(msg):
                        return msg
            pytest.fail(f"no such state within {within} s; last: {last}")
        finally:
            ws.close()
            # Wait for the close to complete: the socket is shut only when the server's
            # close frame (or the closing timeout) ends the stream, and a test that returns
            # before that leaves it open for the leak check to find.
            with contextlib.suppress(TimeoutError):
                while await asyncio.wait_for(ws.read_message(), 10) is not None:
                    pass
    return asyncio.run(run())


def dump_dom(url: str) -> str:
    with tempfile.TemporaryDirectory(prefix="hil-chromium-") as profile:
        result = subprocess.run(
            [chromium_path(), "--headless", "--no-sandbox", "--disable-gpu",
             "--disable-background-networking", "--disable-component-update", "--no-first-run",
             "--disable-dev-shm-usage", f"--user-data-dir={profile}", "--window-size=1400,700",
             "--virtual-time-budget=2000", "--dump-dom", url],
            capture_output=True, text=True, timeout=90, stdin=subprocess.DEVNULL)
    assert result.returncode == 0, result.stderr[-1500:]
    return result.stdout


def robot_state(state: dict[str, Any], robot_id: int) -> dict[str, Any]:
    found: dict[str, Any] = next(r for r in state["robots"] if r["id"] == robot_id)
    return found


def both_drawn(state: dict[str, Any]) -> bool:
    drawn = {r["id"] for r in state["robots"] if r["alive"] and r["pos"]}
    return drawn == {1, 2} and state["target"] is not None and bool(state["searched"])


def colour_pixels(png: Path, rgb: tuple[int, int, int], right_edge: int) -> int:
    image = cv2.imread(str(png))
    assert image is not None
    bgr = np.array(rgb[::-1], dtype=np.int16)
    region = image[:, :right_edge].astype(np.int16)
    return int((np.abs(region - bgr).max(axis=2) < 24).sum())


def test_status_page_draws_the_map_and_both_robots_and_a_killed_one_vanishes(
        spawn: Spawn, net: str, tmp_path: Path) -> None:
    con, page = console(spawn, net, tmp_path / "memory.db", "--command", "find green")
    robot(spawn, net, 1, f"source_node={GAUNTLET}", f"dest_node={LYNN}", "base_x=0",
          "base_y=0", f"searched={json.dumps(SEARCHED)}")
    r2 = robot(spawn, net, 2, f"source_node={PINKU}", f"dest_node={MING}", "base_x=0",
               "base_y=0", "self_know_location=4", f'role_locations={{"2": {MING_READER}}}')
    state = watch(page, both_drawn)
    assert state["command"] == "find green" and state["alist"] == "((find . 32) (green . 4))"
    one, two = robot_state(state, 1), robot_state(state, 2)
    assert (one["source_name"], one["dest_name"], one["pos"], one["heading"]) == (
        "gauntlet", "lynn", [0.0, 3.0], 270.0)
    assert (two["source_name"], two["dest_name"], two["heading"]) == ("pinku", "ming", 0.0)
    assert two["sees_target"] and not one["sees_target"]
    assert state["target"]["colour"] == "green" and state["target"]["names"] == ["ming", "reader"]
    assert state["searched"] == [[GAUNTLET, LYNN]]

    dom = dump_dom(page)
    assert dom.count('class="corridor') == 14 and dom.count('<circle id="node-') == 13
    assert 'id="corridor-0-1" class="corridor searched"' in dom
    assert 'id="target" class="target green"' in dom
    assert 'id="robot-1"' in dom and 'id="robot-2"' in dom
    assert 'data-source="pinku" data-dest="ming"' in dom
    png = screenshot(page, tmp_path / "status.png", width=1400, height=700, wait_ms=2000)
    map_right = 1400 - 480  # the side panel is 480 px wide
    assert colour_pixels(png, (0xF2, 0xD5, 0x3C), map_right) > 2000  # the map, in yellow
    assert colour_pixels(png, (0x35, 0xD0, 0xFF), map_right) > 100  # robot 1
    assert colour_pixels(png, (0xFF, 0x5C, 0xD6), map_right) > 100  # robot 2
    assert colour_pixels(png, (0x2F, 0xD4, 0x5A), map_right) > 300  # the green corridor

    killed_at = time.monotonic()
    r2.proc.send_signal(signal.SIGKILL)
    r2.proc.wait(GUARD)
    gone = watch(page, lambda s: not robot_state(s, 2)["alive"])
    assert time.monotonic() - killed_at <= TIMEOUT + 1.0
    assert robot_state(gone, 2)["last_heard_age"] >= TIMEOUT and robot_state(gone, 2)["pos"] is None
    assert robot_state(gone, 1)["alive"] and gone["alive"] == [1]
    dom = dump_dom(page)
    assert 'id="robot-1"' in dom and 'id="robot-2"' not in dom
    assert 'id="row-2" class="dead"' in dom or 'class="dead" id="row-2"' in dom
    assert con.stop() == 0
    assert con.expect(lambda line: line.startswith("STOPPED console (signal)"), "STOPPED")


def test_memory_survives_a_restart_and_a_joining_robot_learns_within_one_period(
        spawn: Spawn, net: str, tmp_path: Path) -> None:
    db = tmp_path / "team.db"
    first, page = console(spawn, net, db, "--command", "find green")
    r1 = robot(spawn, net, 1, f"source_node={GAUNTLET}", f"dest_node={LYNN}",
               f"searched={json.dumps(SEARCHED)}", "self_know_location=4",
               f'role_locations={{"2": {MING_READER}}}')
    watch(page, lambda s: bool(s["searched"]) and s["target"] is not None)
    assert first.stop() == 0
    assert r1.stop() == 0

    second, page = console(spawn, net, db)
    state = watch(page, lambda s: True)
    assert state["command"] == "find green" and state["run"] == 2
    assert state["reloaded"] == "find green; 1 corridor searched; object near ming-reader"
    joiner = robot(spawn, net, 2, joint=True)
    ready = joiner.record("ready")
    learned = joiner.record("joint", lambda r: r["values"]["role_bindings"] == FIND_GREEN)
    values = learned["values"]
    assert learned["t"] - ready["t"] <= PERIOD + 0.2  # one period, and scheduling slack
    assert values["searched"] == SEARCHED
    assert values["self_know_location"] == 4 and values["role_locations"][2] == MING_READER
    assert second.stop() == 0 and joiner.stop() == 0

    history = subprocess.run(
        [sys.executable, "-m", "hivemind.cli", "console", "history", str(db), "--run", "1"],
        cwd=REPO, capture_output=True, text=True, timeout=GUARD, check=True).stdout
    assert history.startswith("run 1: console Cerebus, started ")
    assert "console   > find green   [args]  -> sent ((find . 32) (green . 4))" in history
    assert "robot 1   joined (incarnation " in history
    assert "gauntlet -> lynn; searched gauntlet-lynn; knows object near ming-reader" in history
    assert "console   stop (" in history.splitlines()[-1]
    run2 = subprocess.run(
        [sys.executable, "-m", "hivemind.cli", "console", "history", str(db)],
        cwd=REPO, capture_output=True, text=True, timeout=GUARD, check=True).stdout
    assert "reloaded from memory: find green; 1 corridor searched; object near ming-reader" in run2
    assert "robot 2   joined" in run2 and "robot 1" not in run2


def test_commands_piped_in_by_a_script(spawn: Spawn, tmp_path: Path) -> None:
    p = spawn("console", ["console", "--net", "mem://script", "--http", "off",
                          "--db", str(tmp_path / "m.db")], stdin=True)
    p.expect(lambda line: line.startswith("READY console 0 page=off net=mem://script"), "READY")
    assert p.proc.stdin is not None
    p.proc.stdin.write("find green\nfind purple\n\nstop\n")
    p.proc.stdin.close()
    p.expect(lambda line: line == "OK. Standing the team down.", "the answer to stop")
    assert p.seen[1:] == [
        "> find green", "ok.", "Cerebus find green.", "OK. Activating team.....",
        "(No robot hears me yet: each one gets this within a period of joining.)",
        "> find purple", 'I don\'t know the colour "purple". Colours: red, green or blue.',
        "> ",
        "> stop", "ok.", "Cerebus stop.", "OK. Standing the team down.",
        "(No robot hears me yet: each one gets this within a period of joining.)",
    ][: len(p.seen) - 1]
    p.expect(lambda line: line.startswith("(No robot"), "the last line")
    assert p.stop() == 0
    assert p.expect(lambda line: line.startswith("STOPPED"), "STOPPED")
    listing = subprocess.run(
        [sys.executable, "-m", "hivemind.cli", "console", "history", str(tmp_path / "m.db"),
         "--list"], cwd=REPO, capture_output=True, text=True, timeout=GUARD, check=True).stdout
    assert listing.startswith("run 1: ") and "net mem://script" in listing
    assert "0 datagrams, 3 commands" in listing


def test_the_prompt_on_a_terminal(tmp_path: Path) -> None:
    import pty
    import tty

    master, slave = pty.openpty()
    tty.setraw(slave)
    proc = subprocess.Popen(
        [sys.executable, "-m", "hivemind.cli", "console", "--net", "mem://prompt", "--http",
         "off", "--db", str(tmp_path / "m.db")], cwd=REPO,
        env={**os.environ, "PYTHONPATH": str(REPO)}, stdin=slave, stdout=slave,
        stderr=subprocess.DEVNULL)
    os.close(slave)
    seen = b""

    def read_until(text: bytes) -> None:
        nonlocal seen
        deadline = time.monotonic() + GUARD
        while text not in seen:
            assert time.monotonic() < deadline, f"no {text!r} in {seen!r}"
            ready, _, _ = select.select([master], [], [], 0.2)
            if ready:
                seen += os.read(master, 4096)

    try:
        read_until(b"Hello.")
        read_until(b"> ")
        os.write(master, b"sentry green\r")
        read_until(b"Sentries online..")
        os.write(master, b"quit\r")
        assert proc.wait(GUARD) == 0
        read_until(b"STOPPED console (user left)")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(GUARD)
        os.close(master)
    text = seen.decode().replace("\r", "")
    assert "ok.\nCerebus sentry green.\nOK. Activating team.....\nSentries online..\n" in text


def test_status_page_of_a_testbed_run_and_a_killed_robot_vanishes(tmp_path: Path) -> None:
    """``hil run`` of find green (real robot processes on emulated bases, the console as a
    child): the page draws the map and both robots where they believe they are; robot 2 is
    SIGKILLed and vanishes from the page within the dead timeout plus one period (sim time);
    the run goes on."""
    run = subprocess.Popen(
        [sys.executable, "-m", "hil.cli", "run", "worlds/scenarios/find-green.toml",
         "--speed", "2", "--duration", "80", "--runs", str(tmp_path)],
        cwd=REPO, env={**os.environ, "PYTHONPATH": str(REPO)}, text=True,
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        page = run_dir = None
        assert run.stderr is not None
        deadline = time.monotonic() + 60
        while (page is None or run_dir is None) and time.monotonic() < deadline:
            line = run.stderr.readline()
            assert line, "hil run ended before it was up"
            if line.startswith("console status page: "):
                page = line.split()[-1]
            elif line.startswith("run directory: "):
                run_dir = Path(line.split(": ", 1)[1].strip())
        assert page is not None and run_dir is not None
        threading.Thread(target=run.stderr.read, daemon=True).start()  # keep the pipe flowing

        moving = watch(page, lambda s: both_drawn_moving(s), within=60)
        assert moving["command"] == "find green"
        dom = dump_dom(page)
        assert dom.count('class="corridor') == 14 and dom.count('<circle id="node-') == 13
        assert 'id="robot-1"' in dom and 'id="robot-2"' in dom
        png = screenshot(page, tmp_path / "status.png", width=1400, height=700, wait_ms=1500)
        map_right = 1400 - 480
        assert colour_pixels(png, (0xF2, 0xD5, 0x3C), map_right) > 2000  # the map
        assert colour_pixels(png, (0x35, 0xD0, 0xFF), map_right) > 100  # robot 1
        assert colour_pixels(png, (0xFF, 0x5C, 0xD6), map_right) > 100  # robot 2

        log = (run_dir / "logs" / "testbed.log").read_text()
        pid = int(log.split("robot2 ready (pid ")[1].split(")")[0])
        before = watch(page, lambda s: robot_state(s, 2)["alive"])
        os.kill(pid, signal.SIGKILL)
        gone = watch(page, lambda s: not robot_state(s, 2)["alive"], within=60)
        timeout, period = 10.0, 1.0  # the testbed's defaults, sim seconds
        assert gone["t"] - before["t"] <= timeout + period + 0.5
        assert robot_state(gone, 1)["alive"] and gone["alive"] == [1]
        dom = dump_dom(page)
        assert 'id="robot-1"' in dom and 'id="robot-2"' not in dom
    finally:
        run.send_signal(signal.SIGINT)  # Ctrl-C: the run stops cleanly
        assert run.wait(GUARD) == 130


def both_drawn_moving(state: dict[str, Any]) -> bool:
    drawn = {r["id"] for r in state["robots"] if r["alive"] and r["pos"]}
    return drawn == {1, 2} and bool(state["searched"])


def test_a_piped_command_is_taken_at_the_sim_time_it_was_written(spawn: Spawn,
                                                                 tmp_path: Path) -> None:
    """In lockstep a line written to the console's stdin while it sleeps is acted on when it
    next wakes, every time: what a seeded testbed run's commands rely on to rerun exactly
    (a reader thread handed it over a turn late now and then, under load)."""
    from hil.devices.sim_clock import SimClockServer

    db = tmp_path / "m.db"
    with SimClockServer(tmp_path / "clock.sock", speed=0.0, lockstep=True,
                        name=f"hil-test-{os.getpid()}-console-clock") as clock:
        p = spawn("console", ["console", "--net", "mem://lockstep", "--http", "off",
                              "--db", str(db), "--clock", clock.url], stdin=True)
        assert p.proc.stdin is not None

        def asleep() -> float:
            """Serve the clock until the console asks to sleep; its wake time."""
            deadline = time.monotonic() + GUARD
            while not (clock.participants and clock.next_wake() is not None):
                assert time.monotonic() < deadline and p.proc.poll() is None, "no sleep"
                clock.poll(0.01)
            wake = clock.next_wake()
            assert wake is not None
            return wake

        taken_at = []
        t = 0.0
        for i in range(12):
            while t < 0.3 * (i + 1):  # let the console run a while between commands
                wake = asleep()
                t = max(round(t + 0.01, 6), wake)
                clock.publish(t)
            wake = asleep()
            p.proc.stdin.write("status\n")
            p.proc.stdin.flush()
            t = max(round(t + 0.01, 6), wake)
            clock.publish(t)  # at once, as the testbed does: the line is there at this wake
            taken_at.append(round(t, 6))
        asleep()
        p.expect(lambda line: line.startswith("READY"), "READY")
        p.proc.stdin.close()
        p.proc.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + GUARD
        while p.proc.poll() is None:  # time goes on until it has left
            assert time.monotonic() < deadline, "the console did not stop"
            clock.poll(0.01)
            t = round(t + 0.01, 6)
            clock.publish(t)
        assert p.proc.returncode == 0
    with contextlib.closing(sqlite3.connect(db)) as memory:
        rows = memory.execute("SELECT t FROM commands ORDER BY rowid").fetchall()
    assert [round(t, 6) for (t,) in rows] == taken_at
