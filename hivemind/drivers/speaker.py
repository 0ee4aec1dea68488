"""The robot's voice, picked by URL: ``log`` (default: a log line the testbed collects) or
``cmd:PROGRAM`` (on hardware, e.g. ``cmd:espeak-ng``: the text goes as its argument)."""

from __future__ import annotations

import logging
import shlex
import subprocess
from typing import Protocol

log = logging.getLogger("hivemind.speech")

SPEAKER_FORMS = ("log", "cmd:PROGRAM [ARGS]")


class Speaker(Protocol):
    def say(self, text: str) -> None: ...

    def close(self) -> None: ...


class LogSpeaker:
    """Speech as a log line: ``SAY robot 2: Hello from pinku``."""

    def __init__(self, robot_id: int = 0) -> None:
        self.robot_id = robot_id
        self.said: list[str] = []

    def say(self, text: str) -> None:
        self.said.append(text)
        log.warning("SAY robot %d: %s", self.robot_id, text)

    def close(self) -> None:
        pass


class CommandSpeaker:
    """Runs a text-to-speech program per line, without waiting for it to finish."""

    def __init__(self, argv: list[str]) -> None:
        self.argv = argv
        self._procs: list[subprocess.Popen[bytes]] = []

    def say(self, text: str) -> None:
        self._procs = [p for p in self._procs if p.poll() is None]
        try:
            self._procs.append(subprocess.Popen([*self.argv, text], stdin=subprocess.DEVNULL,
                                                stdout=subprocess.DEVNULL))
        except OSError as exc:
            log.error("speaker %s failed: %s (said: %s)", self.argv[0], exc, text)

    def close(self) -> None:
        for p in self._procs:
            p.wait()


def open_speaker(url: str = "log", robot_id: int = 0) -> Speaker:
    if url in ("", "log"):
        return LogSpeaker(robot_id)
    if url.startswith("cmd:") and url[4:].strip():
        return CommandSpeaker(shlex.split(url[4:]))
    raise ValueError(f"unknown speaker URL {url!r}; accepted forms: {', '.join(SPEAKER_FORMS)}")
