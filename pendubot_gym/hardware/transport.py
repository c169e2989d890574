"""Frames to and from the motors over a python-can bus (``socketcan`` on a rig, ``virtual`` in
tests and with the software rig).

A command or special frame goes to a motor with its id as the (11-bit) arbitration id; the
motor's reply carries its id in its first data byte, which is how :meth:`MotorBus.receive` tells
the replies apart.
"""

from __future__ import annotations

import time
from typing import Any

__all__ = ["MotorBus", "open_bus"]


def open_bus(interface: str, channel: str, bitrate: int | None = None) -> Any:
    """A python-can bus (``can.Bus``); ``bitrate`` (bit/s) only where the interface sets it.
    An interface unknown or not there raises ``ValueError`` naming it and the channel."""
    import can  # optional (the rig extra): only a run on a bus needs it

    kwargs: dict[str, Any] = {"interface": interface, "channel": channel}
    if bitrate is not None and interface != "virtual":
        kwargs["bitrate"] = bitrate
    try:
        return can.Bus(**kwargs)
    except (can.CanError, OSError) as exc:
        raise ValueError(f"CAN interface {interface!r}, channel {channel!r}: cannot open it ({exc})") from None


class MotorBus:
    """The motors' side of a python-can ``bus``: :meth:`send` a frame to a motor, :meth:`receive`
    a motor's reply within a timeout, :meth:`drain` late replies."""

    def __init__(self, bus: Any) -> None:
        import can  # optional (the rig extra): only a run on a bus needs it

        self.bus = bus
        self._message = can.Message

    def send(self, motor_id: int, data: bytes) -> None:
        """Send the 8 data bytes ``data`` to motor ``motor_id``."""
        self.bus.send(self._message(arbitration_id=motor_id, data=data, is_extended_id=False))

    def receive(self, motor_id: int, timeout: float) -> bytes | None:
        """The data of the next reply of motor ``motor_id`` within ``timeout`` s (wall clock), or
        ``None``; replies of other motors in between are dropped."""
        end = time.perf_counter() + timeout
        while True:
            left = end - time.perf_counter()
            msg = self.bus.recv(timeout=max(left, 0.0))
            if msg is None:
                return None
            data = bytes(msg.data)
            if data and data[0] == motor_id:
                return data
            if left <= 0:
                return None

    def drain(self) -> int:
        """Drop the frames waiting (late replies); their number."""
        n = 0
        while self.bus.recv(timeout=0.0) is not None:
            n += 1
        return n

    def close(self) -> None:
        self.bus.shutdown()
