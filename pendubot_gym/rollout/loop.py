"""The rollout loop: a batch of episodes stepped together, one batched ``predict`` per step.

:func:`run_batch` is the one loop every evaluation runs (evaluate, the comparison, the studies,
the sweep's evaluation, RealAIGym's simulator, the paper's figures): the policy sees the whole
``(B, obs_dim)`` batch each step (one controller state per row), the batch
(:mod:`pendubot_gym.rollout.batch`) steps every row, and each row's episode ends at its first
termination or truncation (divergence, a fall with ``terminate_on_fall``, the time limit); from
then on its records repeat its last step and it is scored as it is. :func:`run_lockstep` runs it
on ``B`` single envs.

Success (:func:`success_and_time`): the full episode without divergence, and the true state in
the upright region (the env's ``info["upright"]``, the switching region of section V-B) at the
end and at every step of the last ``hold`` seconds. Time to balance: the start of the final
uninterrupted upright stretch of a successful episode (:func:`~pendubot_gym.rollout.metrics.time_to_stay`).
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from agents.policy import Policy, as_policy
from pendubot_gym.dynamics.friction import friction_torque
from pendubot_gym.rollout.batch import Batch, LockstepEnvs
from pendubot_gym.rollout.metrics import time_to_stay

__all__ = ["Rollout", "run_batch", "run_lockstep", "success_and_time", "true_omega_a", "RECORDABLE"]

#: What :func:`run_batch` can record besides the upright flags: the batch's info keys and the
#: policy's state (``"policy_state"``) and the rewards summed per episode (``"returns"``).
RECORDABLE = ("state", "torque", "external_torque", "policy_state", "returns")


@dataclass
class Rollout:
    """What happened in ``B`` episodes of ``T`` steps (rows past an episode's end repeat its last step)."""

    dt: float
    seeds: list[int]
    upright: np.ndarray  # (B, T) bool
    length: np.ndarray  # (B,) steps actually taken
    diverged: np.ndarray  # (B,) bool
    friction: np.ndarray  # (B, 2, 6) true friction of each episode
    states: np.ndarray | None = None  # (B, T, 4) true state after each step
    torque: np.ndarray | None = None  # (B, T) applied torque (N m)
    external: np.ndarray | None = None  # (B, T, 2) external torques (N m)
    policy_state: np.ndarray | None = None  # (B, T, S) the policy's state after each predict
    theta: np.ndarray | None = None  # (B, 5) true lumped parameters
    final_policy_state: np.ndarray | None = None  # (B, S) the policy's state after its last predict
    returns: np.ndarray | None = None  # (B,) the rewards summed over each episode
    terminated: np.ndarray | None = None  # (B,) bool: the episode ended by termination
    truncated: np.ndarray | None = None  # (B,) bool: ... by truncation (neither: it ran all the steps)
    extra: dict[str, Any] = field(default_factory=dict)  # other recorded info keys, (B, T, ...)

    @property
    def times(self) -> np.ndarray:
        """Time (s) after each step."""
        return self.dt * np.arange(1, self.upright.shape[1] + 1)


def success_and_time(rollout: Rollout, hold: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """Per episode: success (upright for the final ``hold`` s and at the end, full length, no
    divergence) and the time to balance (s; NaN for failures)."""
    b, t = rollout.upright.shape
    k = max(1, int(round(hold / rollout.dt)))
    full = (rollout.length == t) & ~rollout.diverged
    success = full & rollout.upright[:, t - k:].all(axis=1)
    # the time at the start of the step that begins the final upright stretch
    stay = time_to_stay(rollout.dt * np.arange(t), rollout.upright)
    return success, np.where(success, stay, np.nan)


def true_omega_a(states: np.ndarray, friction: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """The true disturbance on the actuated channel, ``Omega_a = -Ga fa(dqa)`` (friction on the
    actuated joint only; rad/s^2), from the env's ``info`` (state, friction, params)."""
    th1, th2, th3 = theta[..., 0], theta[..., 1], theta[..., 2]
    xi = th1 * th2 - th3**2 * np.cos(states[..., 1]) ** 2
    return -(th2 / xi) * friction_torque(states[..., 2], friction[0])


def run_batch(
    batch: Batch,
    policy: Policy | Any,
    n_steps: int,
    record: Collection[str] = (),
    seeds: Sequence[int] | None = None,
    on_step: Callable[[int], None] | None = None,
) -> Rollout:
    """Step ``batch`` (already reset; its first observations in ``batch.obs``) for up to
    ``n_steps`` steps with one ``policy.predict`` per step on all ``B`` rows.

    The policy is reset first and told each row's episode start at the first step. A row's
    episode ends at its first ``terminated`` or ``truncated``; the loop stops early when every
    row has ended. ``record`` names what to keep per step besides the upright flags: info keys
    of the batch (``"state"``: ``(B, T, 4)``, ``"torque"``: ``(B, T)``, ``"external_torque"``:
    ``(B, T, 2)``, any other key into ``Rollout.extra``), ``"policy_state"`` (the policy's
    ``(B, S)`` state after each predict) and ``"returns"`` (``(B,)``). A row's records after its
    end repeat its last step. ``on_step(k)`` is called after step ``k`` (progress bars).

    ``Rollout.friction`` and ``theta`` are the batch's (``batch.friction``, ``batch.theta``)
    when it has them, zeros otherwise.
    """
    policy = as_policy(policy)
    record = set(record)
    b = batch.num_envs
    seeds = [0] * b if seeds is None else [int(s) for s in seeds]
    upright = np.zeros((b, n_steps), dtype=bool)
    length = np.zeros(b, dtype=int)
    diverged = np.zeros(b, dtype=bool)
    ended_by = np.zeros((2, b), dtype=bool)  # terminated, truncated
    active = np.ones(b, dtype=bool)
    returns = np.zeros(b) if "returns" in record else None
    keys = [k for k in record if k not in ("policy_state", "returns")]
    arrays: dict[str, np.ndarray] = {}
    pstates = None
    final_state = None
    obs = batch.obs
    policy.reset()
    state = None
    episode_start = np.ones(b, dtype=bool)
    all_live = True  # no row has ended yet: whole-row assignments, no masks (the usual case)
    steps = 0
    for k in range(n_steps):
        actions, state = policy.predict(obs, state=state, episode_start=episode_start, deterministic=True)
        episode_start = np.zeros(b, dtype=bool)
        if isinstance(state, np.ndarray) and state.ndim == 2 and state.shape[0] == b:
            final_state = state if all_live or final_state is None else np.where(active[:, None], state, final_state)
            if "policy_state" in record:
                if pstates is None:
                    pstates = np.zeros((b, n_steps, state.shape[1]))
                pstates[:, k] = final_state
        obs, reward, terminated, truncated, info = batch.step(actions)
        steps = k + 1
        for key in keys:
            arr = arrays.get(key)
            if arr is None:
                value = np.asarray(info[key])
                arr = arrays[key] = np.zeros((b, n_steps, *value.shape[1:]), dtype=value.dtype)
            if all_live:
                arr[:, k] = info[key]
            else:
                value = np.asarray(info[key])
                arr[active, k] = value[active]
                arr[~active, k] = arr[~active, k - 1]
        if all_live:
            if returns is not None:
                returns += reward
            upright[:, k] = info["upright"]
            diverged |= info["diverged"]
            if not (np.count_nonzero(terminated) or np.count_nonzero(truncated)):
                if on_step is not None:
                    on_step(k)
                continue
            all_live = False
            live = active.copy()
        else:
            live = active.copy()
            if returns is not None:
                returns[live] += reward[live]
            upright[live, k] = info["upright"][live]
            diverged |= live & np.asarray(info["diverged"], dtype=bool)
        ended_by[0] |= live & np.asarray(terminated, dtype=bool)
        ended_by[1] |= live & np.asarray(truncated, dtype=bool) & ~ended_by[0]
        active &= ~(ended_by[0] | ended_by[1])
        length[live & ~active] = k + 1
        if on_step is not None:
            on_step(k)
        if not active.any():
            for arr in arrays.values():  # the rows' last values, as if stepped to the end
                arr[:, k + 1:] = arr[:, k:k + 1]
            if pstates is not None:
                pstates[:, k + 1:] = pstates[:, k:k + 1]
            break
    length[active] = steps
    friction = getattr(batch, "friction", None)
    theta = getattr(batch, "theta", None)
    extra = {key: arr for key, arr in arrays.items() if key not in ("state", "torque", "external_torque")}
    return Rollout(
        batch.dt, seeds, upright, length, diverged,
        np.zeros((b, 2, 6)) if friction is None else friction,
        arrays.get("state"), arrays.get("torque"), arrays.get("external_torque"), pstates,
        theta, final_state, returns, ended_by[0], ended_by[1], extra,
    )


def run_lockstep(
    make_env: Callable[[], gym.Env] | str,
    policy: Policy | Any,
    seeds: Sequence[int],
    n_steps: int | None = None,
    options: Mapping[str, Any] | Sequence[Mapping[str, Any] | None] | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    record: bool | Collection[str] = False,
) -> Rollout:
    """Run one episode per seed on ``B`` single envs in lockstep (:func:`run_batch` on
    :class:`~pendubot_gym.rollout.batch.LockstepEnvs`): each episode is exactly a single env's.

    ``make_env`` is an env id (made with ``gym.make(id, **env_kwargs)``) or a factory. ``n_steps``
    defaults to the env's ``max_episode_steps``. ``options`` is one reset-options mapping for all
    episodes or one per episode. ``record``: ``True`` keeps the states, torques, external torques
    and policy states; or the names to keep (see :func:`run_batch`).
    """
    if isinstance(make_env, str):
        env_id, kwargs = make_env, dict(env_kwargs or {})

        def factory() -> gym.Env:
            return gym.make(env_id, **kwargs)
    else:
        factory = make_env
    seeds = [int(s) for s in seeds]
    if options is None or isinstance(options, Mapping):
        per_episode = [options] * len(seeds)
    else:
        per_episode = list(options)
        if len(per_episode) != len(seeds):
            raise ValueError(f"options: got {len(per_episode)} mappings for {len(seeds)} seeds")
    if record is True:
        record = ("state", "torque", "external_torque", "policy_state")
    elif record is False:
        record = ()
    batch = LockstepEnvs(factory, seeds, per_episode)
    try:
        if n_steps is None:
            n_steps = batch.max_episode_steps
            if n_steps is None:
                raise ValueError("n_steps is required for an env without max_episode_steps")
        return run_batch(batch, policy, int(n_steps), record, seeds)
    finally:
        batch.close()
