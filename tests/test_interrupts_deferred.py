"""``interrupts_deferred``: a real Ctrl-C or SIGTERM sent to this process during the block
lets the block finish, then unwinds as the signal would have; the handlers are put back."""

from __future__ import annotations

import os
import signal

import pytest

from hivemind.command_line import Terminated, interrupts_deferred


@pytest.mark.parametrize(("signum", "raised"), [(signal.SIGINT, KeyboardInterrupt),
                                                (signal.SIGTERM, Terminated)])
def test_a_signal_in_the_block_is_raised_when_the_block_is_done(
        signum: int, raised: type[BaseException]) -> None:
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    finished = False
    with pytest.raises(raised) as caught, interrupts_deferred():
        os.kill(os.getpid(), signum)  # handled at the next bytecode, here in the block
        finished = True
    assert finished and type(caught.value) is raised
    assert {s: signal.getsignal(s) for s in before} == before


def test_a_block_without_a_signal_runs_as_usual() -> None:
    with interrupts_deferred():
        value = 1
    assert value == 1 and signal.getsignal(signal.SIGINT) is signal.default_int_handler
