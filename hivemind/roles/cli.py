"""``hivemind rules``: check rule files."""

from __future__ import annotations

import argparse
from typing import Any

from hivemind.command_line import CommandError
from hivemind.exit_codes import ExitCode

from ._analysis import analyze
from ._compiler import compile_rules
from ._errors import RuleError, RuleErrors
from ._parser import parse_program


def check(args: argparse.Namespace) -> int:
    """Check every file, then refuse (exit 2) if any had errors: each error as FILE:LINE:COL."""
    problems: list[str] = []
    failed = 0
    for path in args.files:
        found = _check_file(path, args)
        problems += found
        failed += bool(found)
    if len(problems) == 1:
        raise CommandError(problems[0])
    if problems:
        raise CommandError(f"{failed} of {len(args.files)} rule files have errors", problems)
    return 0


def _check_file(path: str, args: argparse.Namespace) -> list[str]:
    """The file's errors, one a line; none: its report printed."""
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except OSError as e:
        return [f"{path}: {e.strerror}"]
    except UnicodeDecodeError as e:
        return [f"{path}: not UTF-8 text (byte {e.start}: {e.object[e.start]:#04x})"]
    try:
        rs = analyze(parse_program(text, path))
        net = compile_rules(rs)
    except RuleErrors as e:
        return [RuleError.__str__(err) for err in e.errors]
    except RuleError as e:
        return [str(e)]
    print(
        f"{path}: ok: {rs.clause_count} clauses; {len(rs.inputs)} inputs, "
        f"{len(rs.derived)} derived predicates, {len(rs.actions)} action signals, "
        f"{len(rs.delayed)} unit delays; {net.code.operations} operations per update"
    )
    if args.verbose_report:
        print(f"  inputs:  {', '.join(rs.inputs) or '-'}")
        print(f"  derived: {', '.join(rs.derived) or '-'}")
        print(f"  actions: {', '.join(a.key for a in rs.actions) or '-'}")
        for reader, read in sorted(rs.delayed):
            print(f"  delay:   {reader} reads last cycle's {read}")
    if args.show_code:
        print(net.source)
    return []


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "rules",
        help="role-passing rule programs: check syntax and meaning",
        description="Work with role-passing rule files (syntax: docs/rules.md).",
    )
    sub = p.add_subparsers(dest="rules_command", metavar="ACTION")
    c = sub.add_parser(
        "check",
        help="parse, check and compile rule files; errors as FILE:LINE:COL",
        description="Parse, check and compile rule files. Exit status 2 if any has errors.",
    )
    c.add_argument("files", nargs="+", metavar="FILE")
    c.add_argument(
        "--report", dest="verbose_report", action="store_true",
        help="list inputs, derived predicates, actions and delays",
    )
    c.add_argument("--show-code", action="store_true", help="print the generated Python")
    c.set_defaults(func=check)
    p.set_defaults(func=lambda args: p.print_help() or ExitCode.BAD_INPUT)
