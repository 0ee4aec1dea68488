#!/usr/bin/env python3
"""Calibrate the robot's colour pool, floor model and camera principal point on the testbed.

Builds a straight corridor with a red, a green and a blue ball, renders the robot's camera
from many distances and bearings, takes each ball's pixels (and the floor's) from the
renderer's segmentation mask, and reports their NUV statistics (hivemind.perception's
conversion), the initial colour models derived from them (Table 7-1's form), and the offset
between where hivemind.perception's camera model projects each ball and where the renderer
drew it (the principal point). Prints JSON; ``--out DIR`` also writes calibration.json there.

    python scripts/calibrate_colours.py --camera 160x120
"""
# test-args: --views 2 --camera 80x60 --out {tmp}

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as pb

from hil.run.options import camera_size
from hil.world.pybullet_world import World
from hil.world.sensors import CameraConfig
from hivemind.perception import CameraGeometry, nuv
from hivemind.worldfile import parse_world

# One ball of each colour on a straight corridor (shared with the perception tests).
CALIBRATION_WORLD = (Path(__file__).resolve().parent.parent / "worlds" / "balls.toml").read_text()


def render_with_mask(world: World, robot_id: int) -> tuple[np.ndarray, np.ndarray]:
    cam = world.camera
    eye, target = world.camera_pose(robot_id)
    view = pb.computeViewMatrix(eye, target, [0, 0, 1], physicsClientId=world.client)
    proj = pb.computeProjectionMatrixFOV(cam.vfov_deg, cam.width / cam.height, cam.near, cam.far)
    _, _, rgba, _, seg = pb.getCameraImage(cam.width, cam.height, view, proj, shadow=0,
                                           renderer=pb.ER_TINY_RENDERER,
                                           physicsClientId=world.client)
    image = np.asarray(rgba, dtype=np.uint8).reshape(cam.height, cam.width, 4)[:, :, :3]
    mask = np.asarray(seg).reshape(cam.height, cam.width)
    return image, np.where(mask >= 0, mask & ((1 << 24) - 1), -1)


def axis_model(values: np.ndarray) -> list[float]:
    """Table 7-1's six numbers from measured values: the seed's widths around our means."""
    mean = float(values.mean())
    spread = float(np.percentile(values, 99) - np.percentile(values, 1)) / 2
    half = max(20.0, round(spread + 10.0))
    return [round(mean, 1), 15.0, round(mean - half, 1), round(mean + half, 1), 5.0, 20.0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--camera", default="160x120", type=camera_size, help="camera size WxH")
    parser.add_argument("--views", type=int, default=8, help="distances per ball (0.8..4 m)")
    parser.add_argument("--out", default=None, help="folder for calibration.json")
    args = parser.parse_args()
    camera: CameraConfig = args.camera
    width, height = camera.width, camera.height
    spec = parse_world(CALIBRATION_WORLD, "<calibration>")
    geometry = CameraGeometry(width, height, principal_offset=(0.0, 0.0))
    pixels: dict[str, list[np.ndarray]] = {"red": [], "green": [], "blue": [], "floor": []}
    offsets: list[tuple[float, float]] = []
    with World(spec, 1, camera=camera, seed=0) as world:
        balls = {o.spec.colour: o for o in world.objects}
        distances = np.linspace(0.8, 4.0, args.views)
        bearings = np.radians([-18.0, -8.0, 0.0, 8.0, 18.0])
        for colour, ball in balls.items():
            for d in distances:
                for b in bearings:
                    # The robot faces west; the ball is d ahead of the base at bearing b.
                    x = ball.spec.x - d * math.cos(b)
                    y = ball.spec.y - d * math.sin(b)
                    world.teleport(1, x, y, 0.0)
                    world.step()
                    image, mask = render_with_mask(world, 1)
                    on_ball = mask == ball.body_id
                    if on_ball.sum() >= 12:
                        pixels[colour].append(image[on_ball])
                        p = geometry.project(d * math.cos(b), d * math.sin(b), ball.spec.radius)
                        rows, cols = np.nonzero(on_ball)
                        full = (rows.min() > 0 and rows.max() < height - 1 and cols.min() > 0
                                and cols.max() < width - 1)
                        if p is not None and full:
                            offsets.append((float(rows.mean() - p[0]), float(cols.mean() - p[1])))
                    pixels["floor"].append(image[mask == world.floor_id])
    result: dict[str, Any] = {"camera": f"{width}x{height}", "colours": {}, "measured": {}}
    for name, chunks in pixels.items():
        if not chunks:
            continue
        rgb = np.concatenate(chunks).astype(np.float64)
        y, nu, nv = nuv(rgb)
        result["measured"][name] = {
            "pixels": int(len(rgb)),
            "rgb_mean": [round(float(v), 1) for v in rgb.mean(axis=0)],
            "Y": [round(float(y.mean()), 1), round(float(y.std()), 2)],
            "NU": [round(float(nu.mean()), 1), round(float(nu.std()), 2),
                   round(float(nu.min()), 1), round(float(nu.max()), 1)],
            "NV": [round(float(nv.mean()), 1), round(float(nv.std()), 2),
                   round(float(nv.min()), 1), round(float(nv.max()), 1)],
        }
        if name != "floor":
            result["colours"][name] = {"NU": axis_model(nu), "NV": axis_model(nv)}
    if offsets:
        off = np.array(offsets)
        result["principal_offset_px"] = {"row": round(float(np.median(off[:, 0])), 2),
                                         "column": round(float(np.median(off[:, 1])), 2),
                                         "views": len(offsets)}
    text = json.dumps(result, indent=2)
    print(text)
    if args.out:
        Path(args.out).mkdir(parents=True, exist_ok=True)
        (Path(args.out) / "calibration.json").write_text(text + "\n")


if __name__ == "__main__":
    main()
