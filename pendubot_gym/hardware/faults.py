"""The software rig's faults, and their spelling on the command line (``KIND:MOTOR:START[:DURATION]``)."""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["FAULT_KINDS", "Fault", "parse_fault"]

#: ``drop``: no reply; ``stuck``: the reply of the fault's start, repeated (a frozen encoder);
#: ``slow``: replies ``delay`` s late (a slow motor controller).
FAULT_KINDS = ("drop", "stuck", "slow")


@dataclass(frozen=True)
class Fault:
    """A fault of the ``motor`` (``"shoulder"`` or ``"elbow"``) from ``start`` s on, for
    ``duration`` s: ``kind`` one of :data:`FAULT_KINDS`; ``delay`` (s) of a ``"slow"`` reply."""

    kind: str
    motor: str = "shoulder"
    start: float = 0.0
    duration: float = math.inf
    delay: float = 0.05

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise ValueError(f"fault kind must be one of {list(FAULT_KINDS)}, got {self.kind!r}")
        if self.motor not in ("shoulder", "elbow"):
            raise ValueError(f"fault motor must be 'shoulder' or 'elbow', got {self.motor!r}")
        if not (self.start >= 0 and self.duration > 0 and self.delay >= 0):
            raise ValueError(f"fault start and delay must be >= 0 s and duration > 0 s, got {self}")

    def active(self, t: float) -> bool:
        return self.start <= t < self.start + self.duration


def parse_fault(text: str) -> Fault:
    """``KIND:MOTOR:START[:DURATION[:DELAY]]`` (s) as a :class:`Fault`; ``ValueError`` naming the part."""
    parts = text.split(":")
    if not 3 <= len(parts) <= 5:
        raise ValueError(f"a fault is KIND:MOTOR:START[:DURATION[:DELAY]], got {text!r}")
    try:
        numbers = [float(p) for p in parts[2:]]
    except ValueError:
        raise ValueError(f"fault {text!r}: START, DURATION and DELAY must be numbers of seconds") from None
    keys = ("start", "duration", "delay")
    return Fault(parts[0], parts[1], **dict(zip(keys, numbers, strict=False)))
