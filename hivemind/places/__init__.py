"""The place pool's machinery: the map, localization, navigation and search (seed 7.3).

Layers, each using only those above it:

``_map``
    The topological map, from the world file (``hivemind.worldfile``); expected walls.
``_odometry``
    The heading filter (filterpy Kalman) and dead reckoning between landmarks.
``_calibration``
    The encoders' distance scale, learnt online from the sonar's fixes.
``_doubt``
    Doubt: whether a commit the map and odometry make implausible is believed.
``_localize``
    Markov localization over landmarks (filterpy discrete Bayes), doubting implausible
    commits.
``_relocalize``
    Global localization: a joint belief over (heading offset, landmark) for a robot told
    little (a reboot), converging from its arrivals.
``_navigate``
    The landmark-to-landmark lookup table; lookup vectors around a blocked
    landmark (the trapping path).
``_corridor_search``
    One robot's corridor search (the team's division of it is ``tasks.team_search``).

``place_pool`` makes GRL's place pool: one slot per landmark, by name.
"""

from ..roles import Pool, PoolRegistry
from ._calibration import CalibrationConfig, OdometryCalibration
from ._corridor_search import CorridorSearch
from ._doubt import Doubt, DoubtConfig, OdometryError
from ._localize import Localization, LocalizerConfig, MarkovLocalizer
from ._map import EMPTY_MAP, TopoMap, Walls, angle_diff, heading_between
from ._navigate import LookupTable, lookup_vector, trapping_path
from ._odometry import DeadReckoner, HeadingFilter
from ._relocalize import GlobalLocalizer, Hypothesis, RelocalizeConfig


def place_pool(tmap: TopoMap, registry: PoolRegistry | None = None) -> Pool[str]:
    """The place pool: the landmarks' names, in map order (slot i is landmark i)."""
    return Pool("place-pool", tmap.names, registry)


__all__ = [
    "EMPTY_MAP",
    "CalibrationConfig",
    "CorridorSearch",
    "DeadReckoner",
    "Doubt",
    "DoubtConfig",
    "HeadingFilter",
    "Localization",
    "LocalizerConfig",
    "GlobalLocalizer",
    "Hypothesis",
    "LookupTable",
    "MarkovLocalizer",
    "OdometryCalibration",
    "OdometryError",
    "RelocalizeConfig",
    "TopoMap",
    "Walls",
    "angle_diff",
    "heading_between",
    "lookup_vector",
    "place_pool",
    "trapping_path",
]
