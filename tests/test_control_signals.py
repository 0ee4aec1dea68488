"""Signal networks: dependency order, unit delays on cycles, rule networks inside."""

from __future__ import annotations

import pytest

from hivemind.control import Network, NetworkError, RisingEdge
from hivemind.roles import load_rules, roleset


def test_signals_are_evaluated_after_their_inputs_whatever_the_creation_order() -> None:
    net = Network()
    log: list[str] = []
    x = net.forward("x", 0)
    doubled = net.fn("doubled", lambda v: log.append("doubled") or v * 2, x)
    src = net.source("src", lambda: log.append("src") or 21)
    net.define(x, src)
    net.step(0.0)
    assert doubled.value == 42
    assert log == ["src", "doubled"]
    assert net.delayed == []


def test_a_cycle_is_cut_by_a_unit_delay() -> None:
    net = Network()
    count_prev = net.forward("count_prev", 0)
    count = net.fn("count", lambda p: p + 1, count_prev)
    net.define(count_prev, count)
    values = []
    for t in range(4):
        net.step(float(t))
        values.append(count.value)
    assert values == [1, 2, 3, 4]
    assert net.delayed == [("count", "count_prev")]  # count reads last cycle's value
    net.reset()
    assert count.value is None and count_prev.value == 0


def test_transducers_see_the_step_time() -> None:
    net = Network()
    flag = {"v": False}
    src = net.source("src", lambda: flag["v"], initial=False)
    edge = net.transduce("edge", RisingEdge(), src, initial=False)
    out = []
    for v in (False, True, True, False, True):
        flag["v"] = v
        net.step(0.0)
        out.append(edge())
    assert out == [False, True, False, False, True]


def test_rule_networks_run_inside_the_signal_network() -> None:
    rules = load_rules("action goto/1.\ncan_grab(X) :- see(X), near(X).\ngoto(X) :- can_grab(X).")
    net = Network()
    world = {"see": 0, "near": 0}
    see = net.source("see", lambda: world["see"], 0)
    near = net.source("near", lambda: world["near"], 0)
    out = net.rules("rules", rules, {"see": see, "near": near})
    world.update(see=roleset("patient", "object"), near=roleset("patient"))
    net.step(0.0)
    assert out["can_grab"].value == roleset("patient")
    assert out["goto(_)"].value == roleset("patient")
    with pytest.raises(NetworkError):
        net.rules("bad", rules, {"smell": see})


def test_network_errors() -> None:
    net = Network()
    net.constant("k", 1)
    with pytest.raises(NetworkError):
        net.constant("k", 2)
    f = net.forward("f", 0)
    with pytest.raises(NetworkError, match="never defined"):
        net.step(0.0)
    net.define(f, net["k"])
    with pytest.raises(NetworkError, match="already defined"):
        net.define(f, net["k"])
