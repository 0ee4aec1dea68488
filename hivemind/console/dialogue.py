"""What the console says back, in the style of the seed's transcripts (7.6.1, 8.3.1)::

    Hello.
    > find green
    ok.
    Cerebus find green.
    OK. Activating team.....

``answer`` turns a parsed line into a ``Reply``: the lines to print and, for a
command that travels, the bindings to send. A rejected line gets its helpful
answer and no bindings, so the console's value stays as it was.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from hivemind.console.lexicon import COLOURS, Bindings, Command, Rejected

GREETING = "Hello."
DEFAULT_NAME = "Cerebus"


@dataclass(frozen=True)
class Reply:
    lines: tuple[str, ...]
    command: Command | None = None  # set when the team is told something

    @property
    def bindings(self) -> Bindings | None:
        return None if self.command is None else self.command.bindings


HELP: dict[str, str] = {
    "find": "find <colour>      search the map for the ball of that colour; the team "
            "converges on it",
    "sentry": "sentry <colour>    search for an intruder wearing that colour and trap it "
              "between two robots",
    "announce": "announce <text>    visit every landmark and say the text at each one",
    "stop": "stop               stand the team down (it stops what it is doing)",
    "status": "status             who is alive, where they are, what the team knows",
    "help": "help [word]        this list, or one command",
}


def help_lines(word: str | None) -> tuple[str, ...]:
    if word in HELP:
        return (HELP[word],)
    if word in COLOURS:
        return (f'"{word}" is a colour: "find {word}" or "sentry {word}".',)
    if word is not None:
        return (f'"{word}" is a word I know but not a command.', *HELP.values())
    return ("I understand these commands:", *HELP.values(),
            f"Colours: {', '.join(COLOURS)}.")


def answer(parsed: Command | Rejected | None, *, name: str, current: Command | None,
           robots_alive: int, status: tuple[str, ...] = ()) -> Reply:
    """The console's reply to one input line."""
    if parsed is None:
        return Reply(())
    if isinstance(parsed, Rejected):
        return Reply((parsed.answer,))
    if parsed.verb == "help":
        return Reply(help_lines(parsed.argument))
    if parsed.verb == "status":
        return Reply(status)
    lines = ["ok.", f"{name} {parsed.text}."]
    if current is not None and current.bindings == parsed.bindings:
        lines.append("OK. The team is already on it.")
    elif parsed.verb == "stop":
        lines.append("OK. Standing the team down.")
    else:
        lines.append("OK. Activating team.....")
        if parsed.verb == "sentry":
            lines.append("Sentries online..")
    if robots_alive == 0:
        lines.append("(No robot hears me yet: each one gets this within a period of joining.)")
    return Reply(tuple(lines), parsed)


def status_lines(s: dict[str, Any], name: str, names: dict[int, str]) -> tuple[str, ...]:
    """The ``status`` answer, from the same state the status page shows."""
    if s.get("command") is None:
        lines = [f"{name}: no command yet."]
    else:
        lines = [f"{name}: {s['command']} for {s['since']} s, bindings {s['alist']}."]
    robots = s.get("robots") or []
    if not robots:
        lines.append("No robot has been heard.")
    for r in robots:
        if not r["alive"]:
            lines.append(f"robot {r['id']}: dead (last heard {r['last_heard_age']} s ago).")
            continue
        where = ""
        if r["source"] is not None:
            where = f"; at {r['source_name']}"
            if r["dest"] is not None and r["dest"] != r["source"]:
                where = f"; {r['source_name']} -> {r['dest_name']}"
        hears = "hears me" if r["hears_console"] else "does not hear me"
        lines.append(f"robot {r['id']}: alive, heard {r['last_heard_age']} s ago, "
                     f"{r['rate']:.1f} datagrams/s, {hears}{where}.")
    searched = s.get("searched") or []
    if searched:
        corridors = ", ".join(f"{names.get(a, f'L{a}')}-{names.get(b, f'L{b}')}"
                              for a, b in searched)
        lines.append(f"Searched: {corridors}.")
    target = s.get("target")
    if isinstance(target, dict):
        seen = target["seen_by"]
        by = f", seen by robot {', '.join(map(str, seen))}" if seen else ", seen by no robot now"
        lines.append(f"{target['object']}: near {target['names'][0]}-{target['names'][1]}{by}.")
    return tuple(lines)
