"""Perception for the pilot: the depth map of each frame and the colour trackers.

At start-up, on a few frames with nothing right ahead, the robot calibrates its camera's
colour response from the floor in front (``hivemind.perception.ColourCalibrator``: the
configured floor is the reference; the trackers' and the floor labelling's lookup tables are
corrected), then checks the floor model against the corrected floor and learns it where it
does not fit. Only on frames that show the floor ahead, as the camera itself sees it: the
surface filling the floor patch goes on up to where the floor lies ``FLOOR_CLEAR_M`` ahead
(``reaches``: not half a wall's dark skirting), and not on above the horizon
(``rises_above_camera``: a wall close by, which a robot turning on the spot at start-up sweeps
its camera across). The front sonar need not report either: it sweeps at 2 Hz and is deaf to
a smooth wall met obliquely. Such a frame is neither calibrated on nor learnt, but it counts
as a look: the checks keep to the first second or so after switch-on, as before (a passer-by
walking up later filled one robot's view with grey trousers, even to the tolerances and
reaching 1.5 m, when the looks waited for floor frames). A robot that sees no floor in its
looks keeps its configured colours and floor.

The trackers see only what lies below the camera's height (``below_camera``): every target
the tasks look for stands on the floor (a ball; the intruder's legs, the colour it wears,
from the floor up), while a passerby's top in a task's colour is higher than the mast
camera at any range (the people model dresses one in five so: ``hil.world.people``). A
thing higher than the camera appears above the image's horizon row wherever it is.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable

import numpy as np
import numpy.typing as npt

from .. import events
from ..perception import (
    CameraGeometry,
    ColourCalibrator,
    ColourModel,
    Depth,
    DepthSensor,
    FloorModel,
    TrackerPool,
    colour_pool,
    correct,
    floor_fits,
    learn_floor,
    reaches,
    rises_above_camera,
)
from ..roles import PoolRegistry
from ._follow import front_distance
from ._sensed import Sensed

FLOOR_LOOKS = 10  # start-up frames on which the floor model is checked (learn_floor) ...
FLOOR_CLEAR_M = 1.5  # ... each with nothing on the front sonar this near: floor ahead,
FLOOR_AFTER_S = 1.0  # ... once the sonar ring has swept (2 Hz) and said so

ABOVE_MARGIN_PX = 2.0  # rows (at 160 wide) above the horizon still given to the trackers
NEUTRAL = 128  # the grey the rest is painted: no colour's chroma

log = logging.getLogger(__name__)


def below_camera(image: npt.NDArray[np.uint8], geometry: CameraGeometry
                 ) -> npt.NDArray[np.uint8]:
    """``image`` with the rows above the horizon (all of what is higher than the camera)
    painted neutral grey, for the colour trackers."""
    top = math.floor(geometry.horizon_row - ABOVE_MARGIN_PX * geometry.width / 160.0)
    if top <= 0:
        return image
    out = image.copy()
    out[:top] = NEUTRAL
    return out


class Vision:
    """The camera's two readings: free space (``Depth``) and the colour trackers."""

    def __init__(self, geometry: CameraGeometry, floor: FloorModel,
                 colours: Iterable[ColourModel], registry: PoolRegistry,
                 calibrate: bool = True) -> None:
        self.geometry = geometry
        self.depth_sensor = DepthSensor(geometry, floor)
        self.calibrator = ColourCalibrator(floor) if calibrate else None
        self.gains = (1.0, 1.0, 1.0)  # the camera's colour response, once calibrated
        self._floor_looks_left = FLOOR_LOOKS  # start-up frames to check the floor model on
        self._started_at: float | None = None
        self.registry = registry
        self.colours = colour_pool(colours, registry=registry)
        self.trackers = TrackerPool(geometry, self.colours, registry=registry)
        self.depth: Depth | None = None  # the latest frame's, while it still says something
        self.floor_targets = True  # trackers see below the camera only (tests: off)
        self.walls_seen = True  # start-up checks skip a wall filling the view (tests: off)

    def look(self, s: Sensed, turning_on_the_spot: bool) -> Depth | None:
        """This cycle's depth map (None without a new frame); the trackers see the frame."""
        if s.image is None:
            if turning_on_the_spot:
                self.depth = None  # a frame from before the turn says nothing now
            return None
        if self._started_at is None:
            self._started_at = s.t
        if self._floor_looks_left and s.t - self._started_at >= FLOOR_AFTER_S \
                and front_distance(s.sonar) >= FLOOR_CLEAR_M:
            self._check_floor(s.image)
        depth = self.depth_sensor.measure(s.image)
        self.trackers.update(below_camera(s.image, self.geometry) if self.floor_targets
                             else s.image)
        self.depth = depth
        return depth

    def _shows_floor(self, image: npt.NDArray[np.uint8]) -> bool:
        """Whether the floor patch may be the floor: its surface reaches ``FLOOR_CLEAR_M``
        ahead and does not rise above the horizon."""
        if not self.walls_seen:
            return True
        g, floor = self.geometry, self.depth_sensor.floor
        return (reaches(image, g.row_of_floor_distance(FLOOR_CLEAR_M), floor)
                and not rises_above_camera(image, g.horizon_row, floor))

    def _check_floor(self, image: npt.NDArray[np.uint8]) -> None:
        """At start-up, while nothing stands right ahead (a wall ahead would be taken for the
        floor): calibrate the camera's colours on the floor in front, then check the floor
        model against the (corrected) floor; if it does not fit, learn it. A frame that does
        not show the floor (``_shows_floor``) still counts: the looks stay the first second's
        or so, before a passer-by can walk up and fill the view."""
        self._floor_looks_left -= 1
        shows = self._shows_floor(image)
        cal = self.calibrator
        if cal is not None:
            if shows:
                cal.look(image)
            if not cal.ready and self._floor_looks_left > FLOOR_LOOKS // 2:
                return  # more floor to see before the camera is judged
            self._calibrate(cal)
        if not shows:
            return  # a wall is no floor to learn
        image = correct(image, self.gains)
        learned = learn_floor(image, self.depth_sensor.floor)
        if learned is not None:
            log.info("floor: the configured floor does not match what the camera sees; "
                     "learnt Y %.1f NU %.1f NV %.1f from the floor in front",
                     learned.y, learned.nu, learned.nv)
            self.depth_sensor = DepthSensor(self.geometry, learned, self.depth_sensor.config,
                                            self.depth_sensor.tables)
            self._floor_looks_left = 0
        elif floor_fits(image, self.depth_sensor.floor):
            self._floor_looks_left = 0

    def _calibrate(self, cal: ColourCalibrator) -> None:
        """Judge the camera from the floor seen so far; correct trackers and floor labelling."""
        self.calibrator = None
        result = cal.result()
        if result is None:
            log.info("colour calibration: no even floor seen at start-up; colours as configured")
            return
        log.info("%s", result.describe())
        events.emit("calibrated", outcome=result.outcome, seen=list(result.seen),
                    expected=list(result.expected), gains=list(result.gains),
                    frames=result.frames)
        if result.corrected:
            self.gains = result.gains
            tables = result.tables()
            self.trackers.calibrate(tables)
            d = self.depth_sensor
            self.depth_sensor = DepthSensor(self.geometry, d.floor, d.config, tables)
