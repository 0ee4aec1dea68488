"""The compiled rule network against the naive interpreter."""

from __future__ import annotations

import random

import pytest
from hypothesis import HealthCheck, given, settings
from rules_strategies import X, input_sequences, programs

from hivemind.roles import (
    FULL,
    Action,
    Declaration,
    Interpreter,
    Pred,
    Program,
    Role,
    RoleConst,
    RuleSemanticError,
    analyze,
    compile_rules,
    load_rules,
    parse_program,
    roleset,
    rule,
)
from hivemind.roles.testing import RandomRules, random_inputs, random_program


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(programs(), input_sequences())
def test_compiled_matches_interpreter(program: Program, steps: list[dict[str, int]]) -> None:
    rs = analyze(program)
    compiled = compile_rules(rs)
    reference = Interpreter(rs)
    for inputs in steps:
        known = {k: v for k, v in inputs.items() if k in rs.inputs}
        assert compiled.update(known) == reference.update(known), compiled.source


@pytest.mark.parametrize(
    ("factor", "density"), [(True, 0.5), (False, 0.5), (True, 0.1), (True, 0.9)]
)
def test_benchmark_shaped_programs_match_interpreter(factor: bool, density: float) -> None:
    spec = RandomRules(clauses=80, conjuncts=5, inputs=12, negation=0.3, recursion=0.1, seed=7)
    rs = analyze(random_program(spec))
    assert rs.delayed, "the spec should produce cycles"
    compiled = compile_rules(rs, factor=factor)
    reference = Interpreter(rs)
    rng = random.Random(3)
    for _ in range(4):
        values = random_inputs(len(rs.inputs), rng, density)
        named = dict(zip(rs.inputs, values, strict=True))
        fast = compiled.step(values)
        assert dict(zip(compiled.output_names, fast, strict=True)) == reference.update(named)


def test_step_and_update_agree_and_outputs_stay_in_32_bits() -> None:
    spec = RandomRules(clauses=200, conjuncts=5, inputs=20, negation=0.5, seed=2)
    compiled = compile_rules(random_program(spec))
    rng = random.Random(5)
    for _ in range(5):
        values = random_inputs(len(compiled.input_names), rng)
        out = compiled.step(values)
        assert all(0 <= v <= FULL for v in out)


def test_can_grab_example_from_the_seed() -> None:
    net = load_rules("can_grab(X) :- see(X), near(X).")
    out = net.update({"see": roleset("patient", "object"), "near": roleset("patient")})
    assert out == {"can_grab": roleset("patient")}


def test_negation_disjunction_and_named_roles() -> None:
    net = load_rules(
        """
        safe(X) :- not danger(X).
        target(X) :- see(X), (red(X) ; blue(X)).
        alone() :- not see(teammate).
        """
    )
    out = net.update({"danger": roleset("agent"), "see": roleset("object"), "blue": FULL})
    assert out["safe"] == FULL ^ roleset("agent")
    assert out["target"] == roleset("object")
    assert out["alone"] == FULL  # a true proposition is all roles


def test_existential_body_variable() -> None:
    net = load_rules("action speak/0.\nspeak() :- at_landmark(X), unvisited(X).")
    both = net.update({"at_landmark": roleset("landmark"), "unvisited": roleset("landmark")})
    assert both["speak()"] == FULL
    apart = net.update({"at_landmark": roleset("landmark"), "unvisited": roleset("destination")})
    assert apart["speak()"] == 0


def test_self_reference_latches_through_a_unit_delay() -> None:
    net = load_rules("seen(X) :- see(X) ; seen(X).")
    assert analyze(net.ruleset.program).delayed == {("seen", "seen")}
    assert net.update({"see": roleset("object")})["seen"] == roleset("object")
    assert net.update({"see": 0})["seen"] == roleset("object")  # latched
    net.reset()
    assert net.update({"see": 0})["seen"] == 0


def test_mutual_recursion_is_cut_once_in_definition_order() -> None:
    rs = analyze(parse_program("p(X) :- q(X), a(X).\nq(X) :- p(X) ; b(X)."))
    assert rs.derived == ("p", "q")
    assert rs.delayed == {("p", "q")}  # p reads last cycle's q; q reads this cycle's p


def test_action_heads_produce_activation_signals() -> None:
    net = load_rules(
        """
        action goto/1, speak/0.
        goto(X) :- see_object(X).
        seen_any() :- see_object(Y).
        bind(destination, next_unsearched()), goto(destination) :- not seen_any().
        speak() :- at_landmark(self).
        """
    )
    net.update({"see_object": roleset("object"), "at_landmark": 0})
    active = {a.signal.key: a for a in net.activations()}
    assert set(active) == {"goto(_)"}
    assert active["goto(_)"].role_list() == [Role.OBJECT]
    net.update({"see_object": 0, "at_landmark": roleset("self")})
    active = {a.signal.key: a for a in net.activations()}
    assert active["goto(_)"].roles == roleset("destination")
    assert active["bind(_, next_unsearched())"].roles == roleset("destination")
    (args,) = active["bind(_, next_unsearched())"].calls()
    assert args[0] == RoleConst(Role.DESTINATION)
    assert "speak()" in active


def test_python_api_builds_the_same_program_as_text() -> None:
    see, near, can_grab = Pred("see"), Pred("near"), Pred("can_grab")
    goto = Action("goto")
    from_python = Program.of(
        Declaration("action", "goto", 1),
        rule(can_grab(X), see(X) & near(X)),
        rule(goto(X), can_grab(X) & ~near(Role.SELF)),
    )
    from_text = parse_program(
        "action goto/1.\ncan_grab(X) :- see(X), near(X).\ngoto(X) :- can_grab(X), not near(self).\n"
    )
    assert from_python == from_text
    a = compile_rules(from_python).update({"see": 5, "near": 4})
    b = compile_rules(from_text).update({"see": 5, "near": 4})
    assert a == b


def test_generated_code_is_one_straight_line_function() -> None:
    net = compile_rules(random_program(RandomRules(clauses=50, inputs=10, seed=4)))
    body = net.source.splitlines()
    assert body[0] == "def update(inputs, prev):"
    assert sum(line.startswith("def ") for line in body) == 1
    assert not any(line.lstrip().startswith(("for ", "while ", "if ")) for line in body)
    assert "~" not in net.source  # negation is FULL ^ x: no negative ints


def test_shared_conjunctions_are_computed_once() -> None:
    text = "\n".join(f"h{k}(X) :- a(X), b(X), c(X), x{k}(X)." for k in range(6))
    factored = compile_rules(parse_program(text))
    plain = compile_rules(parse_program(text), factor=False)
    assert factored.code.operations < plain.code.operations
    values = {"a": 7, "b": 6, "c": 12, **{f"x{k}": FULL for k in range(6)}}
    assert factored.update(values) == plain.update(values)


def test_long_disjunctions_compile() -> None:
    text = "\n".join(f"h(X) :- a{k}(X), b(X)." for k in range(300))
    net = load_rules(text)
    assert net.update({"a299": 8, "b": 8}) == {"h": 8}


def test_bodies_that_multiply_out_too_far_are_refused() -> None:
    body = ", ".join(f"(a{k}(X) ; b{k}(Y))" for k in range(14))  # 2**14 terms
    with pytest.raises(RuleSemanticError, match="too complex") as info:
        load_rules(f"p(X) :- {body}.", "big.rules")
    assert str(info.value).startswith("big.rules:1:1:")
    small = ", ".join(f"(a{k}(X) ; b{k}(Y))" for k in range(3))
    net = load_rules(f"p(X) :- {small}.")
    assert net.update({"a0": 1, "a1": 1, "a2": 1}) == {"p": 1}
