"""``hil bench base-latency``: from a velocity frame written on the pty to the body moving.

A client thread opens a robot's pty like a real driver would and, trial after
trial, writes the two AXIS_SET_DIR frames of a small forward velocity (one
``write()``), noting the time; the testbed loop (``hil.devices.rflex_base.BaseServer``: the
world stepping in real time, the base serviced whenever its pty is readable)
notes when the first world step after which the body has moved ends. Then the
client stops the robot, waits until it is still plus a random part of a step
(so writes fall at random phases of the step schedule) and goes again.

Target: p99 <= one physics step + one frame time at 115200 baud (a 23-byte
AXIS_SET_DIR frame takes 2.0 ms on a real line; a pty delivers it at once).
"""

from __future__ import annotations

import argparse
import json
import os
import random
import sys
import threading
import time
from typing import Any

import numpy as np

from hil.run.options import world_file
from hil.world.shipped import DEFAULT_WORLD, shipped
from hivemind.benchmarks import conditions, percentiles
from hivemind.command_line import count, for_people

FRAME_BYTES = 23  # AXIS_SET_DIR: 14 data bytes + 9
TRANS_UNITS = 31271.8


def _axis_frames(v_units: int) -> bytes:
    from firmware_emu.codec import encode_frame
    from firmware_emu.messages import spec

    m = spec("MOT_AXIS_SET_DIR")
    return b"".join(encode_frame(m.frame({"axis": axis, "velocity": v, "accel": 10 * 31272,
                                          "torque": 30000, "direction": 1}))
                    for axis, v in ((0, v_units), (1, 0)))


class _Probe:
    """What the world's steps tell the client: the latency of each trial (write -> the first
    step after which the body moves) and whether the robot is at rest."""

    def __init__(self, body: Any) -> None:
        self.body = body
        self.latencies: list[float] = []
        self.written: list[float] = []  # time of the pending trial's write
        self.moved = threading.Event()
        self.still = threading.Event()
        self.done = threading.Event()
        self.failure: list[BaseException] = []

    def on_step(self, now: float) -> None:
        v = self.body.velocity()[0]
        if self.written and v > 0:
            self.latencies.append(time.monotonic() - self.written.pop())
            self.moved.set()
        if v == 0.0:
            self.still.set()
        else:
            self.still.clear()


def _client(path: str, probe: _Probe, trials: int, physics_hz: int,
            rng: random.Random) -> None:
    """A driver on the pty: release the brake, then each trial wait for rest, write the go
    frames at a random phase of the physics step, wait for motion, halt."""
    import termios
    import tty

    from firmware_emu.codec import encode_frame
    from firmware_emu.messages import spec

    go, halt = _axis_frames(round(0.02 * TRANS_UNITS)), _axis_frames(0)
    fd = os.open(path, os.O_RDWR | os.O_NOCTTY)
    try:
        tty.setraw(fd)
        termios.tcflush(fd, termios.TCIOFLUSH)
        os.write(fd, encode_frame(spec("MOT_BRAKE_RELEASE").frame()))
        step = 1.0 / physics_hz
        for _ in range(trials):
            if not probe.still.wait(5.0):
                raise RuntimeError("the robot did not come to rest")
            time.sleep(0.01 + rng.uniform(0.0, 2 * step))  # a random phase
            probe.moved.clear()
            probe.written.append(time.monotonic())
            os.write(fd, go)
            if not probe.moved.wait(5.0):
                raise RuntimeError("the robot did not move")
            probe.still.clear()
            os.write(fd, halt)
    except BaseException as e:  # reported by the main thread
        probe.failure.append(e)
    finally:
        os.close(fd)
        probe.done.set()


def run(world_file: str, trials: int, control_hz: int, seed: int = 0) -> dict[str, Any]:
    from firmware_emu.controller import BaseConfig
    from hil.devices.rflex_base import BaseServer, open_bases, physics_rate
    from hil.world.pybullet_world import World
    from hivemind.worldfile import load_world

    physics_hz = physics_rate(control_hz)
    rng = random.Random(seed)
    with World(load_world(world_file), 1, physics_hz=physics_hz, control_hz=control_hz,
               seed=seed) as world:
        world.teleport(1, 1.5, 0.0, 0.0)  # an open corridor, facing along it
        (base,) = open_bases(world, None, BaseConfig(brake_at_power_on=False))
        server = BaseServer(world, [base])
        probe = _Probe(world.robot(1))
        server.on_step = probe.on_step
        thread = threading.Thread(target=_client, name="latency-client", daemon=True,
                                  args=(base.path, probe, trials, physics_hz, rng))
        probe.still.set()
        thread.start()
        try:
            server.run(probe.done.is_set, duration=60.0 + trials)
        finally:
            probe.done.set()
            thread.join(10.0)
            counters = base.counters
            base.close()
        if probe.failure:
            raise probe.failure[0]
        stats = server.stats
    return _report(world_file, trials, control_hz, physics_hz, probe.latencies,
                   stats.late_steps, counters)


def _report(world_file: str, trials: int, control_hz: int, physics_hz: int,
            latencies: list[float], late_steps: int, counters: Any) -> dict[str, Any]:
    ms = np.array(latencies) * 1e3
    physics_ms = 1e3 / physics_hz
    frame_ms = FRAME_BYTES * 10 / 115200 * 1e3
    target = physics_ms + frame_ms
    return {
        "bench": "base-latency",
        "conditions": conditions(**{
            "world": world_file,
            "trials": trials,
            "physics_hz": physics_hz,
            "control_hz": control_hz,
            "physics_step_ms": round(physics_ms, 3),
            "frame_bytes": FRAME_BYTES,
            "frame_time_ms_at_115200": round(frame_ms, 3),
            "measured": "write() of the velocity frames on the pty slave -> end of the first "
                        "world step after which the body has moved (monotonic clock)",
        }),
        "results": {
            "samples": int(ms.size),
            **{f"{k}_ms": v for k, v in percentiles(ms, (50, 90, 99)).items() if k != "max"},
            "max_ms": round(float(ms.max()), 3),
            "mean_ms": round(float(ms.mean()), 3),
            "target_p99_ms": round(target, 3),
            "target_met": bool(np.percentile(ms, 99) <= target),
            "late_steps": late_steps,
            "frames_ok": counters.frames_ok,
            "bad_frames": counters.bad_frames,
        },
    }


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "base-latency", help="pty velocity frame -> body moving, p50/p99",
        description=for_people(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--world", default=shipped(DEFAULT_WORLD), type=world_file,
                        help="world file")
    parser.add_argument("--trials", type=count(1, 1_000_000, "--trials"), default=200)
    parser.add_argument("--control-hz", type=count(1, 10_000, "--control-hz"), default=240,
                        help="world steps per second (default 240 = one physics step each)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="print only the JSON object")
    parser.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    report = run(args.world, args.trials, args.control_hz, args.seed)
    if not args.json:
        r = report["results"]
        print(f"  median {r['median_ms']} ms, p99 {r['p99_ms']} ms "
              f"(target {r['target_p99_ms']} ms)", file=sys.stderr)
    print(json.dumps(report, indent=None if args.json else 2))
    return 0
