"""A find run as the console sees it: the status page's screenshot and the run's history.

Starts ``hivemind console`` on a UDP broadcast port with the nu-3west map and
``--command "find green"``, and two scripted robots in this process (real peer
layers on their own sockets, the robots' aggregation functions) that drive the
seed's find run of 8.2.1 at ``--speed`` m/s: from gauntlet, robot 1 takes the
north corridor to ming and reader, robot 2 the south one; each shares its
source and destination landmarks, odometry and the corridors it has searched,
and robot 1 reports the green ball (between ming and reader) when it gets
within 5 m of it. After ``--seconds`` the page is captured with headless
Chromium (the robots keep broadcasting meanwhile), the console is stopped and
``hivemind console history`` prints the run.

    python scripts/console_demo.py --out docs/figures/console-status.png --seconds 7.5
"""
# test-args: --out {tmp}/console.png --seconds 2.5 --speed 6 --period 0.3

from __future__ import annotations

import argparse
import math
import socket
import subprocess
import sys
import threading
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from hil.testing.browser import screenshot  # noqa: E402
from hivemind.drivers.clock import WallClock  # noqa: E402
from hivemind.drivers.net import open_transport  # noqa: E402
from hivemind.peer.catalog import landmark_pair, peer_comm_77  # noqa: E402
from hivemind.peer.core import PeerConfig, PeerCore  # noqa: E402
from hivemind.peer.host import Peer  # noqa: E402
from hivemind.places import TopoMap  # noqa: E402
from hivemind.roles import Role  # noqa: E402

WORLD = REPO / "worlds" / "nu-3west.toml"
ROUTES = {1: ["gauntlet", "lynn", "brian", "pinku", "ming", "reader"],
          2: ["gauntlet", "rob", "aaron", "donna", "encyclopedia"]}
BALL = (16.0, 0.0)  # halfway between ming and reader
SIGHT = 5.0  # metres down a straight corridor at which a robot's camera picks out the ball


class ScriptedRobot:
    def __init__(self, robot_id: int, route: list[str], net: str, period: float,
                 clock: WallClock) -> None:
        self.m = TopoMap.from_file(WORLD)
        self.index = dict(self.m.index)
        self.route = [self.index[n] for n in route]
        self.n = len(self.m.landmarks)
        core = PeerCore(peer_comm_77(robot_id, self.n).schema,
                        PeerConfig(robot_id=robot_id, period=period, timeout=5 * period),
                        incarnation=robot_id * 7919, now=clock.now())
        self.peer = Peer(core, open_transport(net), clock)
        self.rows = [0] * self.n
        self.sees = False

    def at(self, travelled: float) -> tuple[int, int, float, float]:
        """(source, dest, x, y) after ``travelled`` metres along the route."""
        for a, b in zip(self.route, self.route[1:], strict=False):
            la, lb = self.m.landmarks[a], self.m.landmarks[b]
            length = math.hypot(lb.x - la.x, lb.y - la.y)
            if travelled <= length:
                f = travelled / length
                return a, b, la.x + f * (lb.x - la.x), la.y + f * (lb.y - la.y)
            travelled -= length
            self.rows[a] |= 1 << b  # a corridor driven end to end has been searched
        last = self.m.landmarks[self.route[-1]]
        return self.route[-1], self.route[-1], last.x, last.y

    def update(self, travelled: float) -> None:
        source, dest, x, y = self.at(travelled)
        values = {"source_node": source, "dest_node": dest, "base_x": round(x * 1000),
                  "base_y": round(y * 1000), "searched": tuple(self.rows)}
        if math.hypot(x - BALL[0], y - BALL[1]) < SIGHT:
            self.sees = True
        if self.sees:
            values["self_know_location"] = Role.OBJECT.bit
            values["role_locations"] = {Role.OBJECT.value: landmark_pair(self.index["ming"],
                                                                         self.index["reader"])}
        self.peer.core.set_values(values)


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="console-status.png", help="screenshot PNG")
    ap.add_argument("--seconds", type=float, default=7.5, help="drive this long, then capture")
    ap.add_argument("--speed", type=float, default=2.0, help="robot speed, m/s")
    ap.add_argument("--period", type=float, default=0.5, help="broadcast period, s")
    ap.add_argument("--db", default=None, help="memory file (default: next to --out)")
    args = ap.parse_args()
    out = Path(args.out)
    db = Path(args.db) if args.db else out.with_suffix(".db")
    db.unlink(missing_ok=True)
    net = f"udp-broadcast://127.255.255.255:{free_port()}"
    console = subprocess.Popen(
        [sys.executable, "-m", "hivemind.cli", "console", "--net", net, "--map", str(WORLD),
         "--db", str(db), "--http", "127.0.0.1:0", "--period", str(args.period), "--timeout",
         str(5 * args.period), "--no-stdin", "--command", "find green"],
        cwd=REPO, stdout=subprocess.PIPE, text=True)
    assert console.stdout is not None
    clock = WallClock()
    robots: list[ScriptedRobot] = []
    try:
        ready = console.stdout.readline()
        if not ready.startswith("READY console"):
            raise SystemExit(f"the console did not start: {ready!r}")
        page = ready.split("page=")[1].split()[0]
        robots = [ScriptedRobot(r, route, net, args.period, clock)
                  for r, route in ROUTES.items()]
        start = clock.now()
        captured = threading.Event()

        def drive() -> None:  # the robots stop at --seconds but go on broadcasting
            while not captured.is_set():
                elapsed = min(clock.now() - start, args.seconds)
                for r in robots:
                    r.update(args.speed * elapsed)
                    r.peer.step(0.05)

        driver = threading.Thread(target=drive)
        driver.start()
        try:
            clock.sleep_until(start + args.seconds)
            screenshot(page, out, width=1400, height=720, wait_ms=1500)
        finally:
            captured.set()
            driver.join()
        print(f"screenshot: {out}")
    finally:
        console.terminate()
        console.wait(30)
        for r in robots:
            r.peer.close()
    history = subprocess.run(
        [sys.executable, "-m", "hivemind.cli", "console", "history", str(db)], cwd=REPO,
        capture_output=True, text=True, check=True).stdout
    print(history, end="")
    return 0 if console.returncode == 0 and "> find green" in history else 1


if __name__ == "__main__":
    sys.exit(main())
