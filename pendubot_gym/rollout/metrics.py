"""Performance metrics of pendubot trajectories, ours and RealAIGym's (v2 leaderboard).

Every function takes sampled trajectories with optional leading batch axes:

* ``t`` — ``(N,)`` sample times (s), shared by the batch;
* ``x`` — ``(..., N, 4)`` true states ``(qa, qu, dqa, dqu)`` in the paper's coordinates
  (``qa`` from the horizontal, ``qu`` relative; rad, rad/s);
* ``u`` — ``(..., N)`` shoulder torque (N m) applied from ``t[k]`` to ``t[k + 1]``.

RealAIGym's criteria follow their ``analysis/leaderboard.py``: the energy is
``sum |dq_k tau_k|`` over position increments, the torque cost ``sum u^2 dt``, the smoothness
``std(diff u)``, the velocity cost ``sum (dqa^2 + dqu^2) dt``; the v2 score is
``success * (1 - 1/5 sum_i tanh(pi c_i / n_i))`` over swing-up time, energy, torque cost,
smoothness and velocity cost with ``n = (20, 60, 20, 0.1, 400)``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from pendubot_gym.dynamics.angles import wrap

__all__ = [
    "V2_NORMALISATION",
    "break_at_wraps",
    "end_effector_height",
    "swing_up_time",
    "upright_mask",
    "time_to_stay",
    "energy",
    "max_torque",
    "integrated_torque",
    "torque_cost",
    "torque_smoothness",
    "velocity_cost",
    "limit_cycle_amplitude",
    "v2_score",
]

#: RealAIGym v2 normalisation constants of the five scored criteria.
V2_NORMALISATION: dict[str, float] = {
    "swing_up_time": 20.0,
    "energy": 60.0,
    "torque_cost": 20.0,
    "torque_smoothness": 0.1,
    "velocity_cost": 400.0,
}


def break_at_wraps(t: np.ndarray, angle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(t, wrap(angle))`` with a NaN inserted wherever the wrapped angle jumps by more than pi
    between samples, so that a plotted line breaks there instead of drawing a vertical stroke
    across the axes. ``t`` and ``angle`` are ``(N,)``; the outputs are ``(N + jumps,)``."""
    t = np.asarray(t, dtype=float)
    y = wrap(np.asarray(angle, dtype=float))
    jumps = np.flatnonzero(np.abs(np.diff(y)) > np.pi) + 1
    return np.insert(t, jumps, np.nan), np.insert(y, jumps, np.nan)


def end_effector_height(x: np.ndarray, l1: float, l2: float) -> np.ndarray:
    """Height of link 2's tip above the shoulder (m): ``l1 sin qa + l2 sin(qa + qu)``, ``(..., N)``."""
    x = np.asarray(x)
    return l1 * np.sin(x[..., 0]) + l2 * np.sin(x[..., 0] + x[..., 1])


def _final_stretch_start(t: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Time at which the final uninterrupted run of ``True`` in ``mask`` (``(..., N)``) starts;
    ``inf`` where the last sample is ``False``."""
    mask = np.asarray(mask, dtype=bool)
    n = mask.shape[-1]
    # index of the last False; the stretch starts right after it
    last_false = n - 1 - np.argmax(~mask[..., ::-1], axis=-1)
    any_false = (~mask).any(axis=-1)
    start = np.where(any_false, last_false + 1, 0)
    out = np.where(start < n, np.asarray(t)[np.minimum(start, n - 1)], np.inf)
    return out if out.ndim else float(out)


def swing_up_time(t: np.ndarray, x: np.ndarray, l1: float, l2: float, height: float = 0.9) -> np.ndarray:
    """RealAIGym's swing-up time: start of the final uninterrupted stretch with the tip above
    ``height * (l1 + l2)``; ``inf`` when the trajectory does not end up there."""
    return _final_stretch_start(t, end_effector_height(x, l1, l2) > height * (l1 + l2))


def upright_mask(x: np.ndarray, region: tuple[float, float, float, float] = (0.35, 0.4, 0.3, 0.3)) -> np.ndarray:
    """``(..., N)`` bool: within the paper's switching region around upright (rad, rad, rad/s, rad/s)."""
    x = np.asarray(x)
    return (
        (np.abs(wrap(x[..., 0] - np.pi / 2)) <= region[0])
        & (np.abs(wrap(x[..., 1])) <= region[1])
        & (np.abs(x[..., 2]) <= region[2])
        & (np.abs(x[..., 3]) <= region[3])
    )


def time_to_stay(t: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Start of the final uninterrupted stretch of ``mask`` (e.g. :func:`upright_mask`); ``inf`` if none."""
    return _final_stretch_start(t, mask)


def energy(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Mechanical work put in by the motor, ``sum_k |(qa[k+1] - qa[k]) u[k]|`` (J)."""
    dq = np.diff(np.asarray(x)[..., 0], axis=-1)
    return np.abs(dq * np.asarray(u)[..., :-1]).sum(-1)


def max_torque(u: np.ndarray) -> np.ndarray:
    """``max |u|`` (N m)."""
    return np.abs(u).max(-1)


def integrated_torque(t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``sum |u_k| dt_k`` (N m s)."""
    return (np.abs(np.asarray(u)[..., :-1]) * np.diff(t)).sum(-1)


def torque_cost(t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``sum u_k^2 dt_k`` (N^2 m^2 s)."""
    return (np.asarray(u)[..., :-1] ** 2 * np.diff(t)).sum(-1)


def torque_smoothness(u: np.ndarray) -> np.ndarray:
    """Standard deviation of the torque's changes between samples, ``std(diff u)`` (N m)."""
    return np.std(np.diff(u, axis=-1), axis=-1)


def velocity_cost(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``sum (dqa_k^2 + dqu_k^2) dt_k`` (rad^2/s)."""
    v = np.asarray(x)[..., :-1, 2:]
    return ((v**2).sum(-1) * np.diff(t)).sum(-1)


def limit_cycle_amplitude(t: np.ndarray, x: np.ndarray, window: float = 2.0) -> np.ndarray:
    """Half the peak-to-peak of the wrapped angle errors from upright over the last ``window`` s.

    Returns ``(..., 2)``: amplitudes of ``qa - pi/2`` and ``qu`` (rad).
    """
    t = np.asarray(t)
    tail = t >= t[-1] - window
    x = np.asarray(x)[..., tail, :]
    err = np.stack([wrap(x[..., 0] - np.pi / 2), wrap(x[..., 1])], axis=-1)
    return 0.5 * (err.max(-2) - err.min(-2))


def v2_score(success: np.ndarray, criteria: Mapping[str, np.ndarray]) -> np.ndarray:
    """RealAIGym's v2 performance score from ``success`` (bool) and the five criteria of
    :data:`V2_NORMALISATION` (a mapping of arrays of one shape); 0 where not successful."""
    total = sum(np.tanh(np.pi * np.asarray(criteria[k], dtype=float) / n) for k, n in V2_NORMALISATION.items())
    with np.errstate(invalid="ignore"):
        score = np.asarray(success, dtype=float) * (1.0 - total / len(V2_NORMALISATION))
    return np.where(np.asarray(success, dtype=bool), score, 0.0)
