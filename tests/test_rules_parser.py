"""The textual rule syntax: parsing, printing, and errors with positions."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from rules_strategies import programs

from hivemind.roles import (
    And,
    Atom,
    Call,
    Clause,
    Head,
    Not,
    Or,
    Role,
    RoleConst,
    RuleError,
    RuleErrors,
    RuleSemanticError,
    RuleSyntaxError,
    Var,
    analyze,
    format_program,
    parse_formula,
    parse_program,
)


def test_parses_the_seed_examples() -> None:
    prog = parse_program(
        """
        % town crier (seed 7.4.1), with the role for Y named
        action goto/1, speak-string/0.
        speak-string() :- at-landmark(X), unvisited-landmark(X).
        bind(destination, get-unvisited-landmark()), goto(destination) :- true.
        """
    )
    c1, c2 = prog.clauses
    assert c1.heads == (Head("speak-string"),)
    assert c1.body == And((Atom("at-landmark", Var("X")), Atom("unvisited-landmark", Var("X"))))
    assert c2.heads[0] == Head(
        "bind", (RoleConst(Role.DESTINATION), Call("get-unvisited-landmark"))
    )
    outputs = ("speak-string()", "bind(_, get-unvisited-landmark())", "goto(_)")
    assert analyze(prog).outputs == outputs


def test_operator_spellings_and_precedence() -> None:
    a, b, c = (Atom(n, Var("X")) for n in "abc")
    assert parse_formula("a(X), b(X) ; c(X)") == Or((And((a, b)), c))
    assert parse_formula("a(X) & (b(X) | c(X))") == And((a, Or((b, c))))
    assert parse_formula("not a(X), ~b(X), \\+ c(X)") == And((Not(a), Not(b), Not(c)))


@settings(max_examples=100, deadline=None)
@given(programs())
def test_printing_then_parsing_gives_the_same_tree(program: object) -> None:
    assert parse_program(format_program(program)) == program  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("text", "line", "col", "fragment"),
    [
        ("p(X) :- q(X)", 1, 13, "'.' ending the clause"),
        ("p(X) :- q(X) r(X).", 1, 14, "'.' ending the clause"),
        ("\n\n  p(X) :- q(X, Y).", 3, 14, "unary"),
        ("p(X) :- nobody_role(bob).", 1, 21, "unknown role 'bob'"),
        ("p(X) :- q(X) $ r(X).", 1, 14, "unexpected character '$'"),
        ("X :- q(X).", 1, 1, "not the variable X"),
        ("p(X) :- q.", 1, 10, "'(' after 'q'"),
        ("input see.", 1, 10, "'/' and an arity"),
        ("p(X) :- (q(X), r(X).", 1, 20, "')' closing"),
    ],
)
def test_syntax_errors_report_line_and_column(
    text: str, line: int, col: int, fragment: str
) -> None:
    with pytest.raises(RuleSyntaxError) as info:
        parse_program(text, "demo.rules")
    err = info.value
    assert (err.line, err.col) == (line, col), str(err)
    assert fragment in err.message
    assert str(err).startswith(f"demo.rules:{line}:{col}: ")


@pytest.mark.parametrize(
    ("text", "line", "col", "fragment"),
    [
        ("p(X) :- q(Y).", 1, 1, "head variable X does not occur in the body"),
        ("p(X) :- q(X).\nr(X) :- q().", 2, 9, "q is used with 0 argument(s)"),
        ("action goto/1.\np(X) :- goto(X).", 2, 9, "actions may only appear in heads"),
        ("action goto/1.\ngoto(X, Y) :- a(X), b(Y).", 2, 1, "one variable"),
        ("action goto/1.\ngoto() :- a().", 2, 1, "takes 1 argument"),
        ("p(X, self) :- a(X).", 1, 1, "predicate heads are unary"),
        ("input see/1.\nsee(X) :- a(X).", 2, 1, "declared an input"),
        ("input see/1.\np(X) :- see(X), sea(X).", 2, 17, "not declared an input"),
        ("p(f()) :- a().", 1, 1, "not a call"),
    ],
)
def test_semantic_errors_report_positions(text: str, line: int, col: int, fragment: str) -> None:
    with pytest.raises(RuleError) as info:
        analyze(parse_program(text, "demo.rules"))
    err = info.value
    errors = err.errors if isinstance(err, RuleErrors) else [err]
    match = [e for e in errors if fragment in e.message]
    assert match, str(err)
    assert isinstance(match[0], RuleSemanticError)
    assert (match[0].line, match[0].col) == (line, col), str(match[0])


def test_several_errors_are_reported_together() -> None:
    with pytest.raises(RuleErrors) as info:
        analyze(parse_program("p(X) :- q(Y).\nr(X) :- s(Z).\n", "two.rules"))
    lines = str(info.value).splitlines()
    assert [ln.split(":")[1] for ln in lines] == ["1", "2"]


def test_comments_and_facts() -> None:
    prog = parse_program("# hash comment\nalways(self). % a fact about one role\n")
    assert prog.clauses == (Clause((Head("always", (RoleConst(Role.SELF),)),)),)
