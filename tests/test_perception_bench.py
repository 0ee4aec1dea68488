"""hil bench perception: the JSON it prints, on a short tour."""

from __future__ import annotations

import argparse
import json

import pytest
from scenes import WORLDS

from hil.bench import perception
from hil.commands.bench import BENCH_MODULES


def test_the_perception_bench_prints_its_figures(capsys: pytest.CaptureFixture[str]) -> None:
    assert "hil.bench.perception" in BENCH_MODULES
    parser = argparse.ArgumentParser()
    perception.register(parser.add_subparsers(dest="bench"))
    args = parser.parse_args(["perception", "--world", str(WORLDS / "office-3x4.toml"),
                              "--arrivals", "4", "--camera", "80x60,64x48",
                              "--timing-arrivals", "2", "--json"])
    assert args.func(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["world"] == "office-3x4"
    assert out["arrivals"] == 4
    assert out["landmark_accuracy"] == 1.0 and out["false_positives"] == 0
    assert sum(sum(row.values()) for row in out["confusion"].values()) == 4
    assert set(out["cycle_ms"]) == {"80x60", "64x48"}
    assert all(0 < ms < 50 for ms in out["cycle_ms"].values())
    assert [r["arrivals"] for r in out["runs"]] == [4, 2]
    assert out["conditions"]["objects"] == "removed"
