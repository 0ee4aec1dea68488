"""Robots on their own computers (``hil run --remote``): the clock over TCP admits the right
robots and refuses the rest in one line; a run across network namespaces is the same run as
with local devices; a cut link is a death and the team carries on."""

from __future__ import annotations

import concurrent.futures
import json
import os
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from hil.devices.sim_clock import SimClockServer
from hil.run.remote import RemoteRobots
from hivemind.drivers.clock import Clock, open_clock
from hivemind.drivers.net_clock import NetSimClock

REPO = Path(__file__).resolve().parent.parent
WORLD = REPO / "worlds" / "nu-3west.toml"
SCRIPT = REPO / "scripts" / "remote_team.py"
NEEDS_ROOT = "needs root for network namespaces (ip netns, veth, bridge); CI has root"


@pytest.fixture
def served(tmp_path: Path) -> Iterator[tuple[SimClockServer, RemoteRobots, str]]:
    notes: list[str] = []
    gate = RemoteRobots([1, 2], WORLD, tmp_path, lambda line, *a, **k: notes.append(line),
                        lambda: 0.0, [])
    server = SimClockServer(tmp_path / "clock.sock", speed=None, lockstep=True,
                            name=f"hil-test-{os.getpid()}-netclock")
    try:
        host, port = server.listen("127.0.0.1", 0, gate)
        yield server, gate, f"simtcp://{host}:{port}"
    finally:
        server.close()
        gate.close()


def _while_serving(server: SimClockServer, call: Callable[[], Any]) -> Any:
    """``call()`` on a thread while this one serves the clock; its result (or error)."""
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        future = pool.submit(call)
        while not future.done():
            server.poll(0.01)
        return future.result()


def _connect(server: SimClockServer, url: str, robot: int, world: Path) -> Clock:
    clock: Clock = _while_serving(server, lambda: open_clock(url, robot, world))
    return clock


def test_the_clock_refuses_wrong_robots_in_one_line_and_serves_the_right_one(
        served: tuple[SimClockServer, RemoteRobots, str], tmp_path: Path) -> None:
    server, gate, url = served
    with pytest.raises(ConnectionError, match=r"refused robot 7: robot 7 is not in this run "
                                              r"\(its robots: 1, 2\)$"):
        _connect(server, url, 7, WORLD)
    other = tmp_path / "other.toml"
    other.write_text(WORLD.read_text() + "\n# another world\n")
    with pytest.raises(ConnectionError, match="runs another world than this run's "
                                              "nu-3west.toml"):
        _connect(server, url, 1, other)
    clock = _connect(server, url, 1, WORLD)
    try:
        assert isinstance(clock, NetSimClock)
        with pytest.raises(ConnectionError, match="robot 1 is already connected"):
            _connect(server, url, 1, WORLD)
        delivered: list[tuple[int, int]] = []
        clock.delivered = lambda serial, frame: delivered.append((serial, frame))
        clock.send_line("READY robot 1")
        with concurrent.futures.ThreadPoolExecutor(1) as pool:
            asleep = pool.submit(clock.sleep_until, 0.05)
            while not any(p.wake_at for p in server.participants):
                server.poll(0.01)
            server.publish(0.05)
            asleep.result(timeout=10)
        assert clock.now() == 0.05 and delivered == [(0, 0)]
        assert gate.ready == {1} and "READY robot 1" in (tmp_path / "robot1.log").read_text()
    finally:
        clock.close()  # type: ignore[attr-defined]
    while gate.connected:
        server.poll(0.01)
    assert gate.deaths == [{"name": "robot1", "t": 0.0, "exit_code": None}]


def test_a_port_in_use_is_one_line(served: tuple[SimClockServer, RemoteRobots, str],
                                   tmp_path: Path) -> None:
    server, gate, url = served
    taken = int(url.rsplit(":", 1)[1])
    other = SimClockServer(tmp_path / "other.sock", name=f"hil-test-{os.getpid()}-other")
    try:
        with pytest.raises(OSError, match=f"the clock cannot listen on 127.0.0.1:{taken}: "
                                          "Address already in use"):
            other.listen("127.0.0.1", taken, gate)
    finally:
        other.close()


def test_hil_run_remote_names_the_robots_that_never_came(tmp_path: Path) -> None:
    out = subprocess.run(
        [sys.executable, "-m", "hil.cli", "run", "--remote", "127.0.0.1", "--remote-wait", "1",
         "--robots", "2", "--camera", "none", "--duration", "2", "--runs", str(tmp_path)],
        capture_output=True, text=True, timeout=120, cwd=REPO)
    assert out.returncode == 2, out.stderr[-2000:]
    last = out.stderr.strip().splitlines()[-1]
    assert "never came within 1 s: robot1, robot2" in last, out.stderr[-2000:]
    assert "robot 1: on its computer run: " in out.stderr


def _namespaces() -> set[str]:
    listed = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True, check=True)
    return {line.split()[0] for line in listed.stdout.splitlines() if line.strip()}


def _links() -> set[str]:
    listed = subprocess.run(["ip", "-o", "link"], capture_output=True, text=True, check=True)
    return {line.split(":")[1].strip().split("@")[0] for line in listed.stdout.splitlines()}


def _remote_team(tmp_path: Path, *args: str, timeout: float) -> list[dict[str, Any]]:
    """Run the script; its JSON lines. Every namespace and link it made is gone after."""
    if os.geteuid() != 0:
        pytest.skip(NEEDS_ROOT)
    before = (_namespaces(), _links())
    out = subprocess.run([sys.executable, str(SCRIPT), "--runs", str(tmp_path), *args],
                         capture_output=True, text=True, timeout=timeout, cwd=REPO)
    assert (_namespaces(), _links()) == before, "namespaces or links left behind"
    assert out.returncode == 0, out.stderr[-3000:]
    return [json.loads(line) for line in out.stdout.splitlines()]


def test_lockstep_across_namespaces_is_the_local_run(tmp_path: Path) -> None:
    local, compared, remote = _remote_team(tmp_path, "--compare-local", "--task", "none",
                                           "--duration", "6", timeout=240)
    assert compared["compare"]["same"], compared
    assert remote["sim_seconds"] == local["sim_seconds"] == 6.0
    assert remote["robots"]["1"]["base"]["frames_ok"] > 0 and remote["camera_frames"] > 0


@pytest.mark.slow
def test_the_default_find_run_across_namespaces_is_the_local_run(tmp_path: Path) -> None:
    local, compared, remote = _remote_team(tmp_path, "--compare-local", timeout=900)
    assert compared["compare"]["same"], compared
    assert remote["verdict"]["outcome"] == "converged"


@pytest.mark.slow
def test_a_cut_link_is_a_death_and_the_team_carries_on(tmp_path: Path) -> None:
    (remote,) = _remote_team(tmp_path, "--cut", "2@12", "--cut-for", "8", timeout=900)
    assert [d["name"] for d in remote["deaths"]] == ["robot2"]
    assert remote["deaths"][0]["exit_code"] is None and 12 <= remote["deaths"][0]["t"] < 60
    noticed = [(m["by"], m["robot"], m["event"]) for m in remote["membership"]]
    assert (1, 2, "dead") in noticed and (1, 2, "rejoined") in noticed
    assert remote["verdict"]["outcome"] == "converged"


def test_a_rebooted_computer_is_not_told_where_it_stands() -> None:
    """After a reboot the robot's program runs without the start pose the testbed printed
    (where it was switched on): it localizes on the map (``--start unknown``)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("remote_team", SCRIPT)
    assert spec is not None and spec.loader is not None
    script = importlib.util.module_from_spec(spec)
    sys.modules["remote_team"] = script  # its dataclasses look their module up
    try:
        spec.loader.exec_module(script)
    finally:
        del sys.modules["remote_team"]
    first = ["hivemind", "robot", "--map", "w.toml", "--start", "a3", "--heading", "90.0",
             "--offset=0.4,-1.2", "--robot", "2"]
    assert script.rebooted(first) == ["hivemind", "robot", "--map", "w.toml", "--robot", "2",
                                      "--start", "unknown"]
