"""The command console: a team member (peer 0) that takes commands, shows the team, remembers.

Seed sections 7.6 (commands, status display), 7.7 (the console's shared values
and aggregation functions) and 10.2 (the console as the team's long-lived
memory). Modules, each using only those above it:

``lexicon``     the small lexicon and the finite-state parser; bindings alists
``dialogue``    the console's answers, in the seed's transcript style
``picture``     where robots are drawn, and how the target's corridor is coloured
``team``        what the console hears (``ConsoleCore``), remembers (``Knowledge``)
                and tells (``ConsoleTeamView``)
``memory``      the SQLite memory file: runs, datagrams, commands, events, state
``history``     a run's timeline from the memory file
``service``     ``Console``: the team thread that runs all of it on a clock and a network
``web``         the status page's tornado server
``command``     ``hivemind console`` and ``hivemind console history``
"""

from hivemind.console.dialogue import Reply, answer
from hivemind.console.lexicon import Command, Rejected, format_alist, parse, read_bindings

__all__ = ["Command", "Rejected", "Reply", "answer", "format_alist", "parse", "read_bindings"]
