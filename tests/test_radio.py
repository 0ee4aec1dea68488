"""The radio medium: loss models, latency, range, faults, counters, records, the UDP relay."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from hil.devices.radio import DatagramRecord, LinkSpec, RadioMedium, RadioRelay
from hil.devices.radio_models import GilbertElliott, IidLoss, closed_form_all_informed
from hivemind.drivers.clock import ManualClock
from hivemind.drivers.net import open_transport
from hivemind.peer.wire import build

WAIT = 2.0


def frame(sender: int, seq: int = 0) -> bytes:
    (d,) = build(b"\x00\x00", sender=sender, incarnation=1, sequence=seq, schema_id=0)
    return d


def delivered_to(m: RadioMedium, now: float, sender: int, receivers: list[int]) -> set[int]:
    return {d.receiver for d in m.transmit(now, sender, receivers, b"x" * 10)}


def binomial_ok(k: int, n: int, p: float, sigmas: float = 5.0) -> bool:
    return abs(k - n * p) <= sigmas * math.sqrt(n * p * (1 - p)) + 1


def test_iid_loss_rate() -> None:
    m = RadioMedium(seed=1, link=LinkSpec(IidLoss(0.3)))
    n = 20000
    got = sum(len(delivered_to(m, 0.0, 1, [2])) for _ in range(n))
    assert binomial_ok(got, n, 0.7)
    c = m.counters[(1, 2)]
    assert (c.sent, c.delivered, c.lost) == (n, got, n - got)


def test_gilbert_elliott_loss_rate_and_bursts() -> None:
    model = GilbertElliott.from_arrival(0.6, rho=0.8)
    assert model.arrival_probability() == pytest.approx(0.6)
    m = RadioMedium(seed=2, link=LinkSpec(model))
    outcomes = [bool(delivered_to(m, 0.0, 1, [2])) for _ in range(40000)]
    assert np.mean(outcomes) == pytest.approx(0.6, abs=0.03)
    runs, run = [], 0
    for ok in outcomes:
        if not ok:
            run += 1
        elif run:
            runs.append(run)
            run = 0
    assert np.mean(runs) == pytest.approx(model.mean_loss_burst(), rel=0.1)
    assert model.mean_loss_burst() > 1 / 0.6  # burstier than i.i.d.


def test_gilbert_with_rho_zero_is_iid() -> None:
    g = GilbertElliott.from_arrival(0.3, rho=0.0)
    for k in range(6):
        assert g.survival(k) == pytest.approx(IidLoss(0.7).survival(k))


@pytest.mark.parametrize("model", [IidLoss(0.5), GilbertElliott.from_arrival(0.5, 0.6)])
def test_vectorised_first_arrivals_match_survival(model: IidLoss | GilbertElliott) -> None:
    rng = np.random.default_rng(3)
    first = model.first_arrivals(rng, (20000,))
    for k in range(5):
        assert np.mean(first > k) == pytest.approx(model.survival(k), abs=0.015)


def test_closed_form_small_cases() -> None:
    # one receiver, i.i.d.: a geometric mean 1/p, std sqrt(1-p)/p
    mean, std = closed_form_all_informed(IidLoss(0.75), 1)
    assert mean == pytest.approx(4.0) and std == pytest.approx(math.sqrt(0.75) / 0.25)
    # two receivers, p = 1/2: E[max] = 2 + 2 - 4/3 = 8/3
    assert closed_form_all_informed(IidLoss(0.5), 2)[0] == pytest.approx(8 / 3)


def test_latency_and_jitter() -> None:
    m = RadioMedium(seed=4, link=LinkSpec(latency=0.02, jitter=0.01))
    times = [d.at for _ in range(500) for d in m.transmit(10.0, 1, [2, 3], b"x")]
    assert len(times) == 1000
    assert min(times) >= 10.02 and max(times) < 10.03
    assert np.std(times) > 0.002


def test_range_limit_from_positions() -> None:
    where = {1: (0.0, 0.0), 2: (30.0, 40.0), 3: (60.0, 80.0)}  # 1-2: 50 m, 1-3: 100 m
    m = RadioMedium(positions=lambda: where, range_m=60.0)
    assert delivered_to(m, 0.0, 1, [2, 3, 0]) == {2, 0}  # console 0 has no body: in range
    where[3] = (0.0, 59.0)  # the world moves robot 3 closer
    assert delivered_to(m, 1.0, 1, [2, 3]) == {2, 3}
    assert m.counters[(1, 3)].out_of_range == 1


def test_blackout_partition_and_heal() -> None:
    m = RadioMedium()
    team = [1, 2, 3, 4]
    m.blackout(2)
    assert delivered_to(m, 0.0, 1, team) == {3, 4}
    assert delivered_to(m, 0.0, 2, team) == set()
    m.restore(2)
    m.partition([1, 2], [3])  # 4 is in no group: the rest
    assert delivered_to(m, 0.0, 1, team) == {2}
    assert delivered_to(m, 0.0, 3, team) == set()
    assert delivered_to(m, 0.0, 4, team) == set()
    m.heal()
    assert delivered_to(m, 0.0, 4, team) == {1, 2, 3}
    assert m.counters[(2, 1)].blackout == 1 and m.counters[(1, 3)].partitioned == 1


def test_scripted_faults_as_data() -> None:
    m = RadioMedium(seed=5)
    m.schedule(5.0, {"do": "blackout", "robot": 3})
    m.schedule(8.0, {"do": "restore", "robot": 3})
    m.schedule(9.0, {"do": "loss", "p": 1.0})
    m.schedule(10.0, {"do": "loss", "p": 0.0, "src": 1, "dst": 2})
    m.schedule(11.0, {"do": "latency", "latency": 0.1, "src": 1, "dst": 2})
    assert m.next_scheduled() == 5.0
    assert delivered_to(m, 4.9, 1, [2, 3]) == {2, 3}
    assert delivered_to(m, 5.0, 1, [2, 3]) == {2}
    assert delivered_to(m, 8.5, 1, [2, 3]) == {2, 3}
    assert delivered_to(m, 9.5, 1, [2, 3]) == set()
    assert delivered_to(m, 10.5, 1, [2, 3]) == {2}
    (d,) = m.transmit(12.0, 1, [2], b"x")
    assert d.at == pytest.approx(12.1)
    with pytest.raises(ValueError, match="unknown radio fault"):
        m.schedule(1.0, {"do": "explode"})


def test_every_transmission_recorded() -> None:
    m = RadioMedium(seed=6, link=LinkSpec(IidLoss(0.5)))
    for t in range(50):
        got = delivered_to(m, float(t), 1, [2, 3, 4])
        assert m.records[-1] == DatagramRecord(float(t), 1, tuple(sorted(got)), 10)
    assert len(m.records) == 50
    total = m.totals()
    assert total.sent == 150 and total.delivered + total.lost == 150


def test_seeded_runs_repeat() -> None:
    def run(seed: int) -> list[tuple[int, ...]]:
        m = RadioMedium(seed=seed, link=LinkSpec(GilbertElliott.from_arrival(0.5), jitter=0.1))
        for t in range(100):
            m.transmit(float(t), 1, [2, 3], b"x")
        return [r.receivers for r in m.records]

    assert run(7) == run(7)
    assert run(7) != run(8)


def test_medium_rejects_bad_parameters() -> None:
    with pytest.raises(ValueError):
        IidLoss(1.5)
    with pytest.raises(ValueError):
        GilbertElliott.from_arrival(0.5, rho=1.0)
    with pytest.raises(ValueError):
        LinkSpec(latency=-1.0)


def test_relay_forwards_learns_stations_and_applies_faults() -> None:
    medium = RadioMedium(seed=9)
    with RadioRelay(medium) as relay:
        ends = [open_transport(relay.peer_url()) for _ in range(3)]
        try:
            for i, t in enumerate(ends):
                t.send(frame(i + 1))
            assert ends[0].recv(WAIT) == frame(2)
            assert ends[0].recv(WAIT) == frame(3)
            assert ends[1].recv(WAIT) == frame(3)
            assert set(relay.stations) == {1, 2, 3}
            medium.blackout(3)
            ends[0].send(frame(1, 1))
            assert ends[1].recv(WAIT) == frame(1, 1)
            ends[2].send(b"not a hivemind datagram")
            medium.restore(3)
            ends[0].send(frame(1, 2))
            assert ends[2].recv(WAIT) == frame(1, 2)  # frame(1, 1) never reached 3
            assert ends[1].recv(WAIT) == frame(1, 2)
            assert medium.counters[(1, 3)].blackout == 1
        finally:
            for t in ends:
                t.close()
    assert relay.stats.unidentified == 1
    assert [r.sender for r in medium.records] == [1, 2, 3, 1, 1]


def test_relay_serves_a_registered_station_before_it_transmits() -> None:
    with (
        RadioRelay() as relay,
        open_transport(relay.peer_url()) as quiet,
        open_transport(relay.peer_url()) as loud,
    ):
        relay.register(2, quiet.local_address)  # type: ignore[attr-defined]
        loud.send(frame(1))
        assert quiet.recv(WAIT) == frame(1)


def test_relay_holds_delayed_datagrams_on_its_clock() -> None:
    clock = ManualClock(0.0, auto_advance=False)
    medium = RadioMedium(link=LinkSpec(latency=5.0))
    with RadioRelay(medium, clock=clock) as relay:
        a, b = open_transport(relay.peer_url()), open_transport(relay.peer_url())
        try:
            b.send(frame(2))  # b is known
            a.send(frame(1))
            assert b.recv(0.2) is None  # five clock seconds have not passed
            clock.advance(5.0)
            assert b.recv(WAIT) == frame(1)
        finally:
            a.close()
            b.close()


def test_random_module_not_shared() -> None:
    """The medium's draws do not depend on (or disturb) the global random state."""
    random.seed(0)
    before = random.random()
    random.seed(0)
    m = RadioMedium(seed=1, link=LinkSpec(IidLoss(0.5)))
    m.transmit(0.0, 1, [2], b"x")
    assert random.random() == before
