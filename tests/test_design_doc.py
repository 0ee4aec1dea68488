"""``docs/design.md`` is held to the code: a doc that drifts fails here, not in a reader's head.

* the package order it states is ``hil.LAYERS`` (the one order; the layering test reads it
  too), and ``hil/__init__.py`` lists its packages in that order;
* its drawing shows every ``hil`` package;
* its table of what ``hil`` takes from ``hivemind`` is exactly the imports the code makes;
* every module, file, class, attribute and constant it names in backticks exists.

Each check is a function of the doc's text, so the tests below also show what each refuses.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import re
from functools import cache
from pathlib import Path

import pytest

from hil import LAYERS

REPO = Path(__file__).resolve().parent.parent
DOC = REPO / "docs" / "design.md"
PACKAGES = ("hil", "hivemind", "firmware_emu")
ORDER_LINE = "The order, bottom up:"
TAKES_HEADING = "### What `hil` takes from `hivemind`"


# -- the checks ----------------------------------------------------------------------------------
def order_problems(doc: str) -> list[str]:
    lines = [line for line in doc.splitlines() if line.startswith(ORDER_LINE)]
    if len(lines) != 1:
        return [f"the doc needs one line starting {ORDER_LINE!r} (has {len(lines)})"]
    stated = tuple(re.findall(r"`([a-z_]+)`", lines[0]))
    if stated != LAYERS:
        return [f"the doc's order {stated} is not hil.LAYERS {LAYERS}"]
    return []


def init_order_problems() -> list[str]:
    doc = ast.get_docstring(ast.parse((REPO / "hil" / "__init__.py").read_text())) or ""
    listed = tuple(re.findall(r"^``hil\.([a-z_]+)``$", doc, re.MULTILINE))
    return [] if listed == LAYERS else [f"hil/__init__.py lists {listed}, not {LAYERS}"]


def drawing_problems(doc: str) -> list[str]:
    blocks = re.findall(r"```\n(.*?)```", doc, re.DOTALL)
    if not blocks:
        return ["the doc has no drawing"]
    return [f"the drawing leaves out hil.{layer}" for layer in LAYERS
            if not re.search(rf"\bhil\.{layer}\b", blocks[0])]


def real_arrows() -> set[tuple[str, str]]:
    """(hil package, hivemind module or package) for every import from hil into hivemind."""
    arrows = set()
    for path in (REPO / "hil").rglob("*.py"):
        parts = path.relative_to(REPO / "hil").parts
        if len(parts) < 2:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module] if isinstance(node, ast.ImportFrom) and node.module else []
            for name in names:
                if name.startswith("hivemind."):
                    arrows.add((parts[0], ".".join(name.split(".")[:2])))
    return arrows


def documented_arrows(doc: str) -> set[tuple[str, str]]:
    section = doc.split(TAKES_HEADING, 1)[1].split("\n#", 1)[0] if TAKES_HEADING in doc else ""
    arrows = set()
    for row in re.findall(r"^\| `hil\.([a-z_]+)` \|(.*)\|$", section, re.MULTILINE):
        arrows |= {(row[0], target) for target in re.findall(r"`(hivemind\.[a-z_]+)`", row[1])}
    return arrows


def arrow_problems(doc: str) -> list[str]:
    real, said = real_arrows(), documented_arrows(doc)
    return ([f"hil.{a} imports {b}: not in the doc's table" for a, b in sorted(real - said)]
            + [f"the doc says hil.{a} imports {b}; it does not" for a, b in sorted(said - real)])


def name_problems(doc: str) -> list[str]:
    return [f"`{token}` names nothing in the code" for token in sorted(set(_code_tokens(doc)))
            if not _exists(token)]


# -- names ---------------------------------------------------------------------------------------
def _code_tokens(doc: str) -> list[str]:
    """Backticked names that claim to be code: paths, dotted names, Class.attr, CONSTANTS."""
    tokens = [re.sub(r"\(.*\)$", "", raw.strip())  # a call: its function
              for raw in re.findall(r"`([^`\n]+)`", doc)]
    return [t for t in tokens if _claims_to_be_code(t)]


def _claims_to_be_code(token: str) -> bool:
    if " " in token or "=" in token or token.startswith("-"):
        return False  # a command line or an option
    if "/" in token:
        return (token.endswith((".py", "/"))
                and token.split("/")[0] in (*PACKAGES, "tests", "docs", "scripts", "worlds"))
    return bool(token.split(".")[0] in PACKAGES and "." in token
                or re.fullmatch(r"[A-Z][A-Za-z0-9]+\.[a-z_][a-z0-9_]*", token)
                or re.fullmatch(r"[A-Z][A-Z0-9]*_[A-Z0-9_]+", token))


def _exists(token: str) -> bool:
    if "/" in token:
        return (REPO / token.rstrip("/")).exists()
    if token.split(".")[0] in PACKAGES:
        return _dotted_exists(token)
    if "." in token:
        cls, attr = token.split(".")
        return any(attr in members for members in _classes().get(cls, []))
    return token in _constants()


def _dotted_exists(token: str) -> bool:
    parts = token.split(".")
    for cut in range(len(parts), 0, -1):
        module_name = ".".join(parts[:cut])
        try:
            if importlib.util.find_spec(module_name) is None:
                continue
        except ModuleNotFoundError:  # a name inside a module, not a submodule
            continue
        value: object = importlib.import_module(module_name)
        rest = parts[cut:]
        for i, attr in enumerate(rest):
            if not hasattr(value, attr):  # an instance attribute, named last, is one too
                return (isinstance(value, type) and i == len(rest) - 1
                        and attr in _members_of(value.__name__))
            value = getattr(value, attr)
        return True
    return False


def _members_of(cls: str) -> set[str]:
    return set().union(*_classes().get(cls, [set()]))


@cache
def _modules() -> list[ast.Module]:
    return [ast.parse(p.read_text()) for pkg in PACKAGES for p in (REPO / pkg).rglob("*.py")]


@cache
def _classes() -> dict[str, list[set[str]]]:
    """Each class name in the project, with the names defined on it: methods, class-level
    names and every ``self.X`` assigned in its methods."""
    found: dict[str, list[set[str]]] = {}
    for tree in _modules():
        for node in ast.walk(tree):
            if isinstance(node, ast.ClassDef):
                members = {n.name for n in node.body
                           if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)}
                members |= {t.id for n in node.body if isinstance(n, ast.Assign | ast.AnnAssign)
                            for t in (n.targets if isinstance(n, ast.Assign) else [n.target])
                            if isinstance(t, ast.Name)}
                members |= {t.attr for n in ast.walk(node) if isinstance(n, ast.Attribute)
                            and isinstance(n.ctx, ast.Store) and isinstance(n.value, ast.Name)
                            and n.value.id == "self" for t in [n]}
                found.setdefault(node.name, []).append(members)
    return found


@cache
def _constants() -> set[str]:
    return {t.id for tree in _modules() for n in tree.body
            if isinstance(n, ast.Assign | ast.AnnAssign)
            for t in (n.targets if isinstance(n, ast.Assign) else [n.target])
            if isinstance(t, ast.Name)}


# -- the doc as it stands ------------------------------------------------------------------------
def test_the_doc_states_the_one_package_order() -> None:
    assert order_problems(DOC.read_text()) == []
    assert init_order_problems() == []


def test_the_drawing_shows_every_package() -> None:
    assert drawing_problems(DOC.read_text()) == []


def test_the_doc_lists_exactly_what_hil_takes_from_hivemind() -> None:
    assert arrow_problems(DOC.read_text()) == []


def test_every_name_the_doc_gives_exists() -> None:
    assert name_problems(DOC.read_text()) == []


# -- what each check refuses ---------------------------------------------------------------------
def _drifted(old: str, new: str) -> str:
    doc = DOC.read_text()
    assert old in doc, f"the drift test needs {old!r} in the doc"
    return doc.replace(old, new, 1)


def test_a_reordered_package_list_is_refused() -> None:
    doc = _drifted("`testing`, `campaign`", "`campaign`, `testing`")
    assert order_problems(doc)


def test_a_package_left_out_of_the_drawing_is_refused() -> None:
    doc = DOC.read_text()
    drawing = re.findall(r"```\n(.*?)```", doc, re.DOTALL)[0]
    doc = doc.replace(drawing, drawing.replace("hil.campaign", "hil.c"), 1)
    assert drawing_problems(doc) == ["the drawing leaves out hil.campaign"]


def test_an_arrow_missing_from_the_table_is_refused() -> None:
    doc = _drifted("| `hil.view` | `hivemind.worldfile` |", "| `hil.view` | `hivemind.nothing` |")
    problems = arrow_problems(doc)
    assert any("not in the doc's table" in p for p in problems)
    assert any("it does not" in p for p in problems)


@pytest.mark.parametrize("name", ["Testbed._robot_did", "COMMAND_MODULES",
                                  "hil.run.testbed.describe_summary", "hil/run/nothing.py",
                                  "hivemind.behaviors.Pilot.no_such_method"])
def test_a_name_that_does_not_exist_is_refused(name: str) -> None:
    doc = DOC.read_text() + f"\nSee `{name}`.\n"
    assert name_problems(doc) == [f"`{name}` names nothing in the code"]
