"""The notice while numba compiles: said on stderr as soon as a compilation runs, nothing when
everything loads from numba's cache."""

from __future__ import annotations

import io
import threading

from numba.core import event

from pendubot_gym.cli.compile_notice import MESSAGE, compile_notice


def test_a_compilation_is_announced_and_its_end_reported():
    out = io.StringIO()
    ended = threading.Event()
    with compile_notice(stream=out, after=0.0, every=0.05):
        event.start_event("numba:compile")
        ended.wait(0.6)  # a compilation in progress, as numba reports one
        event.end_event("numba:compile")
    text = out.getvalue()
    assert text.startswith(MESSAGE) and "first run only" in text
    assert text.rstrip().endswith("s") and "compiled the simulator in" in text
    assert "Traceback" not in text


def test_nothing_is_said_without_a_compilation():
    out = io.StringIO()
    with compile_notice(stream=out, after=0.0, every=0.05):
        threading.Event().wait(0.2)
    assert out.getvalue() == ""
