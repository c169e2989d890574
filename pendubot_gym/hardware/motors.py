"""T-motor AK-series motors in MIT mode: the value ranges of each motor type, as data.

A command packs a position (rad), a velocity (rad/s), the gains ``kp`` (N m/rad) and ``kd``
(N m s/rad) and a feed-forward torque (N m) into fixed-point fields scaled over these ranges; a
reply packs position, velocity and torque over the same ranges. ``direction`` is the firmware's
axis direction (``-1``: the motor counts clockwise seen from the output side), applied to
positions, velocities and torques both ways. The figures are those of the motor driver
``mini-cheetah-motor-driver-socketcan`` 0.4.3 (``motor_driver.canmotorlib``), the driver
RealAIGym's rigs run.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["MotorType", "MOTOR_TYPES", "motor_type"]


@dataclass(frozen=True)
class MotorType:
    """Ranges of one motor type and firmware: ``(min, max)`` of position (rad), velocity (rad/s),
    ``kp`` (N m/rad), ``kd`` (N m s/rad) and torque (N m); the firmware's axis ``direction``
    (``1`` or ``-1``); ``reply_bytes``: the length of a status reply (6, or 8 with temperature
    and error code)."""

    name: str
    position: tuple[float, float]
    velocity: tuple[float, float]
    kp: tuple[float, float]
    kd: tuple[float, float]
    torque: tuple[float, float]
    direction: int
    reply_bytes: int = 6


def _t(name: str, p: float, v: float, t: float, direction: int, reply_bytes: int = 6) -> MotorType:
    return MotorType(name, (-p, p), (-v, v), (0.0, 500.0), (0.0, 5.0), (-t, t), direction, reply_bytes)


#: The motor types by name (firmware version after ``_V``: ``V1p1`` is 1.1).
MOTOR_TYPES: dict[str, MotorType] = {m.name: m for m in (
    _t("AK80_6_V1", 95.5, 45.0, 18.0, -1),
    _t("AK80_6_V1p1", 12.5, 22.5, 12.0, -1),
    _t("AK80_6_V2", 12.5, 76.0, 12.0, 1),
    _t("AK80_9_V1p1", 12.5, 22.5, 18.0, 1),
    _t("AK80_9_V2", 12.5, 25.64, 18.0, 1),
    _t("AK70_10_V1p1", 12.5, 50.0, 24.0, 1),
    _t("AK10_9_V1p1", 12.5, 50.0, 65.0, -1, reply_bytes=8),
)}


def motor_type(name: str | MotorType) -> MotorType:
    """The :class:`MotorType` named ``name`` (:data:`MOTOR_TYPES`); ``ValueError`` naming the known ones."""
    if isinstance(name, MotorType):
        return name
    try:
        return MOTOR_TYPES[name]
    except KeyError:
        raise ValueError(f"unknown motor type {name!r}; known: {', '.join(MOTOR_TYPES)}") from None
