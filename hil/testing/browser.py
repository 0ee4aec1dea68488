"""Headless Chromium screenshots of pages the testbed serves (viewer, status pages).

A real browser is a real part: when Debian's ``chromium`` is missing this raises
rather than letting a test skip quietly. Flags follow what works on a machine
with no GPU and no network: software WebGL (SwiftShader), no background
networking, a fresh profile per shot.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

CANDIDATES = ("chromium", "chromium-browser", "google-chrome")


def chromium_path() -> str:
    for name in CANDIDATES:
        path = shutil.which(name)
        if path:
            return path
    raise FileNotFoundError(
        "headless Chromium is needed for browser tests: apt-get install -y chromium")


def screenshot(url: str, png: str | Path, *, width: int = 1000, height: int = 600,
               wait_ms: int = 4000, timeout: float = 90.0) -> Path:
    """Load ``url`` in headless Chromium and save a screenshot to ``png``."""
    png = Path(png)
    with tempfile.TemporaryDirectory(prefix="hil-chromium-") as profile:
        cmd = [
            chromium_path(), "--headless", "--no-sandbox", "--disable-gpu",
            "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            "--no-first-run", "--disable-dev-shm-usage", f"--user-data-dir={profile}",
            f"--window-size={width},{height}", f"--virtual-time-budget={wait_ms}",
            f"--screenshot={png}", url,
        ]
        result = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                                stdin=subprocess.DEVNULL)
    if result.returncode != 0 or not png.exists():
        raise RuntimeError(f"chromium failed ({result.returncode}): {result.stderr[-1500:]}")
    return png
