"""A real rig: the T-motor AK-series protocol, its CAN transport, a software rig answering as the
motors would, and the real-time control loop with its safety (docs/hardware.md)."""
