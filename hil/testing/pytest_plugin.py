"""The testbed as a pytest fixture (registered as a ``pytest11`` plugin).

    def test_crash(testbed):
        run = testbed.start("worlds/scenarios/capture.toml", speed="max")
        run.crash(1, at=20, reboot_after=5)
        result = run.wait()
        assert result.outcome == "trapped"

``testbed.start`` boots a scenario's run (world, devices, robot processes) and
returns a ``Run`` whose fault methods take the sim time to act at; ``wait``
runs it to the end and returns a ``Result``. Everything a run started is
stopped and closed when the test ends, pass or fail. Run directories go under
the test's temporary folder unless ``runs=`` says otherwise.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest

if TYPE_CHECKING:  # the plugin loads in every pytest session: the testbed only when used
    from hil.run.summary import RunSummary
    from hil.run.testbed import Testbed


@dataclass
class Result:
    outcome: str  # the judge's; an untasked scenario's is "survived" or "casualty"
    success: bool
    times: dict[str, float | None]
    summary: RunSummary
    run_dir: Path

    @property
    def record(self) -> Path:
        return self.run_dir / "record.sqlite"


class Run:
    def __init__(self, testbed: Testbed) -> None:
        self.tb = testbed

    def __getattr__(self, fault: str) -> Any:
        from hil.run.faults import FAULT_NAMES

        if fault not in FAULT_NAMES:
            raise AttributeError(fault)

        def apply(robot: int | None = None, *, at: float | None = None, **args: Any) -> None:
            spec: dict[str, Any] = {"do": fault, **args}
            if robot is not None:
                spec["robot"] = robot
            if at is not None:
                spec["at"] = at
            self.tb.faults.apply(spec)

        return apply

    def wait(self) -> Result:
        summary = self.tb.run()
        verdict = summary.verdict
        return Result(
            outcome=verdict.outcome if verdict else "completed",
            success=verdict.success if verdict else True,
            times=dict(verdict.times) if verdict else {},
            summary=summary, run_dir=Path(summary.run_dir))


class TestbedFactory:
    __test__ = False

    def __init__(self, runs_root: Path) -> None:
        self.runs_root = runs_root
        self._testbeds: list[Testbed] = []

    def start(self, scenario: str | Path, *, speed: float | str | None = None,
              duration: float | None = None, seed: int | None = None,
              camera: str = "80x60", **overrides: Any) -> Run:
        from hil.run.options import parse_camera_size, parse_speed
        from hil.run.scenario import load_scenario
        from hil.run.testbed import RunConfig, Testbed

        sc = load_scenario(scenario)
        config = RunConfig.from_scenario(sc, duration=duration, seed=seed,
                                         runs_root=self.runs_root,
                                         camera=parse_camera_size(camera), **overrides)
        if speed is not None:
            config.speed = parse_speed(speed)
        tb = Testbed(config)
        self._testbeds.append(tb)
        tb.start()
        return Run(tb)

    def close(self) -> None:
        while self._testbeds:
            self._testbeds.pop().close()


@pytest.fixture
def testbed(tmp_path: Path) -> Iterator[TestbedFactory]:
    """Start scenario runs on the HIVEMind testbed; all cleaned up after the test."""
    factory = TestbedFactory(tmp_path / "runs")
    try:
        yield factory
    finally:
        factory.close()
