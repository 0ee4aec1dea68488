"""``hivemind peer``: a robot process that runs only the peer layer.

It broadcasts the section 7.7 value set with demo values and reports on stdout, one JSON
object per line (flushed), so that a supervisor can follow it. The lines:

  READY {"event": "ready", ...}      transport and clock open, about to broadcast (READY is
                                     the launcher's readiness mark); its incarnation, period...
  {"event": "sent", "seq": 0, "t": T, "bytes": B, "fragments": F}
                                     its first period's datagrams left at clock time T
                                     (B bytes in F datagrams, all fragments counted)
  {"event": "joined" | "died" | "rejoined" | "hears_me", "robot": R, "t": T, ...}
                                     membership, as docs/protocol.md section 7 defines it
  {"event": "joint", "t": T, "values": {NAME: VALUE, ...}}
                                     with --joint: its joint beliefs each time they change.
                                     A value this peer aggregates with no_op (a robot does
                                     so for the console's per-robot vectors) prints null.
  {"event": "stopped", "reason": R, "stats": {...}}
                                     on SIGTERM/SIGINT or after --duration: its counters,
                                     every drop reason included

--value NAME=JSON fixes a shared value, as JSON of its kind: a corridor_matrix is a list of
row bit masks (--value searched=[2,0,0,0,0,0,0,0,0,0,0]), a role_predicate an integer bit
mask, a role_function an object of role number to number (--value role_locations='{"2":
1029}'), a small_int an integer (--value source_node=3), bindings a list of [word, roleset]
pairs, null for #f. --no-demo sends #f for every value not fixed so.

Times are the robot's clock (--clock). The incarnation grows from boot to boot
($HIVEMIND_STATE_DIR, docs/protocol.md section 6). The full robot program embeds the same
Peer; this command exists so multi-process tests and benchmarks can use real OS processes.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
from collections.abc import Callable
from dataclasses import asdict
from types import FrameType
from typing import Any

from hivemind.command_line import CommandError, count, number
from hivemind.drivers.clock import Clock, ClockStopped, open_clock
from hivemind.drivers.net import open_transport
from hivemind.peer.awareness import Died, HearsMe, Joined, MembershipEvent, Rejoined
from hivemind.peer.catalog import LANDMARKS_77, demo_values_77, peer_comm_77
from hivemind.peer.core import PeerConfig, PeerCore
from hivemind.peer.errors import PeerMisuse
from hivemind.peer.host import Peer
from hivemind.peer.incarnation import next_incarnation
from hivemind.peer.wire import HEADER

KEY_ENV = "HIVEMIND_TEAM_KEY"


class _Terminate(BaseException):
    pass


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "peer",
        help="run only the HIVEMind peer layer (broadcast demo values, log membership)",
        description=__doc__.split("\n", 2)[2] if __doc__ else None,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--id", type=int, required=True, help="robot id (0 = console)")
    p.add_argument("--net", required=True,
                   help="network URL: udp-broadcast://127.255.255.255:4950 for peers on one "
                        "host, udp-broadcast://255.255.255.255:4950 on a robot LAN, "
                        "udp://RELAY:PORT through the testbed radio relay")
    p.add_argument("--clock", default="wall", help="clock URL (default: wall)")
    p.add_argument("--max-team", type=count(1, 65535, "--max-team"), default=10,
                   help="storage slots (default 10)")
    p.add_argument("--period", type=number("--period", above=0), default=1.0,
                   help="broadcast period, s (default 1)")
    p.add_argument("--timeout", type=number("--timeout", above=0), default=10.0,
                   help="dead after silence, s (10)")
    p.add_argument("--batch", type=number("--batch", lo=0), default=0.1,
                   help="take what arrived every B seconds, as the robot program's 10 Hz cycle "
                        "does, instead of waking for each datagram (0.1; 0 = each datagram, "
                        "for exact arrival times)")
    p.add_argument(
        "--team-key", help=f"team authentication key (or ${KEY_ENV}, or --team-key-file)"
    )
    p.add_argument("--team-key-file", help="file whose contents are the team key")
    p.add_argument("--duration", type=number("--duration", above=0),
                   help="exit after this many seconds")
    p.add_argument("--roles-known", type=int, default=4, help="demo: roles with locations")
    p.add_argument("--landmarks", type=int, default=LANDMARKS_77,
                   help=f"landmarks in the shared matrices (default {LANDMARKS_77})")
    p.add_argument("--value", action="append", default=[], metavar="NAME=JSON",
                   help="send this value instead of the demo one (repeatable; null = #f)")
    p.add_argument("--no-demo", action="store_true", help="send #f for values not given")
    p.add_argument("--joint", action="store_true", help="print joint beliefs when they change")
    p.set_defaults(func=run)


def fixed_values(texts: list[str]) -> dict[str, Any]:
    """``NAME=JSON`` pairs as shared values (lists become tuples, role keys ints)."""
    out: dict[str, Any] = {}
    for text in texts:
        name, sep, raw = text.partition("=")
        if not sep:
            raise ValueError(f"--value {text!r}: expected NAME=JSON")
        value = json.loads(raw)
        if isinstance(value, dict):
            value = {int(k): v for k, v in value.items()}
        elif isinstance(value, list):
            value = tuple(tuple(v) if isinstance(v, list) else v for v in value)
        out[name.strip()] = value
    return out


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, tuple | list):
        return [_jsonable(v) for v in value]
    return value


def team_key(args: argparse.Namespace) -> bytes | None:
    if args.team_key_file:
        with open(args.team_key_file, "rb") as f:
            return f.read().strip() or None
    text = args.team_key if args.team_key is not None else os.environ.get(KEY_ENV)
    return text.encode("utf-8") if text else None


def event_record(event: MembershipEvent) -> dict[str, Any]:
    names = {Joined: "joined", Died: "died", Rejoined: "rejoined", HearsMe: "hears_me"}
    return {"event": names[type(event)], **asdict(event)}


def _emit(record: dict[str, Any], prefix: str = "") -> None:
    """One JSON line on stdout; a reader that went away does not stop the robot."""
    try:
        sys.stdout.write(prefix + json.dumps(record) + "\n")
        sys.stdout.flush()
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)


def _first_period_reporter() -> Callable[[bytes, float], None]:
    """An ``on_send`` that emits a ``sent`` event for the first period's datagrams, every
    fragment counted, once its last fragment has gone."""
    first_bytes = [0]

    def on_send(datagram: bytes, now: float) -> None:
        *_, sequence, index, count, _, _ = HEADER.unpack_from(datagram)
        if sequence == 0:
            first_bytes[0] += len(datagram)
            if index == count - 1:  # the last fragment of the first period
                _emit({"event": "sent", "seq": 0, "t": now, "bytes": first_bytes[0],
                       "fragments": count})

    return on_send


def _emit_ready(args: argparse.Namespace, incarnation: int, schema_id: int, now: float,
                receive_buffer: int | None) -> None:
    _emit(
        {
            "event": "ready",
            "id": args.id,
            "pid": os.getpid(),
            "incarnation": incarnation,
            "net": args.net,
            "period": args.period,
            "timeout": args.timeout,
            "max_team": args.max_team,
            "schema_id": schema_id,
            "receive_buffer": receive_buffer,
            "t": now,
        },
        prefix="READY ",
    )


def _serve(args: argparse.Namespace, core: PeerCore, peer: Peer, clock: Clock,
           fixed: dict[str, Any]) -> None:
    """Step the peer for the run's duration (for ever without one): the demo's values (and
    the fixed ones) set once a period, the joint beliefs emitted as they change."""
    until = None if args.duration is None else clock.now() + args.duration
    joint: dict[str, Any] | None = None
    valued_for = -1  # the sequence number the values were last set for
    while until is None or clock.now() < until:
        if core.sequence != valued_for:  # once a period, not once a datagram heard
            valued_for = core.sequence
            values = {} if args.no_demo else demo_values_77(
                args.id, core.sequence, roles_known=args.roles_known,
                landmarks=args.landmarks)
            core.set_values({**values, **fixed})
        peer.step(None if until is None else max(0.0, until - clock.now()))
        if args.joint and core.joint_beliefs() != joint:
            joint = core.joint_beliefs()
            _emit({"event": "joint", "t": clock.now(), "values": _jsonable(joint)})


def run(args: argparse.Namespace) -> int:
    definition = peer_comm_77(args.id, args.landmarks)
    try:
        fixed = fixed_values(args.value)
        for name, value in fixed.items():
            definition.schema.decls[definition.schema.position(name)].canonical(value)
    except (ValueError, PeerMisuse) as exc:
        raise CommandError(str(exc)) from None
    config = PeerConfig(
        robot_id=args.id,
        max_team=args.max_team,
        period=args.period,
        timeout=args.timeout,
        team_key=team_key(args),
    )
    clock = open_clock(args.clock, robot_id=args.id)
    incarnation = next_incarnation(args.id)
    core = PeerCore(definition.schema, config, incarnation=incarnation, now=clock.now())
    transport = open_transport(args.net)
    peer = Peer(core, transport, clock, on_event=lambda e: _emit(event_record(e)),
                on_send=_first_period_reporter(), batch=args.batch)

    def terminate(signum: int, frame: FrameType | None) -> None:
        raise _Terminate

    previous = {s: signal.signal(s, terminate) for s in (signal.SIGTERM, signal.SIGINT)}
    reason = "duration"
    try:
        _emit_ready(args, incarnation, definition.schema.schema_id, clock.now(),
                    getattr(transport, "receive_buffer", None))
        _serve(args, core, peer, clock, fixed)
    except _Terminate:
        reason = "signal"
    except ClockStopped:
        reason = "clock stopped"
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        peer.close()
        close_clock = getattr(clock, "close", None)
        if close_clock is not None:
            close_clock()
    _emit({"event": "stopped", "reason": reason, "stats": core.stats.as_dict(),
           "flooded_batches": peer.flooded_batches})
    return 0
