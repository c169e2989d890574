"""A software rig: a thread that answers on a CAN bus as the two motors of a pendubot would,
simulating a model file in (clock) time.

The plant is the model's (rigid body, rotors, friction on both joints) integrated by the kernel
(:func:`pendubot_gym.dynamics.kernel.integrate`) in RK4 steps of at most ``sim_dt``, each time a
frame arrives, up to the clock's present. Each motor runs the MIT law on its last command,
``kp (p - p_meas) + kd (v - v_meas) + torque`` clipped to its type's torque range, the command
acting the model's ``actuation_delay`` after it arrived; a disabled motor gives no torque. A reply
reports the motor's position (the joint angle rounded to ``encoder_quantum``), velocity and
torque, packed by the codec (its fixed-point steps included), ``latency`` s after the frame came.

Faults (:class:`~pendubot_gym.hardware.faults.Fault`), each on one motor from ``start`` s for
``duration`` s: ``"drop"`` (no reply), ``"stuck"`` (the reply of the fault's start, repeated: a
frozen encoder), ``"slow"`` (replies ``delay`` s late: a slow motor controller).
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pendubot_gym.dynamics import kernel
from pendubot_gym.dynamics.model_file import ModelFile
from pendubot_gym.hardware import codec
from pendubot_gym.hardware.codec import Command, Reply
from pendubot_gym.hardware.faults import Fault
from pendubot_gym.hardware.joints import Joint, Joints

__all__ = ["RigSettings", "SoftwareRig"]

#: Speeds (rad/s) past which the simulation stops as diverged.
_V_MAX = 1e3


@dataclass(frozen=True)
class RigSettings:
    """The rig: its ``model``, motors (``joints``), start state ``x0`` (``(qa, qu, dqa, dqu)``,
    default hanging at rest), encoder resolution (rad; 0 for none), reply ``latency`` (s),
    largest RK4 step ``sim_dt`` (s) and ``faults``."""

    model: ModelFile
    joints: Joints = field(default_factory=Joints)
    x0: tuple[float, float, float, float] = (-math.pi / 2, 0.0, 0.0, 0.0)
    encoder_quantum: float = 2 * math.pi / 16384
    latency: float = 1e-4
    sim_dt: float = 5e-4
    faults: tuple[Fault, ...] = ()


def _wait(seconds: float) -> None:
    """Wait ``seconds``: spun below a millisecond (a sleep that short overshoots by the scheduler's
    granularity, far more than the bus latency it stands for), slept above."""
    if seconds >= 1e-3:
        time.sleep(seconds)
        return
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass


class _Motor:
    """One simulated motor: enabled or not, its zero, its commands with the time each acts from."""

    def __init__(self, joint: Joint) -> None:
        self.joint = joint
        self.enabled = False
        self.offset = 0.0  # the position (motor frame) the last zero frame made 0
        self.commands: deque[tuple[float, Command | None]] = deque([(-math.inf, None)])
        self.stuck: bytes | None = None

    def command_at(self, t: float) -> Command | None:
        while len(self.commands) > 1 and self.commands[1][0] <= t:
            self.commands.popleft()
        return self.commands[0][1]

    def torque(self, command: Command | None, p: float, v: float) -> float:
        """The motor's torque (motor frame, N m) at its position ``p`` and velocity ``v``."""
        if command is None:
            return 0.0
        tau = command.kp * (command.position - p) + command.kd * (command.velocity - v) + command.torque
        low, high = self.joint.motor.torque
        return min(max(tau, low), high)


class SoftwareRig(threading.Thread):
    """The rig on ``bus`` (a python-can bus of its own on the loop's channel) in ``clock``'s
    time (see the module docstring). ``start()`` runs it; ``stop()`` ends it. ``states`` holds
    the true ``(t, qa, qu, dqa, dqu)`` at each frame when ``keep_states``."""

    def __init__(self, bus: Any, clock: Any, settings: RigSettings, keep_states: bool = False) -> None:
        super().__init__(name="software-rig", daemon=True)
        import can  # optional (the rig extra): the rig answers on a python-can bus

        self.bus = bus
        self.clock = clock
        self.settings = settings
        self._message = can.Message
        self._p = settings.model.model_vector()
        self._delay = float(settings.model.actuation_delay)
        self.x = np.array(settings.x0, dtype=np.float64)
        kernel.integrate(self.x.copy(), 0.0, 0.0, self._p, 1e-6, 1, _V_MAX)  # compiled now, not at the first frame
        self.t = clock.now()
        self.diverged = False
        self._motors = {j.motor_id: _Motor(j) for j in settings.joints.both}
        self._names = {settings.joints.shoulder.motor_id: "shoulder", settings.joints.elbow.motor_id: "elbow"}
        self._halt = threading.Event()
        self.states: list[tuple[float, ...]] | None = [] if keep_states else None
        self.frames = 0

    def stop(self) -> None:
        """End the thread once the frames waiting are taken."""
        self._halt.set()
        self.join(timeout=2.0)

    # -- the plant ------------------------------------------------------------------------------

    def _motor_frames(self) -> tuple[tuple[float, float], tuple[float, float]]:
        return self.settings.joints.motor_state(tuple(self.x))

    def _torques(self, t: float) -> tuple[float, float]:
        """The joint torques ``(tau_a, tau_u)`` (N m) acting at ``t``."""
        (ps, pe), (vs, ve) = self._motor_frames()
        out = []
        for motor, p, v in zip(self._motors.values(), (ps, pe), (vs, ve), strict=True):
            out.append(motor.joint.direction * motor.torque(motor.command_at(t), p - motor.offset, v))
        return out[0], out[1]

    def advance(self, t_end: float) -> None:
        """Integrate the plant up to ``t_end`` (s)."""
        h_max = self.settings.sim_dt
        while t_end - self.t > 1e-9 and not self.diverged:
            h = min(h_max, t_end - self.t)
            ua, uu = self._torques(self.t)
            if kernel.integrate(self.x, ua, uu, self._p, h, 1, _V_MAX) != kernel.STATUS_OK:
                self.diverged = True
            self.t += h

    # -- the bus --------------------------------------------------------------------------------

    def _reply(self, motor: _Motor, t: float) -> bytes:
        (ps, pe), (vs, ve) = self._motor_frames()
        shoulder = motor.joint.motor_id == self.settings.joints.shoulder.motor_id
        p, v = (ps, vs) if shoulder else (pe, ve)
        q = self.settings.encoder_quantum
        p = p - motor.offset
        if q:
            p = q * round(p / q)
        tau = motor.torque(motor.command_at(t), p, v)
        return codec.encode_reply(motor.joint.motor, Reply(motor.joint.motor_id, p, v, tau))

    def handle(self, motor_id: int, data: bytes) -> bytes | None:
        """Take one frame for ``motor_id`` at the clock's present; the reply's bytes (``None``
        for an unknown motor or a dropped reply)."""
        motor = self._motors.get(motor_id)
        if motor is None or len(data) != 8:
            return None
        t = self.clock.now()
        self.advance(t)
        self.frames += 1
        if self.states is not None:
            self.states.append((t, *self.x))
        special = codec.SPECIAL_FRAMES.get(data)
        if special == "zero":
            (ps, pe), _ = self._motor_frames()
            motor.offset = ps if motor.joint.motor_id == self.settings.joints.shoulder.motor_id else pe
        elif special in ("enable", "disable"):
            motor.enabled = special == "enable"
            motor.commands.append((t + self._delay, None))
        elif motor.enabled:
            motor.commands.append((t + self._delay, codec.decode_command(motor.joint.motor, data)))
        reply = self._reply(motor, t)
        for fault in self.settings.faults:
            if fault.motor != self._names[motor_id]:
                continue
            if fault.active(t):
                if fault.kind == "drop":
                    return None
                if fault.kind == "stuck":
                    motor.stuck = motor.stuck or reply
                    reply = motor.stuck
                elif fault.kind == "slow":
                    time.sleep(fault.delay)
        return reply

    def run(self) -> None:
        latency = self.settings.latency
        while True:
            halted = self._halt.is_set()
            msg = self.bus.recv(timeout=0.0 if halted else 0.02)
            if msg is None and halted:
                return  # after the frames sent before the stop (a last disable) are taken
            if msg is None or msg.is_extended_id:
                continue
            reply = self.handle(msg.arbitration_id, bytes(msg.data))
            if reply is None:
                continue
            if latency:
                _wait(latency)
            self.bus.send(self._message(arbitration_id=0, data=reply, is_extended_id=False))
