"""``hil base serve`` as a user runs it: a child process, JSON lines, a driver on the link."""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
from pathlib import Path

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


def test_serve_prints_a_line_per_robot_and_serves_until_sigterm(tmp_path: Path) -> None:
    proc = subprocess.Popen(
        [sys.executable, "-m", "hil.cli", "base", "serve", "--world", "worlds/nu-3west.toml",
         "--robots", "2", "--run-dir", str(tmp_path)],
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
        finally:
            driver.close()
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err[-2000:].decode(errors="replace")
    counters = [json.loads(line) for line in (reader.buf + out).splitlines()]
    assert [c["robot"] for c in counters] == [1, 2]
    second = counters[1]["counters"]
    assert second["frames_ok"] >= 8 and second["bad_checksum"] == 0 and second["resyncs"] == 0
    assert not list(tmp_path.glob("robot*.tty"))  # links removed on exit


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
    try:
        line = Lines(proc).next()
        st = os.stat(str(line["tty"]))
        assert stat.S_IMODE(st.st_mode) == 0o660 and st.st_gid == os.getgid()
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0
