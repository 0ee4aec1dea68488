"""``hivemind rules``: check rule files."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ._analysis import analyze
from ._compiler import compile_rules
from ._errors import RuleError, RuleErrors
from ._parser import parse_program


def check(args: argparse.Namespace) -> int:
    failed = False
    for path in args.files:
        try:
            with open(path, encoding="utf-8") as f:
                text = f.read()
        except OSError as e:
            print(f"{path}: {e.strerror}", file=sys.stderr)
            failed = True
            continue
        try:
            rs = analyze(parse_program(text, path))
            net = compile_rules(rs)
        except RuleErrors as e:
            for err in e.errors:
                print(RuleError.__str__(err), file=sys.stderr)
            failed = True
            continue
        except RuleError as e:
            print(str(e), file=sys.stderr)
            failed = True
            continue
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
    return 1 if failed else 0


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
        description="Parse, check and compile rule files. Exit status 1 if any has errors.",
    )
    c.add_argument("files", nargs="+", metavar="FILE")
    c.add_argument(
        "--report", dest="verbose_report", action="store_true",
        help="list inputs, derived predicates, actions and delays",
    )
    c.add_argument("--show-code", action="store_true", help="print the generated Python")
    c.set_defaults(func=check)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])
