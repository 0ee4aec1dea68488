"""World files: the shipped worlds load; malformed ones are reported with file, line and reason."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from hil.world.generate import office_grid_toml
from hil.world.geometry import wall_segments
from hivemind.worldfile import WorldError, load_world, parse_world

WORLDS = Path(__file__).resolve().parent.parent / "worlds"

BASE = """
[world]
name = "t"

[[landmark]]
name = "a"
x = 0.0
y = 0.0

[[landmark]]
name = "b"
x = 5.0
y = 0.0

[[corridor]]
from = "a"
to = "b"
"""


def problems(extra: str, base: str = BASE) -> list[str]:
    with pytest.raises(WorldError) as info:
        parse_world(textwrap.dedent(base) + textwrap.dedent(extra), "t.toml")
    return info.value.problems


def test_nu_3west_matches_the_seed() -> None:
    spec = load_world(WORLDS / "nu-3west.toml")
    names = {"gauntlet", "lynn", "brian", "pinku", "ming", "hammond", "reader", "donna",
             "encyclopedia", "aaron", "rob", "lounge", "deadend"}
    assert set(spec.landmarks) == names
    assert spec.exit == "gauntlet"
    assert 45 <= spec.total_length <= 60  # "an aggregate path length of 50m"
    xmin, ymin, xmax, ymax = spec.extent
    assert 17 <= xmax - xmin <= 22 and 5 <= ymax - ymin <= 9  # "6 meters by 20 meters"
    # gauntlet is at the east end (x grows westward)
    assert spec.landmarks["gauntlet"].x == min(lm.x for lm in spec.landmarks.values())
    for route in (["gauntlet", "lynn", "brian", "pinku", "ming"],
                  ["deadend", "hammond", "donna", "aaron", "rob"],
                  ["hammond", "pinku", "brian"]):
        for a, b in zip(route, route[1:], strict=False):
            assert b in spec.neighbours(a), f"{a}-{b} is not a corridor"
    assert [r.heading_deg for r in spec.robots] == [0.0, 0.0]  # facing west


def test_nolounge_variant_joins_aaron_and_pinku() -> None:
    spec = load_world(WORLDS / "nu-3west-nolounge.toml")
    assert "lounge" not in spec.landmarks
    assert "aaron" in spec.neighbours("pinku")


@pytest.mark.parametrize("path", sorted(WORLDS.glob("*.toml")), ids=lambda p: p.name)
def test_every_shipped_world_loads_and_builds_walls(path) -> None:
    spec = load_world(path)
    walls = wall_segments(spec)
    assert len(walls) >= 2 * len(spec.corridors)


def test_office_grid_is_general() -> None:
    spec = parse_world(office_grid_toml(4, 5, 4.0, robots=3), "grid.toml")
    assert len(spec.landmarks) == 20
    assert len(spec.corridors) == 4 * 4 + 3 * 5
    assert len(spec.robots) == 3


def test_unknown_landmark() -> None:
    assert problems('[[corridor]]\nfrom = "a"\nto = "zed"\n') == [
        "t.toml:20: corridor[1].to: unknown landmark 'zed'"]


def test_corridor_not_at_45_degrees() -> None:
    assert problems('[[landmark]]\nname = "c"\nx = 10.0\ny = 3.0\n'
                    '[[corridor]]\nfrom = "b"\nto = "c"\n') == [
        "t.toml:22: corridor[1] (b-c): direction 31.0 deg is not a multiple of 45"]


def test_overlapping_landmarks() -> None:
    assert problems('[[landmark]]\nname = "c"\nx = 5.5\ny = 0.0\n') == [
        "t.toml:18: landmark[2] (c): overlaps landmark 'b' (0.50 m apart, less than the "
        "corridor width 1.8 m)"]


def test_missing_field() -> None:
    assert problems('[[landmark]]\nname = "c"\nx = 9.0\n'
                    '[[corridor]]\nfrom = "b"\nto = "c"\n') == [
        "t.toml:18: landmark[2].y: missing field",
        "t.toml:23: corridor[1].to: unknown landmark 'c'"]


def test_unknown_colour() -> None:
    assert problems('[[object]]\ncolour = "mauve"\nat = [2.0, 0.0]\n') == [
        "t.toml:19: object[0].colour: unknown colour 'mauve' (known: red, green, blue)"]


def test_object_off_the_corridors() -> None:
    assert problems('[[object]]\ncolour = "green"\nat = [2.0, 3.0]\n') == [
        "t.toml:20: object[0].at: (2.00, 3.00) is off the corridors"]


def test_object_on_corridor_fraction() -> None:
    spec = parse_world(textwrap.dedent(BASE) + '[[object]]\ncolour = "red"\n'
                       'corridor = ["a", "b"]\nfraction = 0.4\n', "t.toml")
    assert (spec.objects[0].x, spec.objects[0].y) == (2.0, 0.0)


def test_misspelt_key_and_every_problem_reported() -> None:
    found = problems('[[robot]]\nid = 1\nat = "nowhere"\nheadin = 90\n')
    assert found == [
        "t.toml:21: robot[0].headin: unknown field (allowed: at, heading, id, offset)",
        "t.toml:20: robot[0].at: unknown landmark 'nowhere'",
    ]


def test_toml_syntax_error_names_the_file() -> None:
    with pytest.raises(WorldError, match=r"^t.toml: TOML syntax error: .*line 2"):
        parse_world("[world]\nname = \n", "t.toml")


def test_missing_file() -> None:
    with pytest.raises(WorldError, match="no-such.toml: cannot read"):
        load_world("no-such.toml")


@pytest.mark.parametrize(("line", "says"), [
    ("wall_height = -2", "world.wall_height: must be 0.3 to 10, got -2"),
    ("wall_thickness = -0.1", "world.wall_thickness: must be 0.01 to 1, got -0.1"),
    ("alcove_depth = -3", "world.alcove_depth: must be 0 to 5, got -3"),
    ("corridor_width = nan", "world.corridor_width: expected a finite number, got nan"),
], ids=["wall_height", "wall_thickness", "alcove_depth", "nan"])
def test_building_sizes_out_of_range_are_refused_with_their_line(line: str, says: str) -> None:
    text = BASE.replace('name = "t"\n', f'name = "t"\n{line}\n', 1)
    with pytest.raises(WorldError) as err:
        parse_world(text, "w.toml")
    assert any(p.startswith("w.toml:4: ") and says in p for p in err.value.problems), \
        err.value.problems


def test_an_alcove_may_be_zero_deep() -> None:
    spec = parse_world(BASE.replace('name = "t"\n', 'name = "t"\nalcove_depth = 0\n', 1),
                       "w.toml")
    assert spec.alcove_depth == 0.0
