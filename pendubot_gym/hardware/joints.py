"""Which motor drives which joint, and the change between the motors' frames and the paper's
coordinates.

A motor reads 0 where it was zeroed, with the pendubot hanging at rest, and counts in its own
``direction`` (``1``: counter-clockwise seen as the paper draws the arm, ``-1``: clockwise). So
``qa = d_s p_s - pi/2`` (the shoulder link from the horizontal), ``qu = d_e p_e`` (the elbow
relative to link 1), velocities alike, and a joint torque ``tau`` is the motor torque
``d tau``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pendubot_gym.hardware.motors import MotorType, motor_type

__all__ = ["Joint", "Joints"]


@dataclass(frozen=True)
class Joint:
    """One joint's motor: CAN id (1..127), type and mounting direction (``1`` or ``-1``)."""

    motor_id: int
    motor: MotorType
    direction: int = 1

    def __post_init__(self) -> None:
        if not 1 <= self.motor_id <= 127:
            raise ValueError(f"motor id must be in 1..127, got {self.motor_id!r}")
        if self.direction not in (1, -1):
            raise ValueError(f"motor direction must be 1 or -1, got {self.direction!r}")


@dataclass(frozen=True)
class Joints:
    """The shoulder's (actuated) and the elbow's motor; by default ids 1 and 2, AK80-6 V1.1
    (RealAIGym's C.1 rig), both counting counter-clockwise."""

    shoulder: Joint = field(default_factory=lambda: Joint(1, motor_type("AK80_6_V1p1")))
    elbow: Joint = field(default_factory=lambda: Joint(2, motor_type("AK80_6_V1p1")))

    def __post_init__(self) -> None:
        if self.shoulder.motor_id == self.elbow.motor_id:
            raise ValueError(f"the shoulder and the elbow motor have the same id {self.shoulder.motor_id}")

    @property
    def both(self) -> tuple[Joint, Joint]:
        return self.shoulder, self.elbow

    def state(self, positions: tuple[float, float], velocities: tuple[float, float]) -> tuple[float, ...]:
        """``(qa, qu, dqa, dqu)`` (rad, rad/s) of the motors' ``positions`` and ``velocities``
        (shoulder, elbow)."""
        ds, de = self.shoulder.direction, self.elbow.direction
        return (ds * positions[0] - math.pi / 2, de * positions[1], ds * velocities[0], de * velocities[1])

    def motor_state(self, x: tuple[float, ...]) -> tuple[tuple[float, float], tuple[float, float]]:
        """The motors' ``(positions, velocities)`` of a joint state ``x = (qa, qu, dqa, dqu)``."""
        ds, de = self.shoulder.direction, self.elbow.direction
        return (ds * (x[0] + math.pi / 2), de * x[1]), (ds * x[2], de * x[3])
