"""Campaigns (hil campaign): bad files refused with their line before any run; a real Dask
scheduler and two workers on loopback, one killed mid-campaign; an interrupted campaign
resumed. Every result present exactly once, nothing left running or in /dev/shm."""

from __future__ import annotations

import json
import os
import selectors
import signal
import sqlite3
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import psutil
import pytest

from hil.testing.leaks import named_pids, orphaned_segments, processes_naming, shm_segments

ROOT = Path(__file__).resolve().parent.parent
WORLD = ROOT / "worlds" / "nu-3west.toml"
SHORT = f"""
[campaign]
name = "short"
robots = 1
camera = "64x48"
duration = 4
wall_limit = 120

[matrix]
worlds = ["{WORLD}"]
tasks = ["find green"]
placements = ["world"]
seeds = SEEDS
"""

CRASH = """
[[fault_plan]]
name = "p"
faults = [{{at = {at}, do = "crash", robot = {robot}}}]
"""


def cells_in(tmp_path: Path) -> dict[str, str]:
    """The environment for a campaign (and its workers) whose runs' scratch folders are
    made under ``tmp_path``: ``_nothing_left`` then looks only at this test's runs, not at a
    campaign somebody else runs on the machine meanwhile."""
    return {**os.environ, "TMPDIR": str(tmp_path)}


def hil(*argv: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "hil.cli", *argv], cwd=cwd, env=cells_in(cwd),
                          capture_output=True, text=True, timeout=300)


def write(tmp_path: Path, text: str, name: str = "c.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize(("text", "says"), [
    (SHORT.replace("seeds = SEEDS", "seeds = 1\ncolour = 'red'"), "c.toml:14: matrix.colour: "
     "unknown key"),
    (SHORT.replace('"find green"', '"dance"').replace("SEEDS", "1"), "c.toml:11: "
     "matrix.tasks: 'dance': I don't know the word"),
    (SHORT.replace("SEEDS", "0"), "c.toml:9: matrix: the matrix is empty"),
    # What 'hil run' refuses, refused here too, before any run starts:
    (SHORT.replace("robots = 1", "robots = 0").replace("SEEDS", "1"),
     "c.toml:4: campaign.robots: must be a whole number, 1 to 64, got 0"),
    (SHORT.replace("SEEDS", "1") + CRASH.format(at=2.0, robot=2),
     "c.toml:17: fault_plan[0].faults: crash: no robot 2 in this run (robots 1)"),
    (SHORT.replace("SEEDS", "1") + CRASH.format(at=4.5, robot=1),
     "c.toml:17: fault_plan[0].faults: crash: at must be 0 to 4 s (the run's length), "
     "got 4.5"),
    (SHORT.replace("find green", "find blue").replace("SEEDS", "1"),
     "c.toml:11: matrix.tasks: world nu-3west cannot host 'find blue' with placement "
     "'world': "),
    (SHORT.replace("SEEDS", "[true, 2]"), "c.toml:13: matrix.seeds: expected a count or a "
     "list of whole numbers"),
], ids=["unknown key", "unknown task", "empty matrix", "no robots", "no such robot",
        "fault after the end", "a world that cannot host the task", "a seed not a number"])
def test_a_bad_campaign_file_is_refused_with_its_line(tmp_path: Path, text: str,
                                                      says: str) -> None:
    out = hil("campaign", str(write(tmp_path, text)), "--db", str(tmp_path / "c.sqlite"),
              cwd=tmp_path)
    assert out.returncode == 2, out.stderr
    assert says in out.stderr and "Traceback" not in out.stderr
    # Refused before anything was made: no database, no run directory, no Dask cluster
    # (its workers would have written their scratch folders under TMPDIR, tmp_path).
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml"]


def test_what_the_checks_refuse_at_the_edge_they_accept_inside_it(tmp_path: Path) -> None:
    """A fault at the run's last second on its last robot, a task a world hosts only with a
    random placement's own ball: every cell is made."""
    from hil.campaign.spec import load_campaign

    text = (SHORT.replace("robots = 1", "robots = 2").replace("find green", "find blue")
            .replace('placements = ["world"]', 'placements = ["random"]')
            .replace("SEEDS", "2") + CRASH.format(at=4.0, robot=2))
    spec = load_campaign(write(tmp_path, text))
    assert len(spec.cells) == 2
    assert {(c.robots, c.plan, c.faults[0]["robot"]) for c in spec.cells} == {(2, "p", 2)}


def test_an_unreachable_scheduler_is_one_line_and_exit_2(tmp_path: Path) -> None:
    spec = write(tmp_path, SHORT.replace("SEEDS", "1"))
    out = hil("campaign", str(spec), "--db", str(tmp_path / "c.sqlite"), "--scheduler",
              "tcp://127.0.0.1:9", cwd=tmp_path)
    lines = [x for x in out.stderr.splitlines() if x.strip() and "pybullet build" not in x]
    assert out.returncode == 2 and len(lines) == 1, out.stderr
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in lines[0]
    assert not (tmp_path / "c.sqlite").exists()  # nothing ran: no database in the way


def _keys(db: Path) -> list[str]:
    with sqlite3.connect(db) as con:
        return [k for (k,) in con.execute("SELECT key FROM results")]


def _read_until(proc: subprocess.Popen[str], text: str, timeout: float = 240.0) -> list[str]:
    """The child's stderr lines up to the first that holds ``text`` (or its end)."""
    assert proc.stderr is not None
    seen: list[str] = []
    with selectors.DefaultSelector() as sel:
        sel.register(proc.stderr, selectors.EVENT_READ)
        deadline = time.monotonic() + timeout  # a hang guard
        while time.monotonic() < deadline and sel.select(deadline - time.monotonic()):
            line = proc.stderr.readline()
            seen.append(line)
            if not line or text in line:
                return seen
    raise AssertionError(f"never saw {text!r}; saw:\n{''.join(seen)}")


def _runs_here(pid: int, tmp_path: Path) -> bool:
    """Whether a process belongs to this test's campaign: it has ``cells_in``'s environment.
    Not "a child of this test": a run the stopped campaign left tidying up has been handed to
    init by then (seen on a loaded machine: its camera segment outlived the leak check)."""
    try:
        return psutil.Process(pid).environ().get("TMPDIR") == str(tmp_path)
    except (psutil.NoSuchProcess, psutil.AccessDenied):
        return False


def _nothing_left(shm_before: set[str], tmp_path: Path) -> None:
    """No run of the campaign still running (a run told to stop gets its grace to tidy up,
    a hang guard, not a sleep), no orphaned segment. The runs are those under ``tmp_path``
    (``cells_in``)."""
    stopping = []
    made = {pid for name in shm_segments() - shm_before for pid in named_pids(name)
            if _runs_here(pid, tmp_path)}
    # A run the stop caught still setting up has made no segment yet, and its command line
    # ('-m hil.campaign.cell') names no scratch folder: its environment says whose it is.
    starting = {pid for pid in processes_naming("hil.campaign.cell") if _runs_here(pid, tmp_path)}
    for pid in set(processes_naming(f"{tmp_path}/hil-cell-")) | made | starting:
        try:
            stopping.append(psutil.Process(pid))
        except psutil.NoSuchProcess:
            continue
    _, alive = psutil.wait_procs(stopping, timeout=30)
    assert not [p for p in alive if p.status() != psutil.STATUS_ZOMBIE], \
        "a run of the campaign is still running"
    assert not [s for s in orphaned_segments(shm_before) if s.startswith("hil-")]


def test_an_interrupted_campaign_resumes_with_only_what_is_missing(tmp_path: Path) -> None:
    spec, db = write(tmp_path, SHORT.replace("SEEDS", "3")), tmp_path / "c.sqlite"
    shm_before = shm_segments()
    proc = subprocess.Popen([sys.executable, "-m", "hil.cli", "campaign", str(spec), "--db",
                             str(db), "--json"], cwd=tmp_path, env=cells_in(tmp_path),
                            stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    try:
        while not db.exists() or not _keys(db):  # the first run is in: stop it there
            assert proc.poll() is None, "the campaign ended before it was interrupted"
            time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err
    # Not left for atexit to close half made (a stop while the workers spawn).
    assert "Exception ignored in atexit" not in err, err
    first = _keys(db)
    assert 1 <= len(first) < 3
    _nothing_left(shm_before, tmp_path)
    out = hil("campaign", str(spec), "--db", str(db), "--resume", "--json", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    keys = _keys(db)
    assert sorted(keys) == sorted(set(keys)) and len(keys) == 3  # each once, none lost
    assert set(first) <= set(keys)
    ran = json.loads(out.stdout)["campaign"]
    assert (ran["already_done"], ran["ran_now"]) == (len(first), 3 - len(first))
    _nothing_left(shm_before, tmp_path)


@pytest.mark.parametrize(("signum", "status", "whole_group"), [
    (signal.SIGINT, 130, True),  # Ctrl-C: the terminal signals the whole process group
    (signal.SIGTERM, 143, False),  # kill PID: the command alone
], ids=["ctrl-c", "sigterm"])
def test_a_campaign_stopped_on_dask_says_so_in_one_line(
        tmp_path: Path, signum: signal.Signals, status: int, whole_group: bool) -> None:
    """Stopped while Dask runs its cells: the status 'hil run' gives for the same signal,
    one line, no traceback, no Dask log line (``distributed.*``), nothing left running."""
    spec, db = write(tmp_path, SHORT.replace("SEEDS", "3")), tmp_path / "c.sqlite"
    shm_before = shm_segments()
    proc = subprocess.Popen([sys.executable, "-m", "hil.cli", "campaign", str(spec), "--db",
                             str(db)], cwd=tmp_path, env=cells_in(tmp_path),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        seen = _read_until(proc, "worker(s)")  # the first run is in; Dask runs the rest
        if whole_group:
            os.killpg(proc.pid, signum)
        else:
            proc.send_signal(signum)
        err = "".join(seen) + proc.communicate(timeout=120)[1]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == status, err
    assert "Traceback" not in err, err
    assert not [line for line in err.splitlines() if "distributed." in line], err
    said = [line for line in err.splitlines() if line.startswith("stopped (")]
    assert said == [f"stopped ({signum.name}): 1 of 3 runs are in {db}; --resume runs the "
                    "rest"], err
    _nothing_left(shm_before, tmp_path)


@pytest.fixture
def dask_cluster(tmp_path: Path) -> Iterator[tuple[str, list[subprocess.Popen[bytes]]]]:
    """A real ``dask scheduler`` and two ``dask worker`` processes on loopback."""
    file = tmp_path / "scheduler.json"
    dask = str(Path(sys.executable).with_name("dask"))
    logs = open(tmp_path / "dask.log", "wb")  # noqa: SIM115 - closed below
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(file)],
                              stdout=logs, stderr=logs, env=cells_in(tmp_path))]
    try:
        deadline = time.monotonic() + 60
        while not file.exists():
            assert time.monotonic() < deadline and procs[0].poll() is None
            time.sleep(0.1)
        for name in ("worker-a", "worker-b"):
            procs.append(subprocess.Popen(
                [dask, "worker", "--scheduler-file", str(file), "--nthreads", "1",
                 "--no-nanny", "--no-dashboard", "--name", name, "--host", "127.0.0.1"],
                stdout=logs, stderr=logs, env=cells_in(tmp_path)))
        yield json.loads(file.read_text())["address"], procs
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        logs.close()


def test_a_worker_killed_mid_campaign_loses_no_run(
        tmp_path: Path, dask_cluster: tuple[str, list[subprocess.Popen[bytes]]]) -> None:
    address, procs = dask_cluster
    spec, db = write(tmp_path, SHORT.replace("SEEDS", "6")), tmp_path / "c.sqlite"
    shm_before = shm_segments()
    campaign = subprocess.Popen(
        [sys.executable, "-m", "hil.cli", "campaign", str(spec), "--db", str(db),
         "--scheduler", address], cwd=tmp_path, env=cells_in(tmp_path), stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE, text=True)
    try:
        _read_until(campaign, "1/6 done")
        worker = psutil.Process(procs[1].pid)
        running = [c for c in worker.children(recursive=True)]
        os.kill(procs[1].pid, signal.SIGKILL)  # worker-a, most likely mid-run
        procs[1].wait(timeout=30)
        psutil.wait_procs(running, timeout=60)
        assert campaign.wait(timeout=300) == 0
    finally:
        if campaign.poll() is None:
            campaign.kill()
            campaign.wait()
    keys = _keys(db)
    assert len(keys) == 6 and len(set(keys)) == 6  # every run once
    _nothing_left(shm_before, tmp_path)


@pytest.mark.parametrize("path", sorted((ROOT / "worlds" / "campaigns").glob("*.toml")),
                         ids=lambda p: p.name)
def test_shipped_campaign_files_expand_to_their_runs(path: Path) -> None:
    from hil.campaign.spec import load_campaign

    spec = load_campaign(path)
    keys = [c.key for c in spec.cells]
    assert keys and len(keys) == len(set(keys))  # every run has a key of its own


def test_the_report_shows_rates_intervals_figures_and_rerun_commands(tmp_path: Path) -> None:
    """A campaign database (real SQLite) with one task over two world families: the JSON's
    rates and Wilson intervals, the PNGs, and the HTML page as Chromium renders it."""
    import cv2

    from hil.campaign.cell import Cell
    from hil.campaign.db import CampaignDB
    from hil.testing.browser import screenshot

    db_path = tmp_path / "c.sqlite"
    with CampaignDB(db_path) as db:
        db.set_meta("name", "report-test")
        for seed in range(10):
            family = "office" if seed < 5 else "loop"
            ok = seed not in (3, 7)
            cell = Cell("find green", f"{family}-w", "", family, "random", seed)
            db.add(cell.key, cell.as_json(), {
                "task": "find green", "world": f"{family}-w", "family": family,
                "placement": "random", "plan": "none", "seed": seed, "success": ok,
                "outcome": "converged" if ok else "not_found",
                "first_sighting": 10.0 + seed, "converge_or_trap": 30.0 + seed if ok else None,
                "total": 30.0 + seed if ok else None,
                "rerun": [f"hil run --task 'find green' --seed {seed}"]})
    html, figures = tmp_path / "report.html", tmp_path / "figures"
    out = hil("campaign", "report", str(db_path), "--html", str(html), "--png", str(figures),
              "--json", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout)
    task = summary["tasks"]["find green"]
    assert (task["successes"], task["runs"]) == (8, 10)
    assert task["ci95"] == [0.49, 0.943]  # Wilson's interval for 8 of 10
    assert task["by_family"]["office"]["successes"] == 4
    assert [f["seed"] for f in summary["failures"]] == [3, 7]
    for png in ("success.png", "times.png"):
        assert cv2.imread(str(figures / png)) is not None
    page = html.read_text()
    assert "hil run --task &#x27;find green&#x27; --seed 7" in page  # each failure's rerun
    assert "first sighting 30 s; converge after sighting 20-30 s" in page  # in words
    assert "{&#x27;" not in page  # no Python dict
    shot = screenshot(html.as_uri(), tmp_path / "page.png", width=1200, height=900)
    image = cv2.imread(str(shot))
    assert image is not None and image.std() > 10  # a page was drawn, not a blank one


def test_report_on_a_missing_database_is_one_line(tmp_path: Path) -> None:
    out = hil("campaign", "report", str(tmp_path / "nope.sqlite"), cwd=tmp_path)
    assert out.returncode == 2 and "no campaign database at" in out.stderr
    assert "Traceback" not in out.stderr


def _as_ran(config: Any) -> tuple[Any, ...]:
    """What makes a run the run it is: its team, length, pace, seed, camera and scenario
    (its task, judge, console lines, intruder, objects, placement and faults)."""
    s = config.scenario
    return (config.robots, config.duration, config.speed, config.seed,
            (config.camera.width, config.camera.height), s.task, s.colour, s.within,
            s.converge_m, s.commands, s.intruder, s.objects, s.placement, s.faults,
            Path(config.world).read_text())


def test_a_failed_runs_rerun_command_makes_the_same_run(tmp_path: Path) -> None:
    """A real campaign (one run without faults, one with a crash): each failure's rerun
    command, read by 'hil run''s own parser, asks for the run the campaign made -- its
    robots, duration, speed and fault plan (a scenario file the report writes) included."""
    import dataclasses
    import shlex

    from hil.campaign.cell import Cell
    from hil.cli import build_parser
    from hil.commands.run import run_config
    from hil.run.options import parse_camera_size
    from hil.run.scenario import task_scenario
    from hil.run.testbed import RunConfig

    spec = write(tmp_path, SHORT.replace("SEEDS", "1") + '\n[[fault_plan]]\nname = "none"\n'
                 + CRASH.format(at=2.0, robot=1))
    db = tmp_path / "c.sqlite"
    out = hil("campaign", str(spec), "--db", str(db), "--json", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    # One run to go on Dask, one worker: its close is quiet (no idle workers timed out).
    assert "Traceback" not in out.stderr and "distributed." not in out.stderr, out.stderr
    out = hil("campaign", "report", str(db), "--html", str(tmp_path / "r.html"), "--json",
              cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    failures = json.loads(out.stdout)["failures"]
    assert sorted(f["plan"] for f in failures) == ["none", "p"]  # 4 s finds no ball
    with sqlite3.connect(db) as con:
        cells = {Cell.from_json(c).plan: Cell.from_json(c)
                 for (c,) in con.execute("SELECT cell FROM results")}
    for failure in failures:
        cell = cells[failure["plan"]]
        (command,) = failure["rerun"]
        words = shlex.split(command)
        assert words[:2] == ["hil", "run"]
        rerun = run_config(build_parser(words[1:]).parse_args(words[1:]))
        made = task_scenario(cell.task, str(WORLD), cell.robots, cell.seed, cell.duration,
                             placement=cell.placement)
        campaign = RunConfig.from_scenario(dataclasses.replace(made, faults=cell.faults),
                                           camera=parse_camera_size(cell.camera))
        campaign.speed = cell.speed
        assert _as_ran(rerun) == _as_ran(campaign), command
    assert (tmp_path / "r-reruns").is_dir()


def test_times_panels_label_their_axes_and_say_dashed_only_where_drawn() -> None:
    """A find campaign: the seed has a first-sighting figure (dashed), no 'total' one."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hil.campaign.report import _times_panel

    runs = [{"task": "find green", "first_sighting": 10.0 + i, "total": 40.0 + i}
            for i in range(4)]
    fig, (sighting, total) = plt.subplots(1, 2)
    try:
        _times_panel(sighting, "first_sighting", runs)
        _times_panel(total, "total", runs)
        assert sighting.get_ylabel() == total.get_ylabel() == "runs"
        assert "dashed: the seed's robots" in sighting.get_xlabel()
        assert [line.get_linestyle() for line in sighting.get_lines()] == ["--"]
        assert total.get_xlabel() == "seconds" and not total.get_lines()
    finally:
        plt.close(fig)
