"""One control cycle's sensor readings, as the drivers hand them to the pilot."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt


@dataclass(frozen=True)
class Sensed:
    """One cycle's sensor readings, as the drivers give them."""

    t: float
    image: npt.NDArray[np.uint8] | None  # (H, W, 3) RGB, or None without a new frame
    odometry: tuple[float, float, float]  # the base's integrated pose (its own frame)
    velocity: tuple[float, float]  # measured (v m/s, w rad/s)
    sonar: Sequence[float]  # 16 ranges, m, NaN = no echo
    bumpers: Sequence[bool] = ()
    # When each range was measured, on the clock of ``t`` (the base sweeps its ring at
    # about 2 Hz, so a range may be half a second old); empty, or NaN: at ``t``.
    sonar_t: Sequence[float] = ()
