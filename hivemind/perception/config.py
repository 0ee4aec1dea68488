"""The perception tables of a robot's configuration file (TOML, ``hivemind robot --config``).

Every table and key is optional; the defaults are the testbed's mast camera, its carpet and
the colour models calibrated on its renderer (docs/perception.md)::

    [camera]
    width = 160
    height = 120
    hfov_deg = 60.0
    height_m = 0.6          # lens above the floor
    forward_m = 0.10        # lens ahead of the base's centre
    tilt_deg = 12.0         # pitched down
    principal_offset = [-0.5, 0.5]   # (row, column) pixels from the image centre

    [floor]                 # the carpet, in Y, NU, NV
    y = 81.6
    nu = -17.9
    nv = 19.8
    y_tol = 30.0
    chroma_tol = 8.0

    [colours.red]           # Table 7-1: <mean, stdev, min_mean, max_mean, min_stdev, max_stdev>
    nu = [-36.9, 15.0, -56.9, -16.9, 5.0, 20.0]
    nv = [154.3, 15.0, 134.3, 174.3, 5.0, 20.0]

A colour table replaces that colour's model or adds a new colour. Unknown keys are errors
(a misspelt key silently ignored would be a robot that sees wrong).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from ._camera import CameraGeometry
from ._colours import DEFAULT_COLOURS, DEFAULT_FLOOR, Axis, ColourModel, FloorModel


class ConfigError(ValueError):
    """A robot configuration file's perception tables are malformed."""


@dataclass(frozen=True)
class PerceptionConfig:
    camera: CameraGeometry
    floor: FloorModel
    colours: tuple[ColourModel, ...]


_CAMERA_KEYS = {"width", "height", "hfov_deg", "height_m", "forward_m", "tilt_deg",
                "principal_offset"}


def _check_keys(table: dict[str, Any], allowed: set[str], where: str) -> None:
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ConfigError(f"[{where}]: unknown key(s) {', '.join(unknown)} "
                          f"(allowed: {', '.join(sorted(allowed))})")


def parse(data: dict[str, Any]) -> PerceptionConfig:
    cam = data.get("camera", {})
    _check_keys(cam, _CAMERA_KEYS, "camera")
    base = CameraGeometry()
    try:
        offset = tuple(float(v) for v in cam.get("principal_offset", base.principal_offset))
        if len(offset) != 2:
            raise ConfigError("[camera]: principal_offset is [row, column]")
        camera = CameraGeometry(
            int(cam.get("width", base.width)), int(cam.get("height", base.height)),
            float(cam.get("hfov_deg", base.hfov_deg)), float(cam.get("height_m", base.height_m)),
            float(cam.get("forward_m", base.forward_m)), float(cam.get("tilt_deg", base.tilt_deg)),
            (offset[0], offset[1]))
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"[camera]: {exc}") from exc
    fl = data.get("floor", {})
    floor_keys = {f.name for f in fields(FloorModel)}
    _check_keys(fl, floor_keys, "floor")
    floor = FloorModel(**{k: float(fl.get(k, getattr(DEFAULT_FLOOR, k))) for k in floor_keys})
    models = {m.name: m for m in DEFAULT_COLOURS}
    for name, table in data.get("colours", {}).items():
        _check_keys(table, {"nu", "nv"}, f"colours.{name}")
        try:
            old = models.get(name)
            nu = Axis.from_sequence(table["nu"]) if "nu" in table else (old and old.nu)
            nv = Axis.from_sequence(table["nv"]) if "nv" in table else (old and old.nv)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"[colours.{name}]: {exc}") from exc
        if not nu or not nv:
            raise ConfigError(f"[colours.{name}]: a new colour needs both nu and nv")
        models[name] = ColourModel(name, nu, nv)
    return PerceptionConfig(camera, floor, tuple(models.values()))


def load(path: str | Path | None) -> PerceptionConfig:
    """The perception configuration of a robot config file (all defaults for None)."""
    if path is None:
        return parse({})
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not UTF-8 text (byte {exc.start}: "
                          f"{exc.object[exc.start]:#04x})") from exc
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"{path}: {exc}") from exc
    try:
        return parse(data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from exc
