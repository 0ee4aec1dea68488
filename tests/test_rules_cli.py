"""``hivemind rules check`` and ``hivemind bench rules``, run as commands."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest


def hivemind(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "hivemind.cli", *args],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def test_help_lists_the_commands() -> None:
    out = hivemind("--help")
    assert out.returncode == 0
    assert "rules" in out.stdout and "bench" in out.stdout
    bench = hivemind("bench", "--help")
    assert "rules" in bench.stdout


def test_rules_check_reports_a_good_file(tmp_path: Path) -> None:
    path = tmp_path / "crier.rules"
    path.write_text(
        "action goto/1, speak/0.\n"
        "speak() :- at_landmark(X), unvisited(X).\n"
        "seen(X) :- see(X) ; seen(X).\n"
        "goto(X) :- seen(X).\n"
    )
    out = hivemind("rules", "check", "--report", str(path))
    assert out.returncode == 0, out.stderr
    assert f"{path}: ok: 3 clauses" in out.stdout
    assert "1 unit delays" in out.stdout
    assert "delay:   seen reads last cycle's seen" in out.stdout


def test_rules_check_reports_errors_with_file_line_col(tmp_path: Path) -> None:
    bad = tmp_path / "bad.rules"
    bad.write_text("ok(X) :- a(X).\n\nbroken(X) :- a(X) b(X).\n")
    out = hivemind("rules", "check", str(bad))
    assert out.returncode == 2  # the user's to fix (hivemind.exit_codes)
    assert out.stderr == (f"hivemind rules check: {bad}:3:19: expected '.' ending the clause, "
                          "found 'b'\n")
    meaning = tmp_path / "meaning.rules"
    meaning.write_text("p(X) :- q(Y).\nr(X) :- s(X, Z).\n")
    out = hivemind("rules", "check", str(meaning))
    assert out.returncode == 2
    assert f"{meaning}:2:12: predicates in rule bodies are unary" in out.stderr  # at the ','
    semantic = tmp_path / "semantic.rules"
    semantic.write_text("p(X) :- q(Y).\nr(X) :- s(Z).\n")
    out = hivemind("rules", "check", str(semantic))
    assert out.returncode == 2
    assert [line.split(": ")[0] for line in out.stderr.splitlines()] == [
        f"{semantic}:1:1",
        f"{semantic}:2:1",
        "hivemind rules check",  # then one line saying how many files failed
    ]
    missing = hivemind("rules", "check", str(tmp_path / "nope.rules"))
    assert missing.returncode == 2 and "nope.rules" in missing.stderr


def test_bench_rules_prints_json_with_conditions() -> None:
    out = hivemind(
        "bench", "rules", "--clauses", "100", "--conjuncts", "5", "--json",
        "--updates", "50", "--repeats", "2",
    )
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["clauses"] == 100 and result["conjuncts"] == 5
    assert result["us_per_update"] > 0
    # Both are rounded from the same unrounded median: they agree to the last digit printed.
    share = result["us_per_update"] * 100 / 1e6
    assert result["cpu_share_at_100hz"] == pytest.approx(share, abs=1e-5)
    assert {"python", "cpus", "loadavg_1m"} <= set(result["conditions"])
    assert result["rule_set"]["seed"] == 1
