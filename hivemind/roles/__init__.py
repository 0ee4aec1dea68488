"""Role-passing: indexical roles, pools, and rule networks over them.

Layers, each using only those above it:

``_roles``
    The 32 roles (named here and nowhere else), rolesets as bit masks,
    predicates as rolesets, functions as 32-slot vectors.
``_pools``
    Pools of items bound to roles (GRL's ``make-pool``, ``bind-item!``,
    ``pool-lookup``, ``pool-predicate``, ``pool-function``), least recently
    used allocation, and a registry for unbinding roles everywhere.
``_syntax``, ``_parser``, ``_errors``
    Rule programs as trees, written in Python (``Pred``, ``Action``, ``rule``)
    or parsed from text with line and column in errors (docs/rules.md).
``_analysis``
    Checks a program and fixes its meaning: inputs, derived predicates,
    action signals, evaluation order, and the unit delays that cut cycles.
``_interpreter``
    The reference semantics, slow and obvious.
``_compiler``
    The same semantics as one generated straight-line Python function of
    bitwise operations, compiled once.
``testing``
    Random programs and inputs (benchmark and tests).

The control runtime that runs rule networks every cycle and turns their
activation signals into behaviors is ``hivemind.control``.
"""

from ._analysis import ActionSignal, NormRule, RuleSet, analyze
from ._compiler import Activation, CompiledRules, compile_rules
from ._errors import RuleError, RuleErrors, RuleSemanticError, RuleSyntaxError
from ._interpreter import Interpreter
from ._parser import parse_formula, parse_program
from ._pools import (
    Pool,
    PoolRegistry,
    bind_item,
    global_unbind,
    make_pool,
    pool_allocate_slot,
    pool_function,
    pool_lookup,
    pool_predicate,
)
from ._roles import (
    EMPTY,
    FULL,
    ROLE_COUNT,
    ROLE_NAMES,
    Predicate,
    Role,
    RoleFunction,
    RoleLike,
    format_roleset,
    function_vector,
    has_role,
    iter_bits,
    predicate_where,
    proposition,
    role,
    roles_in,
    roleset,
    threshold,
)
from ._syntax import (
    FALSE,
    TRUE,
    Action,
    And,
    Atom,
    Call,
    Clause,
    Declaration,
    Formula,
    Head,
    Not,
    Or,
    Pred,
    Program,
    RoleConst,
    SourcePosition,
    Truth,
    Var,
    call,
    declare,
    format_formula,
    format_program,
    rule,
)


def load_rules(text: str, source: str = "<rules>") -> CompiledRules:
    """Parse, check and compile rule text in one step."""
    return compile_rules(parse_program(text, source))


__all__ = [
    "EMPTY",
    "FALSE",
    "FULL",
    "ROLE_COUNT",
    "ROLE_NAMES",
    "TRUE",
    "Action",
    "ActionSignal",
    "Activation",
    "And",
    "Atom",
    "Call",
    "Clause",
    "CompiledRules",
    "Declaration",
    "Formula",
    "Head",
    "Interpreter",
    "NormRule",
    "Not",
    "Or",
    "Pool",
    "PoolRegistry",
    "SourcePosition",
    "Pred",
    "Predicate",
    "Program",
    "Role",
    "RoleConst",
    "RoleFunction",
    "RoleLike",
    "RuleError",
    "RuleErrors",
    "RuleSemanticError",
    "RuleSet",
    "RuleSyntaxError",
    "Truth",
    "Var",
    "analyze",
    "bind_item",
    "call",
    "compile_rules",
    "declare",
    "format_formula",
    "format_program",
    "format_roleset",
    "function_vector",
    "global_unbind",
    "has_role",
    "iter_bits",
    "load_rules",
    "make_pool",
    "parse_formula",
    "parse_program",
    "pool_allocate_slot",
    "pool_function",
    "pool_lookup",
    "pool_predicate",
    "predicate_where",
    "proposition",
    "role",
    "roles_in",
    "roleset",
    "rule",
    "threshold",
]
