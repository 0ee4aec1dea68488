"""The intruder of "capture evading target" (seed 6.1.3, 8.3): a person who walks the
corridors, flees robots, and wins by reaching the exit.

Theory of operation. The intruder walks corridor centre lines from landmark to
landmark at about 1 m/s along a route: a scenario's (the seed's in nu-3west was
deadend -> hammond -> donna -> aaron -> rob -> the exit), or by default from the
landmark farthest from the world's exit (a dead end where there is one) by the
shortest way to the exit (``default_start``). It looks where it walks: a robot in
line of sight, within ``view_range`` and ``view_angle`` of its heading, makes it
(after a seeded reaction delay) take the shortest way to the exit -- on, or back the
way it came -- that avoids every landmark where it has seen a robot (hammond ->
pinku -> brian in the seed). It remembers a robot as guarding the landmark nearest
to where it was seen, for ``memory_s`` after it last saw it there. With no way
left it is *cornered*: it stops and looks around, and tries again every
``replan_s`` (a guard it no longer sees is forgotten, and the way past it open). A
cornered intruder that a robot comes within ``flinch_m`` of backs away from it, to the
landmark farthest from that robot it can walk to without walking at it (down its corridor,
or through the junction it stands in, round a corner too): a person does not let a robot
drive up to them.

The seed's fairness rules hold by construction: it stays on the corridor
centre lines, and it is a solid body (robots cannot pass it; it cannot pass
them: a robot in its way stops it, and shuts the way it was walking, as a robot it
sees there would -- pushed along by the world's velocity it used to slide past a robot
that stood in a 1.7 m corridor). It wears the target colour on its legs ("brightly
colored non-specular pants", 6.1.3) so the robots' cameras can see it.

Whether it is *trapped* is the judge's question, from where the robots stand
(``hil.run.judges.way_out_shut``), not from what the intruder believes; it has
*escaped* when it reaches the exit.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import random
from collections import deque
from dataclasses import dataclass

from hil.world import magellan
from hil.world.bullet import pb
from hil.world.geometry import corridor_distances
from hivemind.worldfile import COLOURS, Landmark, WorldSpec, point_segment_distance

log = logging.getLogger(__name__)

AWAY_DEG = 60.0  # a way out more than this off the bearing to a robot leads away from it
CONTACT_M = 0.05  # a robot this near its body, ahead of it, is in its way
SEED_ROUTE = ("deadend", "hammond", "donna", "aaron", "rob")  # the seed's, in nu-3west (8.3)


@dataclass(frozen=True)
class IntruderConfig:
    colour: str = "green"
    start: str | None = None  # None: default_start(world)
    route: tuple[str, ...] = ()  # landmarks to walk by, then the shortest way to the exit
    speed: float = 1.0  # m/s
    speed_jitter: float = 0.1  # +/- fraction, drawn once per run
    view_range: float = 8.0  # m
    view_angle_deg: float = 70.0  # half-angle of what it notices ahead
    reaction_s: tuple[float, float] = (0.3, 1.0)  # seeded delay before turning back
    start_delay_s: float = 0.0
    memory_s: float = 15.0  # how long a guard it no longer sees is remembered
    replan_s: float = 1.0  # how often a cornered intruder tries again
    flinch_m: float = 3.0  # a cornered intruder backs away from a robot this near
    radius: float = 0.22
    height: float = 1.7
    seed: int = 0


def default_start(spec: WorldSpec) -> str:
    """Where an intruder starts unless told: the landmark farthest from the exit by
    corridor (a dead end where there is one: somebody hiding at the back of the floor)."""
    if spec.exit is None:
        raise ValueError(f"{spec.source}: the world names no exit")
    far = corridor_distances(spec, spec.exit)
    dead_ends = [n for n in spec.landmarks if len(spec.neighbours(n)) == 1 and n != spec.exit]
    candidates = dead_ends or [n for n in spec.landmarks if n != spec.exit] or [spec.exit]
    return max(candidates, key=lambda n: (far.get(n, 0.0), n))


def route_problems(spec: WorldSpec, config: IntruderConfig) -> list[tuple[str, str]]:
    """What keeps ``config``'s intruder from walking in ``spec``: (field, reason) pairs."""
    problems = []
    if spec.exit is None:
        problems.append(("exit", f"{spec.source} names no exit ([world] exit = LANDMARK): "
                                 "an intruder has nowhere to go"))
    for key, names in (("start", [config.start] if config.start else []),
                       ("route", list(config.route))):
        problems += [(key, f"unknown landmark {n!r} in {spec.source}")
                     for n in names if n not in spec.landmarks]
    return problems


class Intruder:
    """An ``Agent`` for ``World.agents``."""

    def __init__(self, world: object, spec: WorldSpec, config: IntruderConfig) -> None:
        if config.colour not in COLOURS:
            raise ValueError(f"intruder colour {config.colour!r}: one of {', '.join(COLOURS)}")
        problems = route_problems(spec, config)
        if problems:
            raise ValueError("intruder: " + "; ".join(f"{k}: {why}" for k, why in problems))
        if config.start is None:
            config = dataclasses.replace(config, start=default_start(spec))
        assert config.start is not None and spec.exit is not None
        self.spec = spec
        self.config = config
        self.height = config.height
        self.rng = random.Random(config.seed)
        self.speed = config.speed * (1 + self.rng.uniform(-config.speed_jitter,
                                                          config.speed_jitter))
        self.velocity = (0.0, 0.0)
        self.blocked: dict[str, float] = {}  # landmark -> when it last saw a robot guard it
        self.last = config.start  # the landmark it last passed
        route = list(config.route)
        if route and route[0] == config.start:
            route = route[1:]
        self.plan: deque[str] = deque(route)
        self.plan.extend(self._path(route[-1] if route else config.start, spec.exit)[1:])
        self.cornered = False
        self.escaped = False
        self.sightings: list[tuple[float, int]] = []  # (time, robot id) it noticed
        self._noticed: dict[str, float] = {}  # guarded landmark -> when it reacts
        self._stuck_s = 0.0
        self._next_try = 0.0  # when a cornered intruder tries again
        self.body_id = self._make_body(world)

    # -- body ----------------------------------------------------------------------------------
    def _make_body(self, world: object) -> int:
        c = world.client  # type: ignore[attr-defined]
        cfg = self.config
        legs = 0.9
        shapes = [pb.GEOM_CYLINDER, pb.GEOM_CYLINDER]
        vis = pb.createVisualShapeArray(
            shapeTypes=shapes, radii=[cfg.radius, cfg.radius * 0.9],
            lengths=[legs, cfg.height - legs],
            rgbaColors=[[*COLOURS[cfg.colour], 1], [0.35, 0.35, 0.4, 1]],
            visualFramePositions=[[0, 0, legs / 2 - cfg.height / 2],
                                  [0, 0, legs + (cfg.height - legs) / 2 - cfg.height / 2]],
            physicsClientId=c)
        col = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=cfg.radius, height=cfg.height,
                                      physicsClientId=c)
        x, y = self.spec.landmarks[self.last].xy
        body = pb.createMultiBody(70.0, col, vis, [x, y, cfg.height / 2 + 0.002],
                                  physicsClientId=c)
        pb.changeDynamics(body, -1, localInertiaDiagonal=[1e6, 1e6, 1e6], lateralFriction=0.0,
                          physicsClientId=c)
        return int(body)

    def position(self, world: object) -> tuple[float, float]:
        pos, _ = pb.getBasePositionAndOrientation(self.body_id,
                                                  physicsClientId=world.client)  # type: ignore[attr-defined]
        return (pos[0], pos[1])

    # -- the agent's step ------------------------------------------------------------------------
    def before_step(self, world: object) -> None:
        t = world.time  # type: ignore[attr-defined]
        if t < self.config.start_delay_s or self.escaped:
            self.velocity = (0.0, 0.0)
            return
        here = self.position(world)
        seen = self._robots_in_view(world, here)  # once a step: a ray per robot in range
        for robot_id, guarded, _ in seen:
            if guarded in self.blocked:
                self.blocked[guarded] = t  # still guarded: remembered for longer
            elif guarded not in self._noticed:
                self.sightings.append((t, robot_id))
                self._noticed[guarded] = t + self.rng.uniform(*self.config.reaction_s)
        for guarded, react_at in list(self._noticed.items()):
            if t >= react_at:
                del self._noticed[guarded]
                self.blocked[guarded] = t
                self._replan(here)
        for name in [n for n, seen in self.blocked.items() if t - seen > self.config.memory_s]:
            del self.blocked[name]  # no robot seen there for a while: the way may be open
        if self.cornered and t >= self._next_try:
            self._next_try = t + self.config.replan_s
            self._replan(here)
        if self.cornered and not self.plan:
            self._back_away(here, [xy for _, _, xy in seen])
        self._walk(world, here)

    def _back_away(self, here: tuple[float, float], robots: list[tuple[float, float]]) -> None:
        """Cornered, with a robot closing in: walk away from the nearest one it sees."""
        near = [(d, xy) for xy in robots if (d := math.dist(here, xy)) <= self.config.flinch_m]
        if not near:
            return
        _, robot = min(near)
        spots = set(self._ends_here(here))
        at = self._nearest_landmark(here)
        if math.dist(at.xy, here) < 0.5:
            spots |= set(self.spec.neighbours(at.name))
        toward = math.atan2(robot[1] - here[1], robot[0] - here[0])
        def away(name: str) -> bool:  # not the way to the robot (round a corner is away too)
            x, y = self.spec.landmarks[name].xy
            bearing = math.atan2(y - here[1], x - here[0])
            return math.dist((x, y), here) > 0.5 and \
                abs(math.remainder(bearing - toward, 2 * math.pi)) > math.radians(AWAY_DEG)
        options = [n for n in spots if away(n) and n != self.spec.exit]
        if options:
            target = max(options, key=lambda n: (math.dist(self.spec.landmarks[n].xy, robot), n))
            self.plan = deque([target])
            log.info("intruder backs away to %s", target)

    def _walk(self, world: object, here: tuple[float, float]) -> None:
        if not self.plan:
            self.velocity = (0.0, 0.0)
            return
        target = self.spec.landmarks[self.plan[0]].xy
        dx, dy = target[0] - here[0], target[1] - here[1]
        dist = math.hypot(dx, dy)
        step = self.speed * world.control_dt  # type: ignore[attr-defined]
        if self._robot_in_the_way(world, here, (dx / max(dist, 1e-9), dy / max(dist, 1e-9))):
            self.velocity = (0.0, 0.0)
            self.blocked[self.plan[0]] = world.time  # type: ignore[attr-defined]
            self._replan(here)
            return
        if dist <= max(step, 0.05):
            self.last = self.plan.popleft()
            if self.last == self.spec.exit:
                self.escaped = True
                self.velocity = (0.0, 0.0)
                log.info("intruder reached the exit %s", self.last)
                return
            self._walk(world, here)
            return
        self.velocity = (self.speed * dx / dist, self.speed * dy / dist)

    def _robot_in_the_way(self, world: object, here: tuple[float, float],
                          heading: tuple[float, float]) -> bool:
        """Whether a robot touches (or all but touches) its body on the side it walks to."""
        reach = self.config.radius + magellan.RADIUS + CONTACT_M
        for robot in world.robots:  # type: ignore[attr-defined]
            x, y, _ = robot.pose()
            rx, ry = x - here[0], y - here[1]
            along = rx * heading[0] + ry * heading[1]
            if along > 0.0 and math.hypot(rx, ry) <= reach:
                return True
        return False

    def _replan(self, here: tuple[float, float]) -> None:
        """A robot guards a landmark now: take the shortest way to the exit through
        unguarded landmarks, on from the landmark ahead or back from the one behind."""
        options = []
        for first in ([self.plan[0]] if self.plan else self._ends_here(here)) + [self.last]:
            if first in self.blocked:
                continue
            path = self._path(first, self.spec.exit)
            if path:
                length = math.dist(here, self.spec.landmarks[first].xy) + sum(
                    math.dist(self.spec.landmarks[a].xy, self.spec.landmarks[b].xy)
                    for a, b in zip(path, path[1:], strict=False))
                options.append((length, path))
        if not options:
            if self.cornered and self.plan:
                return  # backing away from a robot: on, then look again
            self.plan.clear()
            if not self.cornered:
                log.info("intruder is cornered (robots guard %s)",
                         ", ".join(sorted(self.blocked)))
            self.cornered = True
            return
        self.cornered = False
        _, path = min(options)
        if self.plan and path[0] != self.plan[0]:
            self.last = self.plan[0]  # turning back: it now walks from the far end
        self.plan = deque(path)
        log.info("intruder flees by %s", " -> ".join(path))

    def _ends_here(self, here: tuple[float, float]) -> list[str]:
        """The two ends of the corridor it stands in (a standing intruder may go either way)."""
        c = min(self.spec.corridors, key=lambda c: point_segment_distance(
            here, self.spec.landmarks[c.a].xy, self.spec.landmarks[c.b].xy))
        return [c.a, c.b]

    def _path(self, start: str, goal: str | None) -> list[str]:
        """Shortest path (breadth-first, by hops) through landmarks no robot guards."""
        prev: dict[str, str | None] = {start: None}
        queue = deque([start])
        while queue:
            node = queue.popleft()
            if node == goal:
                path = [node]
                while (p := prev[path[-1]]) is not None:
                    path.append(p)
                return path[::-1]
            for n in self.spec.neighbours(node):
                if n not in prev and n not in self.blocked:
                    prev[n] = node
                    queue.append(n)
        return []

    def _nearest_landmark(self, xy: tuple[float, float]) -> Landmark:
        return min(self.spec.landmarks.values(), key=lambda lm: math.dist(lm.xy, xy))

    def _robots_in_view(self, world: object, here: tuple[float, float]
                        ) -> list[tuple[int, str, tuple[float, float]]]:
        """(robot id, the landmark nearest it, where it is) for each robot it can see
        (ahead while it walks, all around while it stands cornered)."""
        vx, vy = self.velocity
        standing = vx == 0 and vy == 0  # cornered (or not started): it looks all around
        if standing and not self.cornered:
            return []
        heading = math.atan2(vy, vx)
        seen = []
        for robot in world.robots:  # type: ignore[attr-defined]
            x, y, _ = robot.pose()
            dist = math.hypot(x - here[0], y - here[1])
            if dist > self.config.view_range:
                continue
            bearing = math.atan2(y - here[1], x - here[0])
            if not standing and abs(math.remainder(bearing - heading, 2 * math.pi)) > \
                    math.radians(self.config.view_angle_deg):
                continue
            # The eye is at the edge of its own body: a ray from inside it may stop on it.
            out = (self.config.radius + 0.05) / max(dist, 1e-6)
            eye = (here[0] + out * (x - here[0]), here[1] + out * (y - here[1]), 1.0)
            if line_of_sight(world, eye, (x, y, 0.15), robot.body_id):
                seen.append((robot.robot_id, self._nearest_landmark((x, y)).name, (x, y)))
        return seen


def line_of_sight(world: object, eye: tuple[float, float, float],
                  target: tuple[float, float, float], target_body: int) -> bool:
    """Whether the first thing on the ray from ``eye`` to ``target`` is ``target_body``
    (or nothing: the target point itself is in free space)."""
    c = world.client  # type: ignore[attr-defined]
    hit = pb.rayTest(list(eye), list(target), physicsClientId=c)[0]
    if hit[0] < 0:
        return True
    if hit[0] == target_body:
        return True
    # The ray may first pass through the looker itself or another agent standing right there.
    return bool(hit[2] > 0.999)
