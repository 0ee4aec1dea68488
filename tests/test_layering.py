"""The house rules, checked on the syntax tree so that no spelling slips past:

* ``hivemind/`` is robot code: it never imports the testbed, the emulator or pybullet (however
  the import is written: ``import``, ``from``, relative, ``importlib.import_module``,
  ``__import__``);
* its timers go through the clock interface (sim time depends on it): no ``time.sleep`` or
  ``time.monotonic`` however ``time`` or the function is named locally;
* ``hivemind.worldfile``, the one reader of the world-file format, imports nothing of the
  project (the testbed and the robots both read it);
* ``hil/``'s packages stack: each imports only those below it (``hil/__init__.py`` lists them).
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

from hil import LAYERS

REPO = Path(__file__).resolve().parent.parent
HIVEMIND = REPO / "hivemind"
HIL = REPO / "hil"
FORBIDDEN = {"hil", "firmware_emu", "pybullet", "pybullet_data"}
CLOCK_MODULE = HIVEMIND / "drivers" / "clock.py"
# Timers. (perf_counter is allowed: benchmarks measure CPU cost with it, no timer reads it.)
TIMERS = {"time", "monotonic", "sleep", "time_ns", "monotonic_ns"}
# hil's packages bottom up: each may import itself and those before it.
HIL_LAYERS = list(LAYERS)


@dataclass(frozen=True)
class Use:
    line: int
    what: str


def module_name(path: Path) -> str:
    parts = list(path.relative_to(REPO).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(source: str, module: str, is_package: bool = False) -> list[Use]:
    """Every module ``source`` imports, by absolute name (relative imports resolved against
    ``module``), dynamic imports of a literal name included."""
    package = module if is_package else module.rpartition(".")[0]
    found: list[Use] = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [Use(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            found.append(Use(node.lineno, base))
            found += [Use(node.lineno, f"{base}.{a.name}") for a in node.names if a.name != "*"]
        elif (isinstance(node, ast.Call) and node.args
              and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)
              and _called_name(node.func) in {"import_module", "__import__"}):
            found.append(Use(node.lineno, node.args[0].value))
    return found


def _called_name(func: ast.expr) -> str:
    if isinstance(func, ast.Name):
        return func.id
    return func.attr if isinstance(func, ast.Attribute) else ""


def timer_uses(source: str) -> list[Use]:
    """Reads of the ``time`` module's timers, whatever they are called here: ``import time as
    t; t.sleep()``, ``from time import monotonic as now; now()``, ``from time import *``,
    ``getattr(time, "sleep")``."""
    tree = ast.parse(source)
    modules: set[str] = set()  # local names of the time module
    functions: set[str] = set()  # local names of its timers
    found: list[Use] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            modules |= {a.asname or a.name for a in node.names if a.name == "time"}
        elif isinstance(node, ast.ImportFrom) and node.module == "time" and not node.level:
            for a in node.names:
                if a.name == "*":
                    found.append(Use(node.lineno, "from time import *"))
                elif a.name in TIMERS:
                    functions.add(a.asname or a.name)
                    found.append(Use(node.lineno, f"from time import {a.name}"))
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                and node.value.id in modules and node.attr in TIMERS):
            found.append(Use(node.lineno, f"{node.value.id}.{node.attr}"))
        elif (isinstance(node, ast.Call) and _called_name(node.func) == "getattr"
              and len(node.args) >= 2 and isinstance(node.args[0], ast.Name)
              and node.args[0].id in modules and isinstance(node.args[1], ast.Constant)
              and node.args[1].value in TIMERS):
            found.append(Use(node.lineno, f"getattr({node.args[0].id}, {node.args[1].value!r})"))
        elif isinstance(node, ast.Name) and node.id in functions and isinstance(node.ctx,
                                                                                ast.Load):
            found.append(Use(node.lineno, node.id))
    return found


def _files(root: Path) -> list[Path]:
    return sorted(root.rglob("*.py"))


def _imports_of(path: Path) -> list[Use]:
    return imports(path.read_text(), module_name(path), path.name == "__init__.py")


# -- the checks catch what they are for --------------------------------------------------------
@pytest.mark.parametrize("source", [
    "import time as _t\n_t.monotonic()\n",
    "import time\ntime.sleep(1)\n",
    "from time import monotonic as now\nnow()\n",
    "from time import sleep\n",
    "from time import *\n",
    "import time as clock\nwait = getattr(clock, 'sleep')\n",
    "import os, time as t2\nt2.time_ns()\n",
])
def test_an_aliased_timer_is_caught(source: str) -> None:
    assert timer_uses(source)


@pytest.mark.parametrize("source", [
    "import time\ntime.perf_counter()\n",
    "from time import perf_counter as pc\npc()\n",
    "from .clock import monotonic\nmonotonic()\n",
    "sleep = 3\nprint(sleep)\n",
])
def test_what_is_no_timer_passes(source: str) -> None:
    assert timer_uses(source) == []


@pytest.mark.parametrize(("source", "module", "expected"), [
    ("import hil.run as r\n", "hivemind.x", "hil.run"),
    ("from .. import worldfile\n", "hivemind.places._map", "hivemind.worldfile"),
    ("import importlib\nimportlib.import_module('pybullet')\n", "hivemind.x", "pybullet"),
    ("m = __import__('firmware_emu.codec')\n", "hivemind.x", "firmware_emu.codec"),
    ("from ..places import TopoMap\n", "hivemind.tasks.find", "hivemind.places.TopoMap"),
])
def test_imports_are_resolved_however_written(source: str, module: str, expected: str) -> None:
    assert expected in {u.what for u in imports(source, module)}


# -- the house ---------------------------------------------------------------------------------
def test_hivemind_never_imports_the_testbed() -> None:
    offenders = [f"{p.relative_to(REPO)}:{u.line} {u.what}" for p in _files(HIVEMIND)
                 for u in _imports_of(p) if u.what.split(".")[0] in FORBIDDEN]
    assert offenders == []


def test_hivemind_timers_use_the_clock_interface() -> None:
    offenders = [f"{p.relative_to(REPO)}:{u.line} {u.what}" for p in _files(HIVEMIND)
                 if p != CLOCK_MODULE for u in timer_uses(p.read_text())]
    assert offenders == []


def test_the_world_format_reader_imports_nothing_of_the_project() -> None:
    path = HIVEMIND / "worldfile.py"
    project = {"hil", "hivemind", "firmware_emu"}
    assert [u.what for u in _imports_of(path) if u.what.split(".")[0] in project] == []


def test_hil_packages_import_only_those_below_them() -> None:
    offenders = []
    for path in _files(HIL):
        parts = path.relative_to(HIL).parts
        if len(parts) < 2:
            continue  # hil/__init__.py and hil/cli.py sit above every package
        mine = HIL_LAYERS.index(parts[0])
        for use in _imports_of(path):
            target = use.what.split(".")
            if target[0] == "hil" and len(target) > 1 and target[1] in HIL_LAYERS \
                    and HIL_LAYERS.index(target[1]) > mine:
                offenders.append(f"{path.relative_to(REPO)}:{use.line} imports {use.what}")
    assert offenders == []


def test_every_hil_package_says_what_it_owns() -> None:
    for layer in HIL_LAYERS:
        doc = ast.get_docstring(ast.parse((HIL / layer / "__init__.py").read_text()))
        assert doc and len(doc) > 40, f"hil/{layer}/__init__.py needs an opening comment"


# -- the shape of the code ---------------------------------------------------------------------
LONGEST_FUNCTION = 80  # lines
EXEMPT = {REPO / "hivemind" / "roles" / "_compiler.py"}  # code generation reads as one piece


def _code_files() -> list[Path]:
    return [p for pkg in ("hil", "hivemind", "firmware_emu") for p in _files(REPO / pkg)]


def long_functions(source: str, limit: int = LONGEST_FUNCTION) -> list[str]:
    return [f"{n.name} ({n.end_lineno - n.lineno + 1} lines)" for n in ast.walk(ast.parse(source))
            if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef) and n.end_lineno
            and n.end_lineno - n.lineno + 1 > limit]


def test_no_function_is_over_80_lines() -> None:
    offenders = [f"{p.relative_to(REPO)}: {f}" for p in _code_files() if p not in EXEMPT
                 for f in long_functions(p.read_text())]
    assert offenders == []


def test_no_class_name_is_defined_twice() -> None:
    where: dict[str, list[str]] = {}
    for path in _code_files():
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.ClassDef):
                where.setdefault(node.name, []).append(str(path.relative_to(REPO)))
    assert {name: paths for name, paths in where.items() if len(paths) > 1} == {}


def test_the_shape_checks_refuse() -> None:
    body = "\n".join(f"    x{i} = {i}" for i in range(LONGEST_FUNCTION))
    assert long_functions(f"def f():\n{body}\n") == [f"f ({LONGEST_FUNCTION + 1} lines)"]
    assert long_functions("def g():\n    return 1\n") == []
