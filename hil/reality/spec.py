"""What a run's reality is: the knobs, their presets, and the ``[realism]`` table that sets them.

A ``Realism`` is five frozen sections (camera, light, people, sonar, base), each a dataclass
whose every field is a *knob setting*: a number with a unit, bounds and the knob it belongs
to (``setting`` below). Every field's default is the identity, so ``Realism()`` is the
testbed as it was before this model (``ideal``), bit for bit.

Presets are data: ``worlds/realism/NAME.toml``, the same format a user writes (a
``[realism]`` table, optionally ``preset = "..."`` to start from another, then
``[realism.camera]`` and the other sections). Every number in ``seed.toml`` names its source
in ``docs/realism.md`` (``tests/test_realism_sources.py`` holds them together).

A *knob* is a named group of settings that model one cause (``camera.noise``,
``people``, ``sonar.specular``...). ``realism.only(knob)`` keeps that knob's settings and puts
every other back to ideal: the ablation runs each knob alone. A realism is written
``ideal``, ``seed``, ``harsh``, a file path, or ``PRESET:KNOB`` (that preset's knob alone).

Randomness: every draw comes from ``draw(seed, *keys)``, a generator made from the run's
seed and the keys that name what is drawn (a robot id, a frame number, a stream's name), so
a draw never depends on what else was drawn before it, nor on which process draws it.
"""

from __future__ import annotations

import dataclasses
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from hivemind.worldfile import Checker, WorldError, WorldSpec, parse_toml, read_text

PRESET_DIR = Path(__file__).resolve().parents[2] / "worlds" / "realism"
IDEAL = "ideal"


def setting(default: float | int | bool, *, knob: str, unit: str, lo: float | None = 0.0,
            hi: float | None = None, what: str) -> Any:
    """A dataclass field that is a knob's setting: ``default`` is the identity (ideal);
    ``lo``/``hi`` bound what a file may set (inclusive; None: unbounded)."""
    return field(default=default, metadata={"knob": knob, "unit": unit, "lo": lo, "hi": hi,
                                            "what": what})


@dataclass(frozen=True)
class CameraRealism:
    """The camera and its framegrabber, per robot (``hil.reality.camera``)."""

    gain_spread: float = setting(0.0, knob="camera.response", unit="fraction", hi=1.0,
                                 what="s.d. of each robot's per-channel gain about 1")
    white_balance_spread: float = setting(
        0.0, knob="camera.response", unit="ln gain", hi=1.0,
        what="s.d. of each robot's white balance error (red up, blue down, in ln gain)")
    hue_spread: float = setting(0.0, knob="camera.response", unit="deg", hi=90.0,
                                what="s.d. of each robot's chroma phase error (NTSC decoding)")
    saturation_spread: float = setting(0.0, knob="camera.response", unit="fraction", hi=1.0,
                                       what="s.d. of each robot's chroma gain about 1")
    offset_spread: float = setting(0.0, knob="camera.response", unit="levels", hi=64.0,
                                   what="s.d. of each robot's per-channel black offset")
    read_noise: float = setting(0.0, knob="camera.noise", unit="levels at 0 dB", hi=64.0,
                                what="s.d. of the signal-independent noise, per pixel and channel")
    shot_noise: float = setting(0.0, knob="camera.noise", unit="levels^0.5 at 0 dB", hi=16.0,
                                what="photon noise: s.d. this times the root of the level")
    corridor_gain_db: float = setting(
        0.0, knob="camera.noise", unit="dB", hi=40.0,
        what="the AGC gain the camera needs in the building's usual light (light level 1)")
    exposure_speed: float = setting(
        0.0, knob="camera.exposure", unit="fraction a frame", hi=1.0,
        what="auto-exposure: share of the metering error it corrects each frame (0: fixed)")
    agc_max_db: float = setting(0.0, knob="camera.exposure", unit="dB", hi=40.0,
                                what="the most gain the auto-exposure may apply")
    shutter_ms: float = setting(0.0, knob="camera.blur", unit="ms", hi=1000.0,
                                what="the longest exposure: motion blur while the robot turns")
    vignetting: float = setting(0.0, knob="camera.vignetting", unit="fraction", hi=1.0,
                                what="light lost in the frame's corners (cos^4 fall-off)")
    distortion: float = setting(0.0, knob="camera.distortion", unit="fraction", lo=-0.5,
                                hi=0.5, what="radial distortion at the corners (+ barrel)")
    jpeg_quality: int = setting(0, knob="camera.compression", unit="1-100, 0 none", hi=100,
                                what="the framegrabber's compression")
    drop_rate: float = setting(0.0, knob="camera.drops", unit="probability", hi=1.0,
                               what="chance a frame is lost (the robot gets the one before)")


@dataclass(frozen=True)
class LightRealism:
    """Light along the floor (``hil.reality.light``); a world's ``[[light]]`` zones light it
    while this knob is on, else zones drawn from these."""

    zones_per_10m: float = setting(0.0, knob="light", unit="zones per 10 m", hi=20.0,
                                   what="drawn light zones along a corridor")
    level_spread: float = setting(0.0, knob="light", unit="ln level", hi=3.0,
                                  what="s.d. of a drawn zone's ln(level)")
    flicker_share: float = setting(0.0, knob="light", unit="probability", hi=1.0,
                                   what="chance a drawn zone flickers (a failing tube)")
    flicker_depth: float = setting(0.0, knob="light", unit="fraction", hi=1.0,
                                   what="a flickering zone's depth of modulation")
    flicker_hz: float = setting(0.0, knob="light", unit="Hz", hi=1000.0,
                                what="a flickering zone's frequency")


@dataclass(frozen=True)
class PeopleRealism:
    """Passersby and clutter (``hil.reality.walking``: plans and steering;
    ``hil.world.people``: their bodies)."""

    passersby_per_100m: float = setting(0.0, knob="people", unit="people per 100 m", hi=100.0,
                                        what="people walking the walkable corridors")
    groups_per_100m: float = setting(0.0, knob="people", unit="groups per 100 m", hi=20.0,
                                     what="groups of 2-3 standing against a junction's wall")
    group_s: float = setting(0.0, knob="people", unit="s", hi=3600.0,
                             what="mean time a group stands before its people walk off")
    pause_chance: float = setting(0.0, knob="people", unit="probability", hi=1.0,
                                  what="chance a walker pauses at a landmark it reaches")
    pause_s: float = setting(0.0, knob="people", unit="s", hi=600.0,
                             what="mean length of such a pause")
    task_colour_share: float = setting(0.0, knob="people", unit="fraction", hi=1.0,
                                       what="share of people in a red, green or blue top")
    clutter_per_10m: float = setting(0.0, knob="clutter", unit="pieces per 10 m", hi=20.0,
                                     what="bins, chairs, notice boards against the walls")


@dataclass(frozen=True)
class SonarRealism:
    """The sonar ring's echoes (``hil.reality.sonar``). A zero beam or range setting means
    the testbed's own ``SonarConfig`` value."""

    beam_half_angle_deg: float = setting(0.0, knob="sonar.beam", unit="deg", hi=45.0,
                                         what="half-width of the cone the rays sample")
    beam_rays: int = setting(0, knob="sonar.beam", unit="rays", hi=31,
                             what="rays across the cone in azimuth")
    beam_rows: int = setting(0, knob="sonar.beam", unit="rows", hi=9,
                             what="rows of rays in elevation (0 or 1: the horizontal plane)")
    critical_angle_deg: float = setting(90.0, knob="sonar.specular", unit="deg", hi=90.0,
                                        what="incidence past which a smooth surface echoes "
                                             "away from the transducer")
    multipath: bool = setting(False, knob="sonar.specular", unit="true/false",
                              what="an echo lost to a specular wall is traced to a second "
                                   "surface (a long reading)")
    crosstalk: float = setting(0.0, knob="sonar.crosstalk", unit="probability", hi=1.0,
                               what="chance a ping hears a neighbour's nearer echo as its own")
    dropout: float = setting(0.0, knob="sonar.dropouts", unit="probability", hi=1.0,
                             what="chance a transducer's ping gets no echo")
    min_range_m: float = setting(0.0, knob="sonar.range", unit="m", hi=2.0,
                                 what="blanking: echoes nearer than this are not heard")
    max_range_m: float = setting(0.0, knob="sonar.range", unit="m", hi=11.0,
                                 what="the listening window: no echo from beyond it")


@dataclass(frozen=True)
class BaseRealism:
    """The base's wheels, floor and battery (``hil.reality.base``)."""

    slip_carpet: float = setting(0.0, knob="base.slip", unit="fraction", hi=0.5,
                                 what="mean excess the encoders count over the true motion "
                                      "on carpet")
    slip_tile: float = setting(0.0, knob="base.slip", unit="fraction", hi=0.5,
                               what="the same on tile")
    slip_linoleum: float = setting(0.0, knob="base.slip", unit="fraction", hi=0.5,
                                   what="the same on linoleum")
    slip_spread: float = setting(0.0, knob="base.slip", unit="fraction", hi=0.5,
                                 what="s.d. of the slip about its mean, drawn per robot per "
                                      "second")
    threshold_share: float = setting(0.0, knob="base.thresholds", unit="probability", hi=1.0,
                                     what="chance a corridor's mouth at a landmark has a "
                                          "threshold strip")
    threshold_jolt_deg: float = setting(0.0, knob="base.thresholds", unit="deg", hi=30.0,
                                        what="s.d. of the heading jolt crossing one")
    battery_start_min: float = setting(1.0, knob="base.battery", unit="fraction", hi=1.0,
                                       what="each robot starts with a charge drawn between "
                                            "this and full")
    battery_sag: bool = setting(False, knob="base.battery", unit="true/false",
                                what="the motors' top speed falls with the battery voltage")


SECTIONS: dict[str, type[Any]] = {"camera": CameraRealism, "light": LightRealism,
                                  "people": PeopleRealism, "sonar": SonarRealism,
                                  "base": BaseRealism}


@dataclass(frozen=True)
class Realism:
    """A run's reality: ``Realism()`` is ideal; ``name`` says where it came from."""

    name: str = IDEAL
    camera: CameraRealism = field(default_factory=CameraRealism)
    light: LightRealism = field(default_factory=LightRealism)
    people: PeopleRealism = field(default_factory=PeopleRealism)
    sonar: SonarRealism = field(default_factory=SonarRealism)
    base: BaseRealism = field(default_factory=BaseRealism)

    @property
    def is_ideal(self) -> bool:
        return all(getattr(self, s) == kind() for s, kind in SECTIONS.items())

    def on(self, knob: str) -> bool:
        """Whether any of ``knob``'s settings differs from ideal."""
        return any(getattr(getattr(self, s), f.name) != f.default
                   for s, f in _settings() if f.metadata["knob"] == knob)

    def only(self, knob: str) -> Realism:
        """This realism's ``knob`` alone: every other setting ideal."""
        if knob not in knobs():
            raise ValueError(f"unknown knob {knob!r} (knobs: {', '.join(knobs())})")
        sections = {}
        for name, kind in SECTIONS.items():
            mine = getattr(self, name)
            kept = {f.name: getattr(mine, f.name) for f in dataclasses.fields(kind)
                    if f.metadata["knob"] == knob}
            sections[name] = kind(**kept)
        return Realism(name=f"{self.name}:{knob}", **sections)

    def settings(self) -> dict[str, dict[str, float | int | bool]]:
        """Every setting by section, as a file would write it (the record keeps this)."""
        return {name: dataclasses.asdict(getattr(self, name)) for name in SECTIONS}


def _settings() -> list[tuple[str, dataclasses.Field[Any]]]:
    return [(name, f) for name, kind in SECTIONS.items() for f in dataclasses.fields(kind)]


def knobs() -> list[str]:
    """Every knob, in the order the sections declare them."""
    return list(dict.fromkeys(f.metadata["knob"] for _, f in _settings()))


def presets() -> list[str]:
    return [IDEAL] + sorted(p.stem for p in PRESET_DIR.glob("*.toml") if p.stem != IDEAL)


def draw(seed: int, *keys: int | str) -> np.random.Generator:
    """A generator for one named draw of a run (see the module docstring)."""
    words = [seed % 2**63] + [k % 2**63 if isinstance(k, int) else zlib.crc32(k.encode())
                              for k in keys]
    return np.random.default_rng(_entropy(words))


def _entropy(words: list[int]) -> npt.NDArray[np.uint32]:
    """The uint32 words ``SeedSequence`` makes of a list of non-negative ints (each int its
    32-bit words, least significant first; 0 one word): the same generator as the list,
    without numpy's slower coercion of Python ints (a draw is made every ping and frame)."""
    out: list[int] = []
    for k in words:
        out.append(k & 0xFFFFFFFF)
        k >>= 32
        while k:
            out.append(k & 0xFFFFFFFF)
            k >>= 32
    return np.array(out, dtype=np.uint32)


# -- reading -----------------------------------------------------------------------------

def realism_of(text: str) -> Realism:
    """``ideal``, a preset's name, ``PRESET:KNOB``, or a realism file's path; WorldError
    (one line a problem) for anything else."""
    base, _, knob = text.partition(":")
    if base == IDEAL and not knob:
        return Realism()
    path = PRESET_DIR / f"{base}.toml" if base in presets() else Path(base)
    if base not in presets() and not path.is_file():
        raise WorldError([f"unknown realism {text!r}: a preset ({', '.join(presets())}), "
                          "PRESET:KNOB, or a realism file"])
    realism = load_realism(path, name=base if base in presets() else str(path))
    if knob:
        if knob not in knobs():
            raise WorldError([f"unknown knob {knob!r} in realism {text!r} (knobs: "
                              f"{', '.join(knobs())})"])
        return realism.only(knob)
    return realism


def load_realism(path: str | Path, *, name: str | None = None,
                 _seen: tuple[str, ...] = ()) -> Realism:
    """A realism file: its ``[realism]`` table (the only table it may have)."""
    text = read_text(path)
    data = parse_toml(text, str(path))
    check = Checker(str(path), text)
    for key in sorted(set(data) - {"realism"}):
        check.error("unknown table (a realism file has only [realism])", key)
    realism = parse_realism(data.get("realism", {}), check, name=name or str(path),
                            _seen=(*_seen, str(path)))
    if check.problems:
        raise WorldError(check.problems)
    return realism


def parse_realism(table: Any, check: Checker, *, name: str,
                  _seen: tuple[str, ...] = ()) -> Realism:
    """A ``[realism]`` table of a world, scenario, campaign or realism file, its problems
    said through ``check`` (file:line: realism.section.key: what is wrong)."""
    if not isinstance(table, dict):
        check.error("expected a table", "realism")
        return Realism()
    base = _base(table.get("preset", IDEAL), check, _seen)
    for key in sorted(set(table) - {"preset", *SECTIONS}):
        check.error(f"unknown field (allowed: preset, {', '.join(SECTIONS)})", "realism",
                    None, key)
    sections = {}
    for section, kind in SECTIONS.items():
        values = table.get(section, {})
        if not isinstance(values, dict):
            check.error("expected a table", "realism", None, section)
            values = {}
        sections[section] = _section(kind, getattr(base, section), values,
                                     f"realism.{section}", check)
    return Realism(name=name, **sections)


def _base(preset: Any, check: Checker, seen: tuple[str, ...]) -> Realism:
    if preset == IDEAL:
        return Realism()
    if not isinstance(preset, str) or preset not in presets():
        check.error(f"unknown preset {preset!r} (presets: {', '.join(presets())})",
                    "realism", None, "preset")
        return Realism()
    path = PRESET_DIR / f"{preset}.toml"
    if str(path) in seen:
        check.error(f"preset {preset!r} starts from itself", "realism", None, "preset")
        return Realism()
    try:
        return load_realism(path, name=preset, _seen=seen)
    except WorldError as exc:
        check.problems.extend(exc.problems)
        return Realism()


def _section(kind: type[Any], base: Any, values: dict[str, Any], table: str,
             check: Checker) -> Any:
    fields = {f.name: f for f in dataclasses.fields(kind)}
    for key in sorted(set(values) - set(fields)):
        check.error(f"unknown field (allowed: {', '.join(fields)})", table, None, key)
    changed = {}
    for key, f in fields.items():
        if key in values:
            value = _value(f, values[key], table, check)
            if value is not None:
                changed[key] = value
    return dataclasses.replace(base, **changed)


def _value(f: dataclasses.Field[Any], value: Any, table: str,
           check: Checker) -> float | int | bool | None:
    kind: type[Any] = type(f.default)
    if kind is bool:
        if not isinstance(value, bool):
            check.error(f"expected true or false, got {value!r}", table, None, f.name)
            return None
        return value
    if isinstance(value, bool) or not isinstance(value, int | float) \
            or (kind is int and not isinstance(value, int)):
        want = "a whole number" if kind is int else "a number"
        check.error(f"expected {want} ({f.metadata['unit']}), got {value!r}", table, None,
                    f.name)
        return None
    lo, hi = f.metadata["lo"], f.metadata["hi"]
    number = check.number({f.name: value}, f.name, table, None, default=None,
                          within=(lo if lo is not None else -np.inf,
                                  hi if hi is not None else np.inf))
    if number is None:
        return None
    return int(value) if kind is int else number


def world_realism(spec: WorldSpec) -> Realism | None:
    """The world file's own ``[realism]`` table, if it has one (WorldError if it is bad)."""
    if not spec.realism:
        return None
    return table_realism(spec.realism, spec.source, f"{spec.source} [realism]")


def table_realism(table: dict[str, Any], source: str, name: str) -> Realism:
    """A ``[realism]`` table already read from ``source`` (its lines name the problems)."""
    try:
        text = read_text(source)
    except WorldError:
        text = ""
    check = Checker(source, text)
    realism = parse_realism(table, check, name=name)
    if check.problems:
        raise WorldError(check.problems)
    return realism


def chosen(given: Realism | None, scenario: Realism | None, world: Realism | None) -> Realism:
    """A run's realism: the command line's, else the scenario's, else the world's, else
    ideal."""
    return given or scenario or world or Realism()
