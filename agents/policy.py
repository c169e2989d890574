"""The one policy interface of the project, SB3-style, for controllers and learned models alike.

``predict(obs, state=None, episode_start=None, deterministic=True) -> (action, state)``:

* ``obs`` is one observation ``(obs_dim,)`` or a batch ``(N, obs_dim)``; the action has the
  matching shape ``(1,)`` or ``(N, 1)`` (float32, normalised to ``[-1, 1]``).
* ``state`` is the policy's per-row state as returned by the previous call (``None``: the state
  the policy keeps itself from its last call, or a fresh one). Stateless policies return ``None``.
* ``episode_start`` ``(N,)`` bool marks rows whose episode has just begun (their state is reset),
  exactly as in SB3's ``evaluate_policy``.

``reset()`` forgets every kept state. :class:`ControllerPolicy` is the base of the project's
controllers (a float64 state array per row, a torque law in N m); :class:`SB3Policy` adapts a
trained Stable-Baselines3 model to the same interface; :func:`as_policy` accepts either.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np

__all__ = ["ControllerPolicy", "Policy", "SB3Policy", "as_policy", "as_batch"]


def as_batch(obs: Any, min_dim: int = 6) -> tuple[np.ndarray, bool]:
    """``obs`` as a float64 ``(N, d)`` array and whether it was a single observation."""
    arr = np.asarray(obs, dtype=np.float64)
    single = arr.ndim == 1
    if single:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] < min_dim:
        raise ValueError(f"observations must have shape ({min_dim},) or (N, {min_dim}), got {np.shape(obs)}")
    return arr, single


class Policy(ABC):
    """Base class: a policy maps observations to normalised actions, possibly with state."""

    def reset(self) -> None:  # noqa: B027  (stateless policies need nothing)
        """Forget any state kept between calls."""

    @abstractmethod
    def predict(
        self,
        obs: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Actions for ``obs`` and the new state (see the module docstring)."""


class ControllerPolicy(Policy):
    """A controller with a float64 state ``(N, state_size)`` per row and a torque law.

    Subclasses set ``state_size``, ``self.model`` (with ``torque_limit``, N m) and optionally
    ``self.swing_up_policy`` (a policy reset with this one), and implement :meth:`initial_state`
    and :meth:`_step`; ``predict`` handles the state plumbing of the interface (kept state,
    ``episode_start`` resets, the shape check) and normalises the torque by the limit."""

    state_size: int
    model: Any
    swing_up_policy: Policy | None = None
    _state: np.ndarray | None = None

    def reset(self) -> None:
        self._state = None
        if self.swing_up_policy is not None:
            self.swing_up_policy.reset()

    @abstractmethod
    def initial_state(self, n: int) -> np.ndarray:
        """A fresh state ``(n, state_size)`` (initialised at the rows' first observation)."""

    @abstractmethod
    def _step(self, obs: np.ndarray, st: np.ndarray) -> np.ndarray:
        """One control step for every row of ``obs`` ``(N, d)``; updates ``st`` in place; the torque ``(N,)`` (N m)."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        batch, single = as_batch(obs)
        n, size = batch.shape[0], self.state_size
        if state is None:
            state = self._state if self._state is not None and self._state.shape == (n, size) else None
        st = self.initial_state(n) if state is None else np.array(state, dtype=np.float64, copy=True)
        if st.shape != (n, size):
            raise ValueError(f"state must have shape ({n}, {size}), got {st.shape}")
        if episode_start is not None:
            start = np.broadcast_to(np.asarray(episode_start, dtype=bool).reshape(-1), (n,))
            st[start] = self.initial_state(int(start.sum()))
        tau = self._step(batch, st)
        self._state = st
        action = (tau / self.model.torque_limit).astype(np.float32)[:, None]
        return (action[0] if single else action), st.copy()


class SB3Policy(Policy):
    """A Stable-Baselines3 model (``model.predict`` already has this signature)."""

    def __init__(self, model: Any) -> None:
        self.model = model

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return self.model.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)


def as_policy(obj: Any) -> Policy:
    """``obj`` if it is a :class:`Policy`, else an :class:`SB3Policy` around anything with ``predict``."""
    if isinstance(obj, Policy):
        return obj
    if hasattr(obj, "predict"):
        return SB3Policy(obj)
    raise TypeError(f"cannot use {type(obj).__name__} as a policy: it has no predict()")

