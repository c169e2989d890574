"""The loop's clocks: wall time (a rig, the timing benchmark), or simulated time that moves
only at the loop's waits (tests, studies on the software rig).

Both give ``now()`` in seconds since they were made and ``wait_until(t)``.
"""

from __future__ import annotations

import time

__all__ = ["RealClock", "SteppedClock"]

#: How long before a deadline :meth:`RealClock.wait_until` stops sleeping and spins (s): a sleep
#: may overshoot by the scheduler's granularity, a spin does not.
SPIN = 0.0005


class RealClock:
    """Wall time (``time.perf_counter``)."""

    def __init__(self) -> None:
        self._t0 = time.perf_counter()

    def now(self) -> float:
        return time.perf_counter() - self._t0

    def wait_until(self, t: float) -> None:
        """Sleep, then spin the last :data:`SPIN` s, until ``now() >= t``."""
        left = t - self.now()
        if left > SPIN:
            time.sleep(left - SPIN)
        while self.now() < t:
            pass


class SteppedClock:
    """Simulated time that moves only at waits: ``now()`` stays at the last deadline waited for
    while the loop works. A loop and a software rig sharing it run as if every iteration took no
    time, whatever the machine's load: the closed loop of a run is then reproducible, and a run
    takes only its work. Latencies measured on it are zero; time them on :class:`RealClock`."""

    def __init__(self) -> None:
        self._t = 0.0

    def now(self) -> float:
        return self._t

    def wait_until(self, t: float) -> None:
        if t > self._t:
            self._t = t
