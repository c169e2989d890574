"""The registered env ids and what they pass to :class:`pendubot_gym.envs.env.PendubotEnv`.

Registration names the entry points as strings, so registering imports neither the kernel nor
the env: ``import pendubot_gym`` stays as cheap as ``import gymnasium``.

An id's plant (``params``, ``friction``) is registered marked as :class:`IdDefault` (a ``str``
or ``dict`` still, so the spec stays plain data): a call's own ``params`` or ``friction``
replaces one as any argument does, and a call's ``model`` replaces both
(``gym.make("pendubot_gym/PendubotC1SwingUpFriction-v0", model="rig.yaml")``: the C.1 scenario on
that rig). Only a call that passes ``model`` with ``params`` or ``friction`` is refused.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

__all__ = ["ENV_IDS", "PLANT_ARGUMENTS", "IdDefault", "id_default", "register", "C1_FRICTION_LAW"]

#: The arguments that describe the plant, which a model file sets.
PLANT_ARGUMENTS = ("params", "friction")


class IdDefault:
    """The mark of a registered id's default for one of :data:`PLANT_ARGUMENTS`: in force unless
    the call passes that argument, or a ``model`` (whose plant replaces the id's)."""

    __slots__ = ()


class _DefaultText(IdDefault, str):
    __slots__ = ()


class _DefaultMapping(IdDefault, dict):
    __slots__ = ()


def id_default(value: str | dict[str, Any]) -> str | dict[str, Any]:
    """``value`` (a preset name or a mapping) marked as an id's default (:class:`IdDefault`)."""
    return _DefaultText(value) if isinstance(value, str) else _DefaultMapping(value)


#: DFKI's identified friction of RealAIGym's pendubot C.1 rig, ``b v + cf atan(100 v)`` with
#: ``b = 1e-3 N m s`` and ``cf = (0.16, 0.12) N m`` (shoulder, elbow).
C1_FRICTION_LAW = {"actuated": (1e-3, 0.16), "unactuated": (1e-3, 0.12)}
#: That law on eq. (7): ``pendubot_gym.dynamics.friction.atan_law_coefficients(b, cf)`` per joint,
#: written out so that registering the ids runs no fit (the fit imports scipy.optimize; a test
#: checks that these are its floats, bit for bit).
_C1_FRICTION = {
    "actuated": (0.1762085751285835, 80.93104793063492, 12.206729551970609, 0.24923627296600281,
                 12.206714773513596, 0.001),
    "unactuated": (0.13215643134643762, 80.93104793063492, 12.206729551970609, 0.18692720472450208,
                   12.206714773513596, 0.001),
}

#: Registered ids and the keyword arguments they pass to :class:`PendubotEnv`.
ENV_IDS: dict[str, dict] = {
    "pendubot_gym/PendubotSwingUp-v0": {"task": "swing_up"},
    "pendubot_gym/PendubotBalance-v0": {"task": "balance"},
    "pendubot_gym/PendubotSwingUpRandomized-v0": {"task": "swing_up", "randomize": True},
    "pendubot_gym/PendubotBalanceRandomized-v0": {"task": "balance", "randomize": True},
    # The C.1 friction scenario: RealAIGym's C.1 rig at their settings (6 N m, 2 ms, RK4 at 2 ms, start
    # at rest, their final-state box), its identified friction on both joints, every coefficient
    # x log-U[0.5, 2] per episode; 10 s = 5000 steps.
    "pendubot_gym/PendubotC1SwingUpFriction-v0": {
        "task": "swing_up", "params": "dfki_c1", "torque_limit": 6.0, "control_dt": 0.002, "sim_dt": 0.002,
        "init_noise": 0.0, "upright_region": (0.35, 0.35, 1.0, 1.0), "friction": _C1_FRICTION,
        "randomize": {"friction": {"actuated": (0.5, 2.0), "unactuated": (0.5, 2.0)}, "distribution": "log-uniform"},
    },
}
#: Episode lengths (steps) other than the 1000 of 10 ms.
_MAX_EPISODE_STEPS = {"pendubot_gym/PendubotC1SwingUpFriction-v0": 5000}


def register() -> None:
    """Register every id of :data:`ENV_IDS` with Gymnasium (ids already registered are kept)."""
    for env_id, kwargs in ENV_IDS.items():
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point="pendubot_gym.envs.env:PendubotEnv",
                vector_entry_point="pendubot_gym.envs.vector_env:PendubotVectorEnv",
                max_episode_steps=_MAX_EPISODE_STEPS.get(env_id, 1000),
                kwargs={k: id_default(v) if k in PLANT_ARGUMENTS else v for k, v in kwargs.items()},
            )


