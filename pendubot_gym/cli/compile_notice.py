"""Feedback while numba compiles: :func:`compile_notice` says so on stderr, with the seconds
elapsed, from the moment a compilation has run for half a second until it ends.

The kernel and the envs' compiled steps are cached by numba (``cache=True``): only a command's
first run on a machine compiles them (about a minute on 2 busy cores, more under load); later runs
load them in milliseconds and see nothing of this. numba reports a compilation (and not a load
from its cache) through its ``numba:compile`` event, which is what is listened to here.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import IO

from numba.core import event

from pendubot_gym.cli.common import clear_status

__all__ = ["MESSAGE", "compile_notice"]

#: What the notice says (then the seconds elapsed).
MESSAGE = "compiling the simulator (first run only; later runs load it from numba's cache)"


class _Watch(event.Listener):
    """Counts nested compilations (a function compiles those it calls inside its own) and keeps
    the start of the outermost one (``perf_counter`` s)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.depth = 0
        self.since: float | None = None

    def on_start(self, ev: event.Event) -> None:
        with self.lock:
            if self.depth == 0:
                self.since = time.perf_counter()
            self.depth += 1

    def on_end(self, ev: event.Event) -> None:
        with self.lock:
            self.depth = max(self.depth - 1, 0)
            if self.depth == 0:
                self.since = None

    def running_for(self) -> float | None:
        """Seconds the current compilation has run, None when none runs."""
        with self.lock:
            return None if self.since is None else time.perf_counter() - self.since


@contextmanager
def compile_notice(stream: IO[str] | None = None, after: float = 0.5, every: float = 1.0) -> Iterator[None]:
    """Inside the block, a compilation that runs longer than ``after`` s prints :data:`MESSAGE`
    on ``stream`` (default ``sys.stderr``) and the seconds elapsed every ``every`` s (on a
    terminal one line rewritten in place, else a line every 10 s), then one line with the time it
    took. Nothing is printed when everything loads from numba's cache."""
    out = stream if stream is not None else sys.stderr
    tty = bool(getattr(out, "isatty", lambda: False)())
    watch, stop = _Watch(), threading.Event()
    state = {"shown": False, "last": 0.0, "began": 0.0}

    def tick() -> None:
        while not stop.wait(min(every, 0.25)):
            running = watch.running_for()
            if running is None:
                if state["shown"]:
                    _finish()
                continue
            if running < after:
                continue
            if not state["shown"]:
                state["shown"], state["last"], state["began"] = True, running, time.perf_counter() - running
                clear_status()  # a command's transient status line gives way
                out.write(f"{MESSAGE}: {running:.0f} s" if tty else f"{MESSAGE} ...\n")
                out.flush()
            elif running - state["last"] >= (every if tty else 10.0):
                state["last"] = running
                out.write(f"\r{MESSAGE}: {running:.0f} s" if tty else f"  {running:.0f} s\n")
                out.flush()

    def _finish() -> None:
        state["shown"] = False
        took = time.perf_counter() - state["began"]
        out.write(f"{chr(13) if tty else ''}compiled the simulator in {took:.0f} s" + " " * 40 + "\n")
        out.flush()

    thread = threading.Thread(target=tick, name="compile-notice", daemon=True)
    with event.install_listener("numba:compile", watch):
        thread.start()
        try:
            yield
        finally:
            stop.set()
            thread.join()
            if state["shown"]:
                _finish()
