"""The MIT-mode CAN protocol of T-motor AK-series motors: frames to bytes and back.

* special frames (8 bytes): :data:`ENABLE` (motor mode on), :data:`DISABLE` (off),
  :data:`ZERO` (the present position becomes 0); the motor answers each with a status reply;
* a command (8 bytes, big-endian bit fields): position 16 bits, velocity 12, ``kp`` 12, ``kd`` 12,
  feed-forward torque 12; the motor applies ``kp (p - p_meas) + kd (v - v_meas) + torque``;
* a reply (6 bytes, 8 on motors that add temperature and an error code): the motor id, position
  16 bits, velocity 12, torque 12.

Values are in the motor's own frame (rad, rad/s, N m at the output shaft), scaled over the ranges
of its :class:`~pendubot_gym.hardware.motors.MotorType` and the firmware's axis direction applied,
exactly as ``motor_driver.canmotorlib`` does (the conversion truncates toward zero). A command
value outside its range or not finite raises ``ValueError`` naming the field: nothing is clipped
silently; clipping to a safe range is the control loop's job.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from pendubot_gym.hardware.motors import MotorType

__all__ = ["ENABLE", "DISABLE", "ZERO", "SPECIAL_FRAMES", "Command", "Reply", "encode_command", "decode_command",
           "encode_reply", "decode_reply", "to_uint", "to_float"]

ENABLE = bytes.fromhex("FFFFFFFFFFFFFFFC")
DISABLE = bytes.fromhex("FFFFFFFFFFFFFFFD")
ZERO = bytes.fromhex("FFFFFFFFFFFFFFFE")
SPECIAL_FRAMES = {ENABLE: "enable", DISABLE: "disable", ZERO: "zero"}


class Command(NamedTuple):
    """A command in the motor's frame: position (rad), velocity (rad/s), ``kp`` (N m/rad),
    ``kd`` (N m s/rad), feed-forward torque (N m)."""

    position: float
    velocity: float
    kp: float
    kd: float
    torque: float


class Reply(NamedTuple):
    """A status reply in the motor's frame: motor id, position (rad), velocity (rad/s), torque (N m)."""

    motor_id: int
    position: float
    velocity: float
    torque: float


def to_uint(x: float, low: float, high: float, bits: int) -> int:
    """``x`` in ``[low, high]`` to an unsigned ``bits``-bit integer (truncated toward zero)."""
    return int(((x - low) * (2**bits - 1)) / (high - low))


def to_float(raw: int, low: float, high: float, bits: int) -> float:
    """An unsigned ``bits``-bit integer back to ``[low, high]``."""
    return ((raw * (high - low)) / (2**bits - 1)) + low


def _checked(name: str, value: float, bounds: tuple[float, float], motor: MotorType) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"command.{name} must be finite, got {value!r}")
    if not bounds[0] <= value <= bounds[1]:
        raise ValueError(f"command.{name} = {value!r} is outside the {motor.name} range [{bounds[0]}, {bounds[1]}]")
    return value


def encode_command(motor: MotorType, command: Command) -> bytes:
    """The 8 data bytes of ``command`` for ``motor`` (``ValueError`` for a value out of range)."""
    p = _checked("position", command.position, motor.position, motor) * motor.direction
    v = _checked("velocity", command.velocity, motor.velocity, motor) * motor.direction
    kp = _checked("kp", command.kp, motor.kp, motor)
    kd = _checked("kd", command.kd, motor.kd, motor)
    t = _checked("torque", command.torque, motor.torque, motor) * motor.direction
    rp = to_uint(p, *motor.position, 16)
    rv = to_uint(v, *motor.velocity, 12)
    rt = to_uint(t, *motor.torque, 12)
    # the gains scale from 0 to their maximum whatever the minimum (the firmware's convention)
    rkp = int((4095 * kp) / motor.kp[1])
    rkd = int((4095 * kd) / motor.kd[1])
    return bytes((rp >> 8, rp & 0xFF, rv >> 4, ((rv & 0xF) << 4) | (rkp >> 8), rkp & 0xFF,
                  rkd >> 4, ((rkd & 0xF) << 4) | (rt >> 8), rt & 0xFF))


def decode_command(motor: MotorType, data: bytes) -> Command:
    """A command's 8 bytes back to values (what a motor does on receiving them)."""
    if len(data) != 8:
        raise ValueError(f"a command has 8 bytes, got {len(data)}")
    rp = (data[0] << 8) | data[1]
    rv = (data[2] << 4) | (data[3] >> 4)
    rkp = ((data[3] & 0xF) << 8) | data[4]
    rkd = (data[5] << 4) | (data[6] >> 4)
    rt = ((data[6] & 0xF) << 8) | data[7]
    d = motor.direction
    return Command(d * to_float(rp, *motor.position, 16), d * to_float(rv, *motor.velocity, 12),
                   rkp * motor.kp[1] / 4095, rkd * motor.kd[1] / 4095, d * to_float(rt, *motor.torque, 12))


def encode_reply(motor: MotorType, reply: Reply) -> bytes:
    """A status reply's bytes (what a motor sends): each value to the nearest step of its field
    (so :func:`decode_reply` gives back a decoded reply exactly), values beyond the type's ranges
    saturating at them as a motor's fixed-point fields do; temperature and error code 0 where the
    type sends them."""
    d = motor.direction

    def raw(x: float, bounds: tuple[float, float], bits: int) -> int:
        x = min(max(d * float(x), bounds[0]), bounds[1])
        return round((x - bounds[0]) * (2**bits - 1) / (bounds[1] - bounds[0]))

    rp = raw(reply.position, motor.position, 16)
    rv = raw(reply.velocity, motor.velocity, 12)
    rt = raw(reply.torque, motor.torque, 12)
    data = bytes((reply.motor_id & 0xFF, rp >> 8, rp & 0xFF, rv >> 4, ((rv & 0xF) << 4) | (rt >> 8), rt & 0xFF))
    return data + bytes(motor.reply_bytes - 6)


def decode_reply(motor: MotorType, data: bytes) -> Reply:
    """A status reply's bytes to values (``ValueError`` if shorter than 6 bytes)."""
    if len(data) < 6:
        raise ValueError(f"a status reply has at least 6 bytes, got {len(data)}")
    rp = (data[1] << 8) | data[2]
    rv = (data[3] << 4) | (data[4] >> 4)
    rt = ((data[4] & 0xF) << 8) | data[5]
    d = motor.direction
    return Reply(data[0], d * to_float(rp, *motor.position, 16), d * to_float(rv, *motor.velocity, 12),
                 d * to_float(rt, *motor.torque, 12))
