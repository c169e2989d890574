"""The tasks: starting states, the dense reward, the upright test and the balance task's end.

Compiled with numba so the single env and a batched env evaluate the same code per step.

Reward (per control step), on the true state after the step and the normalised action ``a``::

    r = w_height * h - w_velocity * (dqa^2 + dqu^2) - w_torque * a^2 + w_upright * [upright]

with ``h = (th4 sin qa + th5 sin(qa + qu)) / (th4 + th5)`` in ``[-1, 1]``, the potential energy
normalised to 1 at the top and -1 hanging. A step whose integration diverges gets
``-w_diverged``; a balance episode that falls gets ``-w_fallen`` on top of the step's reward.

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

__all__ = [
    "TASKS",
    "REWARD_KEYS",
    "DEFAULT_REWARD_WEIGHTS",
    "DEFAULT_UPRIGHT_REGION",
    "DEFAULT_FALL_LIMITS",
    "reward_vector",
    "wrap_angle",
    "evaluate",
    "evaluate_batch",
]

REWARD_KEYS: tuple[str, ...] = ("height", "velocity", "torque", "upright", "diverged", "fallen")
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
    for key, value in (weights or {}).items():
        if key not in merged:
            raise ValueError(f"unknown reward_weights key {key!r}; known: {list(REWARD_KEYS)}")
        if not math.isfinite(float(value)):
            raise ValueError(f"reward_weights.{key} must be finite, got {value!r}")
        merged[key] = float(value)
    return np.array([merged[k] for k in REWARD_KEYS], dtype=np.float64)


@nb.njit(cache=True, nogil=True)
def wrap_angle(a: float) -> float:
    """Wrap an angle to ``[-pi, pi)``."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@nb.njit(cache=True, nogil=True)
def evaluate(
    x: np.ndarray, action: float, p: np.ndarray, weights: np.ndarray, region: np.ndarray, fall: np.ndarray,
    falls: bool,
):
    """Reward, upright flag and fallen flag of one step; ``x`` ``(4,)``, ``p`` the kernel's model vector."""
    ea = abs(wrap_angle(x[0] - 0.5 * math.pi))
    eu = abs(wrap_angle(x[1]))
    upright = ea <= region[0] and eu <= region[1] and abs(x[2]) <= region[2] and abs(x[3]) <= region[3]
    fallen = falls and (ea > fall[0] or eu > fall[1])
    height = (p[3] * math.sin(x[0]) + p[4] * math.sin(x[0] + x[1])) / (p[3] + p[4])
    r = (
        weights[0] * height
        - weights[1] * (x[2] * x[2] + x[3] * x[3])
        - weights[2] * action * action
        + weights[3] * upright
    )
    if fallen:
        r -= weights[5]
    return r, upright, fallen


@nb.njit(cache=True, nogil=True)
def evaluate_batch(
    x: np.ndarray, action: np.ndarray, p: np.ndarray, weights: np.ndarray, region: np.ndarray, fall: np.ndarray,
    falls: bool, reward: np.ndarray, upright: np.ndarray, fallen: np.ndarray,
) -> None:
    """:func:`evaluate` for each row of ``x`` ``(N, 4)`` with ``p`` ``(N, 17)``; writes the outputs."""
    for i in range(x.shape[0]):
        reward[i], upright[i], fallen[i] = evaluate(x[i], action[i], p[i], weights, region, fall, falls)
