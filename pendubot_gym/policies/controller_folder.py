"""Controller folders: a saved controller (``controller.yaml``) as a policy.

A folder holds a :class:`agents.trajectory.TrajectoryPolicy` (``trajectory.npz``), optionally inside a
:class:`FallbackPolicy` that hands a lost arm to another policy, or (``type: residual``) a
:class:`pendubot_gym.policies.residual.ResidualPolicy` over a base folder.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from agents.policy import Policy, as_batch, as_policy
from agents.trajectory import TrajectoryPolicy
from pendubot_gym.dynamics.angles import wrap
from pendubot_gym.policies.residual import ResidualPolicy
from pendubot_gym.policies.sb3 import SB3ModelPolicy
from pendubot_gym.policies.search import CONTROLLER_FILE, find_folder

__all__ = ["CONTROLLER_FILE", "FallbackPolicy", "load_controller"]


class FallbackPolicy(Policy):
    """``primary`` first; a row whose arm is lost for good switches to ``fallback`` for the rest
    of its episode (a fresh episode of it).

    "Lost": ``after`` steps into the episode or later (the primary's swing-up should be over),
    ``|qa - pi/2| > lost[0]`` or ``|qu| > lost[1]`` (wrapped, rad); or, for a primary that reports
    ``last_deviation`` (:class:`TrajectoryPolicy`), an angle more than ``max_deviation`` rad off
    its trajectory (linear tracking that far off only spins the arm up). RealAIGym's robustness
    benchmark scores the final state only, so a second swing-up can still count.
    """

    def __init__(self, primary: Any, fallback: Any, after: int, lost: Sequence[float] = (1.0, 1.0),
                 max_deviation: float = np.inf) -> None:

        self.primary = as_policy(primary)
        self.fallback = as_policy(fallback)
        self.after = int(after)
        self.lost = np.asarray(lost, dtype=np.float64)
        self.max_deviation = float(max_deviation)
        self._k: np.ndarray | None = None
        self._mode: np.ndarray | None = None
        self._fb_state: Any = None

    def reset(self) -> None:
        self.primary.reset()
        self.fallback.reset()
        self._k = self._mode = self._fb_state = None

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        batch, single = as_batch(obs)
        n = batch.shape[0]
        if self._k is None or self._k.shape != (n,):
            self._k = np.zeros(n, dtype=np.int64)
            self._mode = np.zeros(n, dtype=bool)
            self._fb_state = None
        if episode_start is not None:
            start = np.broadcast_to(np.asarray(episode_start, dtype=bool).reshape(-1), (n,))
            self._k[start] = 0
            self._mode[start] = False
        action, _ = self.primary.predict(batch, episode_start=episode_start, deterministic=True)
        action = np.array(action, dtype=np.float32).reshape(n, 1)
        qa = np.arctan2(batch[:, 1], batch[:, 0])
        qu = np.arctan2(batch[:, 3], batch[:, 2])
        lost = (self._k >= self.after) & ((np.abs(wrap(qa - 0.5 * np.pi)) > self.lost[0])
                                          | (np.abs(wrap(qu)) > self.lost[1]))
        dev = getattr(self.primary, "last_deviation", None)
        if dev is not None and np.shape(dev) == (n,):
            lost |= dev > self.max_deviation
        new = lost & ~self._mode
        self._mode |= lost
        rows = np.flatnonzero(self._mode)
        if rows.size:
            st = None
            if self._fb_state is not None:
                st = np.asarray(self._fb_state)[rows]
            a_fb, st_rows = self.fallback.predict(batch[rows], state=st, episode_start=new[rows], deterministic=True)
            action[rows] = np.asarray(a_fb, dtype=np.float32).reshape(-1, 1)
            if st_rows is not None:
                st_rows = np.asarray(st_rows)
                if self._fb_state is None:
                    self._fb_state = np.zeros((n,) + st_rows.shape[1:])
                self._fb_state[rows] = st_rows
        self._k += 1
        return (action[0] if single else action), None


def load_controller(folder: str | Path, load_fallback: Callable[[str], Policy] | None = None) -> Policy:
    """The controller saved in ``folder`` (``controller.yaml``): a :class:`TrajectoryPolicy`, inside
    a :class:`FallbackPolicy` when the file names a ``fallback`` (a policy spec, built by
    ``load_fallback``, e.g. ``reference``); or, for ``type: residual``, a
    :class:`pendubot_gym.policies.residual.ResidualPolicy` on its ``base`` controller folder (as
    written, else beside ``folder``, else on the search path of :mod:`pendubot_gym.policies.search`)
    with the SB3 model ``residual``."""
    folder = Path(folder)
    path = folder / CONTROLLER_FILE
    if not path.is_file():
        raise FileNotFoundError(f"no {CONTROLLER_FILE} in {folder}")
    cfg = yaml.safe_load(path.read_text())
    if not isinstance(cfg, dict):
        raise ValueError(f"{path}: not a mapping")
    if cfg.get("type") == "residual":
        base = Path(cfg["base"])
        if not (base / CONTROLLER_FILE).is_file():
            beside = folder.parent / base.name
            base = beside if (beside / CONTROLLER_FILE).is_file() else find_folder(
                cfg["base"], (CONTROLLER_FILE,), f"{path}: base {cfg['base']!r}")
        net = SB3ModelPolicy.load(folder, file=cfg.get("residual", "residual.zip"))
        return ResidualPolicy(load_controller(base, load_fallback), net, float(cfg["scale"]), int(cfg["hold"]),
                              int(cfg["n_traj"]), smooth=float(cfg.get("smooth", 0.0)))
    primary = TrajectoryPolicy.load(folder)
    fb = cfg.get("fallback")
    if not fb:
        return primary
    if load_fallback is None:
        raise ValueError(f"{path}: names a fallback policy ({fb['policy']!r}) but no way to build it was given")
    return FallbackPolicy(primary, load_fallback(fb["policy"]), after=int(fb.get("after", 10**9)),
                          lost=fb.get("lost", (1.0, 1.0)), max_deviation=float(fb.get("max_deviation", np.inf)))
