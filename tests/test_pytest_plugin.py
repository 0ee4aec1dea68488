"""The ``testbed`` fixture, used the way a user writes a fault-injection test."""

from __future__ import annotations

import os
import signal
from pathlib import Path

from hil.run.record import read_record
from hil.run.summary import RunSummary
from hivemind import events

REPO = Path(__file__).resolve().parent.parent


def test_crash_and_reboot_through_the_fixture(testbed) -> None:  # type: ignore[no-untyped-def]
    run = testbed.start(REPO / "worlds" / "scenarios" / "wander-crash.toml", speed="max",
                        duration=8.0)
    run.hang(3, at=2.0, duration=1.0)
    result = run.wait()
    assert result.outcome == "survived" and result.success  # an untasked scenario's verdict
    assert result.summary.sim_seconds == 8.0
    faults = [e[2]["fault"] for e in read_record(result.record)["events"] if e[1] == "fault"]
    assert faults == ["hang", "resume"]  # the scenario's own crash comes at 10 s


def test_a_death_the_scenario_did_not_order_fails_the_run(testbed) -> None:  # type: ignore[no-untyped-def]
    run = testbed.start(REPO / "worlds" / "scenarios" / "wander-crash.toml", speed="max",
                        duration=6.0)
    run.tb.faults.at(2.0, lambda: os.kill(run.tb.team.supervisor.children["robot2"].pid,
                                          signal.SIGKILL), "an accident")
    result = run.wait()
    assert result.outcome == "casualty" and not result.success
    verdict = result.summary.verdict
    assert verdict is not None and verdict.details["dead_at_end"] == [2]
    assert [d["name"] for d in verdict.details["uncaused_deaths"]] == ["robot2"]


def event_times(result_summary: RunSummary, robot: int, kind: str, **match: object
                ) -> list[float]:
    """When robot ``robot`` emitted a ``kind`` event whose fields include ``match``."""
    log = (Path(result_summary.run_dir) / "logs" / f"robot{robot}.log").read_text()
    found = [events.parse_line(line) for line in log.splitlines()]
    return [float(e["t"]) for e in found if e is not None and e["event"] == kind
            and all(e.get(k) == v for k, v in match.items())]


def test_the_seeds_capture_transcript_crash_reboot_rejoin_and_trap(testbed) -> None:  # type: ignore[no-untyped-def]
    """Seed 8.3.1: "sentry green"; robot 1's operating system crashes while the intruder runs;
    its teammate marks it dead within the timeout plus a period; it is rebooted, rejoins
    within one transmission cycle, and the team still traps the intruder."""
    run = testbed.start(REPO / "worlds" / "scenarios" / "capture.toml", speed="max")
    run.crash(1, at=12.0, reboot_after=12.0)
    result = run.wait()
    assert result.outcome == "trapped", result.summary.verdict
    summary = result.summary
    assert [d.name for d in summary.deaths] == ["robot1"]
    dead = event_times(summary, 2, "teammate", teammate=1, state="dead")
    assert len(dead) == 1 and 12.0 < dead[0] <= 12.0 + 10.0 + 1.0 + 0.11
    firsts = event_times(summary, 1, "first_broadcast")
    back = event_times(summary, 2, "teammate", teammate=1, state="rejoined", rebooted=True)
    assert len(firsts) == 2 and len(back) == 1 and 0.0 <= back[0] - firsts[1] <= 1.0 + 0.11
    assert summary.verdict is not None and summary.verdict.times["trap"] > 24.0  # type: ignore[operator]  # trapped after robot 1 came back
    # the rebooted robot went back to the team's task within a period of its first datagram
    restarted = [t for t in event_times(summary, 1, "mode") if t > 24.0]
    assert restarted and restarted[0] - firsts[1] <= 1.0 + 0.11
