"""Errors in rule programs: where they are (file:line:col) and what is wrong."""

from __future__ import annotations

from ._syntax import SourcePosition


class RuleError(Exception):
    """A rule program is malformed (syntax) or meaningless (semantics).

    ``str(err)`` is ``source:line:col: message``, the form editors jump to.
    """

    def __init__(self, message: str, pos: SourcePosition | None = None,
                 source: str = "<rules>") -> None:
        self.message = message
        self.pos = pos
        self.source = source
        super().__init__(str(self))

    def __str__(self) -> str:
        where = self.source if self.pos is None else f"{self.source}:{self.pos}"
        return f"{where}: {self.message}"

    @property
    def line(self) -> int | None:
        return None if self.pos is None else self.pos.line

    @property
    def col(self) -> int | None:
        return None if self.pos is None else self.pos.col


class RuleSyntaxError(RuleError):
    """The text is not a rule program."""


class RuleSemanticError(RuleError):
    """The program parses but cannot be compiled (unknown role, arity clash, ...)."""


class RuleErrors(RuleError):
    """Several semantic errors, reported together."""

    def __init__(self, errors: list[RuleError]) -> None:
        self.errors = errors
        first = errors[0]
        super().__init__(first.message, first.pos, first.source)

    def __str__(self) -> str:
        return "\n".join(RuleError.__str__(e) for e in self.errors)
