"""The physical world: one pybullet DIRECT client holding the building, balls and robots.

``World`` owns the client id and passes ``physicsClientId`` on every call, so
several worlds can live in one process (tests do this). Physics runs at a fixed
rate with an integer number of physics substeps per control step, checked up
front; the control step is the testbed's unit of time (motor targets in,
odometry out).

Render cost grows with every body and triangle in the scene, even out of view,
so the building is two static bodies (walls and baseboards, each one mesh for
the renderer and a compound of boxes for collisions) and robots are low-poly
prisms. Gravity is off: robots hover a millimetre above the floor and are moved
by velocity, which is cheap and keeps them upright.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import tempfile
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import cv2
import numpy as np

from hil.reality import base as reality_base
from hil.reality import sonar as reality_sonar
from hil.reality.camera import CameraCue, expose, optics, response
from hil.reality.light import light_field, light_map
from hil.reality.spec import CameraRealism, Realism, SonarRealism
from hil.reality.walking import ClutterPiece, Walkways
from hil.world import magellan
from hil.world.bullet import pb
from hil.world.geometry import Wall, free_space_contains, wall_segments
from hil.world.magellan import MagellanBody, OdometryNoise
from hil.world.people import Passerby, populate
from hil.world.renderers import (
    EglRenderer,
    RendererUnavailable,
    caught_stdout,
    load_egl,
    obj_text,
)
from hil.world.sensors import (
    BUMPER_COUNT,
    RING_RADIUS,
    SONAR_BEARINGS,
    SONAR_COUNT,
    SONAR_HEIGHT,
    CameraConfig,
    SonarConfig,
    bumper_for_bearing,
    sonar_rays,
)
from hivemind.worldfile import COLOURS, BallObject, RobotStart, WorldSpec

log = logging.getLogger(__name__)

HOVER = 0.002  # m between a robot's underside and the floor
COMPOUND_LIMIT = 16  # children pybullet keeps in one compound collision shape


class Agent(Protocol):
    """A moving body the world steps besides the robots (e.g. ``hil.world.intruder.Intruder``):
    it chooses a planar velocity before each control step and the world imposes it."""

    body_id: int
    height: float
    velocity: tuple[float, float]

    def before_step(self, world: World) -> None: ...


@dataclass(frozen=True)
class PlacedObject:
    body_id: int
    spec: BallObject


EGL_CHATTY_FRAMES = 2  # the EGL plugin prints on stdout during its first frames


class World:
    """A built world with N Magellan robots (ids 1..N)."""

    def __init__(
        self,
        spec: WorldSpec,
        robots: int | Sequence[RobotStart] | None = None,
        *,
        physics_hz: int = 240,
        control_hz: int = 60,
        seed: int = 0,
        camera: CameraConfig | None = None,
        sonar: SonarConfig | None = None,
        odometry: OdometryNoise | None = None,
        realism: Realism | None = None,
    ) -> None:
        if physics_hz <= 0 or control_hz <= 0 or physics_hz % control_hz:
            raise ValueError(
                f"physics rate {physics_hz} Hz must be a positive integer multiple of the "
                f"control rate {control_hz} Hz"
            )
        self.spec = spec
        self.physics_hz = physics_hz
        self.control_hz = control_hz
        self.substeps = physics_hz // control_hz
        self.control_dt = 1.0 / control_hz
        self.camera = camera or CameraConfig()
        self.sonar_config = sonar or SonarConfig()
        self.seed = seed
        self.realism = realism or Realism()  # hil.reality: ideal unless told
        self.light = light_field(spec, self.realism.light, seed)  # None: the renderer's
        self.real_camera = self.light is not None or self.realism.camera != CameraRealism()
        self.exposures: dict[int, float] = {}  # each camera's auto-exposure, as it stands
        self._rng = np.random.default_rng(seed)
        self.time = 0.0
        self.steps = 0
        self.sonar_dead: set[int] = set()  # robots whose sonar hears no echo (a fault)
        self._echoes: dict[int, np.ndarray] = {}  # robot -> its transducers' latest echoes
        self.agents: list[Agent] = []  # bodies that are not robots: passersby, the intruder
        # hil.world.people: the realism's passersby (also in agents) and clutter (piece,
        # body id); empty at ideal
        self.people: list[Passerby] = []
        self.clutter: list[tuple[ClutterPiece, int]] = []
        self.walkways: Walkways | None = None
        self.people_obstacles: list[tuple[tuple[float, float], float]] = []  # the balls
        self.client = pb.connect(pb.DIRECT)
        self._closed = False
        self._egl: EglRenderer | None = None
        self._egl_drawn = 0  # frames drawn with EGL (the first ones talk on stdout)
        self._mesh_dir: tempfile.TemporaryDirectory[str] | None = None  # meshes for EGL
        self.renderer_problem: str | None = None  # why "egl" was asked for and is not used
        try:
            if self.camera.renderer == "egl":
                try:
                    self._egl = load_egl(self.client)
                except RendererUnavailable as exc:
                    self.renderer_problem = str(exc)
            self._setup_physics()
            self.walls = wall_segments(spec)
            self._build_building()
            self.objects = [self._add_ball(obj) for obj in spec.objects]
            self.thresholds = self._thresholds()  # strips a wheel jolts over (hil.reality)
            self._threshold_boxes = reality_base.strip_boxes(self.thresholds)
            starts = self._starts(robots)
            self.starts = tuple(starts)  # where each robot was put (a replica needs them)
            noise = odometry if odometry is not None else OdometryNoise()
            self.robots: list[MagellanBody] = [self._add_robot(s, noise) for s in starts]
            self._by_id = {r.robot_id: r for r in self.robots}
            populate(self)  # after the robots, before what a scenario adds: ids match
            self._projection = self._projection_matrix(self.camera)
            for robot in self.robots:  # odometry baseline
                robot.after_step(self.control_dt, robot.pose())
        except BaseException:
            self.close()
            raise

    # -- lifecycle -------------------------------------------------------------------------
    @property
    def renderer(self) -> str:
        """What draws the cameras: "tiny", or "egl (<OpenGL device>)"."""
        return f"egl ({self._egl.device})" if self._egl is not None else "tiny"

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            if self._egl is None:
                pb.disconnect(physicsClientId=self.client)
            else:
                with caught_stdout():  # it says goodbye on stdout
                    pb.disconnect(physicsClientId=self.client)
            if self._mesh_dir is not None:
                self._mesh_dir.cleanup()

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- building ----------------------------------------------------------------------------
    def _setup_physics(self) -> None:
        c = self.client
        pb.setGravity(0, 0, 0, physicsClientId=c)
        pb.setTimeStep(1.0 / self.physics_hz, physicsClientId=c)
        pb.setPhysicsEngineParameter(numSolverIterations=10, physicsClientId=c)

    def _build_building(self) -> None:
        spec, c = self.spec, self.client
        xmin, ymin, xmax, ymax = spec.extent
        margin = 1.0
        floor_half = [(xmax - xmin) / 2 + margin, (ymax - ymin) / 2 + margin, 0.01]
        floor_centre = [(xmax + xmin) / 2, (ymax + ymin) / 2, -0.01]
        floor_vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=floor_half,
                                         rgbaColor=[*spec.materials.floor_rgb, 1],
                                         physicsClientId=c)
        self.floor_id = pb.createMultiBody(0, -1, floor_vis, floor_centre, physicsClientId=c)
        t = spec.wall_thickness
        self.wall_collision_ids: list[int] = []
        self.walls_id = self._static_boxes(
            self.walls, thickness=t, height=spec.wall_height,
            rgb=spec.materials.wall_rgb, collide=True)
        self.baseboards_id = self._static_boxes(
            self.walls, thickness=t + 0.02, height=spec.materials.baseboard_height,
            rgb=spec.materials.baseboard_rgb, collide=False)

    def _static_boxes(self, walls: Sequence[Wall], *, thickness: float, height: float,
                      rgb: tuple[float, float, float], collide: bool) -> int:
        """One visual body (a single mesh) for ``walls``; collisions, if wanted, in separate
        invisible bodies (they cost the renderer nothing). Returns the visual body."""
        c = self.client
        vertices: list[list[float]] = []
        normals: list[list[float]] = []
        indices: list[int] = []
        for wall in walls:
            _box_mesh(wall, thickness, height, vertices, normals, indices)
        visual = self._mesh_visual(vertices, normals, indices, [*rgb, 1])
        if collide:
            # pybullet keeps at most 16 children of a compound shape: chunk the walls.
            for lo in range(0, len(walls), COMPOUND_LIMIT):
                chunk = walls[lo:lo + COMPOUND_LIMIT]
                collision = pb.createCollisionShapeArray(
                    shapeTypes=[pb.GEOM_BOX] * len(chunk),
                    halfExtents=[[w.length / 2 + thickness / 2, thickness / 2, height / 2]
                                 for w in chunk],
                    collisionFramePositions=[[*w.centre, height / 2] for w in chunk],
                    collisionFrameOrientations=[pb.getQuaternionFromEuler([0, 0, w.yaw])
                                                for w in chunk],
                    physicsClientId=c)
                body = int(pb.createMultiBody(0, collision, -1, [0, 0, 0], physicsClientId=c))
                if self._egl is not None:  # EGL draws a body without a visual shape by its
                    # collision shapes, in a colour of its own: these are for touch only
                    pb.changeVisualShape(body, -1, rgbaColor=[0, 0, 0, 0], physicsClientId=c)
                self.wall_collision_ids.append(body)
        return int(pb.createMultiBody(0, -1, visual, [0, 0, 0], physicsClientId=c))

    def _mesh_visual(self, vertices: list[list[float]], normals: list[list[float]],
                     indices: list[int], rgba: list[float],
                     frame: list[float] | None = None) -> int:
        """A visual shape of triangles. The EGL plugin draws meshes only from files: for it
        the triangles go to an OBJ file first (in a folder that goes with the world)."""
        where = {"visualFramePosition": frame} if frame else {}
        if self._egl is None:
            return int(pb.createVisualShape(pb.GEOM_MESH, vertices=vertices, indices=indices,
                                            normals=normals, rgbaColor=rgba,
                                            physicsClientId=self.client, **where))
        if self._mesh_dir is None:
            self._mesh_dir = tempfile.TemporaryDirectory(prefix="hil-world-meshes-")
        fd, path = tempfile.mkstemp(suffix=".obj", dir=self._mesh_dir.name)
        with os.fdopen(fd, "w") as f:
            f.write(obj_text(vertices, normals, indices))
        return int(pb.createVisualShape(pb.GEOM_MESH, fileName=path, rgbaColor=rgba,
                                        physicsClientId=self.client, **where))

    def _add_ball(self, obj: BallObject) -> PlacedObject:
        c = self.client
        vis = pb.createVisualShape(pb.GEOM_SPHERE, radius=obj.radius,
                                   rgbaColor=[*COLOURS[obj.colour], 1], physicsClientId=c)
        col = pb.createCollisionShape(pb.GEOM_SPHERE, radius=obj.radius, physicsClientId=c)
        body = pb.createMultiBody(0, col, vis, [obj.x, obj.y, obj.radius], physicsClientId=c)
        return PlacedObject(body, obj)

    def _starts(self, robots: int | Sequence[RobotStart] | None) -> list[RobotStart]:
        if robots is None:
            return list(self.spec.robots)
        if not isinstance(robots, int):
            return list(robots)
        if robots < 0:
            raise ValueError("number of robots must be >= 0")
        starts = [s for s in self.spec.robots if s.robot_id <= robots]
        taken = {s.robot_id for s in starts}
        spots = iter(self._free_spots([(s.x, s.y) for s in starts]))
        for rid in range(1, robots + 1):
            if rid in taken:
                continue
            try:
                x, y = next(spots)
            except StopIteration:
                raise ValueError(f"{self.spec.source}: no room for {robots} robots") from None
            starts.append(RobotStart(rid, "", 0.0, x, y))
        return sorted(starts, key=lambda s: s.robot_id)

    def _free_spots(self, occupied: list[tuple[float, float]]) -> Iterable[tuple[float, float]]:
        """Robot-sized spots along corridor centre lines, away from others (for extra robots)."""
        spacing = 0.8
        for c in self.spec.corridors:
            a, b = self.spec.landmarks[c.a], self.spec.landmarks[c.b]
            length = math.dist(a.xy, b.xy)
            for i in range(1, int(length / spacing)):
                f = i * spacing / length
                p = (a.x + f * (b.x - a.x), a.y + f * (b.y - a.y))
                if all(math.dist(p, q) >= spacing for q in occupied) and free_space_contains(
                        self.spec, p, magellan.RADIUS):
                    occupied.append(p)
                    yield p

    def _add_robot(self, start: RobotStart, noise: OdometryNoise) -> MagellanBody:
        c = self.client
        col = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=magellan.RADIUS,
                                      height=magellan.BASE_HEIGHT, physicsClientId=c)
        vertices: list[list[float]] = []
        normals: list[list[float]] = []
        indices: list[int] = []
        _prism_mesh(magellan.RADIUS, magellan.BASE_HEIGHT, 8, vertices, normals, indices)
        mast = Wall((-0.12, 0.0), (-0.04, 0.0))
        _box_mesh(mast, 0.28, magellan.MAST_HEIGHT - magellan.BASE_HEIGHT, vertices, normals,
                  indices, z0=magellan.BASE_HEIGHT / 2)
        vis = self._mesh_visual(vertices, normals, indices, [0.22, 0.22, 0.26, 1],
                                frame=[0, 0, -magellan.BASE_HEIGHT / 2])
        z = magellan.BASE_HEIGHT / 2 + HOVER
        body = pb.createMultiBody(magellan.MASS, col, vis, [start.x, start.y, z],
                                  pb.getQuaternionFromEuler([0, 0, start.yaw]),
                                  physicsClientId=c)
        # Huge roll/pitch inertia keeps the base upright in collisions; no friction with
        # the walls so a grazing robot slides along rather than spinning.
        pb.changeDynamics(body, -1, localInertiaDiagonal=[1e6, 1e6, 0.25], lateralFriction=0.0,
                          linearDamping=0.0, angularDamping=0.0, physicsClientId=c)
        rng = np.random.default_rng([self.seed, start.robot_id])
        return MagellanBody(self, start.robot_id, body, noise=noise, rng=rng,
                            realism=self.realism.base, floor=self.spec.materials.floor,
                            seed=self.seed)

    def _thresholds(self) -> np.ndarray:
        """The doorway thresholds of this run: drawn among the corridors' mouths."""
        base = self.realism.base
        if not (base.threshold_share and base.threshold_jolt_deg):
            return np.zeros((0, 2, 2))
        mouths = []
        for c in self.spec.corridors:
            a, b = self.spec.landmarks[c.a].xy, self.spec.landmarks[c.b].xy
            mouths += [(a, b, c.width), (b, a, c.width)]
        return reality_base.thresholds(mouths, base.threshold_share, self.seed)

    # -- stepping ----------------------------------------------------------------------------
    def robot(self, robot_id: int) -> MagellanBody:
        try:
            return self._by_id[robot_id]
        except KeyError:
            raise KeyError(f"no robot {robot_id} (robots: {sorted(self._by_id)})") from None

    def step(self) -> None:
        """Advance one control step (``substeps`` physics steps)."""
        c = self.client
        for robot in self.robots:
            robot.drive.advance(self.control_dt)
        for agent in self.agents:
            agent.before_step(self)
        for _ in range(self.substeps):
            for robot in self.robots:
                _, _, yaw = self.body_pose(robot.body_id)
                v, w = robot.drive.v, robot.drive.w
                pb.resetBaseVelocity(robot.body_id, [v * math.cos(yaw), v * math.sin(yaw), 0],
                                     [0, 0, w], physicsClientId=c)
            for agent in self.agents:
                vx, vy = agent.velocity
                pb.resetBaseVelocity(agent.body_id, [vx, vy, 0], [0, 0, 0], physicsClientId=c)
            pb.stepSimulation(physicsClientId=c)
        before = [robot._last_pose for robot in self.robots]  # noqa: SLF001 - last step's
        after = [self._settle(robot.body_id) for robot in self.robots]
        for robot, pose in zip(self.robots, after, strict=True):
            robot.after_step(self.control_dt, pose)
        if self.thresholds.size:
            self._thresholds_crossed(before, after)
        for agent in self.agents:
            self._settle(agent.body_id, agent.height / 2 + HOVER)
        self.steps += 1
        self.time = self.steps * self.control_dt

    def _thresholds_crossed(self, before: Sequence[tuple[float, float, float] | None],
                            after: Sequence[tuple[float, float, float]]) -> None:
        was = np.array([p[:2] if p is not None else q[:2] for p, q in zip(before, after,
                                                                         strict=True)])
        crossed = reality_base.crossings(was, np.array([q[:2] for q in after]),
                                         self.thresholds, self._threshold_boxes)
        for i in np.flatnonzero(crossed).tolist():
            self._jolt(self.robots[i], after[i])

    def _jolt(self, robot: MagellanBody, pose: tuple[float, float, float]) -> None:
        """A wheel went over a threshold: the heading jumps; the encoders miss it."""
        turn = reality_base.jolt(self.seed, robot.robot_id, self.steps,
                                 self.realism.base.threshold_jolt_deg)
        x, y, yaw = pose
        pb.resetBasePositionAndOrientation(
            robot.body_id, [x, y, magellan.BASE_HEIGHT / 2 + HOVER],
            pb.getQuaternionFromEuler([0, 0, yaw + turn]), physicsClientId=self.client)
        robot._last_pose = (x, y, yaw + turn)  # noqa: SLF001 - the wheels did not roll it

    def step_for(self, seconds: float) -> None:
        for _ in range(int(round(seconds * self.control_hz))):
            self.step()

    def _settle(self, body: int, z: float = magellan.BASE_HEIGHT / 2 + HOVER
                ) -> tuple[float, float, float]:
        """The body's pose, re-levelled if a collision tipped or lifted it."""
        c = self.client
        pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=c)
        roll, pitch, yaw = pb.getEulerFromQuaternion(orn)
        if abs(roll) > 1e-3 or abs(pitch) > 1e-3 or abs(pos[2] - z) > 1e-3:
            pb.resetBasePositionAndOrientation(body, [pos[0], pos[1], z],
                                               pb.getQuaternionFromEuler([0, 0, yaw]),
                                               physicsClientId=c)
        return (pos[0], pos[1], yaw)

    def body_pose(self, body: int) -> tuple[float, float, float]:
        pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=self.client)
        yaw = math.atan2(2 * (orn[3] * orn[2] + orn[0] * orn[1]),
                         1 - 2 * (orn[1] * orn[1] + orn[2] * orn[2]))
        return (pos[0], pos[1], yaw)

    def teleport(self, robot_id: int, x: float, y: float, yaw: float) -> None:
        """Move a robot instantly (the kidnapped-robot fault). Odometry does not see it."""
        robot = self.robot(robot_id)
        z = magellan.BASE_HEIGHT / 2 + HOVER
        pb.resetBasePositionAndOrientation(robot.body_id, [x, y, z],
                                           pb.getQuaternionFromEuler([0, 0, yaw]),
                                           physicsClientId=self.client)
        robot._last_pose = (x, y, yaw)  # noqa: SLF001 - the wheels did not roll

    # -- sensors -----------------------------------------------------------------------------
    @staticmethod
    def _projection_matrix(cam: CameraConfig) -> Sequence[float]:
        matrix: Sequence[float] = pb.computeProjectionMatrixFOV(
            cam.vfov_deg, cam.width / cam.height, cam.near, cam.far)
        return matrix

    def camera_pose(self, robot_id: int) -> tuple[list[float], list[float]]:
        """Eye and target points of a robot's camera."""
        cam = self.camera
        x, y, yaw = self.robot(robot_id).pose()
        eye = [x + cam.forward_m * math.cos(yaw), y + cam.forward_m * math.sin(yaw),
               cam.height_m]
        tilt = math.radians(cam.tilt_deg)
        target = [eye[0] + math.cos(yaw) * math.cos(tilt), eye[1] + math.sin(yaw) * math.cos(tilt),
                  eye[2] - math.sin(tilt)]
        return eye, target

    def render_camera(self, robot_id: int, cue: CameraCue | None = None) -> np.ndarray:
        """The robot's camera frame: (height, width, 3) uint8 RGB, through the run's
        camera and light (``hil.reality``) unless they are ideal. ``cue``: what the
        exposure needs (a render worker is told it); by default this world's own."""
        if not self.real_camera:
            return self.render_view(*self.camera_pose(robot_id))
        cue = cue or self.camera_cue(robot_id)
        eye, target = self.camera_pose(robot_id)
        ideal, depth = self._render(eye, target, (0.0, 0.0, 1.0), self.light is not None,
                                    contiguous=True)
        cam = self.camera
        light = None if self.light is None or depth is None else light_map(
            self.light, depth, eye, target, cam.vfov_deg, cam.near, cam.far, cue.time)
        real = self.realism.camera
        lens = optics(cam.width, cam.height, cam.hfov_deg, real.distortion, real.vignetting)
        frame, self.exposures[robot_id] = expose(
            ideal, real, response(self.seed, robot_id, real), cue, lens, self.seed, robot_id,
            light)
        return frame

    def camera_cue(self, robot_id: int) -> CameraCue:
        """What robot ``robot_id``'s next frame's exposure needs from this world now."""
        return CameraCue(frame=self.steps, time=self.time,
                         yaw_rate=self.robot(robot_id).drive.w,
                         exposure=self.exposures.get(robot_id, 1.0))

    def render_view(self, eye: Sequence[float], target: Sequence[float],
                    up: Sequence[float] = (0.0, 0.0, 1.0)) -> np.ndarray:
        """What a robot's camera would see from ``eye`` looking at ``target``."""
        return self._render(eye, target, up)[0]

    def _render(self, eye: Sequence[float], target: Sequence[float], up: Sequence[float],
                with_depth: bool = False, contiguous: bool = False
                ) -> tuple[np.ndarray, np.ndarray | None]:
        """The ideal frame and, if asked, pybullet's depth buffer (0..1) from ``eye``.
        ``contiguous``: the frame in its own buffer (cv2's copy out of RGBA, the same
        bytes; numpy's copy of the strided view costs 30 times as much), else a view."""
        cam = self.camera
        view = pb.computeViewMatrix(list(eye), list(target), list(up),
                                    physicsClientId=self.client)
        chatty = self._egl is not None and self._egl_drawn < EGL_CHATTY_FRAMES
        with caught_stdout() if chatty else contextlib.nullcontext():  # the OpenGL context
            _, _, rgba, depth, _ = pb.getCameraImage(  # comes up, with more to say
                cam.width, cam.height, view, self._projection, shadow=0,
                renderer=pb.ER_TINY_RENDERER if self._egl is None
                else pb.ER_BULLET_HARDWARE_OPENGL, physicsClientId=self.client)
        self._egl_drawn += chatty
        four = np.asarray(rgba, dtype=np.uint8).reshape(cam.height, cam.width, 4)
        rgb = cv2.cvtColor(four, cv2.COLOR_RGBA2RGB) if contiguous else four[:, :, :3]
        if not with_depth:
            return rgb, None
        return rgb, np.asarray(depth, dtype=np.float32).reshape(cam.height, cam.width)

    def sonar(self, robot_id: int, indices: Sequence[int] | None = None) -> np.ndarray:
        """Ranges (m) of one robot's sonars by client index; NaN where there is no echo."""
        idx = list(range(SONAR_COUNT)) if indices is None else list(indices)
        return self.sonar_batch([(robot_id, idx)])[0]

    def sonar_batch(self, requests: Sequence[tuple[int, Sequence[int]]]) -> list[np.ndarray]:
        """Fire the given sonars of several robots in one ray batch."""
        if self.realism.sonar != SonarRealism():
            return self._sonar_beams(requests)
        cfg = self.sonar_config
        starts, ends, sizes = [], [], []
        for robot_id, indices in requests:
            s, e = sonar_rays(self.robot(robot_id).pose(), np.asarray(indices, dtype=int), cfg)
            starts.append(s)
            ends.append(e)
            sizes.append(len(indices))
        if not starts:
            return []
        all_starts, all_ends = np.vstack(starts), np.vstack(ends)
        fractions = np.ones(len(all_starts))
        limit = pb.MAX_RAY_INTERSECTION_BATCH_SIZE
        for lo in range(0, len(all_starts), limit):
            hits = pb.rayTestBatch(all_starts[lo:lo + limit].tolist(),
                                   all_ends[lo:lo + limit].tolist(),
                                   physicsClientId=self.client)
            for i, hit in enumerate(hits):
                if hit[0] >= 0:
                    fractions[lo + i] = hit[2]
        ranges = fractions.reshape(-1, cfg.rays_per_cone).min(axis=1) * cfg.max_range
        echo = fractions.reshape(-1, cfg.rays_per_cone).min(axis=1) < 1.0
        if cfg.noise_sigma:
            ranges = ranges + self._rng.normal(0.0, cfg.noise_sigma, ranges.shape)
        ranges = np.where(echo, np.clip(ranges, cfg.min_range, cfg.max_range), np.nan)
        out, at = [], 0
        for (robot_id, _), n in zip(requests, sizes, strict=True):
            out.append(ranges[at:at + n] if robot_id not in self.sonar_dead
                       else np.full(n, np.nan))
            at += n
        return out

    def _sonar_beams(self, requests: Sequence[tuple[int, Sequence[int]]]
                     ) -> list[np.ndarray]:
        """``sonar_batch`` through the reality model (``hil.reality.sonar``): beams, specular
        walls and their multipath, blanking, crosstalk and dropouts."""
        if not requests:
            return []
        real, cfg = self.realism.sonar, self.sonar_config
        reach = real.max_range_m or cfg.max_range
        shape = reality_sonar.beam_for(real, cfg.cone_half_angle_deg, cfg.rays_per_cone)
        wanted = [np.asarray(idx, dtype=int) for _, idx in requests]
        poses = np.array([self.robot(rid).pose() for rid, _ in requests]).reshape(-1, 3)
        which = np.repeat(np.arange(len(requests)), [w.size for w in wanted])
        k = np.concatenate(wanted)
        b = poses[which, 2] + SONAR_BEARINGS[k]
        origins = np.column_stack([poses[which, 0] + RING_RADIUS * np.cos(b),
                                   poses[which, 1] + RING_RADIUS * np.sin(b),
                                   np.full(b.size, SONAR_HEIGHT)])
        starts, dirs = reality_sonar.beam_rays(origins, b, shape)
        per_ray = self._echo_ranges(starts, dirs, reach).reshape(-1, shape.size)
        heard = reality_sonar.first_echo(per_ray, real.min_range_m or cfg.min_range)
        out, at = [], 0
        for (robot_id, _), idx in zip(requests, wanted, strict=True):
            ring = self._echoes.setdefault(robot_id, np.full(SONAR_COUNT, np.inf))
            ring[idx] = heard[at:at + idx.size]  # each transducer's latest first echo
            ranges = self._ping(robot_id, idx, ring)
            at += idx.size
            if cfg.noise_sigma:
                ranges = ranges + self._rng.normal(0.0, cfg.noise_sigma, ranges.shape)
            ranges = np.where(np.isfinite(ranges),
                              np.clip(ranges, cfg.min_range, reach), np.nan)
            out.append(ranges if robot_id not in self.sonar_dead else np.full(ranges.size, np.nan))
        return out

    def _echo_ranges(self, starts: np.ndarray, dirs: np.ndarray, reach: float) -> np.ndarray:
        """Each ray's echo range (inf: none): direct, else multipath when it is on."""
        real = self.realism.sonar
        fractions, bodies, normals = self._ray_batch(starts, starts + dirs * reach)
        ranges, specular = reality_sonar.direct_echoes(
            fractions, normals, dirs, bodies == self.floor_id, reach, real.critical_angle_deg)
        if real.multipath and specular.any():
            lost = np.flatnonzero(specular)
            first = fractions[lost] * reach
            s2, d2, left = reality_sonar.bounce_rays(starts[lost], dirs[lost], first,
                                                     normals[lost], reach)
            f2, b2, n2 = self._ray_batch(s2, s2 + d2 * left[:, None])
            ranges[lost] = reality_sonar.bounce_echoes(
                first, dirs[lost], d2, f2, n2, b2 == self.floor_id, left,
                real.critical_angle_deg)
        return ranges

    def _ray_batch(self, starts: np.ndarray, ends: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Hit fractions (1: none), bodies (-1: none) and normals of a batch of rays."""
        hits: list[tuple[Any, ...]] = []  # (body, link, fraction, position, normal)
        limit = pb.MAX_RAY_INTERSECTION_BATCH_SIZE
        for lo in range(0, len(starts), limit):
            hits += pb.rayTestBatch(starts[lo:lo + limit].tolist(), ends[lo:lo + limit].tolist(),
                                    physicsClientId=self.client)
        table = np.array([(h[0], h[2], *h[4]) for h in hits], dtype=float).reshape(-1, 5)
        bodies = table[:, 0].astype(int)
        fractions = np.where(bodies >= 0, table[:, 1], 1.0)
        return fractions, bodies, table[:, 2:]

    def _ping(self, robot_id: int, wanted: np.ndarray, ring: np.ndarray) -> np.ndarray:
        """One robot's wanted readings from its transducers' latest first echoes (``ring``, by
        client index): crosstalk from a neighbour's, then dropouts, drawn for this ping (the
        control step)."""
        real = self.realism.sonar
        ranges: np.ndarray = ring[wanted]
        if not (real.crosstalk or real.dropout):
            return ranges
        u = reality_sonar.ping_draws(self.seed, robot_id, self.steps)
        if real.crosstalk:
            before, after = reality_sonar.neighbours(wanted)
            side = np.where(u[2, wanted] < 0.5, ring[before], ring[after])
            ranges = reality_sonar.crosstalk(ranges, side, u[1, wanted] < real.crosstalk)
        return reality_sonar.dropouts(ranges, u[0, wanted] < real.dropout)

    def bumpers(self, robot_id: int) -> np.ndarray:
        """Which of the 16 bumper panels touch something, from the last step's contacts."""
        robot = self.robot(robot_id)
        x, y, yaw = robot.pose()
        pressed = np.zeros(BUMPER_COUNT, dtype=bool)
        for contact in pb.getContactPoints(bodyA=robot.body_id, physicsClientId=self.client):
            if contact[8] > 0.005:  # contactDistance: not touching yet
                continue
            px, py = contact[5][0], contact[5][1]
            bearing = math.atan2(py - y, px - x) - yaw
            pressed[bumper_for_bearing(bearing)] = True
        return pressed


def _box_mesh(wall: Wall, thickness: float, height: float, vertices: list[list[float]],
              normals: list[list[float]], indices: list[int], z0: float = 0.0) -> None:
    """Append a box around a wall's centre line (flat-shaded: 4 vertices per face)."""
    (ax, ay), (bx, by) = wall.a, wall.b
    length = wall.length
    ux, uy = (bx - ax) / length, (by - ay) / length  # along the wall
    nx, ny = -uy, ux  # across it
    half_t = thickness / 2
    ext = half_t  # close the corners where walls meet
    x0, y0 = ax - ux * ext, ay - uy * ext
    x1, y1 = bx + ux * ext, by + uy * ext
    corners = [
        (x0 + nx * half_t, y0 + ny * half_t), (x1 + nx * half_t, y1 + ny * half_t),
        (x1 - nx * half_t, y1 - ny * half_t), (x0 - nx * half_t, y0 - ny * half_t),
    ]
    z1 = z0 + height
    faces = [
        ([corners[0], corners[1]], (nx, ny, 0.0)),
        ([corners[2], corners[3]], (-nx, -ny, 0.0)),
        ([corners[1], corners[2]], (ux, uy, 0.0)),
        ([corners[3], corners[0]], (-ux, -uy, 0.0)),
    ]
    for (p, q), n in faces:
        _quad(vertices, normals, indices,
              [(p[0], p[1], z0), (q[0], q[1], z0), (q[0], q[1], z1), (p[0], p[1], z1)], n)
    _quad(vertices, normals, indices, [(*c, z1) for c in corners], (0.0, 0.0, 1.0))


def _prism_mesh(radius: float, height: float, sides: int, vertices: list[list[float]],
                normals: list[list[float]], indices: list[int]) -> None:
    """Append a closed-top prism of ``sides`` faces centred on the z axis, base at z=0."""
    ring = [(radius * math.cos(2 * math.pi * i / sides), radius * math.sin(2 * math.pi * i / sides))
            for i in range(sides)]
    for i in range(sides):
        p, q = ring[i], ring[(i + 1) % sides]
        mid = 2 * math.pi * (i + 0.5) / sides
        _quad(vertices, normals, indices,
              [(p[0], p[1], 0.0), (q[0], q[1], 0.0), (q[0], q[1], height), (p[0], p[1], height)],
              (math.cos(mid), math.sin(mid), 0.0))
    top = len(vertices)
    vertices.append([0.0, 0.0, height])
    normals.append([0.0, 0.0, 1.0])
    for p in ring:
        vertices.append([p[0], p[1], height])
        normals.append([0.0, 0.0, 1.0])
    for i in range(sides):
        indices += [top, top + 1 + i, top + 1 + (i + 1) % sides]


def _quad(vertices: list[list[float]], normals: list[list[float]], indices: list[int],
          corners: list[tuple[float, float, float]], normal: tuple[float, float, float]) -> None:
    """Append a quad as two triangles wound counter-clockwise about ``normal``."""
    base = len(vertices)
    a, b, c = (np.array(corners[i]) for i in range(3))
    if np.dot(np.cross(b - a, c - a), normal) < 0:
        corners = corners[::-1]
    for corner in corners:
        vertices.append(list(corner))
        normals.append(list(normal))
    indices += [base, base + 1, base + 2, base, base + 2, base + 3]
