"""``hil bench peer``: what the peer layer costs on the network and the CPU.

N real ``hivemind peer`` processes (robot ids 1..N) broadcast the section 7.7
value set (8 values, a corridor matrix over 11 landmarks, 32 roles) through
the testbed's radio relay over UDP, on the wall clock. After every robot is up
and a warm-up of two periods, the relay's record of every datagram over a
window of S seconds gives the rates and sizes; the shares of 802.11b are of its
11 Mbit/s, per robot and for the team (the seed's section 5.4.1 figure is
per robot, payload only).

Separately, in this process, it times one decision cycle of a robot in a
10-member team (console + 9 robots): decoding the nine datagrams its
teammates sent in one period and aggregating all joint beliefs.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

import hivemind
from hil.devices.radio import RadioMedium, RadioRelay
from hil.run.supervisor import Supervisor
from hivemind.benchmarks import conditions, percentiles
from hivemind.command_line import for_people
from hivemind.drivers.clock import WallClock
from hivemind.peer import PeerConfig, PeerCore
from hivemind.peer.catalog import demo_values_77, landmark_pair, peer_comm_77

BITS_80211B = 11e6
UDP_IP_HEADERS = 28


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "peer",
        help="bandwidth and decode cost of the peer layer (section 7.7 value set)",
        description=for_people(__doc__),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--robots", type=int, default=3, help="robot processes (3)")
    p.add_argument("--seconds", type=float, default=60.0, help="measurement window (60)")
    p.add_argument("--period", type=float, default=1.0, help="broadcast period (1 s)")
    p.add_argument("--roles-known", type=int, default=4, help="roles with a location (4)")
    p.add_argument("--team-key", help="authenticate datagrams (adds an 8-byte tag)")
    p.add_argument("--cycles", type=int, default=2000, help="decode cycles to time (2000)")
    p.add_argument("--json", action="store_true", help="print the JSON object only")
    p.set_defaults(func=main)


# ---------------------------------------------------------------- network


def measure_network(
    robots: int, seconds: float, period: float, roles_known: int, team_key: str | None
) -> dict[str, Any]:
    clock = WallClock()
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(Path(hivemind.__file__).resolve().parent.parent), env.get("PYTHONPATH", "")]
    )
    if team_key:
        env["HIVEMIND_TEAM_KEY"] = team_key
    else:
        env.pop("HIVEMIND_TEAM_KEY", None)
    medium = RadioMedium()
    with RadioRelay(medium, clock=clock) as relay, tempfile.TemporaryDirectory() as tmp:
        sup = Supervisor(Path(tmp), env=env)
        try:
            for r in range(1, robots + 1):
                argv = [sys.executable, "-m", "hivemind.cli", "peer", "--id", str(r)]
                argv += ["--net", relay.peer_url(), "--period", str(period)]
                argv += ["--max-team", str(max(10, robots + 1))]
                argv += ["--roles-known", str(roles_known)]
                sup.start(f"robot{r}", argv)
            t0 = clock.now() + 2 * period  # warm-up: everyone has heard everyone
            clock.sleep_until(t0 + seconds)
            t1 = t0 + seconds
        finally:
            sup.stop_all()
        stats = [_stopped_stats(child.log_path) for child in sup.children.values()]
    window = [rec for rec in medium.records if t0 <= rec.t < t1]
    per_robot = Counter(rec.sender for rec in window)
    sizes = [rec.size for rec in window]
    expected = seconds / period
    deviation = max(abs(per_robot.get(r, 0) - expected) for r in range(1, robots + 1))
    total_bytes = sum(sizes)
    bytes_per_robot_s = total_bytes / robots / seconds
    dgrams_per_robot_s = len(window) / robots / seconds
    return {
        "robots": robots,
        "datagrams_per_robot_per_s": round(dgrams_per_robot_s, 4),
        "bytes_per_datagram": round(statistics.fmean(sizes), 2) if sizes else 0.0,
        "bytes_per_datagram_max": max(sizes, default=0),
        "bytes_per_robot_per_s": round(bytes_per_robot_s, 2),
        "share_of_80211b": round(8 * bytes_per_robot_s / BITS_80211B, 7),
        "team_share_of_80211b": round(8 * bytes_per_robot_s * robots / BITS_80211B, 7),
        "share_of_80211b_with_udp_ip_headers": round(
            8 * (bytes_per_robot_s + UDP_IP_HEADERS * dgrams_per_robot_s) / BITS_80211B, 7
        ),
        "datagrams_per_robot": {str(r): per_robot.get(r, 0) for r in range(1, robots + 1)},
        "expected_per_robot": expected,
        "max_deviation_per_minute": round(deviation * 60.0 / seconds, 3),
        "robot_stats": {"skipped_periods": sum(s.get("skipped_periods", 0) for s in stats)},
    }


def _stopped_stats(log_path: Path) -> dict[str, Any]:
    for line in reversed(log_path.read_text(errors="replace").splitlines()):
        if line.startswith("{") and '"stopped"' in line:
            stats: dict[str, Any] = json.loads(line)["stats"]
            return stats
    return {}


# ---------------------------------------------------------------- CPU


def team_datagrams(
    members: int, cycles: int, roles_known: int, team_key: bytes | None
) -> list[list[bytes]]:
    """Per cycle, the datagrams robot 1's teammates send (console 0 and robots 2..)."""
    cores = [
        PeerCore(
            peer_comm_77(r).schema,
            PeerConfig(robot_id=r, max_team=members, team_key=team_key),
            incarnation=1000 + r,
            now=0.0,
        )
        for r in range(members)
    ]
    out = []
    for cycle in range(cycles):
        now = float(cycle)
        sent = []
        for c in cores:
            c.set_values(demo_values_77(c.robot_id, cycle, roles_known=roles_known))
            sent += [(c.robot_id, d) for d in c.tick(now)]
        for c in cores:  # everyone hears everyone: full TFA blocks
            for _, d in sent:
                c.receive(d, now + 0.01)
        out.append([d for sender, d in sent if sender != 1])
    return out


def decode_aggregate_ms(
    members: int = 10, cycles: int = 2000, roles_known: int = 4, team_key: bytes | None = None
) -> dict[str, float]:
    batches = team_datagrams(members, cycles, roles_known, team_key)
    config = PeerConfig(robot_id=1, max_team=members, team_key=team_key)
    rx = PeerCore(peer_comm_77(1).schema, config, incarnation=1, now=0.0)
    times = []
    for cycle, batch in enumerate(batches):
        now = cycle + 0.02
        start = time.perf_counter()
        for d in batch:
            rx.receive(d, now)
        rx.joint_beliefs()
        times.append(time.perf_counter() - start)
    assert rx.stats.accepted == sum(map(len, batches)), rx.stats.as_dict()
    ms = percentiles([1e3 * t for t in times], (50, 99), digits=4)
    return {
        "mean": round(1e3 * statistics.fmean(times), 4),
        "median": ms["median"],
        "p99": ms["p99"],
        "datagrams_per_cycle": members - 1,
    }


def worst_case_datagram(members: int = 10, team_key: bytes | None = None) -> int:
    """Bytes of the largest 7.7 robot datagram: every role located, every corridor searched,
    the longest integers, a full TFA block. (Robots send no bindings: the console does.)"""
    cfg = PeerConfig(robot_id=1, max_team=members, team_key=team_key)
    core = PeerCore(peer_comm_77(1).schema, cfg, incarnation=1, now=0.0)
    for r in range(members):
        if r != 1:
            other_cfg = PeerConfig(robot_id=r, max_team=members, team_key=team_key)
            other = PeerCore(peer_comm_77(r).schema, other_cfg, incarnation=r, now=0.0)
            assert core.receive(other.tick(0.0)[0], 0.0) is None
    core.set_values(
        {
            "role_bindings": None,
            "searched": ((1 << 11) - 1,) * 11,
            "self_know_location": (1 << 32) - 1,
            "role_locations": (landmark_pair(10, 10),) * 32,
            "source_node": 10,
            "dest_node": 10,
            "base_x": -(1 << 31),
            "base_y": -(1 << 31),
        }
    )
    return max(map(len, core.tick(0.0)))


# ---------------------------------------------------------------- command


def run(args: argparse.Namespace) -> dict[str, Any]:
    key = args.team_key.encode() if args.team_key else None
    net = measure_network(args.robots, args.seconds, args.period, args.roles_known, args.team_key)
    cpu = decode_aggregate_ms(10, args.cycles, args.roles_known, key)
    worst = worst_case_datagram(10, key)
    result: dict[str, Any] = {
        "bench": "peer",
        "conditions": conditions(**{
            "robots": args.robots,
            "seconds": args.seconds,
            "period": args.period,
            "signal_set": "seed section 7.7: 8 values, corridor matrix of 11 landmarks, 32 roles",
            "roles_known": args.roles_known,
            "team_key": bool(key),
            "transport": "udp:// through hil.devices.radio.RadioRelay (no loss), wall clock",
            "processes": "one 'hivemind peer' OS process per robot",
        }),
        **net,
        "decode_aggregate_ms_per_cycle_10_robots": cpu,
        "worst_case_bytes_per_datagram_10_robots": worst,
    }
    result["targets"] = {
        "one_datagram_per_period_within_1_per_min": result["max_deviation_per_minute"] <= 1.0,
        "bytes_per_datagram_le_200": result["bytes_per_datagram_max"] <= 200,
        "worst_case_le_200": worst <= 200,
        "decode_aggregate_lt_1ms": cpu["p99"] < 1.0,
    }
    return result


def main(args: argparse.Namespace) -> int:
    result = run(args)
    print(json.dumps(result) if args.json else json.dumps(result, indent=2))
    return 0
