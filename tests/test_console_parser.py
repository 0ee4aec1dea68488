"""The console's lexicon, finite-state parser and answers: exact bindings, exact words."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hivemind.console.dialogue import answer, help_lines
from hivemind.console.lexicon import (
    MAX_TEXT,
    Command,
    Rejected,
    format_alist,
    parse,
    read_bindings,
)
from hivemind.roles import Role

ACTIVITY, OBJECT, THEME = Role.ACTIVITY.bit, Role.OBJECT.bit, Role.THEME.bit


@pytest.mark.parametrize(("line", "verb", "argument", "bindings"), [
    ("find green", "find", "green", (("find", ACTIVITY), ("green", OBJECT))),
    ("  Find the GREEN ball. ", "find", "green", (("find", ACTIVITY), ("green", OBJECT))),
    ("find a red object", "find", "red", (("find", ACTIVITY), ("red", OBJECT))),
    ("sentry green", "sentry", "green", (("sentry", ACTIVITY), ("green", OBJECT))),
    ("sentry the blue intruder!", "sentry", "blue", (("sentry", ACTIVITY), ("blue", OBJECT))),
    ("announce Hello, world!", "announce", "Hello, world!",
     (("announce", ACTIVITY), ("Hello, world!", THEME))),
    ("announce   two  spaces ", "announce", "two  spaces",
     (("announce", ACTIVITY), ("two  spaces", THEME))),
    ("stop", "stop", None, (("stop", ACTIVITY),)),
    ("STOP!", "stop", None, (("stop", ACTIVITY),)),
    ("status", "status", None, ()),
    ("help", "help", None, ()),
    ("help sentry", "help", "sentry", ()),
])
def test_accepted(line: str, verb: str, argument: str | None,
                  bindings: tuple[tuple[str, int], ...]) -> None:
    parsed = parse(line)
    assert parsed == Command(verb, argument, bindings)
    assert parsed.sends == (verb not in ("status", "help"))


def test_the_seed_alist_in_our_roles() -> None:
    parsed = parse("find green")
    assert isinstance(parsed, Command)
    # seed 7.6.1: ((find . 16384) (green . 16)) with its role numbering; ours: activity, object
    assert format_alist(parsed.bindings) == "((find . 32) (green . 4))"
    assert read_bindings(parsed.bindings) == parsed
    assert read_bindings((("hello there", THEME), ("announce", ACTIVITY))) == Command(
        "announce", "hello there", (("hello there", THEME), ("announce", ACTIVITY)))
    assert read_bindings(()) is None


@pytest.mark.parametrize(("line", "answer_text"), [
    ("fnd green", 'I don\'t know the word "fnd". Did you mean "find"? '
                  'Say "help" for what I understand.'),
    ("dance", 'I don\'t know the word "dance". Say "help" for what I understand.'),
    ("find", 'Find what colour? Say "find" and a colour: red, green or blue.'),
    ("sentry the", 'Sentry what colour? Say "sentry" and a colour: red, green or blue.'),
    ("find ball", 'Find what colour? Say "find" and a colour: red, green or blue.'),
    ("find purple", 'I don\'t know the colour "purple". Colours: red, green or blue.'),
    ("find green now", 'I don\'t understand "now" after "find green". Try "find green".'),
    ("find green green", 'I don\'t understand "green" after "find green". Try "find green".'),
    ("find the green ball please",
     'I don\'t understand "please" after "find the green ball". Try "find the green ball".'),
    ("green", '"green" is a colour, not a command. Try "find green" or "sentry green".'),
    ("the", '"the" is not a command. Commands: find, sentry, announce, stop, status, help.'),
    ("stop now", '"stop" takes nothing after it.'),
    ("status please", '"status" takes nothing after it.'),
    ("announce", 'Announce what? Say "announce" and the words, e.g. "announce hello".'),
    ("announce " + "x" * (MAX_TEXT + 1),
     f"That is {MAX_TEXT + 1} bytes; an announcement is at most {MAX_TEXT}."),
    ("announce bell\x07", "The announce text must be printable characters."),
    ("help xyzzy", 'I don\'t know the word "xyzzy". Say "help" for what I understand.'),
])
def test_rejected(line: str, answer_text: str) -> None:
    assert parse(line) == Rejected(line.strip(), answer_text)


def test_blank_lines_are_not_answered() -> None:
    assert parse("") is None
    assert parse("   \t") is None
    assert answer(None, name="Cerebus", current=None, robots_alive=1).lines == ()


def test_answers_in_the_seed_style() -> None:
    find = parse("find green")
    assert isinstance(find, Command)
    reply = answer(find, name="Cerebus", current=None, robots_alive=2)
    assert reply.lines == ("ok.", "Cerebus find green.", "OK. Activating team.....")
    assert reply.bindings == (("find", ACTIVITY), ("green", OBJECT))
    again = answer(find, name="Cerebus", current=find, robots_alive=2)
    assert again.lines == ("ok.", "Cerebus find green.", "OK. The team is already on it.")
    sentry = answer(parse("sentry green"), name="cerebus", current=find, robots_alive=1)
    assert sentry.lines == ("ok.", "cerebus sentry green.", "OK. Activating team.....",
                            "Sentries online..")
    say = answer(parse("announce Hi there"), name="Cerebus", current=None, robots_alive=0)
    assert say.lines == ("ok.", 'Cerebus announce "Hi there".', "OK. Activating team.....",
                         "(No robot hears me yet: each one gets this within a period of "
                         "joining.)")
    stop = answer(parse("stop"), name="Cerebus", current=find, robots_alive=1)
    assert stop.lines == ("ok.", "Cerebus stop.", "OK. Standing the team down.")


def test_rejections_and_local_commands_send_nothing() -> None:
    for line in ("fnd green", "find", "status", "help find"):
        reply = answer(parse(line), name="Cerebus", current=None, robots_alive=1,
                       status=("team status",))
        assert reply.command is None and reply.bindings is None
    assert answer(parse("status"), name="C", current=None, robots_alive=0,
                  status=("a", "b")).lines == ("a", "b")
    assert help_lines("find") == ("find <colour>      search the map for the ball of that "
                                  "colour; the team converges on it",)
    assert help_lines(None)[0] == "I understand these commands:"
    assert help_lines("green") == ('"green" is a colour: "find green" or "sentry green".',)


@given(st.text(max_size=60))
def test_any_line_is_accepted_with_consistent_bindings_or_rejected(line: str) -> None:
    parsed = parse(line)
    if parsed is None:
        assert not line.strip()
    elif isinstance(parsed, Rejected):
        assert parsed.answer
    else:
        assert read_bindings(parsed.bindings) in (parsed, None)
        assert all(mask in (ACTIVITY, OBJECT, THEME) for _, mask in parsed.bindings)
