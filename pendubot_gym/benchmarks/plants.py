"""The comparison protocol's plants as data, and the friction of its friction runs: what an env of
each plant is built from and the reset option of a friction level, with nothing heavier than numpy
imported, so that a command line can check a plant and its friction against the env before the
protocol (:mod:`pendubot_gym.benchmarks.comparison`, which builds its ``PLANTS`` from
:data:`PLANT_ENVS`) and its policies load.

Friction coefficients are eq. (7)'s ``(g1, g2, g3, g4, g5, g6)``: Stribeck ``g1`` (N m), its decay
``g2`` (s/rad), ``g3`` (s/rad), Coulomb ``g4`` (N m), its sharpness ``g5`` (s/rad), viscous ``g6``
(N m s/rad).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pendubot_gym.dynamics.friction import PAPER_LIKE

__all__ = ["PLANT_ENVS", "ELBOW_SWEEPS", "ELBOW_LEVELS", "friction_option"]

#: Each plant's env: its registered id and constructor kwargs (the protocol's ``Plant.env_id`` and
#: ``Plant.env_kwargs``). eom2015: our paper's rig at the env defaults (10 ms control, 1 ms RK4),
#: the paper's switching region in the angles with RealAIGym's speed bounds. dfki_c1: RealAIGym's
#: pendubot C.1 model 1.0 (6 N m, 2 ms, one RK4 step a control step, their success box, friction
#: off as on their leaderboards, start at rest).
PLANT_ENVS: dict[str, tuple[str, dict[str, Any]]] = {
    "eom2015": ("pendubot_gym/PendubotSwingUp-v0", {"upright_region": (0.35, 0.4, 1.0, 1.0)}),
    "dfki_c1": ("pendubot_gym/PendubotSwingUp-v0",
                {"params": "dfki_c1", "torque_limit": 6.0, "control_dt": 0.002, "sim_dt": 0.002,
                 "upright_region": (0.35, 0.35, 1.0, 1.0), "friction": "none", "init_noise": 0.0}),
}

#: The elbow sweeps of the ``friction`` category: sub-parameter, top of the range, the eq. (7)
#: coefficient it sets (index into ``g1..g6``).
ELBOW_SWEEPS = (("elbow Coulomb g4 (N m)", 0.3, 3), ("elbow viscous g6 (N m s/rad)", 0.01, 5))
#: levels of each elbow sweep, from 0 to its top
ELBOW_LEVELS = 11


def friction_option(name: str, s: float) -> dict[str, Any]:
    """The ``friction`` reset option of the friction run ``name`` at level ``s``: an elbow sweep
    (:data:`ELBOW_SWEEPS`) puts ``s`` in its coefficient on the elbow (a Coulomb term with DFKI's
    sharpness ``g5 = 200/pi`` s/rad, the slope of their ``atan(100 v)`` at rest) and keeps the
    plant's shoulder friction; the shoulder runs (``"shoulder (all)"``, ``"Stribeck g1"``,
    ``"Coulomb g4"``, ``"viscous g6"``) scale those amplitudes of the paper-like law by ``s`` on
    the shoulder, with none on the elbow."""
    for sub, _, index in ELBOW_SWEEPS:
        if name == sub:
            g = np.zeros(6)
            g[index] = s
            if index == 3:
                g[4] = 200 / math.pi
            return {"unactuated": tuple(float(v) for v in g)}
    g = np.array(PAPER_LIKE)
    idx = {"shoulder (all)": [0, 3, 5], "Stribeck g1": [0], "Coulomb g4": [3], "viscous g6": [5]}[name]
    g[idx] *= s
    return {"actuated": tuple(g), "unactuated": None}
