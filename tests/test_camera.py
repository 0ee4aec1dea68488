"""Camera devices: frames over shared memory and over MJPEG/HTTP, compared frame for frame."""

from __future__ import annotations

import contextlib
import os
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from hil.devices.camera_stream import FramePublisher, MjpegServer
from hil.world.pybullet_world import World
from hil.world.sensors import CameraConfig
from hivemind.drivers.camera import ShmCamera, open_camera
from hivemind.drivers.clock import ManualClock
from hivemind.worldfile import load_world

WORLD = Path(__file__).resolve().parent.parent / "worlds" / "nu-3west.toml"


def shm_name(tag: str) -> str:
    return f"hil-test-{tag}-{os.getpid()}"


def test_shm_camera_reads_each_published_frame() -> None:
    publisher = FramePublisher(shm_name("cam"), 8, 6)
    camera = open_camera(publisher.url)
    try:
        assert camera.latest() is None
        for k in range(1, 5):
            image = np.full((6, 8, 3), k * 40, dtype=np.uint8)
            image[0, 0] = (k, 2 * k, 3 * k)
            publisher.publish(image, t=0.1 * k)
            frame = camera.latest()
            assert frame is not None
            assert frame.seq == k and frame.t == pytest.approx(0.1 * k)
            assert np.array_equal(frame.image, image)
        assert camera.latest().seq == 4  # type: ignore[union-attr]  # nothing new: same frame
    finally:
        camera.close()
        publisher.close()


def test_publisher_rejects_a_frame_of_the_wrong_size() -> None:
    publisher = FramePublisher(shm_name("bad"), 8, 6)
    try:
        with pytest.raises(ValueError, match="does not fit"):
            publisher.publish(np.zeros((5, 8, 3), np.uint8), 0.0)
    finally:
        publisher.close()


def test_not_a_camera_segment() -> None:
    from hivemind.drivers.shm import create_segment, destroy_segment

    segment = create_segment(shm_name("junk"), 128)
    try:
        with pytest.raises(ValueError, match="not a HIVEMind camera segment"):
            ShmCamera(segment.name)
    finally:
        destroy_segment(segment)


def test_unknown_camera_url_lists_the_forms() -> None:
    with pytest.raises(ValueError, match=r"accepted forms: v4l2:N, http://.*shm://NAME"):
        open_camera("rtsp://cam")


class Republisher:
    """Keeps a stream flowing while cv2/FFmpeg probes it on open (it wants a few frames)."""

    def __init__(self, publisher: FramePublisher, image: np.ndarray) -> None:
        self.publisher, self.image = publisher, image
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self.stop.wait(0.05):
            self.publisher.publish(self.image, 0.0)

    def close(self) -> None:
        self.stop.set()
        self.thread.join()


def test_http_mjpeg_matches_shm_frame_for_frame() -> None:
    """Rendered frames of a moving robot, read through both devices, agree."""
    cfg = CameraConfig(width=160, height=120)
    with contextlib.ExitStack() as stack:
        world = stack.enter_context(World(load_world(WORLD), 1, camera=cfg))
        publisher = FramePublisher(shm_name("http"), cfg.width, cfg.height)
        stack.callback(publisher.close)
        shm = open_camera(publisher.url)
        stack.callback(shm.close)
        server = MjpegServer({1: publisher})
        flowing = Republisher(publisher, world.render_camera(1))
        try:
            http = open_camera(server.url(1), ManualClock())
        finally:
            flowing.close()
        stack.callback(http.close)
        stack.callback(server.close)  # first: it ends the stream, so the grabber's read returns
        world.robot(1).set_velocity_targets(0.0, 1.0)  # turn: every frame differs
        deadline = time.monotonic() + 60  # hang guard
        compared = 0
        for _ in range(8):
            world.step_for(0.1)
            publisher.publish(world.render_camera(1), world.time)
            via_shm = shm.latest()
            assert via_shm is not None and via_shm.t == pytest.approx(world.time)
            # FFmpeg may still hand over frames queued before this one: the newest frame
            # must arrive and match the shm frame up to JPEG's error.
            while True:
                via_http = http.latest()
                if via_http is not None:
                    error = np.abs(via_http.image.astype(int)
                                   - via_shm.image.astype(int)).mean()
                    if error < 6.0:
                        break
                assert time.monotonic() < deadline, f"frame {via_shm.seq} never came over HTTP"
                time.sleep(0.005)
            compared += 1
        assert compared == 8
