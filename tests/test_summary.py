"""The run summary: typed, versioned, its JSON schema made from the dataclasses and kept in
``docs/run-summary.schema.json``; a real run's summary is valid against it and comes back
from JSON unchanged, and the schema refuses what is not a summary."""

from __future__ import annotations

import copy
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import jsonschema
import pytest

from hil.run.scenario import load_scenario
from hil.run.summary import SCHEMA_VERSION, RunSummary, json_schema
from hil.run.testbed import RunConfig, Testbed
from hil.world.sensors import CameraConfig

REPO = Path(__file__).resolve().parent.parent
SCHEMA_FILE = REPO / "docs" / "run-summary.schema.json"


@pytest.fixture(scope="module")
def crashed_run(tmp_path_factory: pytest.TempPathFactory) -> RunSummary:
    """A short judged run with a death and a reboot in it: every part of a summary filled."""
    scenario = load_scenario(REPO / "worlds" / "scenarios" / "wander-crash.toml")
    config = RunConfig.from_scenario(scenario, runs_root=tmp_path_factory.mktemp("runs"),
                                     duration=4.0, camera=CameraConfig(width=64, height=48),
                                     render_workers=0)
    config.speed = None
    with Testbed(config) as tb:
        tb.start()
        tb.faults.apply({"do": "crash", "robot": 2, "at": 1.0, "reboot_after": 1.0})
        return tb.run()


def validator() -> jsonschema.protocols.Validator:
    schema = json.loads(SCHEMA_FILE.read_text())
    cls = jsonschema.validators.validator_for(schema)
    cls.check_schema(schema)
    return cls(schema)  # type: ignore[no-any-return]


def test_the_schema_file_is_the_one_the_code_makes() -> None:
    assert json.loads(SCHEMA_FILE.read_text()) == json_schema(), \
        "docs/run-summary.schema.json is stale: write json_schema() to it"


def test_a_real_runs_summary_is_valid_and_round_trips(crashed_run: RunSummary) -> None:
    data = crashed_run.to_json()
    validator().validate(data)
    assert data["schema_version"] == SCHEMA_VERSION
    assert RunSummary.from_json(json.loads(json.dumps(data))) == crashed_run
    assert [d.name for d in crashed_run.deaths] == ["robot2"]
    assert [f["fault"] for f in crashed_run.faults] == ["crash", "reboot"]
    assert crashed_run.verdict is not None and crashed_run.verdict.task == "none"
    assert set(crashed_run.robots) == {1, 2, 3} and crashed_run.robots[2].alive


def test_hil_runs_stdout_is_a_valid_summary(tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, "-m", "hil.cli", "run", "--robots", "1",
                           "--duration", "1", "--speed", "max", "--camera", "64x48",
                           "--runs", str(tmp_path)], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    validator().validate(data)
    assert RunSummary.from_json(data).verdict is None  # untasked: nobody judged it


@pytest.mark.parametrize(("what", "spoil"), [
    ("a field missing", lambda d: d.pop("deaths")),
    ("a field it does not know", lambda d: d.update(surprise=1)),
    ("a wrong type", lambda d: d.update(sim_seconds="ten")),
    ("a robot's pose of two numbers", lambda d: d["robots"]["1"].update(pose=[1.0, 2.0])),
    ("a verdict without its outcome", lambda d: d["verdict"].pop("outcome")),
])
def test_the_schema_refuses_what_is_not_a_summary(crashed_run: RunSummary, what: str,
                                                  spoil: Any) -> None:
    data = copy.deepcopy(crashed_run.to_json())
    spoil(data)
    with pytest.raises(jsonschema.ValidationError):
        validator().validate(data)


def test_another_schema_version_is_refused_by_name(crashed_run: RunSummary) -> None:
    data = {**crashed_run.to_json(), "schema_version": SCHEMA_VERSION + 1}
    with pytest.raises(ValueError, match=f"version {SCHEMA_VERSION + 1}"):
        RunSummary.from_json(data)
