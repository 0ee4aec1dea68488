"""The world reader refuses geometry whose walls would cut the corridors: centre lines that
cross where the corridors share no landmark, corridors along one line, a ball inside a wall.
Each is one line with file:line and the table entry, as every other world error is; worlds
whose corridors meet at landmarks (a crossing, a T, a diagonal) still load."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from hil.world.geometry import wall_segments
from hivemind.worldfile import WorldError, parse_world, segments_meet

REPO = Path(__file__).resolve().parent.parent


def world(landmarks: dict[str, tuple[float, float]], corridors: list[tuple[str, str]],
          objects: str = "") -> str:
    """A world file: each landmark and corridor a table of its own (3 + 1 lines each),
    after a 3-line [world] table, so that the tests can count lines."""
    text = '[world]\nname = "g"\n\n'
    for name, (x, y) in landmarks.items():
        text += f'[[landmark]]\nname = "{name}"\nx = {x}\ny = {y}\n\n'
    for a, b in corridors:
        text += f'[[corridor]]\nfrom = "{a}"\nto = "{b}"\n\n'
    return text + objects


def problems(text: str) -> list[str]:
    with pytest.raises(WorldError) as info:
        parse_world(text, "g.toml")
    return info.value.problems


def corridor_line(landmarks: int, index: int) -> int:
    """The header line of [[corridor]] number ``index`` in a ``world`` text."""
    return 4 + 5 * landmarks + 4 * index


CROSS = {"w": (0.0, 0.0), "e": (10.0, 0.0), "n": (5.0, -5.0), "s": (5.0, 5.0)}


def test_corridors_that_cross_where_there_is_no_landmark_are_refused() -> None:
    text = world(CROSS, [("w", "e"), ("n", "s")])
    assert corridor_line(4, 1) == 28 and text.splitlines()[27] == "[[corridor]]"
    assert problems(text) == [
        "g.toml:28: corridor[1] (n-s): crosses corridor[0] (w-e) at (5.00, 0.00), where "
        "they share no landmark"]


def test_diagonals_that_cross_between_landmarks_are_refused() -> None:
    square = {"a": (0.0, 0.0), "b": (6.0, 6.0), "c": (6.0, 0.0), "d": (0.0, 6.0)}
    text = world(square, [("a", "c"), ("a", "b"), ("c", "d")])
    assert problems(text) == [
        f"g.toml:{corridor_line(4, 2)}: corridor[2] (c-d): crosses corridor[1] (a-b) at "
        "(3.00, 3.00), where they share no landmark"]


def test_a_corridor_ending_on_another_that_does_not_end_there_is_refused() -> None:
    """A T needs the landmark on both: here m lies on a-b, which passes it by."""
    tee = {"a": (0.0, 0.0), "b": (10.0, 0.0), "m": (5.0, 0.0), "c": (5.0, 5.0)}
    assert problems(world(tee, [("a", "b"), ("m", "c")])) == [
        f"g.toml:{corridor_line(4, 1)}: corridor[1] (m-c): crosses corridor[0] (a-b) at "
        "(5.00, 0.00), where they share no landmark"]


def test_corridors_along_one_line_are_refused() -> None:
    line = {"a": (0.0, 0.0), "b": (10.0, 0.0), "c": (5.0, 0.0)}
    assert problems(world(line, [("a", "b"), ("a", "c"), ("c", "b")])) == [
        f"g.toml:{corridor_line(3, 1)}: corridor[1] (a-c): runs along corridor[0] (a-b) on "
        "one line (around (2.50, 0.00))",
        f"g.toml:{corridor_line(3, 2)}: corridor[2] (c-b): runs along corridor[0] (a-b) on "
        "one line (around (7.50, 0.00))"]


BALL_WORLD = world({"a": (0.0, 0.0), "b": (5.0, 0.0)}, [("a", "b")])
BALL_LINE = 3 + 5 * 2 + 4 * 1 + 1  # [[object]]; its colour, then its place


@pytest.mark.parametrize(("place", "key"), [
    ("at = [2.0, 0.9]", "at"),  # on the wall line: half the width off the centre line
    ("at = [2.0, 0.8]", "at"),  # the ball's radius reaches into the wall
    ("corridor = [\"a\", \"b\"]\nradius = 1.0", "corridor"),  # wider than the corridor
], ids=["on-the-wall-line", "into-the-wall", "wider-than-the-corridor"])
def test_a_ball_inside_a_wall_is_refused(place: str, key: str) -> None:
    text = BALL_WORLD + f'[[object]]\ncolour = "red"\n{place}\n'
    assert text.splitlines()[BALL_LINE - 1] == "[[object]]"
    found = problems(text)
    assert len(found) == 1, found
    assert found[0].startswith(f"g.toml:{BALL_LINE + 2}: object[0].{key}: ")
    assert "is inside a wall" in found[0]


def test_a_ball_against_a_wall_but_clear_of_it_is_kept() -> None:
    # half the width 0.9, less half the wall 0.05 and the radius 0.1
    spec = parse_world(BALL_WORLD + '[[object]]\ncolour = "red"\nat = [2.0, 0.75]\n', "g.toml")
    assert (spec.objects[0].x, spec.objects[0].y) == (2.0, 0.75)


def test_corridors_meeting_at_landmarks_load_and_build_walls() -> None:
    """A crossing at a landmark, a T, a diagonal, a straight run through a landmark, two
    corridors on one line that do not touch, and a ball in a junction."""
    places = {"hub": (0.0, 0.0), "w": (6.0, 0.0), "e": (-6.0, 0.0), "n": (0.0, -6.0),
              "s": (0.0, 6.0), "tee": (6.0, 6.0), "ne": (-6.0, -6.0), "far": (12.0, 0.0),
              "beyond": (20.0, 0.0), "end": (26.0, 0.0)}
    corridors = [("hub", "w"), ("hub", "e"), ("hub", "n"), ("hub", "s"),  # a crossing
                 ("s", "tee"), ("w", "tee"),  # a T at w (w-far runs on), a corner at tee
                 ("hub", "ne"),  # a diagonal out of the crossing
                 ("w", "far"),  # a straight run through w
                 ("beyond", "end"), ("far", "beyond")]
    ball = '[[object]]\ncolour = "green"\nat = [0.5, 0.5]\n'
    spec = parse_world(world(places, corridors, ball), "g.toml")
    assert len(spec.corridors) == 10 and len(spec.objects) == 1
    assert wall_segments(spec)


@pytest.mark.parametrize(("segments", "met"), [
    (((0, 0), (4, 0), (2, -2), (2, 2)), ("cross", (2.0, 0.0))),
    (((0, 0), (4, 0), (4, 0), (4, 3)), ("cross", (4.0, 0.0))),  # one shared end
    (((0, 0), (4, 0), (4, 0), (8, 0)), ("cross", (4.0, 0.0))),  # end to end, one line
    (((0, 0), (4, 0), (2, 0), (8, 0)), ("overlap", (3.0, 0.0))),
    (((0, 0), (4, 0), (5, 0), (8, 0)), None),  # one line, apart
    (((0, 0), (4, 0), (0, 1), (4, 1)), None),  # parallel
    (((0, 0), (4, 0), (2, 1), (2, 3)), None),  # would cross if longer
], ids=["cross", "shared-end", "end-to-end", "overlap", "collinear-apart", "parallel",
        "short"])
def test_segments_meet(segments: tuple[tuple[float, float], ...],
                       met: tuple[str, tuple[float, float]] | None) -> None:
    assert segments_meet(*segments) == met


def test_hil_world_check_names_the_crossing(tmp_path: Path) -> None:
    bad = tmp_path / "crossed.toml"
    bad.write_text(world(CROSS, [("w", "e"), ("n", "s")]))
    result = subprocess.run([sys.executable, "-m", "hil.cli", "world", "check", str(bad)],
                            capture_output=True, text=True, timeout=120, cwd=REPO)
    assert result.returncode == 2  # bad input (hivemind.exit_codes)
    assert (f"{bad}:28: corridor[1] (n-s): crosses corridor[0] (w-e) at (5.00, 0.00), where "
            "they share no landmark") in result.stderr
