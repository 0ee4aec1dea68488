"""Unix socket addresses for paths of any length.

A socket's address holds at most 107 bytes of path; a run directory deep in a user's
workspace (or pytest's) is longer. Such a path is reached through its folder opened as a
descriptor, ``/proc/self/fd/N/NAME``, which the kernel resolves to the same file.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

UNIX_PATH_MAX = 100  # bytes a socket's path may take (sun_path is 108, less the NUL)


@contextlib.contextmanager
def reachable(path: Path) -> Iterator[str]:
    """A name for ``path`` that fits a Unix socket address: the path itself, or, when it is
    longer (run directories in deep folders), the same file through an open descriptor of
    its folder, ``/proc/self/fd/N/NAME``, for as long as the bind or connect takes."""
    text = str(path)
    if len(os.fsencode(text)) <= UNIX_PATH_MAX:
        yield text
        return
    folder = os.open(path.parent, os.O_PATH)
    try:
        yield f"/proc/self/fd/{folder}/{path.name}"
    finally:
        os.close(folder)
