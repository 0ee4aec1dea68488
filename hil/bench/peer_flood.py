"""A flood against a real peer process: does it cost CPU, or membership?

Two real ``hivemind peer`` processes (robots 1 and 2) share a UDP broadcast port on
127.255.255.255, on the wall clock, robot 1 with the given ``--batch``. After a warm-up of two
periods this process floods the port at ``rate`` datagrams a second for ``flood_s``:

* without a team key, valid datagrams from robot 3 (which runs nowhere), each with the next
  sequence number, so that every one passes every check and is decoded;
* with a key, replays of robot 2's own latest datagram (captured off the air: no key needed).

Then it reads robot 1's log: whether it declared robot 2 (alive all along) dead, when, and its
counters. ``kernel_lost_share`` is the share of what was sent to robot 1 (the flood, robot 2's
datagrams, its own echoes) that it never took: the kernel dropped it from a full receive
buffer.
"""

from __future__ import annotations

import json
import os
import socket
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import hivemind
from hil.run.supervisor import Supervisor
from hil.testing.leaks import cpu_seconds
from hil.testing.net import free_udp_port
from hivemind.peer.catalog import demo_values_77, peer_comm_77
from hivemind.peer.incarnation import STATE_ENV
from hivemind.peer.wire import build, encode_body, peek_sender

BROADCAST = "127.255.255.255"
FLOOD_ID = 3


@dataclass
class FloodConfig:
    rate: float = 10_000.0
    flood_s: float = 10.0
    batch: float = 0.1
    period: float = 1.0
    timeout: float = 10.0
    team_key: str | None = None
    after_s: float = 3.0  # how long the peers run on after the flood
    rcvbuf: int | None = None  # the receive buffer the peers ask for (None: the default)


def _peer_argv(robot: int, port: int, cfg: FloodConfig) -> list[str]:
    url = f"udp-broadcast://{BROADCAST}:{port}"
    if cfg.rcvbuf is not None:
        url += f"?rcvbuf={cfg.rcvbuf}"
    return [sys.executable, "-m", "hivemind.cli", "peer", "--id", str(robot),
            "--net", url, "--period", str(cfg.period),
            "--timeout", str(cfg.timeout), "--batch", str(cfg.batch)]


def _env(cfg: FloodConfig, state: str) -> dict[str, str]:
    env = dict(os.environ)
    root = str(Path(hivemind.__file__).resolve().parent.parent)
    env["PYTHONPATH"] = os.pathsep.join([root, env.get("PYTHONPATH", "")])
    env.pop("HIVEMIND_TEAM_KEY", None)
    if cfg.team_key:
        env["HIVEMIND_TEAM_KEY"] = cfg.team_key
    env[STATE_ENV] = state
    return env


def _capture(port: int, sender: int, within: float) -> bytes:
    """The first datagram of ``sender`` heard on the port within ``within`` seconds."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(("", port))
        sock.settimeout(0.1)
        deadline = time.monotonic() + within
        while time.monotonic() < deadline:
            try:
                data = sock.recv(2048)
            except TimeoutError:
                continue
            if peek_sender(data) == sender:
                return data
    raise RuntimeError(f"robot {sender} was not heard on port {port} within {within:g} s")


def flood(port: int, cfg: FloodConfig, replayed: bytes | None) -> int:
    """Send to the port at ``cfg.rate`` for ``cfg.flood_s`` (paced in 2 ms slices); returns
    how many datagrams went. Forged datagrams are framed beforehand, so the pace is the
    socket's, not the encoder's."""
    total = int(cfg.rate * cfg.flood_s) + 1
    if replayed is not None:
        datagrams = [replayed] * total
    else:
        schema = peer_comm_77(FLOOD_ID).schema
        values = demo_values_77(FLOOD_ID, 0)
        body = encode_body([], [d.canonical(values[d.name]) for d in schema.decls],
                           schema.decls)
        datagrams = [build(body, sender=FLOOD_ID, incarnation=77, sequence=n,
                           schema_id=schema.schema_id)[0] for n in range(total)]
    sent = 0
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
        start = time.monotonic()
        while (elapsed := time.monotonic() - start) < cfg.flood_s and sent < total:
            while sent < min(total, cfg.rate * elapsed):
                try:
                    sock.sendto(datagrams[sent], (BROADCAST, port))
                except OSError:
                    break  # a full send buffer: try again next slice
                sent += 1
            time.sleep(0.002)
    return sent


def _records(log: Path) -> list[dict[str, Any]]:
    out = []
    for line in log.read_text(errors="replace").splitlines():
        text = line.removeprefix("READY ")
        if text.startswith("{"):
            out.append(json.loads(text))
    return out


def run_flood(cfg: FloodConfig) -> dict[str, Any]:
    port = free_udp_port()
    with tempfile.TemporaryDirectory() as tmp:
        sup = Supervisor(Path(tmp), env=_env(cfg, tmp))
        try:
            for robot in (1, 2):
                sup.launch(f"robot{robot}", _peer_argv(robot, port, cfg))
            for child in sup.children.values():
                sup.wait_ready(child, timeout=60.0)
            replayed = _capture(port, 2, 5 * cfg.period) if cfg.team_key else None
            time.sleep(2 * cfg.period)  # warm-up: each has heard the other
            receiver = sup.children["robot1"].pid
            # the peers' wall clock is the system's monotonic clock: their times compare
            cpu0, began = cpu_seconds(receiver), time.monotonic()
            sent = flood(port, cfg, replayed)
            flood_cpu = cpu_seconds(receiver) - cpu0
            flood_wall = time.monotonic() - began
            time.sleep(cfg.after_s)
        finally:
            sup.stop_all()
        records = _records(sup.children["robot1"].log_path)
    return _report(cfg, records, sent, began, flood_wall, flood_cpu)


def _report(cfg: FloodConfig, records: list[dict[str, Any]], sent: int, began: float,
            flood_wall: float, flood_cpu: float) -> dict[str, Any]:
    ready = next(r for r in records if r["event"] == "ready")
    stopped: dict[str, Any] = next((r for r in records if r["event"] == "stopped"),
                                   {"stats": {}})
    stats: dict[str, Any] = stopped["stats"]
    deaths = [r for r in records if r["event"] == "died" and r["robot"] == 2]
    periods = stats.get("periods", 0)
    expected = sent + 2 * periods  # the flood, robot 2's datagrams and its own echoes
    taken = stats.get("received", 0)
    return {
        "attack": "flood",
        "team_key": bool(cfg.team_key),
        "flood": "replays of robot 2's datagram" if cfg.team_key else
                 f"valid datagrams from robot {FLOOD_ID}, each a new sequence number",
        "batch_s": cfg.batch,
        "rate_asked_per_s": cfg.rate,
        "flood_sent": sent,
        "flood_rate_per_s": round(sent / flood_wall, 1),
        "flood_s": round(flood_wall, 2),
        "receiver_took": taken,
        "kernel_lost_share": round(max(0.0, 1 - taken / expected), 4) if expected else 0.0,
        "receiver_cpu_share_of_a_core": round(flood_cpu / flood_wall, 3),
        "receive_buffer_bytes": ready.get("receive_buffer"),
        "flooded_batches": stopped.get("flooded_batches"),
        "teammate_declared_dead": len(deaths),
        "teammate_died_s_into_flood": round(deaths[0]["t"] - began, 2) if deaths else None,
        "drops": stats.get("drops", {}),
        "targets": {"no_live_robot_declared_dead": not deaths},
    }
