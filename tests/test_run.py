"""The launcher: robot processes on the testbed's devices, lockstep, supervision, clean-up."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from hil.run.testbed import RunConfig, Testbed
from hil.testing.leaks import processes_naming
from hil.world.sensors import CameraConfig

REPO = Path(__file__).resolve().parent.parent
SMALL = CameraConfig(width=80, height=60)


def config(tmp_path: Path, **kw: object) -> RunConfig:
    base: dict[str, object] = {"robots": 2, "speed": None, "duration": 4.0, "seed": 1,
                               "camera": SMALL, "runs_root": tmp_path,
                               "console": False}
    base.update(kw)
    return RunConfig(**base)  # type: ignore[arg-type]


def robot_log_events(run_dir: Path, robot_id: int) -> list[dict[str, object]]:
    events = []
    for line in (run_dir / "logs" / f"robot{robot_id}.log").read_text().splitlines():
        if line.startswith("{"):
            events.append(json.loads(line))
    return events


def test_two_robots_run_in_lockstep_on_their_devices(tmp_path: Path) -> None:
    # Untasked HIVEMind robots stand still: these wander, so that they drive their bases.
    with Testbed(config(tmp_path, robot_args=["--wander"])) as tb:
        tb.start()
        devices = tb.devices()
        assert set(devices["robots"]) == {"1", "2"}
        assert devices["robots"]["1"]["base"].endswith("robot1.tty")
        start = {r.robot_id: r.pose() for r in tb.world.robots}  # type: ignore[union-attr]
        summary = tb.run()
    assert summary.sim_seconds == pytest.approx(4.0, abs=0.02)
    assert summary.deaths == ()
    for rid in (1, 2):
        counters = summary.robots[rid].base
        assert counters is not None
        assert counters["frames_ok"] > 50  # velocity commands at 10 Hz, start-up, status
        assert counters["bad_checksum"] == 0 and counters["resyncs"] == 0
        x, y, _ = summary.robots[rid].pose
        assert math.dist((x, y), start[rid][:2]) > 0.05  # it moved
    for rid in (1, 2):
        stopped = robot_log_events(Path(summary.run_dir), rid)[-1]
        assert stopped["event"] == "stopped"
        # 10 Hz for ~4 s of sim time (less the start-up): no cycle lost to load in lockstep
        assert stopped["cycles"] >= 35 and stopped["overruns"] == 0
        assert stopped["frames"] >= 30


def test_speed_max_and_real_time_give_the_same_trajectories(tmp_path: Path) -> None:
    finals, starts = [], []
    for speed in (None, 1.0):  # a wandering robot, so that there is a trajectory to compare
        with Testbed(config(tmp_path, speed=speed, duration=6.0, robots=1,
                            robot_args=["--wander"])) as tb:
            tb.start()
            assert tb.world is not None
            starts.append(tb.world.robot(1).pose())
            finals.append(tb.run().robots[1].pose)
    assert starts[0] == starts[1]
    assert math.dist(starts[0][:2], finals[0][:2]) > 0.5  # it went somewhere
    (x0, y0, a0), (x1, y1, a1) = finals
    assert math.dist((x0, y0), (x1, y1)) < 0.1
    assert abs(math.remainder(a0 - a1, 2 * math.pi)) < 0.15


def test_a_robot_killed_mid_run_leaves_the_run_going_and_nothing_behind(tmp_path: Path
                                                                      ) -> None:
    with Testbed(config(tmp_path, duration=3.0)) as tb:
        tb.start()
        tb.config.duration = 1.0
        tb.run()
        tb.team.supervisor.signal("robot2", signal.SIGKILL)
        tb.config.duration = 3.0
        summary = tb.run()
    assert [d.name for d in summary.deaths] == ["robot2"]
    assert summary.deaths[0].exit_code == -signal.SIGKILL
    assert summary.robots[1].alive and not summary.robots[2].alive
    assert summary.sim_seconds == pytest.approx(3.0, abs=0.02)


def test_sigint_to_the_launcher_cleans_up_everything(tmp_path: Path) -> None:
    proc = subprocess.Popen(
        [sys.executable, "-m", "hil.cli", "run", "--robots", "2", "--duration", "0",
         "--camera", "64x48", "--runs", str(tmp_path)],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 90  # hang guard
        assert proc.stderr is not None
        for line in proc.stderr:
            if line.startswith("t="):  # the loop is running with both robots
                break
            assert time.monotonic() < deadline
        run_dir = next(tmp_path.iterdir())
        assert processes_naming(str(run_dir))  # the robots are there
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err[-2000:]  # stopped by Ctrl-C, cleanly
    summary = json.loads(out)
    assert summary["world"] == "nu-3west" and summary["stopped_by"] == "SIGINT"
    assert processes_naming(str(run_dir)) == []
    assert not [n for n in os.listdir("/dev/shm") if n.startswith(f"hil-{proc.pid}-")]
    assert not (run_dir / "testbed.pid").exists()
    assert not (run_dir / "robot1.tty").exists()


def test_the_console_joins_the_run_and_takes_the_scenario_command(tmp_path: Path) -> None:
    from hil.run.scenario import load_scenario

    scenario = load_scenario(REPO / "worlds" / "scenarios" / "find-green.toml")
    cfg = RunConfig.from_scenario(scenario, duration=4.0, runs_root=tmp_path, camera=SMALL)
    with Testbed(cfg) as tb:
        tb.start()
        page = tb.team.console_page
        assert page is not None and page.startswith("http://127.0.0.1:")
        summary = tb.run()
        modes = {int(r): robot["mode"] for r, robot in tb.poses()["robots"].items()}
    assert modes.keys() == {1, 2} and all(modes.values())  # what 'hil view --attach' shows
    log = (Path(summary.run_dir) / "logs" / "console.log").read_text()
    assert "> find green" in log and "OK. Activating team....." in log
    assert (Path(summary.run_dir) / "team.db").exists()


def test_robots_without_cameras_run_the_team_program_blind(tmp_path: Path) -> None:
    """--camera none: no frames rendered or served, the robots get no camera URL, and they
    still run HIVEMind (the team link's broadcasts), in lockstep."""
    with Testbed(config(tmp_path, camera=None, duration=6.0)) as tb:
        tb.start()
        devices = tb.devices()
        argv = tb.team.robot_argv(1)
        summary = tb.run()
    assert "--camera" not in argv
    assert all(r["camera"] is None and r["camera_http"] is None
               for r in devices["robots"].values())
    assert summary.camera_frames == 0 and summary.deaths == ()
    for rid in (1, 2):
        assert summary.robots[rid].datagrams_sent >= 4  # about one a second
        stopped = robot_log_events(Path(summary.run_dir), rid)[-1]
        assert stopped["event"] == "stopped" and stopped["frames"] == 0
        assert stopped["overruns"] == 0


def test_a_run_killed_outright_is_tidied_and_shown_as_cut_off(tmp_path: Path) -> None:
    """kill -9 of the testbed: its robots die with it; the next look (hil ps) removes its
    stale sockets, pty links, pid file and segments, and hil report says it was cut off."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "hil.cli", "run", "--robots", "1", "--duration", "0",
         "--camera", "64x48", "--runs", str(tmp_path)],
        cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stderr is not None
        for line in proc.stderr:  # the loop is running
            if line.startswith("t="):
                break
        run_dir = next(tmp_path.iterdir())
        robots = processes_naming(str(run_dir))
        assert robots
        proc.kill()
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    gone, alive = psutil.wait_procs([psutil.Process(p) for p in robots
                                     if psutil.pid_exists(p)], timeout=30)
    assert not alive  # the robots died with their testbed
    assert (run_dir / "testbed.pid").exists() and (run_dir / "control.sock").exists()
    ps = subprocess.run([sys.executable, "-m", "hil.cli", "ps", "--runs", str(tmp_path)],
                        capture_output=True, text=True, timeout=60)
    assert "cut off" in ps.stdout and "no live runs" in ps.stdout
    assert not [p.name for p in run_dir.iterdir()
                if p.name in ("testbed.pid", "control.sock", "clock.sock")
                or p.name.endswith(".tty")]
    assert not [n for n in os.listdir("/dev/shm") if n.startswith(f"hil-{proc.pid}-")]
    cut = json.loads((run_dir / "cut_off.json").read_text())
    assert cut["testbed_pid"] == str(proc.pid)
    report = subprocess.run([sys.executable, "-m", "hil.cli", "report", str(run_dir)],
                            capture_output=True, text=True, timeout=60)
    assert report.returncode == 0, report.stderr
    assert "CUT OFF: the testbed" in report.stdout


def test_a_control_socket_deep_in_the_file_system_still_answers(tmp_path: Path) -> None:
    """A run directory whose socket path is longer than a Unix socket address can hold
    (108 bytes): the testbed binds it, and hil fault / hil view reach it, all the same."""
    import threading

    from hil.run.control_socket import ControlClient, ControlServer

    deep = tmp_path / ("run-" + "x" * 60) / ("y" * 60)
    deep.mkdir(parents=True)
    assert len(str(deep / "control.sock")) > 108
    server = ControlServer(deep / "control.sock")
    server.handle("ping", lambda req: "pong")
    done = threading.Event()
    serving = threading.Thread(target=lambda: [server.poll(0.05) for _ in iter(done.is_set,
                                                                               True)])
    serving.start()
    try:
        with ControlClient(deep / "control.sock") as client:
            assert client.call("ping") == "pong"
    finally:
        done.set()
        serving.join(timeout=30)
        server.close()
