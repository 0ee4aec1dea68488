"""The files the project ships under ``worlds/``, found from any folder.

A default such as ``worlds/nu-3west.toml`` names a file relative to the checkout; a user who
runs ``hil run`` or ``hil view`` from another folder means the shipped file, not one in the
folder they happen to be in (unless it is there).
"""

from __future__ import annotations

from pathlib import Path

CHECKOUT = Path(__file__).resolve().parents[2]
DEFAULT_WORLD = "worlds/nu-3west.toml"
DEFAULT_SCENARIO = "worlds/scenarios/find-green.toml"


def shipped(relative: str) -> str:
    """``relative`` from the working folder if it is there, else from this checkout."""
    here = Path(relative)
    if here.is_file() or here.is_absolute():
        return str(here)
    return str(CHECKOUT / relative)
