"""The realism's knobs, presets and tables (``hil.reality.spec``): what a file sets is what a
run gets, ``only`` keeps one knob, draws depend on their names alone."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from hil.reality.spec import (
    SECTIONS,
    Realism,
    chosen,
    draw,
    knobs,
    load_realism,
    realism_of,
    world_realism,
)
from hivemind.worldfile import WorldError, load_world

WORLD = Path(__file__).resolve().parents[1] / "worlds" / "nu-3west.toml"


def _first_setting() -> tuple[str, dataclasses.Field[object]]:
    name, kind = next(iter(SECTIONS.items()))
    return name, dataclasses.fields(kind)[0]


def test_a_file_overrides_its_preset_and_names_itself(tmp_path: Path) -> None:
    section, f = _first_setting()
    path = tmp_path / "mine.toml"
    path.write_text(f'[realism]\npreset = "seed"\n[realism.{section}]\n{f.name} = 0.5\n')
    mine = load_realism(path)
    assert getattr(getattr(mine, section), f.name) == 0.5 and mine.name == str(path)
    seed = realism_of("seed")
    others = {s: getattr(seed, s) for s in SECTIONS if s != section}
    assert {s: getattr(mine, s) for s in others} == others  # the rest is the preset's


def test_only_keeps_one_knob_and_puts_the_rest_back_to_ideal() -> None:
    section, f = _first_setting()
    knob = f.metadata["knob"]
    loud = Realism(**{section: dataclasses.replace(SECTIONS[section](), **{f.name: 0.5})})
    assert loud.on(knob) and not Realism().on(knob)
    assert loud.only(knob) == dataclasses.replace(loud, name=f"ideal:{knob}")
    other = next(k for k in knobs() if k != knob)
    assert loud.only(other).is_ideal
    with pytest.raises(ValueError, match="unknown knob"):
        loud.only("fog")


def test_the_command_line_beats_the_scenario_which_beats_the_world(tmp_path: Path) -> None:
    seed, harsh = realism_of("seed"), realism_of("harsh")
    assert chosen(seed, harsh, harsh) is seed
    assert chosen(None, harsh, seed) is harsh
    assert chosen(None, None, seed) is seed
    assert chosen(None, None, None).is_ideal
    world = tmp_path / "w.toml"
    world.write_text(WORLD.read_text() + '\n[realism]\npreset = "harsh"\n')
    assert world_realism(load_world(world)) == dataclasses.replace(harsh,
                                                                   name=f"{world} [realism]")
    assert world_realism(load_world(WORLD)) is None


def test_a_bad_table_names_file_line_and_field(tmp_path: Path) -> None:
    world = tmp_path / "w.toml"
    world.write_text(WORLD.read_text() + '\n[realism]\npreset = "seed"\nfog = 1\n')
    with pytest.raises(WorldError) as caught:
        world_realism(load_world(world))
    line = len(WORLD.read_text().splitlines()) + 4
    assert caught.value.problems == [
        f"{world}:{line}: realism.fog: unknown field (allowed: preset, camera, light, people, "
        "sonar, base)"]


def test_a_draw_depends_on_its_name_alone() -> None:
    first = draw(7, 1, "camera", 12).normal(size=4)
    assert (draw(7, 1, "camera", 12).normal(size=4) == first).all()
    assert not (draw(7, 2, "camera", 12).normal(size=4) == first).all()
    assert not (draw(7, 1, "sonar", 12).normal(size=4) == first).all()
    assert not (draw(8, 1, "camera", 12).normal(size=4) == first).all()
    assert draw(-1, 3).integers(1 << 30) == draw(-1, 3).integers(1 << 30)  # any seed


def test_a_draw_is_the_generator_of_its_words_as_ints() -> None:
    """``draw`` hands SeedSequence the uint32 words of its ints (cheaper): the very generator
    numpy makes of the ints, big (over 32 bits), small and zero alike."""
    import zlib

    import numpy as np

    for seed, keys in [(7000, ("sonar", 1, 12345)), (2**62 + 5, ("camera.noise", 2**40, 0)),
                       (0, (0, "x")), (-3, (2**32, 2**32 - 1))]:
        ints = [seed % 2**63] + [k % 2**63 if isinstance(k, int) else zlib.crc32(k.encode())
                                 for k in keys]
        assert (draw(seed, *keys).random(4) == np.random.default_rng(ints).random(4)).all()
