"""Town crier (seed 6.1.1, 7.4.1): every landmark announced once, by some robot.

The announcement is the console's ``announce <text>`` (the seed hard-wired it;
here it travels in the bindings as the theme). A landmark counts as visited
for the whole team once some robot announced there: the robots share the
visited set in the diagonal of the ``searched`` matrix. Which robot goes to
which unvisited landmark is ``TeamSearch.assign_landmark``: a share each of one
tour cut in two (``crier_route``), then the optimal assignment of the nearest.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from hivemind.control import BindTo
from hivemind.roles import Role
from hivemind.tasks.context import Activity


class TownCrier(Activity):
    name = "announce"
    RULES = """
    % Town crier, seed 7.4.1.
    input at_landmark/1, unvisited/1.
    action goto/1, speak_string/0.
    speak_string() :- at_landmark(landmark), unvisited(landmark).
    bind(destination, get_unvisited_landmark()), goto(destination).
    """

    def inputs(self) -> Mapping[str, int | bool]:
        ctx = self.ctx
        here = Role.LANDMARK.bit
        return {"at_landmark": here if ctx.at_landmark else 0,
                "unvisited": here if self._unvisited(ctx.here) else 0}

    def _unvisited(self, landmark: int) -> bool:
        ctx = self.ctx
        if ctx.search.is_visited(landmark):
            return False
        # Two robots at one landmark (the start): the lower id speaks. A lower id whose place
        # is not known yet (it has not broadcast one: start-up) may be here too: wait for it,
        # but only at the start: later a teammate with no place is lost (rebooted,
        # localizing), and waiting for it silenced this robot everywhere.
        starting = not ctx.pilot.arrivals
        return not any(robot < ctx.robot_id and (place == (landmark, landmark)
                                                 or (starting and place[0] is None))
                       for robot, place in ctx.view.places.items())

    def functions(self) -> dict[str, Callable[..., BindTo | None]]:
        return {"get_unvisited_landmark": self.get_unvisited_landmark}

    def primitives(self) -> dict[str, Callable[..., None]]:
        return {"speak_string": self.speak_string}

    def get_unvisited_landmark(self) -> BindTo | None:
        ctx = self.ctx
        goal = ctx.search.assign_landmark(ctx.view, ctx.here)
        left = sum(not ctx.search.is_visited(i) for i in range(len(ctx.map)))
        ctx.mode = "crier" if left else "done"
        return ctx.bind_places([goal])

    def speak_string(self) -> None:
        ctx = self.ctx
        ctx.search.visited.add(ctx.here)
        ctx.say(f"{ctx.map.names[ctx.here]}: {ctx.text}")
