"""``hil bench crier-plan``: the town crier's landmark order in a plan-level model, checked
against hand-worked tours, and its in-time share refusing floors the limit cannot hold."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from scenes import floor

from hil.bench.crier_plan import makespan
from hivemind.places import TopoMap

LINE = floor("line", {"a": (0.0, 0.0), "b": (10.0, 0.0), "c": (20.0, 0.0)},
             [("a", "b"), ("b", "c")])
TEE = floor("tee", {"a": (0.0, 0.0), "b": (12.0, 0.0), "c": (24.0, 0.0), "d": (12.0, -10.0)},
            [("a", "b"), ("b", "c"), ("b", "d")])


def _map(tmp_path: Path, text: str) -> TopoMap:
    path = tmp_path / "floor.toml"
    path.write_text(text)
    return TopoMap.from_file(path)


def test_two_robots_at_the_end_of_a_line_take_a_landmark_each(tmp_path: Path) -> None:
    # Robot 1 takes b, robot 2 c (through b): two 10 m legs and two stops for robot 2.
    tmap = _map(tmp_path, LINE)
    for order in ("split", "nearest"):
        assert makespan(tmap, tmap.index["a"], 2, 1.0, 2.0, order) == 24.0
        assert makespan(tmap, tmap.index["a"], 2, 2.0, 0.0, order) == 10.0


def test_one_robot_at_a_junction_clears_the_nearer_ends_first(tmp_path: Path) -> None:
    # From b: d (10 m) and back, then a (12 m), then c (24 m): 10 + 10 + 12 + 24 = 56 m.
    tmap = _map(tmp_path, TEE)
    assert makespan(tmap, tmap.index["b"], 1, 1.0, 0.0, "nearest") == 56.0


def test_the_bench_reports_each_speed_and_refuses_floors_past_the_limit() -> None:
    def bench(*extra: str) -> dict[str, object]:
        out = subprocess.run([sys.executable, "-m", "hil.cli", "bench", "crier-plan",
                              "--worlds", "6", "--speed", "0.8", "1.6", "--json", *extra],
                             capture_output=True, text=True, timeout=120, check=True)
        return json.loads(out.stdout)  # type: ignore[no-any-return]

    report = bench()
    assert set(report["by_order"]) == {"split", "nearest"}  # type: ignore[arg-type]
    slow, fast = (report["by_order"]["split"][s] for s in ("0.8", "1.6"))  # type: ignore[index]
    assert slow["makespan_s"]["n"] == 6 and fast["makespan_s"]["median"] < \
        slow["makespan_s"]["median"]
    assert set(slow["by_family"]) == {"office", "loop", "comb", "L", "U", "random"}
    refused = bench("--limit", "1", "--order", "split")["by_order"]  # type: ignore[index]
    assert refused["split"]["0.8"]["in_time"] == 0.0  # type: ignore[index]
