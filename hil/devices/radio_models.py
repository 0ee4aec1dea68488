"""Packet-loss models for the radio: i.i.d. and Gilbert-Elliott, scalar and vectorised.

Both models are *per transmission*: a directed link (sender -> receiver) draws
one outcome per datagram sent over it. The i.i.d. model loses each datagram
independently with probability ``p_loss``. The Gilbert-Elliott model has a
good and a bad state, a loss probability in each, and a two-state Markov chain
that steps after every transmission (``p_gb``: good -> bad, ``p_bg``: bad ->
good); losses come in bursts, as the seed notes real 802.11 losses do.

``GilbertElliott.from_arrival(p, rho)`` builds the classic Gilbert channel
(no loss when good, all lost when bad) with stationary arrival probability
``p`` and lag-one state correlation ``rho`` = 1 - p_gb - p_bg: ``rho = 0`` is
exactly i.i.d., and the mean loss burst is ``1 / (p (1 - rho))`` datagrams.

For the propagation experiment each model gives the number of broadcasts until
a receiver first hears one (``first_arrivals``, vectorised over many links) and
its survival function ``survival(k) = P(not heard in k broadcasts)``, from
which the closed-form mean and spread of the all-informed time follow.
"""

from __future__ import annotations

import math
import random
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray


class Channel(Protocol):
    def delivered(self, rng: random.Random) -> bool: ...


class LossModel(Protocol):
    def channel(self, rng: random.Random) -> Channel: ...

    def arrival_probability(self) -> float: ...

    def survival(self, k: int) -> float: ...

    def survival_series(self) -> Iterator[float]: ...

    def first_arrivals(
        self, rng: np.random.Generator, shape: tuple[int, ...]
    ) -> NDArray[np.int64]: ...


def _check_prob(name: str, p: float) -> None:
    if not 0.0 <= p <= 1.0:
        raise ValueError(f"{name} must be a probability, got {p}")


class _IidChannel:
    def __init__(self, p_loss: float) -> None:
        self.p_loss = p_loss

    def delivered(self, rng: random.Random) -> bool:
        return rng.random() >= self.p_loss


@dataclass(frozen=True)
class IidLoss:
    p_loss: float = 0.0

    def __post_init__(self) -> None:
        _check_prob("p_loss", self.p_loss)

    def channel(self, rng: random.Random) -> Channel:
        return _IidChannel(self.p_loss)

    def arrival_probability(self) -> float:
        return 1.0 - self.p_loss

    def survival(self, k: int) -> float:
        return float(self.p_loss**k)

    def survival_series(self) -> Iterator[float]:
        s = 1.0
        while True:
            yield s
            s *= self.p_loss

    def first_arrivals(self, rng: np.random.Generator, shape: tuple[int, ...]) -> NDArray[np.int64]:
        if self.p_loss >= 1.0:
            raise ValueError("nothing ever arrives on a link that loses everything")
        return rng.geometric(1.0 - self.p_loss, size=shape).astype(np.int64)


class _GilbertChannel:
    def __init__(self, model: GilbertElliott, bad: bool) -> None:
        self.model = model
        self.bad = bad

    def delivered(self, rng: random.Random) -> bool:
        m = self.model
        lost = rng.random() < (m.loss_bad if self.bad else m.loss_good)
        flip = m.p_bg if self.bad else m.p_gb
        if rng.random() < flip:
            self.bad = not self.bad
        return not lost


@dataclass(frozen=True)
class GilbertElliott:
    p_gb: float
    p_bg: float
    loss_good: float = 0.0
    loss_bad: float = 1.0

    def __post_init__(self) -> None:
        for name in ("p_gb", "p_bg", "loss_good", "loss_bad"):
            _check_prob(name, getattr(self, name))
        if self.p_gb + self.p_bg == 0:
            raise ValueError("a chain that never changes state has no stationary distribution")

    @classmethod
    def from_arrival(cls, p: float, rho: float = 0.5) -> GilbertElliott:
        """Classic Gilbert channel with arrival probability ``p`` and state correlation ``rho``."""
        _check_prob("p", p)
        if not 0.0 <= rho < 1.0:
            raise ValueError(f"rho must be in [0, 1), got {rho}")
        return cls(p_gb=(1.0 - p) * (1.0 - rho), p_bg=p * (1.0 - rho))

    @property
    def stationary_bad(self) -> float:
        return self.p_gb / (self.p_gb + self.p_bg)

    def arrival_probability(self) -> float:
        pb = self.stationary_bad
        return 1.0 - (pb * self.loss_bad + (1.0 - pb) * self.loss_good)

    def mean_loss_burst(self) -> float:
        """Mean run of consecutive losses (classic Gilbert: the mean stay in the bad state)."""
        return math.inf if self.p_bg == 0 else 1.0 / self.p_bg

    def channel(self, rng: random.Random) -> Channel:
        return _GilbertChannel(self, rng.random() < self.stationary_bad)

    def survival(self, k: int) -> float:
        """P(the first k transmissions are all lost), the state starting stationary."""
        for i, s in enumerate(self.survival_series()):
            if i == k:
                return s
        raise AssertionError  # pragma: no cover

    def survival_series(self) -> Iterator[float]:
        """S(0), S(1), ...: (good, bad) = P(all lost so far and now in that state)."""
        good, bad = 1.0 - self.stationary_bad, self.stationary_bad
        while True:
            yield good + bad
            good, bad = good * self.loss_good, bad * self.loss_bad  # lost in this state
            good, bad = (
                good * (1.0 - self.p_gb) + bad * self.p_bg,
                good * self.p_gb + bad * (1.0 - self.p_bg),
            )

    def first_arrivals(self, rng: np.random.Generator, shape: tuple[int, ...]) -> NDArray[np.int64]:
        if self.arrival_probability() <= 0.0:
            raise ValueError("nothing ever arrives on this channel")
        n = int(np.prod(shape))
        out = np.zeros(n, dtype=np.int64)
        pending = np.arange(n)
        bad = rng.random(n) < self.stationary_bad
        k = 0
        while pending.size:
            k += 1
            loss = np.where(bad, self.loss_bad, self.loss_good)
            lost = rng.random(pending.size) < loss
            out[pending[~lost]] = k
            pending, bad = pending[lost], bad[lost]
            flip = rng.random(pending.size) < np.where(bad, self.p_bg, self.p_gb)
            bad = bad ^ flip
        return out.reshape(shape)


def closed_form_all_informed(model: LossModel, receivers: int) -> tuple[float, float]:
    """Mean and std of T = max over independent links of the first-arrival broadcast.

    With S(k) = survival(k), P(T > k) = 1 - (1 - S(k))^m, so
    E[T] = sum_k P(T > k) and E[T^2] = sum_k (2k + 1) P(T > k), k = 0, 1, ...
    """
    if receivers < 1:
        return 0.0, 0.0
    mean = second = 0.0
    for k, s in enumerate(model.survival_series()):
        tail = -math.expm1(receivers * math.log1p(-s)) if s < 1.0 else 1.0
        mean += tail
        second += (2 * k + 1) * tail
        if tail < 1e-15 or k > 1_000_000:
            break
    return mean, math.sqrt(max(0.0, second - mean * mean))
