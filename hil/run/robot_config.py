"""The robot configuration a deployment on this floor would be given (``RUN/robot.toml``).

Two things a real robot is calibrated for, handed to each robot process with ``--config``:
its camera (the model the testbed renders with: ``CameraConfig.geometry``), and its floor
as the camera sees it, measured as a robot measures it (``learn_floor``) on a view of bare
floor (looking down at a corridor away from walls and balls) where it is not the carpet
robots are configured for by default. Nothing is written when the user passes a --config
of their own, or for a run without cameras.
"""

from __future__ import annotations

import math
from pathlib import Path

from hil.run.notes import Notes
from hil.world.pybullet_world import World
from hil.world.sensors import CameraConfig
from hivemind.perception import DEFAULT_FLOOR, CameraGeometry, FloorModel, learn_floor
from hivemind.worldfile import WorldSpec


def derive(world: World, spec: WorldSpec, camera: CameraConfig | None,
           robot_args: list[str], path: Path, notes: Notes) -> Path | None:
    """Write the robots' configuration to ``path``; return it (None: nothing to hand)."""
    if not spec.corridors or "--config" in robot_args or camera is None:
        return None
    x, y = bare_floor(spec)
    height = world.camera.height_m
    floor = learn_floor(world.render_view((x, y, height), (x, y, 0.0), (1.0, 0.0, 0.0)),
                        DEFAULT_FLOOR)
    path.write_text(_camera_table(spec.name, camera.geometry()) + _floor_table(floor))
    if floor is not None:
        notes.note(f"robots get {path.name}: this floor is Y {floor.y:g} NU {floor.nu:g} "
                   f"NV {floor.nv:g} to their cameras", "robot_config")
    return path


def _camera_table(world: str, camera: CameraGeometry) -> str:
    row, col = camera.principal_offset
    return (f"# {world}: the camera as the testbed draws it, and the floor as it sees it "
            f"(derived by the testbed)\n[camera]\nwidth = {camera.width}\n"
            f"height = {camera.height}\nhfov_deg = {camera.hfov_deg!r}\n"
            f"height_m = {camera.height_m!r}\nforward_m = {camera.forward_m!r}\n"
            f"tilt_deg = {camera.tilt_deg!r}\nprincipal_offset = [{row!r}, {col!r}]\n")


def _floor_table(floor: FloorModel | None) -> str:
    if floor is None:
        return ""
    return f"[floor]\ny = {floor.y}\nnu = {floor.nu}\nnv = {floor.nv}\n"


def bare_floor(spec: WorldSpec) -> tuple[float, float]:
    """A point of floor with nothing on it: on a corridor's centre line, away from its ends
    (robots stand at landmarks) and from the balls."""
    for c in spec.corridors:
        a, b = spec.landmarks[c.a].xy, spec.landmarks[c.b].xy
        for f in (0.3, 0.7, 0.5):
            p = (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]))
            if all(math.dist(p, (o.x, o.y)) > 1.0 for o in spec.objects) and \
                    all(math.dist(p, (r.x, r.y)) > 1.0 for r in spec.robots):
                return p
    return spec.landmarks[spec.corridors[0].a].xy
