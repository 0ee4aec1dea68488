"""The textual rule syntax (docs/rules.md), parsed by recursive descent.

Grammar::

    program     := { statement }
    statement   := declaration | clause
    declaration := ("input" | "action") NAME "/" INT { "," NAME "/" INT } "."
    clause      := head { "," head } [ ":-" body ] "."
    head        := NAME "(" [ term { "," term } ] ")"
    term        := VARIABLE | NAME [ "(" [ term { "," term } ] ")" ]
    body        := conj { (";" | "|") conj }
    conj        := unary { ("," | "&") unary }
    unary       := ("not" | "~" | "\\+") unary | "(" body ")" | "true" | "false" | atom
    atom        := NAME "(" [ VARIABLE | NAME ] ")"

NAME starts with a lower-case letter and may hold letters, digits, ``_`` and
``-`` (``see-object``); VARIABLE starts with an upper-case letter or ``_``.
In an atom or head, a NAME argument is a role (``near(self)``); in an action's
arguments ``name(...)`` is a function call. ``%`` and ``#`` start comments.
Errors carry the line and column of the offending token.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from ._errors import RuleSyntaxError
from ._roles import ROLE_NAMES, role
from ._syntax import (
    And,
    Atom,
    AtomArg,
    Call,
    Clause,
    Declaration,
    DeclKind,
    Formula,
    Head,
    Not,
    Or,
    Program,
    RoleConst,
    SourcePosition,
    Statement,
    Term,
    Truth,
    Var,
)

_TOKEN = re.compile(
    r"""
    (?P<ws>[ \t\r\f\v]+)
  | (?P<nl>\n)
  | (?P<comment>[%\#][^\n]*)
  | (?P<neck>:-)
  | (?P<notop>\\\+)
  | (?P<var>[A-Z_][A-Za-z0-9_]*)
  | (?P<name>[a-z][A-Za-z0-9_]*(?:-[A-Za-z0-9_]+)*)
  | (?P<int>[0-9]+)
  | (?P<punct>[(),.;|&~/])
    """,
    re.VERBOSE,
)


@dataclass(frozen=True)
class Token:
    kind: str  # var, name, int, punct, neck, notop, eof
    text: str
    pos: SourcePosition


def tokenize(text: str, source: str = "<rules>") -> list[Token]:
    tokens: list[Token] = []
    i, line, line_start = 0, 1, 0
    while i < len(text):
        m = _TOKEN.match(text, i)
        if m is None:
            pos = SourcePosition(line, i - line_start + 1)
            raise RuleSyntaxError(f"unexpected character {text[i]!r}", pos, source)
        kind = m.lastgroup or ""
        if kind == "nl":
            line += 1
            line_start = m.end()
        elif kind not in ("ws", "comment"):
            tokens.append(Token(kind, m.group(), SourcePosition(line, i - line_start + 1)))
        i = m.end()
    tokens.append(Token("eof", "", SourcePosition(line, i - line_start + 1)))
    return tokens


def _describe(tok: Token) -> str:
    return "end of input" if tok.kind == "eof" else repr(tok.text)


class _Parser:
    def __init__(self, text: str, source: str) -> None:
        self.source = source
        self.toks = tokenize(text, source)
        self.i = 0

    # -- helpers -------------------------------------------------------------
    @property
    def tok(self) -> Token:
        return self.toks[self.i]

    def error(self, message: str, tok: Token | None = None) -> RuleSyntaxError:
        t = tok or self.tok
        return RuleSyntaxError(message, t.pos, self.source)

    def at(self, text: str) -> bool:
        t = self.tok
        return t.kind in ("punct", "neck", "notop") and t.text == text

    def at_word(self, word: str) -> bool:
        return self.tok.kind == "name" and self.tok.text == word

    def advance(self) -> Token:
        t = self.tok
        self.i += 1
        return t

    def expect(self, text: str, what: str | None = None) -> Token:
        if not self.at(text):
            raise self.error(f"expected {what or repr(text)}, found {_describe(self.tok)}")
        return self.advance()

    # -- statements ------------------------------------------------------------
    def program(self) -> Program:
        stmts: list[Statement] = []
        while self.tok.kind != "eof":
            stmts.extend(self.statement())
        return Program(tuple(stmts), self.source)

    def statement(self) -> list[Statement]:
        t = self.tok
        declares = t.kind == "name" and t.text in ("input", "action")
        if declares and self.toks[self.i + 1].kind == "name":
            return list(self.declaration())
        return [self.clause()]

    def declaration(self) -> list[Declaration]:
        kind_tok = self.advance()
        kind: DeclKind = "input" if kind_tok.text == "input" else "action"
        decls: list[Declaration] = []
        while True:
            name = self.tok
            if name.kind != "name":
                raise self.error(f"expected a predicate name, found {_describe(name)}")
            self.advance()
            self.expect("/", "'/' and an arity")
            n = self.tok
            if n.kind != "int":
                raise self.error(f"expected an arity (0, 1, 2, ...), found {_describe(n)}")
            self.advance()
            decls.append(Declaration(kind, name.text, int(n.text), name.pos))
            if self.at(","):
                self.advance()
                continue
            self.expect(".", "',' or '.' ending the declaration")
            return decls

    def clause(self) -> Clause:
        start = self.tok
        heads = [self.head()]
        while self.at(","):
            self.advance()
            heads.append(self.head())
        body: Formula = Truth(True, start.pos)
        if self.at(":-"):
            self.advance()
            body = self.body()
        elif not self.at("."):
            raise self.error(f"expected ':-', ',' or '.' after a head, found {_describe(self.tok)}")
        self.expect(".", "'.' ending the clause")
        return Clause(tuple(heads), body, start.pos)

    def head(self) -> Head:
        t = self.tok
        if t.kind == "var":
            raise self.error(f"a head must be a predicate or action, not the variable {t.text}")
        if t.kind != "name":
            raise self.error(f"expected a head such as 'p(X)', found {_describe(t)}")
        self.advance()
        self.expect("(", f"'(' after {t.text!r} (write '{t.text}()' for no arguments)")
        args: list[Term] = []
        if not self.at(")"):
            args.append(self.term())
            while self.at(","):
                self.advance()
                args.append(self.term())
        self.expect(")", "',' or ')'")
        return Head(t.text, tuple(args), t.pos)

    def term(self) -> Term:
        t = self.tok
        if t.kind == "var":
            self.advance()
            return Var(t.text, t.pos)
        if t.kind != "name":
            raise self.error(f"expected a variable, role or function call, found {_describe(t)}")
        self.advance()
        if self.at("("):
            self.advance()
            args: list[Term] = []
            if not self.at(")"):
                args.append(self.term())
                while self.at(","):
                    self.advance()
                    args.append(self.term())
            self.expect(")", "',' or ')'")
            return Call(t.text, tuple(args), t.pos)
        return self.role_const(t)

    def role_const(self, t: Token) -> RoleConst:
        if t.text not in ROLE_NAMES:
            raise self.error(
                f"unknown role {t.text!r} (variables start with an upper-case letter; "
                f"roles are: {', '.join(ROLE_NAMES)})",
                t,
            )
        return RoleConst(role(t.text), t.pos)

    # -- bodies ----------------------------------------------------------------
    def body(self) -> Formula:
        start = self.tok
        parts = [self.conj()]
        while self.at(";") or self.at("|"):
            self.advance()
            parts.append(self.conj())
        return parts[0] if len(parts) == 1 else Or(tuple(parts), start.pos)

    def conj(self) -> Formula:
        start = self.tok
        parts = [self.unary()]
        while self.at(",") or self.at("&"):
            self.advance()
            parts.append(self.unary())
        return parts[0] if len(parts) == 1 else And(tuple(parts), start.pos)

    def unary(self) -> Formula:
        t = self.tok
        if self.at_word("not") or self.at("~") or self.at("\\+"):
            self.advance()
            return Not(self.unary(), t.pos)
        if self.at("("):
            self.advance()
            f = self.body()
            self.expect(")", "')' closing the parenthesis")
            return f
        if self.at_word("true") and self.toks[self.i + 1].text != "(":
            self.advance()
            return Truth(True, t.pos)
        if self.at_word("false") and self.toks[self.i + 1].text != "(":
            self.advance()
            return Truth(False, t.pos)
        return self.atom()

    def atom(self) -> Atom:
        t = self.tok
        if t.kind == "var":
            raise self.error(f"expected a condition such as 'p(X)', found the variable {t.text}")
        if t.kind != "name":
            raise self.error(f"expected a condition such as 'p(X)', found {_describe(t)}")
        self.advance()
        self.expect("(", f"'(' after {t.text!r} (write '{t.text}()' for a proposition)")
        arg: AtomArg = None
        a = self.tok
        if a.kind == "var":
            self.advance()
            arg = Var(a.text, a.pos)
        elif a.kind == "name":
            self.advance()
            arg = self.role_const(a)
        if self.at(","):
            raise self.error(
                "predicates in rule bodies are unary: one variable or role per condition"
            )
        self.expect(")", "a variable, a role or ')'")
        return Atom(t.text, arg, t.pos)


def parse_program(text: str, source: str = "<rules>") -> Program:
    """Parse rule text; raises ``RuleSyntaxError`` with line and column."""
    return _Parser(text, source).program()


def parse_formula(text: str, source: str = "<formula>") -> Formula:
    p = _Parser(text, source)
    f = p.body()
    if p.tok.kind != "eof":
        raise p.error(f"unexpected {_describe(p.tok)} after the formula")
    return f
