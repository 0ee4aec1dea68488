"""The adaptive colour tracker pool (seed 7.2, after DePristo 1999).

Theory of operation
===================

A tracker is one cluster of a limited N-clusters algorithm over pixels seen as
four-tuples ``<X, Y, NU, NV>``. The cluster is a statistical distribution: a
mean and a standard deviation per dimension. A pixel belongs to it when, in
every dimension D, ``|D_P - mean_D| / stdev_D <= threshold_D``, so its pixels
are close together in the image *and* in colour: a uniformly coloured object.

Each cycle the tracker takes the pixels that pass the test under the current
statistics, then re-estimates mean and stdev of all four dimensions from them
and uses the new values on the next frame: the cluster follows the object as
it moves in the image (X, Y) and as the light on it changes (NU, NV). The
colour statistics are held within the bounds of the colour's model (Table 7-1's
min/max mean and stdev), so a cluster cannot drift onto the floor or a wall.
With too few pixels the object is lost, and the tracker goes back to its
bootstrap: the whole image in X and Y, the colour model's initial mean and
stdev in NU and NV (acquisition, and re-acquisition when the object comes back).
Only the window ``mean +- threshold * stdev`` of X and Y is examined (the X, Y
test is that window), so a tracker that has locked on costs little.

Trackers live in a pool (``hivemind.roles``): ``track(role)`` gives a role a
free tracker (or the least recently used one), which bootstraps from the
colour bound to that role in the colour pool. The percepts of Table 7-2 are
role-indexed: ``see_object`` and ``near_object`` are rolesets (bit i: the
object bound to role i), ``x_coords`` and ``y_coords`` are 32-slot integer
vectors (-1 where nothing is seen). ``see-object?`` holds when the cluster has
enough pixels; ``near-object?`` when it is seen, centred (within
``centre_tolerance`` of the middle column) and low enough in the image that
its centre is no farther than ``near_distance`` (the row is worked out from the
camera geometry for a ball of ``object_radius``).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from ..roles import ROLE_COUNT, Pool, PoolRegistry, Predicate, RoleLike, roleset
from ._camera import CameraGeometry
from ._colours import ColourModel
from ._noise import noise_floor, tolerance_for, trusted
from ._nuv import Y_MIN, Float32Array, NuvTables, U8Array, tables

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class TrackerConfig:
    xy_threshold: float = 2.5  # |X - mean| / stdev in stdevs
    colour_threshold: float = 2.5
    min_pixels: float = 12.0  # see-object? at 160x120 (scaled with the image area, at least 3)
    min_window_px: float = 8.0  # smallest half-window in X and Y (at 160 wide)
    near_distance: float = 1.0  # m: near-object? when the object is this close or closer
    object_radius: float = 0.1  # m, the balls
    centre_tolerance: float = 0.15  # near-object?: |x - centre| within this fraction of width
    noise_floor: bool = True  # ignore chroma darker than the frame's measured noise floor
    compact: bool = True  # acquire on one connected blob, not pixels scattered over the image
    confirm: tuple[int, int] = (3, 5)  # see-object? once a cluster was had in 3 of the last 5


@dataclass(frozen=True)
class Cluster:
    """A tracker's statistics: mean and stdev of X, Y (pixels), NU, NV."""

    mean: tuple[float, float, float, float]
    stdev: tuple[float, float, float, float]
    pixels: int


def _four(a: FloatArray) -> tuple[float, float, float, float]:
    return (float(a[0]), float(a[1]), float(a[2]), float(a[3]))


class ColourTracker:
    """One adaptive cluster following one colour."""

    def __init__(self, geometry: CameraGeometry, config: TrackerConfig | None = None) -> None:
        self.geometry = geometry
        self.config = config or TrackerConfig()
        c = self.config
        area = geometry.width * geometry.height / (160.0 * 120.0)
        self._min_pixels = max(3, int(round(c.min_pixels * area)))
        self._min_window = c.min_window_px * geometry.width / 160.0
        near = geometry.project(c.near_distance, 0.0, c.object_radius)
        self.near_row = near[0] if near is not None else 0.0
        self.model: ColourModel | None = None
        self.cluster: Cluster | None = None
        self._hits: deque[bool] = deque(maxlen=max(1, c.confirm[1]))
        self._bootstrap()

    def assign(self, model: ColourModel) -> None:
        """Track ``model``'s colour from now on, starting from its initial values."""
        self.model = model
        self._hits.clear()
        self._bootstrap()

    def release(self) -> None:
        self.model = None
        self._bootstrap()

    def _bootstrap(self) -> None:
        g = self.geometry
        self._mean = np.array([g.width / 2, g.height / 2, 0.0, 0.0])
        self._stdev = np.array([float(g.width), float(g.height), 1.0, 1.0])
        if self.model is not None:
            m = self.model
            self._mean[2:] = (m.nu.mean, m.nv.mean)
            self._stdev[2:] = (m.nu.stdev, m.nv.stdev)
        self.cluster = None
        self.locked = False

    @property
    def seen(self) -> bool:
        """see-object?: a cluster now, and in ``confirm[0]`` of the last ``confirm[1]``
        frames (the seed's true-time on its vision, \"to eliminate noise\": a few frames'
        glimpse of noise is no sighting, and a sighting survives a frame's dropout)."""
        need = self.config.confirm[0]
        return self.cluster is not None and (need <= 1 or sum(self._hits) >= need)

    def update(self, nu: Float32Array, nv: Float32Array) -> Cluster | None:
        """One cycle on a frame's NU and NV images; the cluster, or None when lost.

        Two refinements keep a moving object: if the cluster reaches the edge of the window
        it was looked for in (the object moved), it is looked for again around its new mean
        with the old spread; if a locked tracker finds too few pixels, it bootstraps on the
        same frame rather than waiting a cycle.
        """
        if self.model is None:
            return None
        found = self._pass(nu, nv, self._mean, self._stdev, not self.locked)
        if found is not None and found[1] and self.locked:
            again = self._pass(nu, nv, found[0][0], self._stdev, False)
            if again is not None:
                found = again
        if found is None and self.locked:
            self._bootstrap()
            found = self._pass(nu, nv, self._mean, self._stdev, True)
        self._hits.append(found is not None)
        if found is None:
            self._bootstrap()
            return None
        (new_mean, new_std, n), _ = found
        self._mean, self._stdev = new_mean, new_std
        self.locked = True
        self.cluster = Cluster(_four(new_mean), _four(new_std), n)
        return self.cluster

    def _pass(self, nu: Float32Array, nv: Float32Array, mean: FloatArray, stdev: FloatArray,
              acquiring: bool) -> tuple[tuple[FloatArray, FloatArray, int], bool] | None:
        """Members under (mean, stdev): their new statistics and whether they touch the
        window's edge inside the image; None with too few. Acquiring (the window is the
        whole image), only the largest connected blob of members counts: an object is one
        blob, noise is pixels scattered over the frame."""
        c, g = self.config, self.geometry
        hx = max(c.xy_threshold * stdev[0], self._min_window)
        hy = max(c.xy_threshold * stdev[1], self._min_window)
        c0, c1 = max(0, int(mean[0] - hx)), min(g.width, int(math.ceil(mean[0] + hx)) + 1)
        r0, r1 = max(0, int(mean[1] - hy)), min(g.height, int(math.ceil(mean[1] + hy)) + 1)
        if c0 >= c1 or r0 >= r1:
            return None
        wnu, wnv = nu[r0:r1, c0:c1], nv[r0:r1, c0:c1]
        member = ((np.abs(wnu - mean[2]) <= c.colour_threshold * stdev[2])
                  & (np.abs(wnv - mean[3]) <= c.colour_threshold * stdev[3]))
        if acquiring and c.compact:
            member = largest_blob(member)
        rows, cols = np.nonzero(member)
        n = len(rows)
        if n < self._min_pixels:
            return None
        xs = cols.astype(np.float64) + c0
        ys = rows.astype(np.float64) + r0
        pnu = wnu[rows, cols].astype(np.float64)
        pnv = wnv[rows, cols].astype(np.float64)
        model = self.model
        assert model is not None
        new_mean = np.array([xs.mean(), ys.mean(),
                             model.nu.clamp_mean(float(pnu.mean())),
                             model.nv.clamp_mean(float(pnv.mean()))])
        new_std = np.array([max(float(xs.std()), 1.0), max(float(ys.std()), 1.0),
                            model.nu.clamp_stdev(float(pnu.std())),
                            model.nv.clamp_stdev(float(pnv.std()))])
        edge = ((cols.min() == 0 and c0 > 0) or (cols.max() == c1 - c0 - 1 and c1 < g.width)
                or (rows.min() == 0 and r0 > 0) or (rows.max() == r1 - r0 - 1 and r1 < g.height))
        return (new_mean, new_std, n), bool(edge)

    @property
    def near(self) -> bool:
        cl = self.cluster
        if cl is None or not self.seen:
            return False
        g = self.geometry
        centred = abs(cl.mean[0] - g.cx) <= self.config.centre_tolerance * g.width
        return centred and cl.mean[1] >= self.near_row


def largest_blob(member: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_]:
    """The largest 8-connected blob of ``member`` (all False when there is none)."""
    if not member.any():
        return member
    count, labels, stats, _ = cv2.connectedComponentsWithStats(
        member.astype(np.uint8), connectivity=8)
    if count <= 1:
        return member
    best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    blob: npt.NDArray[np.bool_] = labels == best
    return blob


class TrackerPool:
    """N colour trackers in a pool; roles bound to them; the Table 7-2 percepts."""

    def __init__(self, geometry: CameraGeometry, colours: Pool[ColourModel], count: int = 4,
                 config: TrackerConfig | None = None, registry: PoolRegistry | None = None
                 ) -> None:
        self.geometry = geometry
        self.colours = colours
        self.trackers = [ColourTracker(geometry, config) for _ in range(count)]
        self.pool: Pool[ColourTracker] = Pool("tracker-pool", self.trackers, registry)
        self._tables = tables()
        self._assigned: dict[int, ColourModel | None] = {}
        self.config = config or TrackerConfig()
        self.floor = Y_MIN  # the chroma noise floor (``_noise``), as last measured
        self._tolerance = tolerance_for(colours.items, self.config.colour_threshold)

    # -- binding ----------------------------------------------------------------------------
    def track(self, r: RoleLike) -> ColourTracker:
        """Give role ``r`` a tracker on the colour bound to it in the colour pool."""
        model = self.colours.lookup(r)
        if model is None:
            raise KeyError(f"role {r!r} is not bound to a colour in {self.colours.name!r}")
        current = self.pool.lookup(r)
        if current is not None and current.model == model:
            return current
        slot = self.pool.allocate_slot(roleset(r))
        tracker = self.pool.item(slot)
        tracker.assign(model)
        return tracker

    def untrack(self, r: RoleLike) -> None:
        tracker = self.pool.lookup(r)
        self.pool.unbind(roleset(r))
        if tracker is not None and not self.pool.roles_of_slot(self.pool.slot_of(tracker)):
            tracker.release()

    def tracking(self, r: RoleLike) -> bool:
        return bool(self.pool.slots_of(r))

    def calibrate(self, nuv_tables: NuvTables) -> None:
        """Convert frames through ``nuv_tables`` from now on (a camera's colour calibration,
        ``_calibrate``): the colour models stay as configured, the frames are corrected."""
        self._tables = nuv_tables

    # -- running ----------------------------------------------------------------------------
    def update(self, image: U8Array) -> None:
        """One cycle of every bound tracker on an RGB frame."""
        busy = [t for t in self.trackers if t.model is not None]
        if not busy:
            return
        nu, nv, idx = self._tables.convert(image)
        if self.config.noise_floor:
            y = self._tables.y[idx]
            # A frame with few dark pixels says little about the noise: the floor falls by
            # at most a tenth a frame, so it does not forget what the frame before measured.
            self.floor = max(noise_floor(y, nu, nv, self._tolerance), 0.9 * self.floor)
            nu, nv = trusted(y, nu, nv, self.floor)
        for tracker in busy:
            tracker.update(nu, nv)

    # -- percepts (Table 7-2) ---------------------------------------------------------------
    def see_object(self) -> Predicate:
        return self.pool.predicate([t.seen for t in self.trackers])

    def near_object(self) -> Predicate:
        return self.pool.predicate([t.near for t in self.trackers])

    def bottom_row(self, r: RoleLike) -> float | None:
        """The image row where role ``r``'s object ends below (its cluster's mean row plus two
        standard deviations, a disc's lowest row), where it stands on the floor; None when
        not seen."""
        tracker = self.pool.lookup(r)
        if tracker is None or tracker.cluster is None or not tracker.seen:
            return None
        return tracker.cluster.mean[1] + 2.0 * tracker.cluster.stdev[1]

    def x_coords(self) -> tuple[int, ...]:
        return self._coords(0)

    def y_coords(self) -> tuple[int, ...]:
        return self._coords(1)

    def _coords(self, axis: int) -> tuple[int, ...]:
        values = [round(t.cluster.mean[axis]) if t.cluster is not None else -1
                  for t in self.trackers]
        out = self.pool.function([float(v) for v in values], -1.0)
        assert len(out) == ROLE_COUNT
        return tuple(int(v) for v in out)


SIGHTING_HOLD_S = 1.0  # a colour unseen for less than this is the same sighting (flicker)


class Sightings:
    """What the trackers report, as transitions only (so a record of them stays small): a
    colour's sighting *begins* when a tracker on it first has a cluster, with the estimate
    of where it is (bearing from the cluster's column, range from the floor under its lowest
    row), and *ends* once no tracker on it has had one for ``hold_s`` seconds."""

    def __init__(self, hold_s: float = SIGHTING_HOLD_S) -> None:
        self.hold_s = hold_s
        self._last: dict[str, float] = {}  # colour -> when a tracker last had it

    def update(self, now: float, pool: TrackerPool) -> list[dict[str, object]]:
        """This cycle's transitions: ``{"state": "begins", "colour", "bearing", "range_m"}``
        (radians counter-clockwise from straight ahead; metres, None above the horizon) or
        ``{"state": "ends", "colour"}``."""
        seen: dict[str, Cluster] = {}
        for tracker in pool.trackers:
            if tracker.model is not None and tracker.cluster is not None and tracker.seen:
                seen.setdefault(tracker.model.name, tracker.cluster)
        out: list[dict[str, object]] = []
        for colour, cluster in seen.items():
            if colour not in self._last:
                out.append({"state": "begins", "colour": colour,
                            **_estimate(pool.geometry, cluster)})
            self._last[colour] = now
        for colour, last in list(self._last.items()):
            if colour not in seen and now - last > self.hold_s:
                del self._last[colour]
                out.append({"state": "ends", "colour": colour})
        return out


def _estimate(g: CameraGeometry, cluster: Cluster) -> dict[str, object]:
    column = cluster.mean[0]
    x, y = g.floor_point(cluster.mean[1] + 2.0 * cluster.stdev[1] + 0.5, column)
    reach = float(np.hypot(x, y))
    return {"bearing": round(g.bearing_of_column(column), 3),
            "range_m": round(reach, 2) if np.isfinite(reach) else None}
