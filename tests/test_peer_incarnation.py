"""Incarnations grow from boot to boot: across a crash (the file), a clock set back (the
file), a lost file (the clock), and two boots within one second."""

from __future__ import annotations

from pathlib import Path

from hivemind.peer.incarnation import next_incarnation


def test_each_boot_is_newer_than_the_last(tmp_path: Path) -> None:
    first = next_incarnation(3, tmp_path, now=1_800_000_000.2)
    assert first == 1_800_000_000
    assert next_incarnation(3, tmp_path, now=1_800_000_000.7) == first + 1  # same second
    assert next_incarnation(3, tmp_path, now=1_000.0) == first + 2  # the clock was set back
    (tmp_path / "incarnation-3").unlink()  # a fresh SD card: the clock still moves it on
    assert next_incarnation(3, tmp_path, now=1_800_000_100.0) == 1_800_000_100


def test_robots_count_apart_and_a_torn_file_is_no_crash(tmp_path: Path) -> None:
    a = next_incarnation(1, tmp_path, now=50.0)
    b = next_incarnation(2, tmp_path, now=50.0)
    assert a == b == 50  # different robots may share a number: ids tell them apart
    (tmp_path / "incarnation-1").write_text("garbage")
    assert next_incarnation(1, tmp_path, now=60.0) == 60
    assert sorted(p.name for p in tmp_path.iterdir()) == ["incarnation-1", "incarnation-2"]
