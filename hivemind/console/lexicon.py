"""The console's command language: a small lexicon and a finite-state parser.

Theory of operation (seed 7.6.1, after Horswill et al. 2000). The console
understands imperative statements only. Each word is looked up in the lexicon,
which gives its lexical *category* and, for words that travel, the *role* it is
bound to. The parser is a finite-state machine over categories; every
transition that consumes a binding word adds ``(word, roleset)`` to the
bindings, and the bindings are the seed's alist, sent to the whole team in the
console's ``role_bindings`` value::

    find green   ->  (("find", ACTIVITY), ("green", OBJECT))   ; ((find . 32) (green . 4))

(The seed prints ``((find . 16384) (green . 16))``: the numbers are role bit
masks, and our roles are numbered by ``hivemind.roles.Role``.)

Rules, one per line of ``TRANSITIONS`` below:

=================  ==========================  =================  ===========================
state              category                    next state         binds
=================  ==========================  =================  ===========================
START              task (find, sentry)         WANT_COLOUR        the word -> activity
START              say (announce)              TEXT               the word -> activity;
                                                                  the rest of the line -> theme
START              halt (stop)                 DONE               the word -> activity
START              ask (status)                DONE               (nothing: local)
START              help                        HELP               (nothing: local)
WANT_COLOUR        article (the, a)            WANT_COLOUR
WANT_COLOUR        colour (red, green, blue)   HAVE_COLOUR        the word -> object
HAVE_COLOUR        noun (ball, intruder, ...)  DONE
HELP               any known word              DONE
=================  ==========================  =================  ===========================

The input may end in HAVE_COLOUR, DONE, HELP or TEXT (with some text). Any
other word or ending is a rejection with an answer that says what was wanted;
a rejected line binds nothing, so nothing is sent. Words are matched without
case and without trailing punctuation; the announce text keeps its own.

The colour names the *object* role for both tasks (in a sentry run the object
is the intruder); ``read_bindings`` gives the robots' side of the convention.
"""

from __future__ import annotations

import difflib
import enum
from dataclasses import dataclass

from hivemind.roles import Role

MAX_TEXT = 200
"""Longest announce text, in UTF-8 bytes (it travels in every console datagram)."""


class Category(enum.Enum):
    TASK = "task"
    SAY = "say"
    HALT = "halt"
    ASK = "ask"
    HELP = "help"
    ARTICLE = "article"
    COLOUR = "colour"
    NOUN = "noun"


class State(enum.Enum):
    START = "start"
    WANT_COLOUR = "want_colour"
    HAVE_COLOUR = "have_colour"
    TEXT = "text"
    HELP = "help"
    DONE = "done"


LEXICON: dict[str, Category] = {
    "find": Category.TASK,
    "sentry": Category.TASK,
    "announce": Category.SAY,
    "stop": Category.HALT,
    "status": Category.ASK,
    "help": Category.HELP,
    "the": Category.ARTICLE,
    "a": Category.ARTICLE,
    "red": Category.COLOUR,
    "green": Category.COLOUR,
    "blue": Category.COLOUR,
    "ball": Category.NOUN,
    "object": Category.NOUN,
    "intruder": Category.NOUN,
    "target": Category.NOUN,
    "person": Category.NOUN,
}

COMMAND_WORDS = ("find", "sentry", "announce", "stop", "status", "help")
COLOURS = tuple(w for w, c in LEXICON.items() if c is Category.COLOUR)

# The role a word of a category is bound to (categories not listed bind nothing).
BINDS: dict[Category, Role] = {
    Category.TASK: Role.ACTIVITY,
    Category.SAY: Role.ACTIVITY,
    Category.HALT: Role.ACTIVITY,
    Category.COLOUR: Role.OBJECT,
}
TEXT_ROLE = Role.THEME

TRANSITIONS: dict[tuple[State, Category], State] = {
    (State.START, Category.TASK): State.WANT_COLOUR,
    (State.START, Category.SAY): State.TEXT,
    (State.START, Category.HALT): State.DONE,
    (State.START, Category.ASK): State.DONE,
    (State.START, Category.HELP): State.HELP,
    (State.WANT_COLOUR, Category.ARTICLE): State.WANT_COLOUR,
    (State.WANT_COLOUR, Category.COLOUR): State.HAVE_COLOUR,
    (State.HAVE_COLOUR, Category.NOUN): State.DONE,
}
FINAL = frozenset({State.HAVE_COLOUR, State.DONE, State.HELP, State.TEXT})
LOCAL_VERBS = frozenset({"status", "help"})

Bindings = tuple[tuple[str, int], ...]


@dataclass(frozen=True)
class Command:
    """An accepted statement: its verb, its argument and the bindings it sends."""

    verb: str
    argument: str | None
    bindings: Bindings

    @property
    def sends(self) -> bool:
        """Whether this command changes what the console tells the team."""
        return self.verb not in LOCAL_VERBS

    @property
    def text(self) -> str:
        """The command as the console repeats it (``find green``, ``announce "hi"``)."""
        if self.argument is None:
            return self.verb
        if self.verb == "announce":
            return f'announce "{self.argument}"'
        return f"{self.verb} {self.argument}"


@dataclass(frozen=True)
class Rejected:
    """A line the console did not accept, and what it says back."""

    line: str
    answer: str


def _norm(word: str) -> str:
    return word.lower().strip(".,!?;:")


def _unknown(word: str) -> str:
    close = difflib.get_close_matches(word, list(LEXICON), n=1, cutoff=0.7)
    hint = f' Did you mean "{close[0]}"?' if close else ""
    return f'I don\'t know the word "{word}".{hint} Say "help" for what I understand.'


def _colours() -> str:
    return ", ".join(COLOURS[:-1]) + " or " + COLOURS[-1]


def _unexpected(state: State, word: str, category: Category, verb: str, seen: str) -> str:
    """The answer for a known word where the machine has no transition for it."""
    if state is State.START:
        if category is Category.COLOUR:
            return f'"{word}" is a colour, not a command. Try "find {word}" or "sentry {word}".'
        return f'"{word}" is not a command. Commands: {", ".join(COMMAND_WORDS)}.'
    if state is State.WANT_COLOUR:
        return f'{verb.capitalize()} what colour? Say "{verb}" and a colour: {_colours()}.'
    if state is State.HAVE_COLOUR or LEXICON[verb] is Category.TASK:
        return f'I don\'t understand "{word}" after "{seen}". Try "{seen}".'
    return f'"{verb}" takes nothing after it.'


def parse(line: str) -> Command | Rejected | None:
    """Parse one input line; None for a blank line (nothing to answer)."""
    raw = line.strip()
    if not raw:
        return None
    tokens = raw.split()
    state = State.START
    verb = ""
    argument: str | None = None
    bindings: list[tuple[str, int]] = []
    consumed: list[str] = []
    for token in tokens:
        word = _norm(token)
        category = LEXICON.get(word)
        if category is None:
            if state is State.START or not word:
                return Rejected(raw, _unknown(word or token))
            if state is State.WANT_COLOUR:
                return Rejected(raw, f'I don\'t know the colour "{word}". Colours: {_colours()}.')
            if state is State.HELP:
                return Rejected(raw, _unknown(word))
            return Rejected(raw, _unexpected(state, word, Category.NOUN, verb, " ".join(consumed)))
        if state is State.HELP:
            argument = word
            state = State.DONE
            consumed.append(word)
            continue
        nxt = TRANSITIONS.get((state, category))
        if nxt is None:
            return Rejected(raw, _unexpected(state, word, category, verb, " ".join(consumed)))
        if state is State.START:
            verb = word
        role = BINDS.get(category)
        if role is not None:
            bindings.append((word, role.bit))
        if category is Category.COLOUR:
            argument = word
        consumed.append(word)
        state = nxt
        if state is State.TEXT:
            return _announce(raw, token, bindings)
    if state not in FINAL:
        return Rejected(raw, _unexpected(state, "", Category.NOUN, verb, " ".join(consumed)))
    return Command(verb, argument, tuple(bindings))


def _announce(raw: str, first: str, bindings: list[tuple[str, int]]) -> Command | Rejected:
    text = raw[len(first) :].strip()  # the verb is the line's first token
    if not text:
        return Rejected(raw, 'Announce what? Say "announce" and the words, e.g. "announce hello".')
    if any(not ch.isprintable() for ch in text):
        return Rejected(raw, "The announce text must be printable characters.")
    size = len(text.encode("utf-8"))
    if size > MAX_TEXT:
        return Rejected(raw, f"That is {size} bytes; an announcement is at most {MAX_TEXT}.")
    bindings.append((text, TEXT_ROLE.bit))
    return Command("announce", text, tuple(bindings))


def format_alist(bindings: Bindings) -> str:
    """The seed's notation: ``((find . 32) (green . 4))``."""
    return "(" + " ".join(f"({word} . {mask})" for word, mask in bindings) + ")"


def read_bindings(bindings: Bindings) -> Command | None:
    """The command a bindings alist carries (the robots' reading of it), or None."""
    verb = next((w for w, m in bindings if m & Role.ACTIVITY.bit), None)
    if verb is None:
        return None
    arg_role = TEXT_ROLE if verb == "announce" else Role.OBJECT
    argument = next((w for w, m in bindings if m & arg_role.bit), None)
    return Command(verb, argument, tuple(bindings))
