"""The tasks: starting states, the dense reward, the upright test and the balance task's end.

Compiled with numba so the single env and a batched env evaluate the same code per step.

Reward (per control step), on the true state after the step and the normalised action ``a``::

    r = w_height * h - w_velocity * (dqa^2 + dqu^2) - w_torque * a^2 + w_upright * [upright]

with ``h = (th4 sin qa + th5 sin(qa + qu)) / (th4 + th5)`` in ``[-1, 1]``, the potential energy
normalised to 1 at the top and -1 hanging. A step whose integration diverges gets
``-w_diverged``; a balance episode that falls gets ``-w_fallen`` on top of the step's reward.
Each term, signed as it enters the reward, is in the step's ``info`` under ``reward_<key>``
(:data:`REWARD_INFO_KEYS`); they add up to the reward.

Upright: ``|wrap(qa - pi/2)| <= r_qa, |wrap(qu)| <= r_qu, |dqa| <= r_dqa, |dqu| <= r_dqu`` with the
switching region of the paper's section V-B ``(0.35, 0.4, 0.3, 0.3)`` by default.
Fallen (balance task): ``|wrap(qa - pi/2)| > 0.8`` or ``|wrap(qu)| > 0.8`` (rad) by default.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numba as nb
import numpy as np

from pendubot_gym.dynamics import checks

__all__ = [
    "TASKS",
    "REWARD_KEYS",
    "REWARD_INFO_KEYS",
    "DEFAULT_REWARD_WEIGHTS",
    "DEFAULT_UPRIGHT_REGION",
    "DEFAULT_FALL_LIMITS",
    "reward_vector",
    "task_vector",
    "evaluate",
    "evaluate_cs",
]

REWARD_KEYS: tuple[str, ...] = ("height", "velocity", "torque", "upright", "diverged", "fallen")
#: The ``info`` key of each term of a step's reward, in the order of :data:`REWARD_KEYS`.
REWARD_INFO_KEYS: tuple[str, ...] = tuple(f"reward_{key}" for key in REWARD_KEYS)
DEFAULT_REWARD_WEIGHTS: dict[str, float] = {
    "height": 1.0,
    "velocity": 1e-3,
    "torque": 1e-2,
    "upright": 1.0,
    "diverged": 100.0,
    "fallen": 0.0,
}
DEFAULT_UPRIGHT_REGION: tuple[float, float, float, float] = (0.35, 0.4, 0.3, 0.3)
DEFAULT_FALL_LIMITS: tuple[float, float] = (0.8, 0.8)

#: Per task: nominal start ``(qa, qu, dqa, dqu)``, half-widths of its uniform noise, and whether
#: the episode ends when the arm falls out of the fall limits.
TASKS: dict[str, dict[str, Any]] = {
    "swing_up": {"state": (-math.pi / 2, 0.0, 0.0, 0.0), "noise": (0.05, 0.05, 0.05, 0.05), "falls": False},
    "balance": {"state": (math.pi / 2, 0.0, 0.0, 0.0), "noise": (0.05, 0.05, 0.05, 0.05), "falls": True},
}


def reward_vector(weights: Mapping[str, float] | None) -> np.ndarray:
    """Merge ``weights`` into the defaults; return them as float64 in the order of :data:`REWARD_KEYS`."""
    merged = dict(DEFAULT_REWARD_WEIGHTS)
    if weights is not None and not isinstance(weights, Mapping):
        raise ValueError(f"reward_weights must be a mapping of {list(REWARD_KEYS)}, got {weights!r}")
    for key, value in (weights or {}).items():
        if not isinstance(key, str) or key not in merged:
            raise ValueError(f"unknown reward_weights key {key!r}; known: {list(REWARD_KEYS)}")
        merged[key] = checks.real(f"reward_weights.{key}", value)
    return np.array([merged[k] for k in REWARD_KEYS], dtype=np.float64)


def task_vector(weights: np.ndarray, region: np.ndarray, fall: np.ndarray) -> np.ndarray:
    """Pack the task for :func:`evaluate`: reward weights (6, order of :data:`REWARD_KEYS`), then
    ``cos`` of the upright region's two angles, its two speeds, and ``cos`` of the two fall limits.

    The angle tests use cosines, ``|wrap(qa - pi/2)| <= r  <=>  sin qa >= cos r`` and
    ``|wrap(qu)| <= r  <=>  cos qu >= cos r`` (for ``0 <= r <= pi``, as
    :class:`pendubot_gym.envs.settings.TaskSettings` checks), so a step needs no angle wrapping and
    shares the sines and cosines of the height.
    """
    region = np.asarray(region, dtype=np.float64)
    fall = np.asarray(fall, dtype=np.float64)
    return np.concatenate([np.asarray(weights, dtype=np.float64), np.cos(region[:2]), region[2:], np.cos(fall)])


@nb.njit(cache=True, nogil=True)
def evaluate(x: np.ndarray, action: float, p: np.ndarray, task: np.ndarray, falls: bool, terms: np.ndarray):
    """Reward, upright flag and fallen flag of one step; ``x`` ``(4,)``, ``p`` the kernel's model
    vector, ``task`` from :func:`task_vector`. The reward's terms go to ``terms`` ``(6,)`` (see
    :func:`evaluate_cs`)."""
    return evaluate_cs(x, math.sin(x[0]), math.cos(x[0]), math.sin(x[1]), math.cos(x[1]), action, p, task, falls,
                       terms)


@nb.njit(cache=True, nogil=True)
def evaluate_cs(
    x: np.ndarray, sa: float, ca: float, su: float, cu: float, action: float, p: np.ndarray, task: np.ndarray,
    falls: bool, terms: np.ndarray,
):
    """:func:`evaluate` given ``sin qa, cos qa, sin qu, cos qu`` (shared with the observation).

    ``terms`` ``(6,)`` receives each term of the reward in the order of :data:`REWARD_KEYS`, signed
    as it enters the reward (the penalties negative, ``diverged`` 0 here): added in that order they
    give the reward exactly, the additions being those of the reward itself.
    """
    upright = sa >= task[6] and cu >= task[7] and abs(x[2]) <= task[8] and abs(x[3]) <= task[9]
    fallen = falls and (sa < task[10] or cu < task[11])
    height = (p[3] * sa + p[4] * (sa * cu + ca * su)) / (p[3] + p[4])
    terms[0] = task[0] * height
    terms[1] = -(task[1] * (x[2] * x[2] + x[3] * x[3]))
    terms[2] = -(task[2] * action * action)
    terms[3] = task[3] * upright
    terms[4] = 0.0
    terms[5] = -task[5] if fallen else 0.0
    r = terms[0] + terms[1] + terms[2] + terms[3]
    if fallen:
        r += terms[5]
    return r, upright, fallen
