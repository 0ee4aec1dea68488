"""Scenario files, run records, and the reports people read."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import cv2
import pytest

from hil.run.record import read_record
from hil.run.scenario import load_scenario
from hil.run.testbed import RunConfig, Testbed
from hil.world.sensors import CameraConfig
from hivemind.worldfile import WorldError

REPO = Path(__file__).resolve().parent.parent
SCENARIOS = REPO / "worlds" / "scenarios"


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.toml")), ids=lambda p: p.name)
def test_shipped_scenarios_load(path: Path) -> None:
    scenario = load_scenario(path)
    assert Path(scenario.world).is_file()


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(textwrap.dedent(text))
    return path


def test_scenario_errors_name_file_line_and_reason(tmp_path: Path) -> None:
    world = REPO / "worlds" / "nu-3west.toml"
    path = write(tmp_path, f"""
        [scenario]
        world = "{world}"
        robots = 0

        [[fault]]
        at = 3
        do = "explode"

        [success]
        task = "capture"
        """)
    with pytest.raises(WorldError) as info:
        load_scenario(path)
    assert info.value.problems == [
        f"{path}:4: scenario.robots: robots must be an integer >= 1, got 0",
        f"{path}:8: fault[0].do: unknown fault 'explode' (known: crash, reboot, hang, "
        "blackout, restore, partition, heal, loss, latency, base_reset, base_hang, line_noise, "
        "camera_freeze, camera_black, sonar_dead, kidnap)",
        f"{path}:11: success.task: a capture task needs an [intruder]",
    ]


def test_missing_world_is_reported(tmp_path: Path) -> None:
    path = write(tmp_path, '[scenario]\nworld = "nowhere.toml"\n')
    with pytest.raises(WorldError, match=r"s.toml:2: scenario.world: no world file"):
        load_scenario(path)


def test_a_scenario_run_is_recorded_and_reported(tmp_path: Path) -> None:
    scenario = load_scenario(SCENARIOS / "wander-crash.toml")
    config = RunConfig.from_scenario(scenario, duration=18.0, runs_root=tmp_path,
                                     camera=CameraConfig(width=64, height=48))
    with Testbed(config) as tb:
        tb.start()
        summary = tb.run()
    record = Path(summary.run_dir) / "record.sqlite"
    rec = read_record(record)
    assert rec["meta"]["robots"] == [1, 2, 3]
    kinds = [kind for _, kind, _ in rec["events"] if kind != "fault_skipped"]
    assert kinds[:3] == ["fault", "death", "fault"]  # crash, the death it caused, reboot
    skipped = [data["fault"]["at"] for _, kind, data in rec["events"] if kind == "fault_skipped"]
    assert skipped and min(skipped) > 18.0  # the scenario's later faults: said, not run
    times = sorted({round(p[0], 3) for p in rec["poses"]})
    assert len(times) >= 170  # 10 Hz for 18 s
    sent_by_2 = [d for d in rec["datagrams"] if d[1] == 2]
    assert 16 <= len(sent_by_2) <= 19  # one a second
    png = tmp_path / "timeline.png"
    result = subprocess.run([sys.executable, "-m", "hil.cli", "report", str(record.parent),
                             "--png", str(png)], capture_output=True, text=True, cwd=REPO,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    assert "robot 1:" in result.stdout and "crash" in result.stdout
    assert cv2.imread(str(png)) is not None


def test_bench_faults_measures_detection_and_rejoin() -> None:
    """Run 2 of a 2-run bench, alone (``--run``): its seed is the bench's second, and its
    rerun command is the command that made it."""
    words = ["bench", "faults", "--scenario", "worlds/scenarios/wander-crash.toml", "--runs",
             "2", "--seed", "3", "--reboot-pose", "landmark", "--camera", "160x120", "--run",
             "2"]
    result = subprocess.run([sys.executable, "-m", "hil.cli", *words, "--json"],
                            capture_output=True, text=True, cwd=REPO, timeout=240)
    assert result.returncode == 0, result.stderr[-2000:]
    import json

    report = json.loads(result.stdout)
    assert report["runs"] == 1 and report["leftovers"] == 0
    (run,) = report["per_run"]
    assert run["seed"] == 4 and run["rerun"] == [" ".join(["hil", *words])]
    assert report["all_detected"] and report["all_rejoined"]
    assert 0 < report["dead_detect_s"]["max"] <= 11.0  # timeout + one period
    assert 0 <= report["rejoin_s"]["max"] <= 1.0  # one period


def test_bench_faults_refuses_a_run_it_does_not_have() -> None:
    result = subprocess.run([sys.executable, "-m", "hil.cli", "bench", "faults", "--runs", "2",
                             "--run", "3"], capture_output=True, text=True, cwd=REPO,
                            timeout=120)
    assert result.returncode == 2 and "--run 3: the bench has 2 runs" in result.stderr
    assert "Traceback" not in result.stderr


def test_a_capture_takes_the_worlds_balls_away(tmp_path: Path) -> None:
    assert load_scenario(SCENARIOS / "capture.toml").objects is False
    assert load_scenario(SCENARIOS / "find-green.toml").objects is True
    path = write(tmp_path, f"""
        [scenario]
        world = "{REPO / 'worlds' / 'nu-3west.toml'}"
        objects = "no"
        """)
    with pytest.raises(WorldError, match=r"s.toml:4: scenario.objects: objects must be true"):
        load_scenario(path)


@pytest.mark.parametrize(("fault", "says"), [
    ('at = 20.0\ndo = "crash"\nrobot = 9', "s.toml:9: fault[0].robot: crash: no robot 9 in "
     "this run (robots 1, 2, 3)"),
    ('at = -10.0\ndo = "crash"\nrobot = 1', "s.toml:7: fault[0].at: crash: at must be 0 to 60 s "
     "(the run's length), got -10"),
    ('at = 600.0\ndo = "crash"\nrobot = 1', "s.toml:7: fault[0].at: crash: at must be 0 to 60 s "
     "(the run's length), got 600"),
    ('at = 5.0\ndo = "partition"\ngroups = [[1], [2, 4]]', "s.toml:9: fault[0].groups: "
     "partition: groups name robots not in this run: [4] (robots 1, 2, 3)"),
    ('at = 5.0\ndo = "loss"\np = 7', "s.toml:9: fault[0].p: loss: p must be 0 to 1, got 7"),
    ('at = 5.0\ndo = "hang"\nrobot = 1\nduration = -3',
     "s.toml:10: fault[0].duration: hang: duration must be 0 or more seconds, got -3"),
], ids=["robot 9 of 3", "before the start", "after the end", "partition of strangers",
        "loss p of 7", "negative duration"])
def test_a_fault_the_run_cannot_have_is_refused_at_load(tmp_path: Path, fault: str,
                                                        says: str) -> None:
    path = write(tmp_path, f"""
        [scenario]
        world = "{REPO / 'worlds' / 'nu-3west.toml'}"
        robots = 3
        duration = 60
        [[fault]]
        {fault.replace(chr(10), chr(10) + '        ')}
        """)
    with pytest.raises(WorldError) as err:
        load_scenario(path)
    assert any(p.endswith(says) for p in err.value.problems), err.value.problems


def test_the_world_is_read_once_a_scenario_has_read_it(tmp_path: Path) -> None:
    """A scenario keeps the world it checked; the testbed builds on that very spec rather than
    parsing the file again. Another world given over the scenario's is read, of course."""
    from hil.run.scenario import task_scenario
    from hil.run.stage import placed
    from hil.world.shipped import DEFAULT_WORLD, shipped

    scenario = task_scenario("find green", shipped(DEFAULT_WORLD))
    assert scenario.spec is not None
    assert placed(scenario.world, scenario)[1] is scenario.spec
    loaded = load_scenario(REPO / "worlds" / "scenarios" / "town-crier.toml")
    assert placed(loaded.world, loaded)[1] is loaded.spec
    other = str(REPO / "worlds" / "office-3x4.toml")
    assert placed(other, scenario)[1].name == "office-3x4"
    with Testbed(RunConfig.from_scenario(scenario, runs_root=tmp_path)) as tb:
        assert tb.spec is scenario.spec
