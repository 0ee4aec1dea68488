"""The behavior-based control runtime (GRL's ideas, seed 6.3 and 7.4-7.5).

Layers, each using only those above it (and ``hivemind.roles``):

``_behaviors``
    Motor vectors (rotation, translation) and behaviors (activation, motor).
``_arbitration``
    Priority, weighted sum and weighted average of behaviors.
``_transducers``
    Signals with state: true-time, delays, edges, hysteresis, latches.
``_signals``
    A network of signals recomputed every cycle in dependency order, cycles
    cut by unit delays; it also runs compiled rule networks.
``_plans``
    Plans compiled to stackless sequencers that start and stop behaviors.
``_generic``, ``_goto``
    Generic actions dispatched on their role's bindings; ``goto`` and its
    visual, place and locations methods.
``_actions``
    Rule activation signals to running actions, ``bind`` and primitives.
``_runner``
    The fixed-rate cycle on hivemind's clock, with overrun accounting.

None of it reads the time itself: a step is given ``now`` by the runner,
whose clock is injected (``hivemind.drivers.clock``).
"""

from ._actions import ActionDispatcher, BindTo, Running
from ._arbitration import Arbitration, PriorityArbiter, priority, weighted_average, weighted_sum
from ._behaviors import INACTIVE, RT, STOP, Behavior, behavior
from ._generic import (
    GenericAction,
    Invocation,
    InvocationStep,
    Method,
    MethodRun,
    MethodStep,
)
from ._goto import GotoContext, make_goto
from ._plans import (
    CallPlan,
    Condition,
    Do,
    If,
    Plan,
    PlanError,
    Sleep,
    Start,
    Startable,
    Step,
    Stop,
    TriggerWhen,
    Wait,
    While,
)
from ._runner import CycleRunner, CycleStats
from ._signals import Network, NetworkError, Signal, Switch
from ._transducers import (
    Changed,
    Delayed,
    FallingEdge,
    Hysteresis,
    Latch,
    RisingEdge,
    Transducer,
    TrueFor,
    TrueTime,
    UnitDelay,
)

__all__ = [
    "INACTIVE",
    "RT",
    "STOP",
    "ActionDispatcher",
    "Arbitration",
    "Behavior",
    "BindTo",
    "CallPlan",
    "Changed",
    "Condition",
    "CycleRunner",
    "CycleStats",
    "Delayed",
    "Do",
    "FallingEdge",
    "GenericAction",
    "GotoContext",
    "Hysteresis",
    "If",
    "Invocation",
    "InvocationStep",
    "Latch",
    "Method",
    "MethodRun",
    "MethodStep",
    "Network",
    "NetworkError",
    "Plan",
    "PlanError",
    "PriorityArbiter",
    "RisingEdge",
    "Running",
    "Signal",
    "Sleep",
    "Start",
    "Startable",
    "Step",
    "Stop",
    "Switch",
    "Transducer",
    "TriggerWhen",
    "TrueFor",
    "TrueTime",
    "UnitDelay",
    "Wait",
    "While",
    "behavior",
    "make_goto",
    "priority",
    "weighted_average",
    "weighted_sum",
]
