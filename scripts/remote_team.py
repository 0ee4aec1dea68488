"""Robots on their own computers, proven on one machine: a judged run across network namespaces.

Builds a Linux network namespace per robot computer and one for the testbed, joined by veth
pairs on a bridge (a real IP network with broadcast, not loopback), runs ``hil run --remote``
in the testbed's namespace, and on each robot's "computer" the one command line the testbed
printed for it (restarted when it exits, as a computer that reboots its robot program would).
Prints the run's JSON summary last; with ``--compare-local`` it first runs the same seed with
local devices and prints that summary and how the two compare. ``--cut ROBOT@T`` takes that
robot's link down at sim time T for ``--cut-for`` wall seconds (a computer dropping off the
network). Tears everything down (namespaces, links, processes), even when the run fails.

Needs root (``ip netns``); ``--loopback`` runs the same over 127.0.0.1 without namespaces.

    sudo python scripts/remote_team.py --compare-local
    sudo python scripts/remote_team.py --cut 2@20
"""
# test-args: --loopback --duration 3 --task none --runs {tmp}

from __future__ import annotations

import argparse
import json
import os
import shlex
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
SUBNET = "10.213.{}"  # 10.213.N.1 the testbed, 10.213.N.(10+id) robot id
IGNORED = {"run_dir", "wall_seconds", "sim_speed", "console_page"}  # differ run to run


@dataclass
class Net:
    """The namespaces, bridge and veths of one run (or nothing, on loopback)."""

    tag: str
    robots: list[int]
    loopback: bool = False
    made: list[list[str]] = field(default_factory=list)  # undo commands, newest last

    def ns(self, who: str) -> str:
        return f"{self.tag}{who}"

    def host_veth(self, who: str) -> str:
        return f"{self.tag}{who}h"

    def address(self, who: str) -> str:
        if self.loopback:
            return "127.0.0.1"
        net = SUBNET.format(os.getpid() % 200 + 20)
        return f"{net}.1" if who == "t" else f"{net}.{10 + int(who[1:])}"

    def prefix(self, who: str) -> list[str]:
        return [] if self.loopback else ["ip", "netns", "exec", self.ns(who)]

    def up(self) -> None:
        if self.loopback:
            return
        bridge = f"{self.tag}br"
        _ip("link", "add", bridge, "type", "bridge")
        self.made.append(["ip", "link", "del", bridge])
        _ip("link", "set", bridge, "up")
        for who in ["t", *(f"r{r}" for r in self.robots)]:
            self._computer(who, bridge)

    def _computer(self, who: str, bridge: str) -> None:
        ns, host, inner = self.ns(who), self.host_veth(who), f"{self.tag}{who}n"
        _ip("netns", "add", ns)
        self.made.append(["ip", "netns", "del", ns])
        _ip("link", "add", host, "type", "veth", "peer", "name", inner)
        self.made.append(["ip", "link", "del", host])
        _ip("link", "set", inner, "netns", ns)
        _ip("link", "set", host, "master", bridge, "up")
        run = ["ip", "netns", "exec", ns, "ip"]
        _run([*run, "addr", "add", f"{self.address(who)}/24", "brd", "+", "dev", inner])
        _run([*run, "link", "set", inner, "up"])
        _run([*run, "link", "set", "lo", "up"])

    def cut(self, robot: int, down: bool) -> None:
        _ip("link", "set", self.host_veth(f"r{robot}"), "down" if down else "up")

    def down(self) -> None:
        for undo in reversed(self.made):
            subprocess.run(undo, capture_output=True, check=False)
        self.made.clear()


def _ip(*args: str) -> None:
    _run(["ip", *args])


def _run(argv: list[str]) -> None:
    result = subprocess.run(argv, capture_output=True, text=True, check=False)
    if result.returncode:
        raise RuntimeError(f"{shlex.join(argv)}: {result.stderr.strip()}")


class Computer(threading.Thread):
    """A robot's computer: runs its command line, and again after it exits (it rebooted),
    until told to stop."""

    def __init__(self, robot: int, argv: list[str], log: Path) -> None:
        super().__init__(name=f"robot{robot}", daemon=True)
        self.robot, self.argv, self.log = robot, argv, log
        self.stopping = threading.Event()
        self.process: subprocess.Popen[bytes] | None = None
        self.boots = 0

    def run(self) -> None:
        with self.log.open("ab") as out:
            while not self.stopping.is_set():
                self.boots += 1
                argv = self.argv if self.boots == 1 else rebooted(self.argv)
                self.process = subprocess.Popen(argv, stdout=out, stderr=out, cwd=REPO)
                self.process.wait()
                self.stopping.wait(1.0)

    def stop(self) -> None:
        self.stopping.set()
        process = self.process
        if process is not None and process.poll() is None:
            process.terminate()
            try:
                process.wait(10)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        self.join(15)


def rebooted(argv: list[str]) -> list[str]:
    """The robot's command line after a reboot: nobody tells its program where it stands now
    (the testbed's start pose was where it was switched on), so it localizes on the map."""
    told = {"--start", "--heading", "--offset"}
    kept: list[str] = []
    skip = False
    for word in argv:
        if skip:
            skip = False
        elif word in told:
            skip = True
        elif word.split("=", 1)[0] not in told:
            kept.append(word)
    return [*kept, "--start", "unknown"]


def hil_run_argv(args: argparse.Namespace) -> list[str]:
    argv = [sys.executable, "-m", "hil.cli", "run", "--seed", str(args.seed),
            "--speed", args.speed, "--runs", str(args.runs)]
    if args.task != "none":
        argv += ["--task", args.task, "--robots", str(args.robots)]
    else:
        argv += ["--robots", str(args.robots)]
    if args.duration is not None:
        argv += ["--duration", str(args.duration)]
    return argv


def run_local(args: argparse.Namespace) -> dict[str, Any]:
    out = subprocess.run(hil_run_argv(args), capture_output=True, text=True, cwd=REPO,
                         timeout=args.timeout, check=False)
    return _summary(out.stdout, out.stderr)


def _summary(stdout: str, stderr: str) -> dict[str, Any]:
    start = stdout.rfind("\n{\n") + 1 if not stdout.startswith("{") else 0
    try:
        summary: dict[str, Any] = json.loads(stdout[start:])
    except ValueError:
        raise RuntimeError(f"the run printed no summary: {stderr.strip()[-1500:]}") from None
    return summary


def commands(stderr: Path, robots: list[int], deadline: float) -> dict[int, list[str]]:
    """The command lines the testbed printed for the robots' computers."""
    marker = ": on its computer run: "
    while time.monotonic() < deadline:
        found = {int(line.split()[1].rstrip(":")): shlex.split(line.split(marker, 1)[1])
                 for line in stderr.read_text().splitlines()
                 if line.startswith("robot ") and marker in line}
        if set(robots) <= set(found):
            return found
        time.sleep(0.1)
    raise RuntimeError(f"the testbed printed no command lines: {stderr.read_text()[-1500:]}")


def run_remote(args: argparse.Namespace, net: Net) -> dict[str, Any]:
    """The run across the namespaces: the testbed, each robot's computer, the cut if any."""
    logs = args.runs / f"remote-{os.getpid()}-{args.seed}"
    logs.mkdir(parents=True, exist_ok=True)
    out, err = logs / "testbed.out", logs / "testbed.err"
    argv = [*net.prefix("t"), *hil_run_argv(args), "--remote", net.address("t"),
            "--remote-wait", "60"]
    computers: list[Computer] = []
    with out.open("w") as so, err.open("w") as se:
        testbed = subprocess.Popen(argv, stdout=so, stderr=se, cwd=REPO)
    try:
        lines = commands(err, net.robots, time.monotonic() + 120)
        for rid, robot_argv in sorted(lines.items()):
            computers.append(Computer(rid, [*net.prefix(f"r{rid}"), *robot_argv],
                                      logs / f"robot{rid}.out"))
            computers[-1].start()
        if args.cut:
            _cut_when_due(args, net, err, testbed)
        testbed.wait(args.timeout)
    finally:
        for c in computers:
            c.stop()
        if testbed.poll() is None:
            testbed.terminate()
            testbed.wait(30)
    return _summary(out.read_text(), err.read_text())


def _cut_when_due(args: argparse.Namespace, net: Net, err: Path,
                  testbed: subprocess.Popen[bytes]) -> None:
    """Cut the robot's link once the run's sim time passes T (read from its control
    socket), and put it back ``--cut-for`` wall seconds later."""
    from hil.run.control_socket import ControlClient, ControlError

    robot, at = (float(x) for x in args.cut.split("@"))
    run_dir = next(line.split("run directory: ", 1)[1] for line in _wait_for(
        err, "run directory: ", testbed))
    while testbed.poll() is None:
        try:
            with ControlClient(Path(run_dir) / "control.sock") as client:
                if float(client.call("poses")["t"]) >= at:
                    break
        except (ControlError, OSError):
            pass
        time.sleep(0.2)
    net.cut(int(robot), True)
    print(f"cut robot {int(robot)}'s link at t>={at:g} s", file=sys.stderr)
    time.sleep(args.cut_for)
    net.cut(int(robot), False)
    print(f"robot {int(robot)}'s link is back", file=sys.stderr)


def _wait_for(path: Path, text: str, process: subprocess.Popen[bytes]) -> list[str]:
    while process.poll() is None:
        found = [line for line in path.read_text().splitlines() if text in line]
        if found:
            return found
        time.sleep(0.1)
    raise RuntimeError(f"the testbed ended first: {path.read_text()[-1500:]}")


def latency(logs: Path) -> dict[str, list[float]]:
    """Every ``latency`` event the robots' computers printed (real time), samples pooled."""
    pooled: dict[str, list[float]] = {}
    for out in sorted(logs.glob("robot*.out")):
        for line in out.read_text(errors="replace").splitlines():
            if line.startswith('{"event": "latency"'):
                for name, samples in json.loads(line).items():
                    if name.endswith("_ms"):
                        pooled.setdefault(name, []).extend(samples)
    return pooled


def figures(samples: list[float]) -> dict[str, float]:
    """Median, p90, p99 and max of ``samples`` (milliseconds), and how many."""
    from hivemind.benchmarks import percentiles

    if not samples:
        return {"n": 0}
    return {"n": len(samples), **percentiles(samples, (50, 90, 99), digits=2)}


def repeat(args: argparse.Namespace, net: Net) -> dict[str, Any]:
    """``--repeat N`` runs, seeds from ``--seed`` on: each summary's line, then the figures."""
    outcomes, pooled = [], {}  # type: ignore[var-annotated]
    first = args.seed
    for seed in range(first, first + args.repeat):
        args.seed = seed
        summary = run_remote(args, net)
        verdict = summary.get("verdict") or {}
        outcomes.append({"seed": seed, "outcome": verdict.get("outcome"),
                         "sim_seconds": summary["sim_seconds"],
                         "wall_seconds": summary["wall_seconds"],
                         "deaths": len(summary["deaths"])})
        print(json.dumps(outcomes[-1]), flush=True)
        for name, samples in latency(args.runs / f"remote-{os.getpid()}-{seed}").items():
            pooled.setdefault(name, []).extend(samples)
    converged = sum(o["outcome"] == "converged" for o in outcomes)
    return {"runs": len(outcomes), "converged": converged,
            "success_rate": round(converged / max(len(outcomes), 1), 3), "outcomes": outcomes,
            **{name: figures(samples) for name, samples in sorted(pooled.items())}}


def compare(local: dict[str, Any], remote: dict[str, Any]) -> dict[str, Any]:
    """Where the two summaries differ, less what differs from run to run."""
    keys = sorted((set(local) | set(remote)) - IGNORED)
    differ = [k for k in keys if local.get(k) != remote.get(k)]
    return {"same": not differ, "differ": differ, "ignored": sorted(IGNORED)}


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--robots", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--task", default="find green", help="the judged task, or 'none'")
    p.add_argument("--speed", default="max", help="'max' (lockstep) or 1 (real time)")
    p.add_argument("--duration", type=float, default=None, help="sim seconds")
    p.add_argument("--runs", type=Path, default=REPO / "runs")
    p.add_argument("--compare-local", action="store_true")
    p.add_argument("--cut", default=None, metavar="ROBOT@T")
    p.add_argument("--cut-for", type=float, default=8.0, metavar="SECONDS")
    p.add_argument("--loopback", action="store_true", help="127.0.0.1, no namespaces")
    p.add_argument("--out", type=Path, default=None,
                   help="also write what is printed last, with the conditions, as bench JSON")
    p.add_argument("--timeout", type=float, default=900.0, help="wall seconds for a run")
    p.add_argument("--repeat", type=int, default=0, metavar="N",
                   help="N runs, seeds from --seed on; prints each, then the figures (success, "
                        "and at real time frame age, serial and clock round trips, skew)")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)
    # Tear down on SIGTERM and on Ctrl-C, also when started in the background (where a shell
    # leaves SIGINT ignored).
    signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(143))
    signal.signal(signal.SIGINT, signal.default_int_handler)
    args.runs = args.runs.resolve()
    if not args.loopback and os.geteuid() != 0:
        print("remote_team.py needs root for network namespaces (or give --loopback)",
              file=sys.stderr)
        return 2
    net = Net(f"hr{os.getpid() % 100000}", list(range(1, args.robots + 1)), args.loopback)
    local = run_local(args) if args.compare_local else None
    try:
        net.up()
        remote = repeat(args, net) if args.repeat else run_remote(args, net)
    finally:
        net.down()
    compared = compare(local, remote) if local is not None else None
    if local is not None:
        print(json.dumps(local))
        print(json.dumps({"compare": compared}))
    print(json.dumps(remote))
    if args.out is not None:
        write_bench(args, remote, local, compared)
    return 0


def write_bench(args: argparse.Namespace, remote: dict[str, Any],
                local: dict[str, Any] | None, compared: dict[str, Any] | None) -> None:
    from hivemind.benchmarks import conditions

    report = {"conditions": conditions(
        task=args.task, robots=args.robots, seed=args.seed, speed=args.speed,
        network="loopback" if args.loopback else "network namespaces on a bridge",
        cut=args.cut, cut_for_s=args.cut_for if args.cut else None),
        **({"compare": compared, "local": local} if compared is not None else {}),
        "remote": remote}
    args.out.write_text(json.dumps(report, indent=1) + "\n")


if __name__ == "__main__":
    sys.exit(main())
