"""A seed reruns exactly: two lockstep runs of one scenario end in the same state, to the bit."""

from __future__ import annotations

from pathlib import Path

from hil.run.scenario import load_scenario
from hil.run.testbed import RunConfig, Testbed

SCENARIO = Path(__file__).resolve().parent.parent / "worlds" / "scenarios" / "find-green.toml"


def run(tmp_path: Path) -> dict[str, object]:
    config = RunConfig.from_scenario(load_scenario(SCENARIO), runs_root=tmp_path, duration=24.0)
    with Testbed(config) as tb:
        tb.start()
        return tb.run()


def test_the_same_seed_gives_the_same_run(tmp_path: Path) -> None:
    first, second = run(tmp_path / "a"), run(tmp_path / "b")
    for rid in ("1", "2"):
        a, b = first["robots"][rid], second["robots"][rid]  # type: ignore[index]
        assert a["pose"] == b["pose"]
        assert a["datagrams_sent"] == b["datagrams_sent"] and a["bytes_sent"] == b["bytes_sent"]
        assert a["base"]["frames_ok"] == b["base"]["frames_ok"]
    assert first["radio"]["links"] == second["radio"]["links"]  # type: ignore[index]
    assert first["verdict"] == second["verdict"]
    assert first["verdict"]["times"]["first_sighting"] is not None  # type: ignore[index]
