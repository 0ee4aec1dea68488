"""``hil bench peer``: what the peer layer costs on the network and the CPU.

N real ``hivemind peer`` processes (robot ids 1..N) broadcast the section 7.7
value set (8 values, a corridor matrix over 11 landmarks, 32 roles) through
the testbed's radio relay over UDP, on the wall clock. After every robot is up
and a warm-up of two periods, the relay's record of every datagram over a
window of S seconds gives the rates and sizes; the shares of 802.11b are of its
11 Mbit/s, per robot and for the team (the seed's section 5.4.1 figure is
per robot, payload only).

For each team it also reads, from the operating system, the CPU each peer process used
over the window (as a share of one core, and the team's share of the whole machine), its
resident and unique memory, how long all N took to start, and the relay's own CPU.

With ``--attack`` it measures something else: how a team heals from replayed, forged and
corrupted datagrams, sequence jumps, a spoofed console and an old life replayed
(``hil.bench.peer_attacks``), or whether a flood of 10,000 datagrams a second gets a live
teammate declared dead (``--attack flood``, real processes: ``hil.bench.peer_flood``).

Separately, in this process, it times one decision cycle of a robot in a
10-member team (console + 9 robots): decoding the nine datagrams its
teammates sent in one period and aggregating all joint beliefs once, per datagram. Two
workloads: ``every_value_changes`` (the demo tour: a new landmark and role locations every
period, the worst case) and ``position_changes`` (base_x, base_y change every period, the
rest every 10th, as a robot driving down a corridor).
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
from hil.bench.peer_attacks import ATTACKS, AttackConfig, run_attack
from hil.bench.peer_flood import FloodConfig, run_flood
from hil.devices.radio import RadioMedium, RadioRelay
from hil.run.supervisor import Supervisor
from hil.testing.leaks import cpu_seconds, memory_mb
from hivemind.benchmarks import conditions, percentiles
from hivemind.command_line import count, for_people, number
from hivemind.drivers.clock import WallClock
from hivemind.peer import PeerConfig, PeerCore
from hivemind.peer.catalog import demo_values_77, landmark_pair, peer_comm_77
from hivemind.peer.incarnation import STATE_ENV

BITS_80211B = 11e6
UDP_IP_HEADERS = 28


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "peer",
        help="bandwidth and decode cost of the peer layer (section 7.7 value set)",
        description=for_people(__doc__),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--robots", type=_team_sizes, default=[3],
                   help="robot processes, or a list of team sizes: 10,50,100 (3)")
    p.add_argument("--seconds", type=number("--seconds", above=0), default=60.0,
                   help="measurement window (60)")
    p.add_argument("--period", type=number("--period", above=0), default=1.0,
                   help="broadcast period (1 s)")
    p.add_argument("--batch", type=number("--batch", lo=0), default=0.1,
                   help="each peer's --batch: take datagrams every B s (0.1; 0 = wake for each)")
    p.add_argument("--roles-known", type=count(0, 1000, "--roles-known"), default=4,
                   help="roles with a location (4)")
    p.add_argument("--team-key", help="authenticate datagrams (adds an 8-byte tag)")
    p.add_argument("--cycles", type=count(1, 10_000_000, "--cycles"), default=2000,
                   help="decode cycles to time (2000)")
    p.add_argument("--attack", choices=(*ATTACKS, "flood"),
                   help="instead: attack a simulated team (replay, forge, bitflip, seq-jump, "
                        "console-spoof, old-life; hil.bench.peer_attacks) and report heal_s "
                        "and phantom_s; or flood a real peer process (flood; "
                        "hil.bench.peer_flood)")
    p.add_argument("--flood-rate", type=number("--flood-rate", above=0), default=10_000.0,
                   help="--attack flood: datagrams a second (10000)")
    p.add_argument("--rcvbuf", type=count(1, 1 << 30, "--rcvbuf"),
                   help="--attack flood: the receive buffer the peers ask for, bytes "
                        "(default: the transport's, 1 MiB)")
    p.add_argument("--forge-count", type=count(0, 1_000_000, "--forge-count"), default=1,
                   help="--attack forge: datagrams the key holder sends (1; 0 = a stream)")
    p.add_argument("--attack-seconds", type=number("--attack-seconds", above=0), default=10.0,
                   help="--attack replay/bitflip (and a forge stream): how long (10 s)")
    p.add_argument("--seed", type=int, default=0, help="--attack: the run's seed (0)")
    p.add_argument("--json", action="store_true", help="print the JSON object only")
    p.set_defaults(func=main)


def _team_sizes(text: str) -> list[int]:
    try:
        sizes = [int(part) for part in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--robots must be whole numbers, got {text!r}")\
            from None
    if not sizes or not all(1 <= n <= 200 for n in sizes):
        raise argparse.ArgumentTypeError(f"--robots must be 1 to 200 each, got {text!r}")
    return sizes


# ---------------------------------------------------------------- network


def measure_network(
    robots: int, seconds: float, period: float, roles_known: int, team_key: str | None,
    progress: Any = None, batch: float = 0.1,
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
        sup = Supervisor(Path(tmp), env={**env, STATE_ENV: tmp})
        try:
            launched = time.monotonic()
            for r in range(1, robots + 1):
                argv = [sys.executable, "-m", "hivemind.cli", "peer", "--id", str(r)]
                argv += ["--net", relay.peer_url(), "--period", str(period)]
                argv += ["--max-team", str(max(10, robots + 1))]
                argv += ["--roles-known", str(roles_known), "--batch", str(batch)]
                sup.launch(f"robot{r}", argv)
            for child in sup.children.values():
                sup.wait_ready(child, timeout=120.0)
            startup_s = time.monotonic() - launched
            if progress:
                progress(f"  {robots} peers up in {startup_s:.1f} s; measuring {seconds:g} s")
            started = clock.now()
            t0 = started + 2 * period  # warm-up: everyone has heard everyone
            clock.sleep_until(t0)
            pids = [child.pid for child in sup.children.values()]
            cpu0, relay0 = [cpu_seconds(pid) for pid in pids], cpu_seconds(os.getpid())
            clock.sleep_until(t0 + seconds)
            t1 = t0 + seconds
            cpu = [cpu_seconds(pid) - c for pid, c in zip(pids, cpu0, strict=True)]
            relay_cpu = cpu_seconds(os.getpid()) - relay0
            memory = [memory_mb(pid) for pid in pids]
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
        "max_deviation": round(deviation, 3),
        "max_deviation_per_minute": round(deviation * 60.0 / seconds, 3),
        "robot_stats": {"skipped_periods": sum(s.get("skipped_periods", 0) for s in stats)},
        "startup_s_all_robots": round(startup_s, 2),
        "cpu_share_per_peer": _spread([c / seconds for c in cpu], 5),
        "team_share_of_machine": round(sum(cpu) / seconds / (os.cpu_count() or 1), 4),
        "relay_share_of_a_core": round(relay_cpu / seconds, 4),
        "rss_mb_per_peer": _spread([m["rss"] for m in memory], 1),
        "uss_mb_per_peer": _spread([m["uss"] for m in memory], 1),
        "cpu_count": os.cpu_count(),
    }


def _spread(values: list[float], digits: int) -> dict[str, float]:
    return {"mean": round(statistics.fmean(values), digits), "max": round(max(values), digits)}


def _stopped_stats(log_path: Path) -> dict[str, Any]:
    for line in reversed(log_path.read_text(errors="replace").splitlines()):
        if line.startswith("{") and '"stopped"' in line:
            stats: dict[str, Any] = json.loads(line)["stats"]
            return stats
    return {}


# ---------------------------------------------------------------- CPU


def team_datagrams(
    members: int, cycles: int, roles_known: int, team_key: bytes | None, hold: int = 1
) -> list[list[bytes]]:
    """Per cycle, the datagrams robot 1's teammates send (console 0 and robots 2..); with
    ``hold`` > 1 only the position changes every cycle, the rest every ``hold`` cycles."""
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
            values = demo_values_77(c.robot_id, cycle // hold, roles_known=roles_known)
            moving = demo_values_77(c.robot_id, cycle, roles_known=roles_known)
            c.set_values({**values, "base_x": moving["base_x"], "base_y": moving["base_y"]}
                         if "base_x" in values else values)
            sent += [(c.robot_id, d) for d in c.tick(now)]
        for c in cores:  # everyone hears everyone: full TFA blocks
            for _, d in sent:
                c.receive(d, now + 0.01)
        out.append([d for sender, d in sent if sender != 1])
    return out


def decode_aggregate_ms(
    members: int = 10, cycles: int = 2000, roles_known: int = 4, team_key: bytes | None = None,
    hold: int = 1,
) -> dict[str, float]:
    batches = team_datagrams(members, cycles, roles_known, team_key, hold)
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
        "us_per_datagram": round(1e3 * ms["median"] / (members - 1), 2),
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


def run(args: argparse.Namespace, progress: Any = None) -> dict[str, Any]:
    key = args.team_key.encode() if args.team_key else None
    teams = []
    for robots in args.robots:
        if progress:
            progress(f"bench peer: starting {robots} peer processes ...")
        teams.append(measure_network(robots, args.seconds, args.period, args.roles_known,
                                     args.team_key, progress, args.batch))
    cpu = {workload: decode_aggregate_ms(10, args.cycles, args.roles_known, key, hold)
           for workload, hold in (("every_value_changes", 1), ("position_changes", 10))}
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
            "batch_s": args.batch,
        }),
        "teams": teams,
        "decode_aggregate_ms_per_cycle_10_robots": cpu,
        "worst_case_bytes_per_datagram_10_robots": worst,
    }
    result["targets"] = {
        # a period's datagram may fall either side of the window's edges, no more
        "one_datagram_per_period_give_or_take_the_window_edge": all(
            t["max_deviation"] <= 1.0 for t in teams),
        "no_skipped_periods": all(t["robot_stats"]["skipped_periods"] == 0 for t in teams),
        "bytes_per_datagram_le_200_teams_of_10": all(
            t["bytes_per_datagram_max"] <= 200 for t in teams if t["robots"] <= 10),
        "worst_case_le_200": worst <= 200,
        "decode_aggregate_lt_1ms": all(c["p99"] < 1.0 for c in cpu.values()),
        "decode_aggregate_le_20us_per_datagram": {
            w: c["us_per_datagram"] <= 20.0 for w, c in cpu.items()},
        "team_under_half_the_machine": all(t["team_share_of_machine"] < 0.5 for t in teams),
        "startup_within_60s": all(t["startup_s_all_robots"] <= 60.0 for t in teams),
        "rss_le_60mb_per_peer": all(t["rss_mb_per_peer"]["max"] <= 60.0 for t in teams),
    }
    return result


def main(args: argparse.Namespace) -> int:
    if args.attack == "flood":
        cfg = FloodConfig(rate=args.flood_rate, flood_s=args.attack_seconds, batch=args.batch,
                          period=args.period, team_key=args.team_key, rcvbuf=args.rcvbuf)
        result = {"bench": "peer", "conditions": conditions(
            processes="robots 1 and 2, real 'hivemind peer' processes, wall clock",
            transport="udp-broadcast://127.255.255.255 (real sockets)", period=args.period),
            **run_flood(cfg)}
        print(json.dumps(result) if args.json else json.dumps(result, indent=2))
        return 0
    if args.attack:
        result = run_attack(AttackConfig(args.attack, seed=args.seed, period=args.period,
                                         attack_s=args.attack_seconds,
                                         forge_count=args.forge_count))
        result = {"bench": "peer", "conditions": conditions(
            simulated="robots 1-3, robot 4 from t=7 s; lossless broadcast; 0.1 s steps",
            period=args.period), **result}
        print(json.dumps(result) if args.json else json.dumps(result, indent=2))
        return 0
    result = run(args, None if args.json else _progress)
    print(json.dumps(result) if args.json else json.dumps(result, indent=2))
    return 0


def _progress(line: str) -> None:
    print(line, file=sys.stderr, flush=True)
