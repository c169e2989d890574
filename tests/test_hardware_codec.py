"""The AK-series MIT-mode codec against the motor driver RealAIGym's rigs run
(``mini-cheetah-motor-driver-socketcan``), byte for byte, and its refusal of bad values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pendubot_gym.hardware import codec
from pendubot_gym.hardware.codec import Command, Reply
from pendubot_gym.hardware.motors import MOTOR_TYPES, motor_type

canmotorlib = pytest.importorskip("motor_driver.canmotorlib", reason="the dev extra installs the reference driver")

N_RANDOM = 10_000


def _reference_controller(name: str):
    """The driver's controller for ``name`` without its socket: frames sent are captured, the
    reply handed back is the one set in ``reply``."""
    ctl = canmotorlib.CanMotorController.__new__(canmotorlib.CanMotorController)
    params = {"AK70_10_V1p1": canmotorlib.AK70_10_V1p1_params}.get(name) or getattr(canmotorlib, f"{name}_PARAMS")
    ctl.motorParams = params
    ctl.motor_id = 1
    bits = canmotorlib.BitArray
    ctl._p_des_BitArray = bits(uint=0, length=16)
    ctl._v_des_BitArray = bits(uint=0, length=12)
    ctl._kp_BitArray = bits(uint=0, length=12)
    ctl._kd_BitArray = bits(uint=0, length=12)
    ctl._tau_BitArray = bits(uint=0, length=12)
    ctl._cmd_bytes = bits(uint=0, length=64)
    ctl._recv_bytes = bits(uint=0, length=48)
    ctl.sent = []
    ctl.reply = bytes(6)
    ctl._send_can_frame = ctl.sent.append
    ctl._recv_can_frame = lambda: (0, 6, ctl.reply)
    return ctl


def test_motor_types_are_the_drivers():
    for name, motor in MOTOR_TYPES.items():
        ref = _reference_controller(name).motorParams
        assert motor.position == (ref["P_MIN"], ref["P_MAX"]) and motor.velocity == (ref["V_MIN"], ref["V_MAX"])
        assert motor.kp == (ref["KP_MIN"], ref["KP_MAX"]) and motor.kd == (ref["KD_MIN"], ref["KD_MAX"])
        assert motor.torque == (ref["T_MIN"], ref["T_MAX"]) and motor.direction == ref["AXIS_DIRECTION"]


def test_commands_and_replies_match_the_reference_driver_byte_for_byte(monkeypatch):
    monkeypatch.setattr(canmotorlib, "dt_sleep", 0.0)  # the driver waits 0.1 ms for each reply
    rng = np.random.default_rng(20240601)
    names = list(MOTOR_TYPES)
    for i in range(N_RANDOM):
        motor = MOTOR_TYPES[names[i % len(names)]]
        ctl = _reference_controller(motor.name)
        # the ranges' ends included: one field in five at a bound
        values = []
        for low, high in (motor.position, motor.velocity, motor.kp, motor.kd, motor.torque):
            x = rng.uniform(low, high)
            values.append(float(rng.choice([low, high]) if rng.random() < 0.2 else x))
        command = Command(*values)
        raw_reply = bytes([1]) + rng.integers(0, 256, 5, dtype=np.uint8).tobytes()
        ctl.reply = raw_reply
        pos, vel, tau = ctl.send_rad_command(*command)
        assert codec.encode_command(motor, command) == ctl.sent[-1], (motor.name, command)
        assert codec.decode_reply(motor, raw_reply) == Reply(1, pos, vel, tau), (motor.name, raw_reply.hex())
        # the software rig's replies: the values the driver decoded give back the same bytes
        assert codec.encode_reply(motor, Reply(1, pos, vel, tau)) == raw_reply + bytes(motor.reply_bytes - 6)


def test_special_frames_are_the_drivers(monkeypatch):
    monkeypatch.setattr(canmotorlib, "set_zero_sleep", 0.0)
    monkeypatch.setattr(canmotorlib, "dt_sleep", 0.0)
    ctl = _reference_controller("AK80_6_V1p1")
    ctl.enable_motor()
    assert ctl.sent == [codec.ZERO, codec.ENABLE]
    ctl.sent.clear()
    ctl.disable_motor()
    assert ctl.sent[-1] == codec.DISABLE


def test_a_command_decodes_to_within_one_step_of_its_values():
    rng = np.random.default_rng(1)
    motor = motor_type("AK80_6_V1p1")
    for _ in range(1000):
        c = Command(*(rng.uniform(lo, hi) for lo, hi in (motor.position, motor.velocity, motor.kp, motor.kd,
                                                         motor.torque)))
        back = codec.decode_command(motor, codec.encode_command(motor, c))
        steps = (25 / 65535, 45 / 4095, 500 / 4095, 5 / 4095, 24 / 4095)
        assert all(abs(a - b) <= s * (1 + 1e-9) for a, b, s in zip(c, back, steps, strict=True))


@pytest.mark.parametrize(("field", "value", "message"), [
    ("torque", 12.5, r"command.torque = 12.5 is outside the AK80_6_V1p1 range \[-12.0, 12.0\]"),
    ("position", -13.0, r"command.position = -13.0 is outside"),
    ("kd", -0.1, r"command.kd = -0.1 is outside"),
    ("velocity", math.nan, r"command.velocity must be finite, got nan"),
    ("kp", math.inf, r"command.kp must be finite"),
])
def test_out_of_range_and_non_finite_values_are_refused(field, value, message):
    command = Command(0.0, 0.0, 0.0, 0.0, 0.0)._replace(**{field: value})
    with pytest.raises(ValueError, match=message):
        codec.encode_command(motor_type("AK80_6_V1p1"), command)


def test_unknown_motor_type_and_short_frames_are_refused():
    with pytest.raises(ValueError, match="unknown motor type 'AK99'; known: AK80_6_V1, "):
        motor_type("AK99")
    with pytest.raises(ValueError, match="at least 6 bytes, got 3"):
        codec.decode_reply(motor_type("AK80_6_V2"), b"\x01\x02\x03")
