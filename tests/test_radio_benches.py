"""The propagation experiment (hil bench broadcast) and the bandwidth bench (hil bench peer)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import pytest

from hil.bench import broadcast, peer
from hil.commands.bench import BENCH_MODULES


def run_bench(module: Any, name: str, argv: list[str], capsys: pytest.CaptureFixture[str]) -> Any:
    parser = argparse.ArgumentParser()
    module.register(parser.add_subparsers(dest="bench"))
    args = parser.parse_args([name, *argv, "--json"])
    assert args.func(args) == 0
    return json.loads(capsys.readouterr().out)


def test_benches_are_registered() -> None:
    assert {"hil.bench.broadcast", "hil.bench.peer"} <= set(BENCH_MODULES)


def test_broadcast_json_plot_and_closed_form(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    png = tmp_path / "fig.png"
    out = run_bench(
        broadcast,
        "broadcast",
        ["--p", "0.9,0.5,0.1", "--team-sizes", "2,5,10", "--large-team-sizes", "10,100"]
        + ["--runs", "1000", "--check-runs", "20000", "--plot", str(png)],
        capsys,
    )
    assert png.stat().st_size > 10_000
    assert out["conditions"]["runs"] == 1000
    assert len(out["results"]) == 9 and len(out["large_results"]) == 6
    for r in out["results"] + out["large_results"]:
        assert set(r) >= {"p", "team_size", "model", "mean", "std", "closed_form_mean"}
        # 1000 runs: the simulated mean is within 4 standard errors of the closed form
        assert abs(r["mean"] - r["closed_form_mean"]) <= 4 * r["stderr"] + 1e-9
    check = out["closed_form_check"]
    assert check["within_2pct"] and check["max_rel_err"] <= 0.02
    # the seed's observation: good networks barely care about team size, bad ones do
    small = {(r["p"], r["team_size"]): r["mean"] for r in out["results"]}
    assert small[(0.9, 10)] - small[(0.9, 2)] < 1.0 < small[(0.1, 10)] - small[(0.1, 2)]


def test_broadcast_gilbert_is_slower_than_iid_and_matches_its_closed_form(
    capsys: pytest.CaptureFixture[str],
) -> None:
    out = run_bench(
        broadcast,
        "broadcast",
        ["--p", "0.5", "--team-sizes", "3,10", "--large-team-sizes", "", "--runs", "4000"]
        + ["--model", "iid,gilbert", "--rho", "0.6", "--check-runs", "0"],
        capsys,
    )
    by = {(r["model"], r["team_size"]): r for r in out["results"]}
    for n in (3, 10):
        g, i = by[("gilbert", n)], by[("iid", n)]
        assert g["mean"] > 1.5 * i["mean"]
        assert abs(g["mean"] - g["closed_form_mean"]) <= 4 * g["stderr"]
    assert "closed_form_check" not in out


def test_decode_aggregate_of_a_ten_robot_team_is_measured() -> None:
    ms = peer.decode_aggregate_ms(members=10, cycles=300)
    assert ms["datagrams_per_cycle"] == 9
    # The figure is the bench's (about 0.2 ms here); the bound only catches a hang or a blow-up.
    assert 0 < ms["median"] <= ms["p99"] < 20.0


def test_worst_case_77_datagram_fits_200_bytes() -> None:
    assert peer.worst_case_datagram(10) <= 200
    assert peer.worst_case_datagram(10, team_key=b"k") <= 200


def test_peer_bench_over_real_processes(capsys: pytest.CaptureFixture[str]) -> None:
    out = run_bench(
        peer,
        "peer",
        ["--robots", "2", "--seconds", "1.0", "--period", "0.25", "--cycles", "200"],
        capsys,
    )
    (team,) = out["teams"]
    assert team["robots"] == 2
    # four grid points of each robot fall in the 1 s window; one may slip across an edge
    assert all(abs(n - 4) <= 1 for n in team["datagrams_per_robot"].values())
    assert 40 <= team["bytes_per_datagram"] <= 200
    assert team["share_of_80211b"] == pytest.approx(
        8 * team["bytes_per_robot_per_s"] / 11e6, rel=1e-3
    )
    assert out["targets"]["bytes_per_datagram_le_200_teams_of_10"]
    # what the operating system says the peers cost: a Python process, not a robot's 100 MB
    assert 0 <= team["cpu_share_per_peer"]["mean"] < 1.0  # (CPU is counted in 10 ms ticks)
    assert 5 < team["rss_mb_per_peer"]["max"] < 60
    cpu = out["decode_aggregate_ms_per_cycle_10_robots"]
    assert set(cpu) == {"every_value_changes", "position_changes"}
    # Which workload is cheaper is the bench's figure, not this test's (two timings compared
    # on a loaded machine flipped once in a CI run); that the steady one reuses what repeats
    # is tests/test_peer_codec.py's.
    assert all(c["median"] > 0 for c in cpu.values())
