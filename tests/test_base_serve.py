"""``hil base serve`` as a user runs it: a child process, JSON lines, a driver on the link."""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
from pathlib import Path

from hil.testing.leaks import reaped
from hivemind.drivers.rflex_base import RflexBase

REPO = Path(__file__).resolve().parent.parent


class Lines:
    """JSON lines from a child's stdout, with a hang guard (select, never sleep)."""

    def __init__(self, proc: subprocess.Popen[bytes]) -> None:
        assert proc.stdout is not None
        self.fd = proc.stdout.fileno()
        self.buf = b""

    def next(self, guard_s: float = 30.0) -> dict[str, object]:
        while b"\n" not in self.buf:
            ready, _, _ = select.select([self.fd], [], [], guard_s)
            assert ready, "hil base serve printed nothing"
            chunk = os.read(self.fd, 65536)
            assert chunk, "hil base serve exited early"
            self.buf += chunk
        line, self.buf = self.buf.split(b"\n", 1)
        return dict(json.loads(line))


def hil_ps(runs: Path) -> str:
    return subprocess.run([sys.executable, "-m", "hil.cli", "ps", "--runs", str(runs)],
                          capture_output=True, text=True, timeout=60, check=True).stdout


def test_serve_prints_a_line_per_robot_and_serves_until_sigterm(tmp_path: Path) -> None:
    run_dir = tmp_path / "serve"
    proc = subprocess.Popen(
        [sys.executable, "-m", "hil.cli", "base", "serve", "--world", "worlds/nu-3west.toml",
         "--robots", "2", "--run-dir", str(run_dir)],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        reader = Lines(proc)
        lines = [reader.next(), reader.next()]
        assert [line["robot"] for line in lines] == [1, 2]
        for line in lines:
            assert str(line["tty"]).startswith("/dev/pts/")
            assert os.readlink(str(line["link"])) == line["tty"]
        driver = RflexBase(str(lines[1]["link"]), open_timeout_s=10.0)
        driver.open()  # real time: the first odometry report arrives within 0.1 s
        try:
            assert driver.ready and driver.odometry.x == 0.0
            for _ in range(60):  # hang guard: the counters are rewritten every second
                listed = hil_ps(tmp_path)
                if "counters: frames_ok" in listed and "frames_ok 0," not in \
                        listed.split("robot 2:")[1]:
                    break
        finally:
            driver.close()
        assert f"{run_dir}  (base serve pid {proc.pid}" in listed
        assert "lost to load" in listed  # what the machine's load has cost, live
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err[-2000:].decode(errors="replace")
    *counters, serve = [json.loads(line) for line in (reader.buf + out).splitlines()]
    assert [c["robot"] for c in counters] == [1, 2]
    second = counters[1]["counters"]
    assert second["frames_ok"] >= 8 and second["bad_checksum"] == 0 and second["resyncs"] == 0
    assert serve["serve"]["wall_s"] > 0 and serve["serve"]["lost_s"] >= 0
    assert not list(run_dir.glob("robot*.tty"))  # links removed on exit
    assert hil_ps(tmp_path).strip() == "no live runs"


def test_sim_time_lost_to_load_is_counted_and_warned(tmp_path: Path) -> None:
    """A machine that stalls the serving loop for 0.8 s (an injected clock jumps): the world
    does not race to catch up; the skipped time is counted, and said as it happens."""
    from hil.devices.rflex_base import BaseServer, open_bases
    from hil.world.pybullet_world import World
    from hivemind.worldfile import load_world

    ticks = iter(range(10**6))

    def clock() -> float:  # 1 ms a call, and one stall of 0.8 s at the 500th call
        n = next(ticks)
        return n * 0.001 + (0.8 if n >= 500 else 0.0)

    warnings: list[str] = []
    with World(load_world(REPO / "worlds" / "nu-3west.toml"), 1) as world:
        bases = open_bases(world, tmp_path)
        try:
            server = BaseServer(world, bases, clock=clock)
            server.warn = warnings.append
            server.run(lambda: False, duration=2.0)
        finally:
            for b in bases:
                b.close()
    figures = server.stats.asdict()
    assert figures["resyncs"] == 1 and 0.75 < figures["lost_s"] < 0.85
    assert figures["sim_s"] < figures["wall_s"] - 0.75
    assert len(warnings) == 1 and "behind real time" in warnings[0]
    assert f"fell {figures['lost_s']:.2f} s" in warnings[0]


def test_the_ptys_can_be_opened_to_a_group(tmp_path: Path) -> None:
    """--tty-mode and --tty-group: a driver run by another user of the group can open the
    base (the system makes ptys crw------- for their owner only)."""
    import grp
    import stat

    group = grp.getgrgid(os.getgid()).gr_name
    proc = subprocess.Popen(
        [sys.executable, "-m", "hil.cli", "base", "serve", "--world", "worlds/nu-3west.toml",
         "--robots", "1", "--run-dir", str(tmp_path), "--tty-mode", "660", "--tty-group",
         group], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    with reaped(proc):
        line = Lines(proc).next()
        st = os.stat(str(line["tty"]))
        assert stat.S_IMODE(st.st_mode) == 0o660 and st.st_gid == os.getgid()
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=30)
    assert proc.returncode == 0
