"""pybullet, imported in this one place without its banner.

pybullet's C extension prints ``pybullet build time: ...`` when it is imported, on the
process's own standard error (the file descriptor, not ``sys.stderr``), so every command
that imports it -- ``hil --help``, a refused option -- would open its stderr with a line that
is not about the command. Here the import runs with file descriptors 1 and 2 pointed at
``/dev/null`` (C's own buffers flushed before they are pointed back); every module takes
``pb`` from here. An import that fails still raises, after the descriptors are back.
"""

from __future__ import annotations

import ctypes
import os
import sys
from types import ModuleType

_libc = ctypes.CDLL(None)


def _quiet_import() -> ModuleType:
    sys.stdout.flush()
    sys.stderr.flush()
    saved = (os.dup(1), os.dup(2))
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        import pybullet

        _libc.fflush(None)  # the banner, if C buffered it, goes to /dev/null too
        module: ModuleType = pybullet
        return module
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)


pb: ModuleType = _quiet_import()
