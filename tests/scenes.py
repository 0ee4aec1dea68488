"""Testbed scenes for the perception, places and behavior tests: small worlds, robot placement,
ground truth by ray casting. Frames come from the testbed's renderer, never drawn by hand."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pybullet as pb

from hil.world.pybullet_world import World

WORLDS = Path(__file__).resolve().parent.parent / "worlds"

# A straight 24 m corridor with one ball of each colour on its centre line.
BALLS = (WORLDS / "balls.toml").read_text()


def floor(name: str, landmarks: dict[str, tuple[float, float]],
          corridors: list[tuple[str, str]], exit_: str | None = None, width: float = 1.8) -> str:
    """A world file's text for a small floor of landmarks (name: x, y) and corridors."""
    lines = ["[world]", f'name = "{name}"', f"corridor_width = {width}"]
    if exit_ is not None:
        lines.append(f'exit = "{exit_}"')
    for landmark, (x, y) in landmarks.items():
        lines += ["", "[[landmark]]", f'name = "{landmark}"', f"x = {x}", f"y = {y}"]
    for a, b in corridors:
        lines += ["", "[[corridor]]", f'from = "{a}"', f'to = "{b}"']
    return "\n".join(lines) + "\n"


# An L: the exit, a spine with a landmark halfway, the bend, and an arm 24 m deep round it.
BEND = floor("bend", {"door": (0.0, 0.0), "mid": (12.0, 0.0), "corner": (24.0, 0.0),
                      "arm": (24.0, 12.0), "back": (24.0, 24.0)},
             [("door", "mid"), ("mid", "corner"), ("corner", "arm"), ("arm", "back")],
             exit_="door")


def look_at(world: World, target: tuple[float, float], distance: float, bearing_deg: float,
            robot_id: int = 1) -> None:
    """Put the robot facing west with ``target`` ``distance`` m ahead at ``bearing_deg``
    (counter-clockwise, i.e. positive to the robot's left) from its base's centre."""
    b = math.radians(bearing_deg)
    world.teleport(robot_id, target[0] - distance * math.cos(b),
                   target[1] - distance * math.sin(b), 0.0)
    world.step()


def true_ranges(world: World, bearings: np.ndarray, robot_id: int = 1, height: float = 0.05
                ) -> np.ndarray:
    """Distance (m) from the base's centre to the first wall along each bearing (rad, CCW
    from the robot's heading), by ray casting the collision bodies; inf for no hit."""
    x, y, yaw = world.robot(robot_id).pose()
    far = 40.0
    starts = [[x, y, height]] * len(bearings)
    ends = [[x + far * math.cos(yaw + b), y + far * math.sin(yaw + b), height] for b in bearings]
    hits = pb.rayTestBatch(starts, ends, physicsClientId=world.client)
    robot_body = world.robot(robot_id).body_id
    out = []
    for hit in hits:
        out.append(hit[2] * far if hit[0] >= 0 and hit[0] != robot_body else math.inf)
    return np.array(out)


def pilot_in(world: World, world_file: Path, start: str, heading_deg: float,
             size: tuple[int, int]) -> tuple[object, object]:
    """A pilot at ``start`` (teleported to its centre) and its in-process robot."""
    from hil.run.in_process import InProcessRobot
    from hivemind.behaviors import Pilot
    from hivemind.perception import CameraGeometry
    from hivemind.places import TopoMap

    tmap = TopoMap.from_file(world_file)
    x, y = tmap.xy[tmap.index[start]]
    world.teleport(1, float(x), float(y), math.radians(heading_deg))
    world.step()
    pilot = Pilot(tmap, CameraGeometry(*size), start, heading_deg)
    return pilot, InProcessRobot(world, 1, pilot)


def nearest_landmark(world: World, pilot: object) -> tuple[int, float]:
    """The landmark nearest the robot's true position and its distance."""
    x, y, _ = world.robot(1).pose()
    xy = pilot.map.xy  # type: ignore[attr-defined]
    d = np.hypot(xy[:, 0] - x, xy[:, 1] - y)
    return int(np.argmin(d)), float(d.min())
