"""The robot's behaviors (seed 7.5) on the control runtime, and the pilot that drives them.

Layers, each using only those above it (and ``hivemind.control``,
``hivemind.perception``, ``hivemind.places``):

``_basic``
    approach, turn-to, unwedge.
``_follow``
    follow-corridor: avoid-side-impact, follow-left-wall, follow-right-wall,
    freespace-follower under priority arbitration.
``_sensed``
    ``Sensed``: one cycle's sensor readings.
``_vision``, ``_position``, ``_heading``
    the pilot's perception (depth map, trackers, the floor check), dead reckoning from
    the last landmark with the localizer, and the vanishing point's heading correction.
``_leg``, ``_route``
    the corridor being driven and its geometry; the destination, the way round
    teammates and blocked corridors, and the next leg.
``_sides``, ``_centring``, ``_arrival``
    the side sonars' openings; the drive to a landmark's centre; what starts, refuses
    and commits an arrival.
``_give_way``, ``_obstacle_wait``, ``_approach_hold``
    backing off or stepping aside from a blocked leg (or back to the landmark's centre);
    waiting at an obstacle down a leg, then giving way to it; an approach held back by
    what is ahead.
``_pilot``
    One control cycle: the parts above wired together, the landmark-to-landmark trip's
    state machine and behavior arbitration (its theory of operation).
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
