"""How a world draws its cameras: pybullet's TinyRenderer, or OpenGL through its EGL plugin.

``tiny`` (the default) draws on the CPU in pybullet itself: the same pixels on every machine,
which the determinism tests rely on. ``egl`` loads pybullet's ``eglRenderer`` plugin into
the world's physics client and draws with OpenGL: on a GPU where the machine has one, or
on Mesa's llvmpipe (software OpenGL on every core) where it has only ``libEGL``. A machine
with neither gets TinyRenderer and a line saying why (``RendererUnavailable``).

The plugin prints its OpenGL banner on the process's standard output (C ``printf``), which
would land in the middle of a command's JSON: it is caught while the plugin loads and
read for the device's name (``EglRenderer.device``: "llvmpipe (LLVM 15.0.6, 256 bits)",
or the GPU's), and kept off the real stdout at load, at the first frames and at the end.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import importlib.util
import os
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass

RENDERERS = ("tiny", "egl")
_libc = ctypes.CDLL(None)


class RendererUnavailable(RuntimeError):
    """The renderer asked for cannot draw on this machine (the message says why)."""


@dataclass(frozen=True)
class EglRenderer:
    plugin: int
    device: str  # the OpenGL renderer string: a GPU's name, or llvmpipe


def load_egl(client: int) -> EglRenderer:
    """Load the EGL plugin into ``client``; RendererUnavailable if it cannot draw here.

    Where EGL cannot start, the plugin ends the whole process (``exit(1)``, "failed to EGL
    with glad"), so a child process tries it first, once (``probe_egl``)."""
    from hil.world.bullet import pb  # here: the commands' --help names the renderers without it

    origin, device = probe_egl()
    with caught_stdout():
        plugin = pb.loadPlugin(origin, "_eglRendererPlugin", physicsClientId=client)
    if plugin < 0:
        raise RendererUnavailable("pybullet's EGL plugin did not load")
    return EglRenderer(plugin, device)


@functools.cache
def probe_egl() -> tuple[str, str]:
    """The plugin's file and the OpenGL device it draws on, tried in a child process;
    RendererUnavailable, saying why, where it cannot draw."""
    spec = importlib.util.find_spec("eglRenderer")
    if spec is None or spec.origin is None:
        raise RendererUnavailable("this pybullet has no eglRenderer plugin")
    try:
        child = subprocess.run([sys.executable, "-c", _PROBE, spec.origin],
                               capture_output=True, text=True, timeout=PROBE_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        raise RendererUnavailable(f"EGL did not start within {PROBE_TIMEOUT_S:g} s") from None
    said = (child.stdout + child.stderr).splitlines()
    if child.returncode != 0 or "drew" not in said:
        why = next((line for line in said if "EGL" in line and "build time" not in line),
                   f"exit code {child.returncode}")
        raise RendererUnavailable(f"EGL cannot draw on this machine ({why.strip()})")
    device = next((line.split("=", 1)[1].strip() for line in said
                   if line.startswith("Renderer")), "unknown OpenGL device")
    return spec.origin, device


PROBE_TIMEOUT_S = 30.0
_PROBE = """
import sys, pybullet as pb
client = pb.connect(pb.DIRECT)
if pb.loadPlugin(sys.argv[1], "_eglRendererPlugin", physicsClientId=client) < 0:
    sys.exit(3)
pb.getCameraImage(8, 8, renderer=pb.ER_BULLET_HARDWARE_OPENGL, physicsClientId=client)
print("drew", flush=True)
"""


def obj_text(vertices: list[list[float]], normals: list[list[float]], indices: list[int]
             ) -> str:
    """Triangles as a Wavefront OBJ file (what the EGL plugin reads meshes from)."""
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in vertices]
    lines += [f"vn {x!r} {y!r} {z!r}" for x, y, z in normals]
    for a, b, c in zip(*(iter(i + 1 for i in indices),) * 3, strict=True):
        lines += [f"f {a}//{a} {b}//{b} {c}//{c}", f"f {a}//{a} {c}//{c} {b}//{b}"]
    return "\n".join(lines) + "\n"


@contextlib.contextmanager
def caught_stdout() -> Iterator[list[str]]:
    """Standard output at the file-descriptor level (where C code writes) into a list of
    lines, filled when the block ends."""
    lines: list[str] = []
    sys.stdout.flush()
    saved = os.dup(1)
    with tempfile.TemporaryFile() as caught:
        os.dup2(caught.fileno(), 1)
        try:
            yield lines
        finally:
            _libc.fflush(None)  # C's own buffer, or it would reach the real stdout later
            os.dup2(saved, 1)
            os.close(saved)
            caught.seek(0)
            lines.extend(caught.read().decode(errors="replace").splitlines())
