"""The ``testbed`` fixture, used the way a user writes a fault-injection test."""

from __future__ import annotations

from pathlib import Path

from hil.run.record import read_record

REPO = Path(__file__).resolve().parent.parent


def test_crash_and_reboot_through_the_fixture(testbed) -> None:  # type: ignore[no-untyped-def]
    run = testbed.start(REPO / "worlds" / "scenarios" / "wander-crash.toml", speed="max",
                        duration=8.0)
    run.hang(3, at=2.0, duration=1.0)
    result = run.wait()
    assert result.outcome == "completed" and result.success
    assert result.summary["sim_seconds"] == 8.0
    faults = [e[2]["fault"] for e in read_record(result.record)["events"] if e[1] == "fault"]
    assert faults == ["hang", "resume"]  # the scenario's own crash comes at 10 s


def log_times(result_summary: dict, robot: int, text: str) -> list[float]:  # type: ignore[type-arg]
    log = (Path(result_summary["run_dir"]) / "logs" / f"robot{robot}.log").read_text()
    return [float(line.split()[0][2:]) for line in log.splitlines()
            if line.startswith("t=") and text in line]


def test_the_seeds_capture_transcript_crash_reboot_rejoin_and_trap(testbed) -> None:  # type: ignore[no-untyped-def]
    """Seed 8.3.1: "sentry green"; robot 1's operating system crashes while the intruder runs;
    its teammate marks it dead within the timeout plus a period; it is rebooted, rejoins
    within one transmission cycle, and the team still traps the intruder."""
    run = testbed.start(REPO / "worlds" / "scenarios" / "capture.toml", speed="max")
    run.crash(1, at=12.0, reboot_after=12.0)
    result = run.wait()
    assert result.outcome == "trapped", result.summary["verdict"]
    summary = result.summary
    assert [d["name"] for d in summary["deaths"]] == ["robot1"]
    dead = log_times(summary, 2, "robot 1 is silent: marked dead")
    assert len(dead) == 1 and 12.0 < dead[0] <= 12.0 + 10.0 + 1.0 + 0.11
    firsts = log_times(summary, 1, "first team broadcast")
    back = log_times(summary, 2, "robot 1 is back after a reboot")
    assert len(firsts) == 2 and len(back) == 1 and 0.0 <= back[0] - firsts[1] <= 1.0 + 0.11
    assert summary["verdict"]["times"]["trap"] > 24.0  # trapped after robot 1 came back
    # the rebooted robot went back to the team's task within a period of its first datagram
    restarted = [t for t in log_times(summary, 1, "starting sentry green") if t > 24.0]
    assert restarted and restarted[0] - firsts[1] <= 1.0 + 0.11
