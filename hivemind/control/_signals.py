"""Signal networks: values recomputed every cycle in dependency order (GRL, seed 6.3).

A ``Network`` holds signals: sources (read the world), functions of other
signals, transducers (functions with state), switches (set by plans), and
rule networks. ``step(now)`` recomputes every signal once, dependencies
first. The order is found once, by depth-first search from the signals in the
order they were made; an input that would close a cycle is read as it was at
the end of the previous cycle (a unit delay, as the GRL compiler inserts), so
a cycle is legal and its delay is reported in ``delayed``. A cycle can only
be made through ``forward``: a placeholder defined later with ``define``.

Every signal's value is also its ``value`` attribute and what calling it
returns, so a signal can be handed to a plan as a condition.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, Generic, TypeVar

from ..roles import CompiledRules
from ._transducers import Transducer

T = TypeVar("T")


class Signal(Generic[T]):
    def __init__(
        self,
        network: Network,
        name: str,
        compute: Callable[..., T] | None,
        inputs: tuple[Signal[Any], ...],
        initial: T,
    ) -> None:
        self.network = network
        self.name = name
        self.compute = compute
        self.inputs = inputs
        self.value: T = initial
        self.initial = initial

    def __call__(self) -> T:
        return self.value

    def __repr__(self) -> str:
        return f"Signal({self.name!r}, value={self.value!r})"


class Switch(Signal[bool]):
    """A boolean source that plans turn on and off (a behavior's switch)."""

    def __init__(self, network: Network, name: str, initial: bool = False) -> None:
        super().__init__(network, name, None, (), initial)

    def start(self) -> None:
        self.value = True

    def stop(self) -> None:
        self.value = False

    @property
    def running(self) -> bool:
        return self.value


class NetworkError(Exception):
    """Misuse of a signal network (an undefined forward reference, a duplicate name)."""


class Network:
    def __init__(self) -> None:
        self._signals: list[Signal[Any]] = []
        self._names: dict[str, Signal[Any]] = {}
        self._forwards: dict[Signal[Any], Signal[Any] | None] = {}
        self._order: list[Signal[Any]] | None = None
        self._transducers: list[Transducer[Any]] = []
        self.delayed: list[tuple[str, str]] = []  # (reader, read) pairs cut by a unit delay
        self.now = 0.0
        self.cycles = 0

    # -- building ------------------------------------------------------------
    def _add(self, sig: Signal[T]) -> Signal[T]:
        if sig.name in self._names:
            raise NetworkError(f"a signal named {sig.name!r} already exists")
        self._signals.append(sig)
        self._names[sig.name] = sig
        self._order = None
        return sig

    def __getitem__(self, name: str) -> Signal[Any]:
        return self._names[name]

    def __contains__(self, name: str) -> bool:
        return name in self._names

    @property
    def signals(self) -> tuple[Signal[Any], ...]:
        return tuple(self._signals)

    def constant(self, name: str, value: T) -> Signal[T]:
        return self._add(Signal(self, name, None, (), value))

    def source(self, name: str, read: Callable[[], T], initial: Any = None) -> Signal[T]:
        """A signal read from outside (a sensor, a driver) at each step."""
        return self._add(Signal(self, name, read, (), initial))

    def fn(
        self, name: str, f: Callable[..., T], *inputs: Signal[Any], initial: Any = None
    ) -> Signal[T]:
        """``f(*input values)``, recomputed every step."""
        return self._add(Signal(self, name, f, tuple(inputs), initial))

    def transduce(
        self, name: str, t: Transducer[T], *inputs: Signal[Any], initial: Any = None
    ) -> Signal[T]:
        """``t.update(now, *input values)``, recomputed every step."""
        self._transducers.append(t)

        def run(*values: Any) -> T:
            return t.update(self.now, *values)

        return self._add(Signal(self, name, run, tuple(inputs), initial))

    def switch(self, name: str, initial: bool = False) -> Switch:
        sw = Switch(self, name, initial)
        self._add(sw)
        return sw

    def forward(self, name: str, initial: T) -> Signal[T]:
        """A placeholder for a signal defined later (``define``); makes cycles possible."""
        sig: Signal[T] = Signal(self, name, None, (), initial)
        self._forwards[sig] = None
        return self._add(sig)

    def define(self, placeholder: Signal[T], target: Signal[T]) -> None:
        if placeholder not in self._forwards:
            raise NetworkError(f"{placeholder.name!r} is not a forward placeholder")
        if self._forwards[placeholder] is not None:
            raise NetworkError(f"{placeholder.name!r} is already defined")
        self._forwards[placeholder] = target
        placeholder.compute = _identity
        placeholder.inputs = (target,)
        self._order = None

    def rules(
        self, name: str, compiled: CompiledRules, inputs: Mapping[str, Signal[int]]
    ) -> dict[str, Signal[int]]:
        """Run a compiled rule network every step; returns a signal per output.

        Inputs of the rule network missing from ``inputs`` read as false.
        """
        unknown = set(inputs) - set(compiled.input_names)
        if unknown:
            raise NetworkError(f"not inputs of rule network {name!r}: {sorted(unknown)}")
        zero = self.constant(f"{name}.false", 0)
        ordered = [inputs.get(n, zero) for n in compiled.input_names]

        def run(*values: int) -> tuple[int, ...]:
            return compiled.step(values)

        outputs = self.fn(name, run, *ordered, initial=(0,) * len(compiled.output_names))
        out: dict[str, Signal[int]] = {}
        for k, out_name in enumerate(compiled.output_names):
            out[out_name] = self.fn(f"{name}.{out_name}", _item(k), outputs, initial=0)
        return out

    # -- running ------------------------------------------------------------
    def compile(self) -> list[Signal[Any]]:
        """The evaluation order (found once, again after the network changes)."""
        if self._order is not None:
            return self._order
        undefined = [s.name for s, t in self._forwards.items() if t is None]
        if undefined:
            raise NetworkError(f"forward signals never defined: {undefined}")
        order: list[Signal[Any]] = []
        state: dict[Signal[Any], int] = {}  # 1 visiting, 2 done
        delayed: list[tuple[str, str]] = []
        for root in self._signals:
            if root in state:
                continue
            stack: list[tuple[Signal[Any], int]] = [(root, 0)]
            state[root] = 1
            while stack:
                sig, i = stack.pop()
                if i < len(sig.inputs):
                    stack.append((sig, i + 1))
                    dep = sig.inputs[i]
                    mark = state.get(dep)
                    if mark is None:
                        state[dep] = 1
                        stack.append((dep, 0))
                    elif mark == 1:
                        delayed.append((sig.name, dep.name))
                    continue
                state[sig] = 2
                order.append(sig)
        self._order = order
        self.delayed = delayed
        return order

    def step(self, now: float) -> None:
        """Recompute every signal once, dependencies first."""
        self.now = now
        for sig in self.compile():
            if sig.compute is not None:
                sig.value = sig.compute(*(d.value for d in sig.inputs))
        self.cycles += 1

    def reset(self) -> None:
        """Initial values back, transducer state cleared."""
        for sig in self._signals:
            sig.value = sig.initial
        for t in self._transducers:
            t.reset()
        self.cycles = 0

    def values(self, names: Sequence[str] | None = None) -> dict[str, Any]:
        sigs = self._signals if names is None else [self._names[n] for n in names]
        return {s.name: s.value for s in sigs}


def _identity(x: T) -> T:
    return x


def _item(k: int) -> Callable[[tuple[int, ...]], int]:
    def get(values: tuple[int, ...]) -> int:
        return values[k]

    return get
