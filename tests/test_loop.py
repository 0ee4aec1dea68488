"""The testbed loop's order is held by the services' declarations: the testbed's own order
passes ``check_order`` (and is the one ``docs/design.md`` gives), and an order that would let
a robot wake to a half-made world, or a service read what is not yet written, is refused."""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import pytest

from hil.run.loop import LoopOrderError, Pacer, Service, check_order
from hil.run.scenario import task_scenario
from hil.run.testbed import RunConfig, Testbed
from hil.world.sensors import CameraConfig
from hil.world.shipped import DEFAULT_WORLD, shipped

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def wired(tmp_path_factory: pytest.TempPathFactory) -> Iterator[list[Service]]:
    """The services of a started lockstep testbed with cameras, a judge and a record."""
    config = RunConfig.from_scenario(
        task_scenario("find green", shipped(DEFAULT_WORLD), robots=1, duration=0.5),
        camera=CameraConfig(64, 48), runs_root=tmp_path_factory.mktemp("runs"),
        render_workers=0)
    config.console = False
    with Testbed(config) as tb:
        tb.start()
        assert tb.pipeline is not None
        yield list(tb.pipeline.services)


def _names(services: list[Service]) -> list[str]:
    return [s.name for s in services]


def _moved(services: list[Service], name: str, before: str) -> list[Service]:
    moving = next(s for s in services if s.name == name)
    rest = [s for s in services if s is not moving]
    at = _names(rest).index(before)
    return [*rest[:at], moving, *rest[at:]]


def test_the_testbeds_order_passes_and_is_the_documented_one(wired: list[Service]) -> None:
    check_order(wired)
    doc = (REPO / "docs" / "design.md").read_text()
    section = doc.split("## The testbed loop", 1)[1]
    documented = re.findall(r"`([a-z-]+)`", section.split("\n\n")[2])
    assert _names(wired) == [n for n in documented if n != "viewer"]  # no live view here
    assert documented[-1] == "viewer"


@pytest.mark.parametrize(("name", "before", "says"), [
    ("wake", "serial-deliver", "wake reads serial before serial-deliver writes it"),
    ("record", "physics", "record reads world before physics writes it"),
    ("bases", "serial-settle", "bases reads serial.in before serial-settle writes it"),
    ("referee", "faults", "referee reads faults before faults writes it"),
])
def test_a_read_before_its_write_is_refused(wired: list[Service], name: str, before: str,
                                            says: str) -> None:
    with pytest.raises(LoopOrderError, match=re.escape(says)):
        check_order(_moved(wired, name, before))


def test_nothing_a_robot_reads_is_written_after_it_wakes(wired: list[Service]) -> None:
    publish = _moved(wired, "camera-publish", "camera-draw")  # frames after the wake
    with pytest.raises(LoopOrderError, match="camera-publish writes frames after the robots "
                                             "are woken"):
        check_order(publish)


def test_a_lagged_read_is_the_last_steps_and_passes(wired: list[Service]) -> None:
    """camera-publish reads the frames camera-draw makes after the wake: declared lagged."""
    publish = next(s for s in wired if s.name == "camera-publish")
    assert "renders" in publish.reads and "renders" in publish.lagged
    check_order(wired)


def test_the_pacer_holds_a_paced_run_to_the_wall_clock() -> None:
    pacer = Pacer(speed=2.0)
    pacer.restart(10.0)
    assert 0.4 < pacer.lag(11.0) <= 0.5  # one sim second at x2 is half a wall second
    assert Pacer(None).lag(1e9) == 0.0  # as fast as the clock allows
