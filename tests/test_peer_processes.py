"""Real robot processes over the radio relay: death within timeout + one period,
rejoin within one period of the rebooted robot's first datagram.

Three ``hivemind peer`` OS processes talk through an in-test ``RadioRelay``.
Every wait is on a line the processes print, bounded by a hang guard; nothing
sleeps. The processes' event times are their wall clocks, which are this
machine's CLOCK_MONOTONIC, the same clock as ``time.monotonic()`` here.
"""

from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from hil.devices.radio import RadioRelay

REPO = Path(__file__).resolve().parent.parent
PERIOD = 0.2
TIMEOUT = 1.0
BATCH = 0.1  # hivemind peer's default --batch
GUARD = 15.0  # hang guard for anything that should happen within a few periods
KEY = "test-team-key"

Record = dict[str, Any]


class PeerProcess:
    def __init__(self, robot: int, url: str, log_dir: Path) -> None:
        self.robot = robot
        self.stderr = open(log_dir / f"peer{robot}-{time.monotonic_ns()}.err", "w")  # noqa: SIM115
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "hivemind.cli", "peer", "--id", str(robot), "--net", url]
            + ["--period", str(PERIOD), "--timeout", str(TIMEOUT)],
            cwd=REPO,
            env={**os.environ, "PYTHONPATH": str(REPO), "HIVEMIND_TEAM_KEY": KEY},
            stdout=subprocess.PIPE,
            stderr=self.stderr,
            text=True,
        )
        self.lines: queue.Queue[Record | None] = queue.Queue()
        self.seen: list[Record] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.put(json.loads(line.removeprefix("READY ")))
        self.lines.put(None)

    def mark(self) -> int:
        return len(self.seen)

    def expect(
        self, what: str, match: Callable[[Record], bool], since: int = 0, within: float = GUARD
    ) -> Record:
        """The first record from ``since`` on (read so far, or still to come) that matches."""
        for rec in self.seen[since:]:
            if match(rec):
                return rec
        deadline = time.monotonic() + within
        while True:
            left = deadline - time.monotonic()
            try:
                rec = self.lines.get(timeout=max(0.0, left))
            except queue.Empty:
                rec = None
                left = -1
            if rec is None:
                tail = "".join(Path(self.stderr.name).read_text().splitlines(True)[-20:])
                why = "exited" if left > 0 else f"no such line within {within} s"
                pytest.fail(f"robot {self.robot}: waiting for {what}: {why}\n{self.seen}\n{tail}")
            self.seen.append(rec)
            if match(rec):
                return rec

    def event(self, name: str, robot: int | None = None, since: int = 0, **fields: Any) -> Record:
        return self.expect(
            f"{name} {robot}",
            lambda r: (
                r["event"] == name
                and (robot is None or r.get("robot") == robot)
                and all(r.get(k) == v for k, v in fields.items())
            ),
            since,
        )

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(GUARD)
        self._reader.join(GUARD)
        if self.proc.stdout is not None:
            self.proc.stdout.close()
        self.stderr.close()


@pytest.fixture
def relay() -> Iterator[RadioRelay]:
    with RadioRelay() as r:
        yield r


@pytest.fixture
def spawn(relay: RadioRelay, tmp_path: Path) -> Iterator[Callable[[int], PeerProcess]]:
    started: list[PeerProcess] = []

    def start(robot: int) -> PeerProcess:
        p = PeerProcess(robot, relay.peer_url(), tmp_path)
        started.append(p)
        p.event("ready")
        return p

    try:
        yield start
    finally:
        for p in started:
            p.close()


def test_death_and_rejoin_across_real_processes(spawn: Callable[[int], PeerProcess]) -> None:
    robots = {r: spawn(r) for r in (1, 2, 3)}
    for r, p in robots.items():
        for other in robots:
            if other != r:
                p.event("joined", other)

    survivors = [robots[1], robots[2]]
    marks = [p.mark() for p in survivors]
    killed_at = time.monotonic()
    robots[3].proc.send_signal(signal.SIGKILL)
    robots[3].proc.wait(GUARD)
    for p, since in zip(survivors, marks, strict=True):
        died = p.event("died", 3, since)
        # at most a datagram in flight, taken at the peer's next batch
        assert died["last_heard"] <= killed_at + 0.05 + BATCH
        assert died["t"] - died["last_heard"] >= TIMEOUT
        assert died["t"] - killed_at <= TIMEOUT + PERIOD

    reborn = spawn(3)
    first = reborn.event("sent")
    for p, since in zip(survivors, marks, strict=True):
        back = p.event("rejoined", 3, since, rebooted=True)
        assert back["incarnation"] == reborn.seen[0]["incarnation"]
        assert back["incarnation"] != robots[3].seen[0]["incarnation"]
        assert 0 <= back["t"] - first["t"] <= PERIOD
    for p in (reborn, *survivors):
        p.proc.send_signal(signal.SIGTERM)
        stopped = p.event("stopped")
        assert stopped["reason"] == "signal"
        assert p.proc.wait(GUARD) == 0
    assert stopped["stats"]["drops"].get("bad_tag", 0) == 0
