"""Device URLs: every form opens, and anything else is a clear error listing the forms."""

from __future__ import annotations

import logging
import sys

import pytest

from hivemind.drivers.camera import open_camera
from hivemind.drivers.speaker import CommandSpeaker, LogSpeaker, open_speaker


def test_log_speaker_logs_what_is_said(caplog: pytest.LogCaptureFixture) -> None:
    speaker = open_speaker("log", robot_id=2)
    assert isinstance(speaker, LogSpeaker)
    with caplog.at_level(logging.INFO, logger="hivemind.speech"):
        speaker.say("Hello from pinku")
    assert "SAY robot 2: Hello from pinku" in caplog.text
    assert speaker.said == ["Hello from pinku"]


def test_command_speaker_runs_the_program(tmp_path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "said.txt"
    script = f"import sys; open({str(out)!r}, 'a').write(sys.argv[1] + '\\n')"
    speaker = open_speaker(f"cmd:{sys.executable} -c \"{script}\"")
    assert isinstance(speaker, CommandSpeaker)
    speaker.say("Intruder alert")
    speaker.close()  # waits for the program
    assert out.read_text() == "Intruder alert\n"


def test_unknown_speaker_lists_the_forms() -> None:
    with pytest.raises(ValueError, match=r"accepted forms: log, cmd:PROGRAM"):
        open_speaker("bluetooth://x")


def test_a_missing_frame_grabber_is_a_clear_error() -> None:
    with pytest.raises(OSError, match="camera v4l2:63: cannot open it"):
        open_camera("v4l2:63")
