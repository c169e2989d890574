"""The loop's safety: limits on the torque sent, on the state measured, and a watchdog.

* the shoulder torque is clipped to ``torque`` (N m) and its change per iteration to
  ``torque_rate * dt`` (N m/s): :func:`limit_torque`;
* a joint past ``position`` (rad from hanging, either joint) or a speed past ``velocity``
  (rad/s) stops the run: :func:`state_violation`;
* :class:`Watchdog` stops it on ``missed_replies`` consecutive iterations with a reply missing
  (none within ``reply_timeout`` s), on the shoulder motor's reply bit for bit unchanged over
  ``stale_replies`` iterations while its command exceeds ``stale_torque`` (a frozen encoder: a
  free arm moves under that torque; the elbow's own friction may hold it still relative to
  link 1, so its encoder cannot be judged so), and on ``max_overruns`` consecutive
  iterations that ended past their deadline.

A stop damps (both motors ``kd = damping`` N m s/rad towards zero speed, no torque) for
``damp_time`` s, then disables them. So the motors are disabled at most this long after a fault
(``dt`` the loop's period): a limit passed, the policy raising or a signal, ``dt + damp_time``;
missing replies, ``missed_replies (dt + reply_timeout) + damp_time`` (the damping waits at most
``dt / 2`` for each reply, so a silent motor does not stretch it beyond its rate); a frozen encoder,
``stale_replies dt + damp_time``; overruns, the overrunning iterations and ``damp_time``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

__all__ = ["Limits", "limit_torque", "state_violation", "start_violation", "Watchdog"]


@dataclass(frozen=True)
class Limits:
    """The safety limits and the stop (see the module docstring); units N m, N m/s, rad, rad/s, s."""

    torque: float = 6.0
    torque_rate: float = 2000.0
    position: float = 3 * math.pi
    velocity: float = 20.0
    reply_timeout: float = 0.01
    missed_replies: int = 3
    stale_replies: int = 50
    stale_torque: float = 0.3
    max_overruns: int = 10
    damping: float = 0.5
    damp_time: float = 0.5
    start_position: float = 0.1
    start_velocity: float = 0.2

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"limit {f.name} must be a finite number >= 0, got {value!r}")
        for name in ("torque", "torque_rate", "position", "velocity", "reply_timeout"):
            if getattr(self, name) <= 0:
                raise ValueError(f"limit {name} must be > 0, got {getattr(self, name)!r}")
        for name in ("missed_replies", "stale_replies", "max_overruns"):
            if int(getattr(self, name)) != getattr(self, name) or getattr(self, name) < 1:
                raise ValueError(f"limit {name} must be an integer >= 1, got {getattr(self, name)!r}")

    def as_dict(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def limit_torque(tau: float, previous: float, limits: Limits, dt: float) -> float:
    """``tau`` (N m) clipped to ``+-limits.torque`` and to within ``limits.torque_rate * dt`` of
    ``previous``; a non-finite ``tau`` raises ``ValueError``."""
    if not math.isfinite(tau):
        raise ValueError(f"the policy's torque is not finite: {tau!r}")
    step = limits.torque_rate * dt
    tau = min(max(tau, previous - step), previous + step)
    return min(max(tau, -limits.torque), limits.torque)


def state_violation(x: tuple[float, ...], limits: Limits) -> str | None:
    """What of the measured ``x = (qa, qu, dqa, dqu)`` breaks the limits, or ``None``."""
    qa, qu, dqa, dqu = x
    if abs(qa + math.pi / 2) > limits.position:
        return f"shoulder position {qa + math.pi / 2:.3f} rad from hanging past the limit {limits.position:g}"
    if abs(qu) > limits.position:
        return f"elbow position {qu:.3f} rad past the limit {limits.position:g}"
    if abs(dqa) > limits.velocity:
        return f"shoulder velocity {dqa:.2f} rad/s past the limit {limits.velocity:g}"
    if abs(dqu) > limits.velocity:
        return f"elbow velocity {dqu:.2f} rad/s past the limit {limits.velocity:g}"
    return None


def start_violation(x: tuple[float, ...], limits: Limits) -> str | None:
    """Why ``x`` is no start (not within ``start_position`` rad of hanging on both joints, or
    moving faster than ``start_velocity`` rad/s), or ``None``."""
    qa, qu, dqa, dqu = x
    far = max(abs(qa + math.pi / 2), abs(qu))
    if far > limits.start_position:
        return (f"not hanging: shoulder {qa + math.pi / 2:.3f} rad from hanging, elbow {qu:.3f} rad "
                f"(start within {limits.start_position:g} rad)")
    if max(abs(dqa), abs(dqu)) > limits.start_velocity:
        return f"not at rest: speeds {dqa:.3f}, {dqu:.3f} rad/s (start below {limits.start_velocity:g} rad/s)"
    return None


class Watchdog:
    """Counts missed replies, an unchanged measurement and overruns (see the module docstring)."""

    def __init__(self, limits: Limits) -> None:
        self.limits = limits
        self.missed = 0
        self.overruns = 0
        self.same = 0
        self._last: bytes | None = None

    def replies(self, raw: tuple[bytes | None, ...], torque: float) -> str | None:
        """After an iteration's replies (``None`` for a missing one) with shoulder command
        ``torque`` (N m): a reason to stop, or ``None``."""
        lim = self.limits
        if any(r is None for r in raw):
            self.missed += 1
            if self.missed >= lim.missed_replies:
                return f"{self.missed} consecutive iterations with a missing reply (timeout {lim.reply_timeout:g} s)"
            return None
        self.missed = 0
        key = raw[0][1:6]  # the shoulder motor's position, velocity and torque fields
        self.same = self.same + 1 if abs(torque) > lim.stale_torque and key == self._last else 0
        self._last = key
        if self.same >= lim.stale_replies:
            return (f"stale measurement: the shoulder motor's reply unchanged {self.same} times while commanding "
                    f"{torque:.2f} N m (a frozen encoder?)")
        return None

    def deadline(self, overrun: bool) -> str | None:
        """After an iteration that ended past its deadline (``overrun``) or not: a reason or ``None``."""
        self.overruns = self.overruns + 1 if overrun else 0
        if self.overruns >= self.limits.max_overruns:
            return f"{self.overruns} consecutive deadlines missed"
        return None
