"""The camera and its framegrabber: what a robot's CCD board camera makes of the ideal frame.

Theory of operation. The renderer's frame is taken as what a perfect camera would send at
the building's usual light, gamma-encoded. ``expose`` undoes the gamma (a 256-entry table)
to get the light on the sensor, then, in the order the light meets them:

1. *the scene's light* (``hil.reality.light``): the light on what each pixel sees;
2. *the lens*: radial distortion (``cv2.remap`` with a map made once a frame size) that
   keeps the diagonal field and bends the rest, and vignetting, a cos^4 fall-off scaled
   to lose ``vignetting`` of the light in the corners;
3. *the robot's colour response*: per-channel gains and a white balance error, drawn once
   a robot from the run's seed (``response``), and, after the gamma, the composite video's
   chroma: a phase (hue) error and a chroma gain (saturation), the NTSC decoder's share;
4. *the exposure*: a total sensitivity ``e`` (1 = what the camera settles to in the usual
   light) is split as the camera does it: the shutter opens up to ``shutter_ms``, then the
   AGC adds gain (``corridor_gain_db`` in the usual light) up to ``agc_max_db``. The
   auto-exposure meters the frame it just exposed (mean luminance against mid grey) and
   corrects ``exposure_speed`` of the error (in stops) for the next frame: its lag. That
   state, one number a robot, travels in the render request (``CameraCue``) and comes
   back with the frame, so a replica in a render worker exposes exactly as the testbed
   would, whichever process draws;
5. *motion blur*: the image moves across the sensor at the robot's yaw rate times the
   focal length in pixels while the shutter is open: a horizontal box of that length;
6. *the sensor's noise* (EMVA 1288's linear model): read noise and shot noise (variance
   proportional to the signal), both amplified by the AGC's gain; the well clips at white;
7. gamma encoding, the chroma's hue and gain, each robot's black offsets, 8 bits;
8. *the framegrabber's compression*: JPEG at ``jpeg_quality`` (``compress``).

Noise is drawn with ``draw(seed, "camera.noise", robot, frame)``, so a frame's noise does
not depend on which process draws it or what was drawn before. Dropped frames happen where
frames are handed to the robots (``FrameDrops``). ``frame_statistics`` measures what a
preset does to frames, for the benches and ``docs/realism.md``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from hil.reality.spec import CameraRealism, draw

Image = npt.NDArray[np.uint8]
FloatArray = npt.NDArray[np.float32]

GAMMA = 2.2  # video's transfer (ITU-R BT.709's 0.45 encoding exponent)
MID_GREY = 0.18 ** (1 / GAMMA)  # what an averaging auto-exposure aims the frame's mean at
SHORTEST_SHUTTER_S = 1e-5  # 1/100,000 s to 1/60 s: the CCD board cameras' electronic
LONGEST_SHUTTER_S = 1 / 60  # shutter (NTSC: one field)
LUMA = np.array([0.299, 0.587, 0.114], dtype=np.float32)  # ITU-R BT.601
_LINEAR = (255.0 * (np.arange(256, dtype=np.float64) / 255.0) ** GAMMA).astype(np.float32)
NOISE_BANK = 2 ** 21
_ENCODE_STEPS = 4096  # the encoding table runs over the root of the level: fine in the darks
_ENCODE = (255.0 * (np.arange(_ENCODE_STEPS + 1) / _ENCODE_STEPS) ** (2 / GAMMA)
           ).astype(np.float32)


@dataclass(frozen=True)
class CameraCue:
    """What a frame's exposure needs besides the scene, carried to whoever draws it: the
    frame's number (its noise), its time (flicker), the robot's yaw rate (rad/s, blur) and
    the auto-exposure's sensitivity set by the frame before."""

    frame: int
    time: float
    yaw_rate: float
    exposure: float = 1.0


_RGB_TO_YUV = np.array([[0.299, 0.587, 0.114], [-0.14713, -0.28886, 0.436],
                        [0.615, -0.51499, -0.10001]])  # ITU-R BT.601, as NTSC carries it


@dataclass(frozen=True)
class Response:
    """One robot's colour response: linear per-channel gains, black offsets in levels, and
    the chroma's phase error (rad) and gain."""

    gains: tuple[float, float, float]
    offsets: tuple[float, float, float]
    hue: float = 0.0
    saturation: float = 1.0

    @functools.cached_property
    def _chroma(self) -> FloatArray | None:
        return self.chroma_matrix()

    def chroma(self) -> FloatArray | None:
        """``chroma_matrix``, worked out once a response (every frame asks for it)."""
        return self._chroma

    def chroma_matrix(self) -> FloatArray | None:
        """The 3x3 matrix that turns encoded RGB through the chroma's error (None: none)."""
        if self.hue == 0.0 and self.saturation == 1.0:
            return None
        c, s = math.cos(self.hue) * self.saturation, math.sin(self.hue) * self.saturation
        turn = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
        matrix: FloatArray = (np.linalg.inv(_RGB_TO_YUV) @ turn @ _RGB_TO_YUV).astype(np.float32)
        return matrix


@functools.lru_cache(maxsize=256)
def response(seed: int, robot_id: int, cam: CameraRealism) -> Response:
    """A robot's colour response, drawn once from the run's seed (and kept: every frame of
    the robot's asks for it)."""
    rng = draw(seed, "camera.response", robot_id)
    g = 1.0 + cam.gain_spread * rng.standard_normal(3)
    wb = cam.white_balance_spread * rng.standard_normal()
    g *= np.exp([wb, 0.0, -wb])
    o = cam.offset_spread * rng.standard_normal(3)
    hue = math.radians(cam.hue_spread) * float(rng.standard_normal())
    saturation = max(0.0, 1.0 + cam.saturation_spread * float(rng.standard_normal()))
    return Response((float(g[0]), float(g[1]), float(g[2])),
                    (float(o[0]), float(o[1]), float(o[2])), hue, saturation)


@dataclass(frozen=True)
class Optics:
    """A lens's maps for one frame size: the remap (None: no distortion), the vignette
    (None: none) and the focal length in pixels."""

    map_x: FloatArray | None
    map_y: FloatArray | None
    vignette: FloatArray | None
    focal_px: float

    @functools.cached_property
    def vignette3(self) -> FloatArray | None:
        """The vignette once for each channel, (height, width, 3): a product of two arrays
        of one shape is a tenth of the cost of numpy's broadcast over the channels."""
        if self.vignette is None:
            return None
        return np.ascontiguousarray(np.repeat(self.vignette[:, :, None], 3, axis=2))


@functools.lru_cache(maxsize=16)
def optics(width: int, height: int, hfov_deg: float, distortion: float,
           vignetting: float) -> Optics:
    """The lens's maps, made once a frame size and setting."""
    focal = (width / 2) / math.tan(math.radians(hfov_deg) / 2)
    ys, xs = np.mgrid[0:height, 0:width].astype(np.float32)
    dx, dy = xs - (width - 1) / 2, ys - (height - 1) / 2
    corner = math.hypot(width / 2, height / 2)
    r2 = (dx * dx + dy * dy) / (corner * corner)
    maps: tuple[FloatArray | None, FloatArray | None] = (None, None)
    if distortion != 0.0:  # a pixel at radius r shows the scene at r (1 + k r^2) / (1 + k)
        scale = (1 + distortion * r2) / (1 + distortion)
        maps = ((dx * scale + (width - 1) / 2).astype(np.float32),
                (dy * scale + (height - 1) / 2).astype(np.float32))
    vignette = None
    if vignetting > 0.0:
        cos4 = np.cos(np.arctan(np.sqrt(dx * dx + dy * dy) / focal)) ** 4
        cos4_corner = math.cos(math.atan(corner / focal)) ** 4
        vignette = (1.0 - vignetting * (1.0 - cos4) / (1.0 - cos4_corner)).astype(np.float32)
    return Optics(maps[0], maps[1], vignette, focal)


def split_exposure(e: float, cam: CameraRealism) -> tuple[float, float]:
    """Sensitivity ``e`` (1 in the usual light) as the camera makes it: (shutter s, AGC gain).
    The shutter is open its longest, and the gain what the usual light needs, at e = 1."""
    total = e * 10 ** (cam.corridor_gain_db / 20)  # in units of the full shutter at 0 dB
    longest = cam.shutter_ms / 1000.0
    if total >= 1.0:
        return longest, total
    return longest * total, 1.0


def exposure_range(cam: CameraRealism) -> tuple[float, float]:
    """The sensitivities the auto-exposure can reach: the shortest shutter to the most gain."""
    g0 = 10 ** (cam.corridor_gain_db / 20)
    shortest = SHORTEST_SHUTTER_S / LONGEST_SHUTTER_S
    return shortest / g0, max(10 ** (cam.agc_max_db / 20), g0) / g0


def next_exposure(e: float, metered: float, cam: CameraRealism) -> float:
    """The auto-exposure's step: ``exposure_speed`` of the error in stops, within range."""
    if cam.exposure_speed == 0.0 or not math.isfinite(metered):
        return e  # nothing to meter by (a frame the renderer spoilt): the setting holds
    lo, hi = exposure_range(cam)
    step = (MID_GREY / max(metered, 1e-4)) ** (cam.exposure_speed * GAMMA)  # in ln e
    return float(min(max(e * step, lo), hi))


def expose(ideal: Image, cam: CameraRealism, robot: Response, cue: CameraCue, lens: Optics,
           seed: int, robot_id: int, light: FloatArray | None = None) -> tuple[Image, float]:
    """The frame robot ``robot_id``'s camera delivers for the ideal frame ``ideal``, and
    the sensitivity its auto-exposure sets for the next frame (the module docstring)."""
    # cv2's products (array by array of one shape, array by a scalar per channel) are
    # numpy's, rounding and all, at a fraction of the cost of a broadcast over channels.
    scene = np.asarray(cv2.LUT(ideal, _LINEAR), dtype=np.float32)  # light on the sensor
    if light is not None:
        cv2.multiply(scene, cv2.cvtColor(light, cv2.COLOR_GRAY2RGB), dst=scene)
    if lens.map_x is not None and lens.map_y is not None:
        scene = np.asarray(cv2.remap(scene, lens.map_x, lens.map_y, cv2.INTER_LINEAR,
                                     borderMode=cv2.BORDER_REFLECT), dtype=np.float32)
    if lens.vignette3 is not None:
        cv2.multiply(scene, lens.vignette3, dst=scene)
    cv2.multiply(scene, _scalar(np.asarray(robot.gains, dtype=np.float32)
                                * np.float32(cue.exposure)), dst=scene)
    shutter, gain = split_exposure(cue.exposure, cam)
    scene = motion_blur(scene, abs(cue.yaw_rate) * shutter * lens.focal_px)
    metered = float(np.minimum(scene[::4, ::4], 255.0).mean(axis=(0, 1)) @ LUMA / 255.0
                    ) ** (1 / GAMMA)
    signal = sensor_noise(scene, cam, gain, seed, draw(seed, "camera.noise", robot_id,
                                                       cue.frame))
    # The well is full at white. fmax/fmin, not clip: a pixel the renderer spoilt (NaN)
    # comes out black rather than as an index off the encoding table.
    np.fmin(np.fmax(signal, 0.0, out=signal), 255.0, out=signal)
    signal *= np.float32(_ENCODE_STEPS ** 2 / 255.0)
    np.sqrt(signal, out=signal)
    signal += np.float32(0.5)
    out: FloatArray = _ENCODE.take(signal.astype(np.intp))  # take: 70 us, indexing 98
    chroma = robot.chroma()
    if chroma is not None:
        out = np.asarray(cv2.transform(out, chroma), dtype=np.float32)
    cv2.add(out, _scalar(np.asarray(robot.offsets, dtype=np.float32)), dst=out)
    out += np.float32(0.5)
    frame = np.clip(out, 0, 255, out=out).astype(np.uint8)
    return compress(frame, cam.jpeg_quality), next_exposure(cue.exposure, metered, cam)


def _scalar(per_channel: FloatArray) -> tuple[float, float, float, float]:
    """Three float32 channel values as cv2's scalar (exact: a float32 is a double)."""
    return (float(per_channel[0]), float(per_channel[1]), float(per_channel[2]), 0.0)


def motion_blur(scene: FloatArray, length_px: float) -> FloatArray:
    """The image smeared ``length_px`` pixels sideways (a turning robot's exposure)."""
    taps = int(round(length_px))
    if taps < 2:
        return scene
    return np.asarray(cv2.blur(scene, (taps, 1), borderType=cv2.BORDER_REFLECT),
                      dtype=np.float32)


def sensor_noise(signal: FloatArray, cam: CameraRealism, gain: float, seed: int,
                 rng: np.random.Generator) -> FloatArray:
    """Read and shot noise (levels, linear): variance (gain read)^2 + gain shot^2 signal,
    ``signal`` being the output level after the gain (EMVA 1288's linear camera model).
    The unit normals are a window of the run's bank (``noise_bank``) at an offset ``rng``
    draws: a frame's own draw, at a fraction of the cost of drawing every pixel anew."""
    if cam.read_noise == 0.0 and cam.shot_noise == 0.0:
        return signal
    var = signal * np.float32(gain * cam.shot_noise ** 2)  # the signal is never below 0
    var += np.float32((gain * cam.read_noise) ** 2)
    bank = noise_bank(seed)
    start = int(rng.integers(0, bank.size - signal.size))
    noise: FloatArray = np.sqrt(var)
    noise *= bank[start:start + signal.size].reshape(signal.shape)
    noise += signal
    return noise


@functools.lru_cache(maxsize=4)
def noise_bank(seed: int) -> FloatArray:
    """A run's unit normals, 2^21 of them (8 MB): a frame's noise is a window of it. Windows
    of two frames that overlap are shifted copies: no pixel's noise repeats in time."""
    return draw(seed, "camera.noise.bank").standard_normal(NOISE_BANK, dtype=np.float32)


def compress(frame: Image, quality: int) -> Image:
    """The framegrabber's JPEG at ``quality`` (0: none), decoded again (RGB in, RGB out)."""
    if quality == 0:
        return frame
    ok, data = cv2.imencode(".jpg", cv2.cvtColor(frame, cv2.COLOR_RGB2BGR),
                            [cv2.IMWRITE_JPEG_QUALITY, quality])
    decoded = cv2.imdecode(data, cv2.IMREAD_COLOR) if ok else None
    if decoded is None:
        raise RuntimeError("JPEG encoding failed")
    return np.asarray(cv2.cvtColor(decoded, cv2.COLOR_BGR2RGB), dtype=np.uint8)


class FrameDrops:
    """Frames lost between the framegrabber and the robot: a lost frame leaves the robot
    with the one before (the driver hands out its last buffer). Seeded per robot and frame
    (``draw(seed, "camera.drops", robot, frame)``)."""

    def __init__(self, seed: int, rate: float) -> None:
        self.seed = seed
        self.rate = rate
        self._last: dict[int, Image] = {}
        self.dropped = 0

    def deliver(self, robot_id: int, frame: int, image: Image) -> Image:
        """The frame the robot gets for ``image`` (exposed as frame number ``frame``)."""
        if self.rate == 0.0:
            return image
        last = self._last.get(robot_id)
        if last is not None and draw(self.seed, "camera.drops", robot_id, frame).random() \
                < self.rate:
            self.dropped += 1
            return last
        self._last[robot_id] = image
        return image


@dataclass(frozen=True)
class FrameStatistics:
    """What a preset does to frames: per-channel temporal noise (s.d. in levels, mean over
    the robots) of a flat patch, and the spread (s.d. across robots) of each channel's mean
    there, relative to the robots' mean (the colour response's spread)."""

    noise: tuple[float, float, float]
    response_spread: tuple[float, float, float]
    robots: int
    frames: int


def frame_statistics(frames: dict[int, list[Image]],
                     patch: tuple[slice, slice] | None = None) -> FrameStatistics:
    """Frames of one view (the same pose) from several robots, several frames each:
    ``frames[robot] = [frame, ...]``; ``patch`` (rows, cols) a flat region of the view
    (default: the middle ninth of the frame)."""
    if not frames or any(len(f) < 2 for f in frames.values()):
        raise ValueError("frame_statistics needs two or more frames from each robot")
    first = next(iter(frames.values()))[0]
    h, w = first.shape[:2]
    rows, cols = patch or (slice(h // 3, 2 * h // 3), slice(w // 3, 2 * w // 3))
    noise, means = [], []
    for stack in frames.values():
        cube = np.stack([f[rows, cols].astype(np.float64) for f in stack])  # (n, h, w, 3)
        noise.append(cube.std(axis=0, ddof=1).mean(axis=(0, 1)))
        means.append(cube.mean(axis=(0, 1, 2)))
    m = np.array(means)
    spread = m.std(axis=0, ddof=1) / m.mean(axis=0) if len(m) > 1 else np.zeros(3)
    n = np.mean(noise, axis=0)
    return FrameStatistics((float(n[0]), float(n[1]), float(n[2])),
                           (float(spread[0]), float(spread[1]), float(spread[2])),
                           len(frames), min(len(f) for f in frames.values()))
