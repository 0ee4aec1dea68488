"""The slow job (``pytest -m slow``): every scenario shipped in ``worlds/scenarios`` runs to
the end with real robot processes, and succeeds: its judge says so, and every robot is alive
at the end (a scenario that crashes one also reboots it)."""

from __future__ import annotations

from pathlib import Path

import pytest

from hil.testing.pytest_plugin import TestbedFactory

SCENARIOS = sorted((Path(__file__).resolve().parent.parent / "worlds" / "scenarios")
                   .glob("*.toml"))


@pytest.mark.slow
@pytest.mark.timeout(900)
@pytest.mark.parametrize("scenario", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_every_shipped_scenario_succeeds(testbed: TestbedFactory, scenario: Path) -> None:
    result = testbed.start(scenario, speed="max").wait()
    assert result.success, (result.outcome, result.times)
    dead = [rid for rid, robot in result.summary.robots.items() if not robot.alive]
    assert dead == [], f"robots dead at the end: {dead}"
