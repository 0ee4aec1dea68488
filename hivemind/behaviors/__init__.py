"""The robot's behaviors (seed 7.5) on the control runtime, and the pilot that drives them.

Layers, each using only those above it (and ``hivemind.control``,
``hivemind.perception``, ``hivemind.places``):

``_basic``
    approach, turn-to, unwedge.
``_follow``
    follow-corridor: avoid-side-impact, follow-left-wall, follow-right-wall,
    freespace-follower under priority arbitration.
``_pilot``
    One control cycle: perception, landmark signals, localization, the
    landmark-to-landmark trip and behavior arbitration.
"""

from ._arrival import Arrival
from ._basic import ApproachConfig, TurnConfig, TurnTo, Unwedge, UnwedgeConfig, approach
from ._follow import FollowConfig, FollowCorridor
from ._pilot import GotoLandmarkRun, Pilot, PilotConfig
from ._sensed import Sensed

__all__ = [
    "ApproachConfig",
    "Arrival",
    "FollowConfig",
    "FollowCorridor",
    "GotoLandmarkRun",
    "Pilot",
    "PilotConfig",
    "Sensed",
    "TurnConfig",
    "TurnTo",
    "Unwedge",
    "UnwedgeConfig",
    "approach",
]
