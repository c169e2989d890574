"""The C.1 rig's identified friction and its per-episode randomisation, on the project's one mapping.

DFKI's ``double_pendulum`` plant has, on each joint, ``F(v) = b v + cf atan(100 v)``; their pendubot
C.1 rig was identified with ``cf = (0.16, 0.12) N m`` and ``b = (1e-3, 1e-3) N m s/rad``
(shoulder, elbow). The mapping onto eq. (7) is :func:`pendubot_gym.dynamics.friction.atan_law_coefficients`
(the project's one: ``g6 = b``, the ``atan`` fitted by two ``tanh`` to 3.2 % of ``cf``; its level at
speed is ``cf pi/2``, 0.25 / 0.19 N m here). This module only names the rig's values and the
per-episode randomisation of the C.1 friction scenario (``PendubotC1SwingUpFriction-v0``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pendubot_gym.dynamics.friction import atan_law_coefficients

__all__ = ["HARDWARE_CF", "HARDWARE_B", "HARDWARE", "hardware_friction", "hardware_randomization"]

#: Identified Coulomb coefficients ``cf`` (N m) of the C.1 rig: shoulder, elbow.
HARDWARE_CF = (0.16, 0.12)
#: Identified viscous coefficients ``b`` (N m s/rad) of the C.1 rig: shoulder, elbow.
HARDWARE_B = (1e-3, 1e-3)


def hardware_friction(scale: float = 1.0) -> dict[str, np.ndarray]:
    """The C.1 rig's identified friction on both joints as the env's ``friction=`` mapping;
    ``scale`` multiplies ``b`` and ``cf``."""
    return {joint: atan_law_coefficients(scale * HARDWARE_B[j], scale * HARDWARE_CF[j])
            for j, joint in enumerate(("actuated", "unactuated"))}


#: ``hardware_friction()``.
HARDWARE: dict[str, np.ndarray] = hardware_friction()


def hardware_randomization(low: float = 0.5, high: float = 2.0, distribution: str = "log-uniform",
                           joints: tuple[str, ...] = ("actuated", "unactuated")) -> dict[str, Any]:
    """The env's ``randomize=`` spec scaling every friction coefficient of ``joints`` by its own
    factor in ``[low, high]`` per episode (zero coefficients stay zero)."""
    return {"friction": {joint: (float(low), float(high)) for joint in joints}, "distribution": distribution}
