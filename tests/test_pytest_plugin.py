"""The ``testbed`` fixture, used the way a user writes a fault-injection test."""

from __future__ import annotations

from pathlib import Path

from hil.record import read_record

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
