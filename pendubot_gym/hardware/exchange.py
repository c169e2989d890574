"""The two motors of a pendubot through the codec: one exchange sends a frame to each and takes
both replies, in the paper's coordinates (:class:`~pendubot_gym.hardware.joints.Joints`)."""

from __future__ import annotations

from pendubot_gym.hardware import codec
from pendubot_gym.hardware.codec import Command
from pendubot_gym.hardware.joints import Joints
from pendubot_gym.hardware.transport import MotorBus

__all__ = ["MotorPair"]


class MotorPair:
    """The shoulder's and the elbow's motor on ``bus``, each reply waited for ``timeout`` s."""

    def __init__(self, bus: MotorBus, joints: Joints, timeout: float) -> None:
        self.bus, self.joints, self.timeout = bus, joints, timeout

    def exchange(self, frames: tuple[bytes, bytes], timeout: float | None = None
                 ) -> tuple[tuple[bytes | None, ...], tuple[float, ...] | None, tuple[float, float]]:
        """Send ``frames`` (shoulder, elbow); the replies' bytes (each waited for ``timeout`` s,
        default the reply timeout), the joint state (``None`` if a reply is missing) and the joint
        torques measured (N m)."""
        self.bus.drain()
        for joint, frame in zip(self.joints.both, frames, strict=True):
            self.bus.send(joint.motor_id, frame)
        wait = self.timeout if timeout is None else timeout
        raw = tuple(self.bus.receive(j.motor_id, wait) for j in self.joints.both)
        if any(r is None for r in raw):
            return raw, None, (0.0, 0.0)
        rs, re_ = (codec.decode_reply(j.motor, r) for j, r in zip(self.joints.both, raw, strict=True))
        x = self.joints.state((rs.position, re_.position), (rs.velocity, re_.velocity))
        tau = (self.joints.shoulder.direction * rs.torque, self.joints.elbow.direction * re_.torque)
        return raw, x, tau

    def same(self, frame: bytes) -> tuple[bytes, bytes]:
        """A special frame (:data:`pendubot_gym.hardware.codec.ENABLE`, ...) for both motors."""
        return frame, frame

    def commands(self, tau_a: float, tau_u: float) -> tuple[bytes, bytes]:
        """The frames of the joint torques ``tau_a``, ``tau_u`` (N m): feed-forward only, no gains."""
        s, e = self.joints.both
        return (codec.encode_command(s.motor, Command(0.0, 0.0, 0.0, 0.0, s.direction * tau_a)),
                codec.encode_command(e.motor, Command(0.0, 0.0, 0.0, 0.0, e.direction * tau_u)))

    def damping(self, kd: float) -> tuple[bytes, bytes]:
        """The frames damping both motors towards zero speed (``kd`` N m s/rad, no torque)."""
        return tuple(codec.encode_command(j.motor, Command(0.0, 0.0, 0.0, kd, 0.0)) for j in self.joints.both)
