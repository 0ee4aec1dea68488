"""Robot perception: what the camera (and the front sonars) tell the robot (seed 7.1-7.3, 7.5.4).

Layers, each using only those above it:

``_camera``
    Camera geometry from the robot's configuration: pixels to floor points.
``_nuv``
    Intensity-normalised YUV and its lookup tables.
``_colours``
    The colour pool's initial colour models (Table 7-1) and the floor model.
``_depth``
    Polly-style depth: floor labelling, the boundary per column, region
    distances, wall line fits, the vanishing point.
``_noise``
    The chroma noise floor: below what intensity a frame's colour is noise.
``_tracker``
    The adaptive colour trackers, their pool and the Table 7-2 percepts.
``_calibrate``
    Colour calibration at start-up: the camera's response from the floor it sees.
``_obstacle``
    An obstacle, not the corridor's end: a narrow run of the depth map, and whether
    anything is seen past what the robot stopped at.
``_features``
    The landmark feature detectors (see-wall-ahead, see-left-wall,
    see-right-wall), delayed; ``corridor?`` and ``landmark?``.
``config``
    The ``[camera]``, ``[floor]``, ``[colours.*]`` tables of a robot's TOML
    configuration.

Nothing here reads a clock: the feature detectors are given ``now`` and the
odometer by their caller.
"""

from ._calibrate import Calibration, ColourCalibrator, correct
from ._camera import MAST_CAMERA, CameraGeometry, CameraMount
from ._colours import (
    DEFAULT_COLOURS,
    DEFAULT_FLOOR,
    Axis,
    ColourModel,
    FloorModel,
    colour_pool,
)
from ._depth import Depth, DepthConfig, DepthSensor, LineFit
from ._features import (
    DistanceDelay,
    FeatureConfig,
    Features,
    LandmarkSignals,
    Seen,
    WallDetectors,
)
from ._floor import floor_fits, learn_floor, reaches, rises_above_camera
from ._noise import noise_floor
from ._nuv import NuvTables, nuv, yuv
from ._obstacle import narrow_run, sees_past
from ._tracker import Cluster, ColourTracker, Sightings, TrackerConfig, TrackerPool

__all__ = [
    "DEFAULT_COLOURS",
    "DEFAULT_FLOOR",
    "Axis",
    "Calibration",
    "ColourCalibrator",
    "NuvTables",
    "CameraGeometry",
    "CameraMount",
    "MAST_CAMERA",
    "Cluster",
    "ColourModel",
    "ColourTracker",
    "Sightings",
    "Depth",
    "DepthConfig",
    "DepthSensor",
    "DistanceDelay",
    "FeatureConfig",
    "Features",
    "FloorModel",
    "LandmarkSignals",
    "LineFit",
    "Seen",
    "TrackerConfig",
    "TrackerPool",
    "WallDetectors",
    "colour_pool",
    "correct",
    "noise_floor",
    "floor_fits",
    "learn_floor",
    "rises_above_camera",
    "reaches",
    "narrow_run",
    "nuv",
    "sees_past",
    "yuv",
]
