"""A run set up end to end: on a real rig's bus, or on a software rig on a virtual bus of its own.

    from pendubot_gym.hardware.session import run_on_software_rig
    result, rig = run_on_software_rig(policy, LoopSettings(), RigSettings(load_model("dfki_c1_identified")),
                                      SteppedClock())
"""

from __future__ import annotations

import itertools
import os
from typing import Any

from pendubot_gym.hardware.joints import Joints
from pendubot_gym.hardware.loop import LoopSettings, RunResult, run_loop
from pendubot_gym.hardware.rig import RigSettings, SoftwareRig
from pendubot_gym.hardware.transport import MotorBus, open_bus

__all__ = ["probe_bus", "run_on_bus", "run_on_software_rig"]

_CHANNELS = itertools.count()


def probe_bus(interface: str, channel: str, bitrate: int | None = None) -> None:
    """Open and close the bus: ``ValueError`` naming it when it cannot be opened."""
    open_bus(interface, channel, bitrate).shutdown()


def run_on_bus(policy: Any, settings: LoopSettings, clock: Any, interface: str, channel: str,
               bitrate: int | None = None, joints: Joints | None = None, name: str = "run") -> RunResult:
    """:func:`~pendubot_gym.hardware.loop.run_loop` on the python-can bus ``interface``/``channel``."""
    bus = MotorBus(open_bus(interface, channel, bitrate))
    try:
        return run_loop(bus, clock, policy, settings, joints, name)
    finally:
        bus.close()


def run_on_software_rig(policy: Any, settings: LoopSettings, rig_settings: RigSettings, clock: Any,
                        name: str = "run", keep_states: bool = False) -> tuple[RunResult, SoftwareRig]:
    """:func:`~pendubot_gym.hardware.loop.run_loop` against a fresh :class:`SoftwareRig` on a
    virtual bus of its own (its motors ``rig_settings.joints``, the loop's too); the result and
    the rig (stopped; its true states in ``states`` with ``keep_states``)."""
    channel = f"pendubot-rig-{os.getpid()}-{next(_CHANNELS)}"
    rig_bus = open_bus("virtual", channel)
    rig = SoftwareRig(rig_bus, clock, rig_settings, keep_states=keep_states)
    bus = MotorBus(open_bus("virtual", channel))
    rig.start()
    try:
        return run_loop(bus, clock, policy, settings, rig_settings.joints, name), rig
    finally:
        rig.stop()
        bus.close()
        rig_bus.shutdown()
