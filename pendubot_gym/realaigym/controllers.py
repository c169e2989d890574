"""Controllers for RealAIGym's pendubot leaderboards, built on the project's nominal model.

:class:`TrajectoryPolicy`: a swing-up trajectory optimised for the simulation leaderboard's v2
score (:mod:`pendubot_gym.realaigym.trajopt`, ``scripts/realaigym_optimize.py``), tracked by
time-varying LQR, then the discrete LQR of the top (``agents.balance`` on the nominal model at
2 ms). RealAIGym's iLQR/TVLQR entries have this structure.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from agents.balance import LQRBalancer, balance_error
from agents.model import NominalModel
from agents.policy import Policy, as_batch
from pendubot_gym.realaigym.plant import LEADERBOARD, RealAIGymParams

__all__ = ["TrajectoryPolicy", "FallbackPolicy", "load_controller", "evaluate_folder", "nominal_model"]


def nominal_model(params: RealAIGymParams = LEADERBOARD, torque_limit: float = 6.0,
                  control_dt: float = 0.002) -> NominalModel:
    """The controllers' frictionless nominal model of RealAIGym's plant."""
    return NominalModel(params.theta, torque_limit, control_dt)


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


class TrajectoryPolicy(Policy):
    """A swing-up trajectory tracked by time-varying LQR, then LQR at the top.

    For the ``k``-th step of an episode (``k < n``): ``u = u*_k - K_k (x - x*_k)`` (angle errors
    wrapped), with ``u* (n,)`` N m, ``x* (n + 1, 4)`` (paper coordinates) and ``K (n, 4)`` from
    :func:`pendubot_gym.realaigym.trajopt.tvlqr`; from step ``n`` on, the discrete LQR of the top
    (``Q``, ``R``, ``control.dlqr`` at 2 ms). Saturated at the torque limit. The trajectory comes
    from :func:`pendubot_gym.realaigym.trajopt.optimize` (``scripts/realaigym_optimize.py``).
    """

    def __init__(self, u: np.ndarray, x: np.ndarray, K: np.ndarray, Q: Sequence[float] = (10.0, 10.0, 1.0, 1.0),
                 R: float = 1.0, model: NominalModel | None = None, R_strong: float | None = None,
                 strong_above: float = np.inf) -> None:
        # Q, R: the top's LQR (the TVLQR gains K come with the trajectory); R_strong: a stiffer LQR
        # for when an angle is more than strong_above rad off upright (recovering from a push)
        self.u = np.asarray(u, dtype=np.float64)
        self.x = np.asarray(x, dtype=np.float64)
        self.K = np.asarray(K, dtype=np.float64)
        n = self.u.size
        if self.u.ndim != 1 or self.x.shape != (n + 1, 4) or self.K.shape != (n, 4):
            raise ValueError(f"trajectory shapes: u (n,), x (n + 1, 4), K (n, 4); got {self.u.shape}, "
                             f"{self.x.shape}, {self.K.shape}")
        for name, arr in (("u", self.u), ("x", self.x), ("K", self.K)):
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"trajectory {name} has non-finite values")
        self.model = model or nominal_model()
        self.Q, self.R = tuple(float(q) for q in Q), float(R)
        self.balancer = LQRBalancer(self.model, Q=self.Q, R=self.R, discrete=True)
        self.R_strong = None if R_strong is None else float(R_strong)
        self.strong_above = float(strong_above)
        self.strong = None if R_strong is None else LQRBalancer(self.model, Q=self.Q, R=self.R_strong, discrete=True)
        self._state: np.ndarray | None = None
        #: per row, the largest wrapped angle error from the trajectory at the last step (rad; 0 after it)
        self.last_deviation: np.ndarray | None = None

    def reset(self) -> None:
        self._state = None
        self.last_deviation = None

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        batch, single = as_batch(obs)
        n = batch.shape[0]
        st = self._state if state is None else np.array(state, dtype=np.float64, copy=True)
        if st is None or st.shape != (n, 1):
            st = np.zeros((n, 1))
        if episode_start is not None:
            st[np.broadcast_to(np.asarray(episode_start, dtype=bool).reshape(-1), (n,))] = 0.0
        x = np.empty((n, 4))
        x[:, 0] = np.arctan2(batch[:, 1], batch[:, 0])
        x[:, 1] = np.arctan2(batch[:, 3], batch[:, 2])
        x[:, 2:] = batch[:, 4:6]
        k = st[:, 0].astype(np.int64)
        on = k < self.u.size
        kk = np.minimum(k, self.u.size - 1)
        e = x - self.x[kk]
        e[:, :2] = _wrap(e[:, :2])
        self.last_deviation = np.where(on, np.abs(e[:, :2]).max(axis=1), 0.0)
        track = self.u[kk] - np.einsum("ij,ij->i", self.K[kk], e)
        eb = balance_error(x)
        top = -(eb @ self.balancer.K)
        if self.strong is not None:
            top = np.where(np.abs(eb[:, :2]).max(axis=1) > self.strong_above, -(eb @ self.strong.K), top)
        lim = self.model.torque_limit
        tau = np.clip(np.where(on, track, top), -lim, lim)
        st[:, 0] += 1
        self._state = st
        action = (tau / lim).astype(np.float32)[:, None]
        return (action[0] if single else action), st.copy()

    # -- saving ----------------------------------------------------------------------------------

    def save(self, folder: str | Path, **meta: Any) -> None:
        """``trajectory.npz`` (``u``, ``x``, ``K``) and ``controller.yaml`` in ``folder``."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(folder / "trajectory.npz", u=self.u, x=self.x, K=self.K)
        cfg = {"type": "trajectory_tvlqr", "trajectory": "trajectory.npz", "Q": list(self.Q), "R": self.R,
               "R_strong": self.R_strong, "strong_above": None if self.strong is None else self.strong_above,
               "steps": int(self.u.size), "dt": self.model.control_dt, **meta}
        (folder / "controller.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))

    @classmethod
    def load(cls, folder: str | Path) -> TrajectoryPolicy:
        folder = Path(folder)
        path = folder / "controller.yaml"
        if not path.is_file():
            raise FileNotFoundError(f"no controller.yaml in {folder}")
        cfg = yaml.safe_load(path.read_text())
        if cfg.get("type") != "trajectory_tvlqr":
            raise ValueError(f"{path}: not a trajectory_tvlqr controller (type {cfg.get('type')!r})")
        data = np.load(folder / cfg["trajectory"])
        strong = cfg.get("strong_above")
        return cls(data["u"], data["x"], data["K"], cfg.get("Q", (10.0, 10.0, 1.0, 1.0)), cfg.get("R", 1.0),
                   R_strong=cfg.get("R_strong"), strong_above=np.inf if strong is None else float(strong))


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
        from agents.policy import as_policy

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
        lost = (self._k >= self.after) & ((np.abs(_wrap(qa - 0.5 * np.pi)) > self.lost[0])
                                          | (np.abs(_wrap(qu)) > self.lost[1]))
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


def load_controller(folder: str | Path) -> Policy:
    """The controller saved in ``folder`` (``controller.yaml``): a :class:`TrajectoryPolicy`, inside
    a :class:`FallbackPolicy` when the file names a ``fallback`` (a policy spec of
    :func:`pendubot_gym.realaigym.protocol.make_policy`, e.g. ``reference``); or, for ``type:
    residual``, a :class:`pendubot_gym.realaigym.residual.ResidualPolicy` on its ``base`` folder
    (relative to the repository or the working directory) with the SB3 model ``residual``."""
    folder = Path(folder)
    path = folder / "controller.yaml"
    if not path.is_file():
        raise FileNotFoundError(f"no controller.yaml in {folder}")
    cfg = yaml.safe_load(path.read_text())
    if not isinstance(cfg, dict):
        raise ValueError(f"{path}: not a mapping")
    if cfg.get("type") == "residual":
        from agents.sb3_policy import SB3ModelPolicy
        from pendubot_gym.realaigym.residual import ResidualPolicy

        base = Path(cfg["base"])
        if not base.exists():
            base = Path(__file__).resolve().parents[2] / base
        net = SB3ModelPolicy.load(folder, file=cfg.get("residual", "residual.zip"))
        return ResidualPolicy(load_controller(base), net, float(cfg["scale"]), int(cfg["hold"]), int(cfg["n_traj"]),
                              smooth=float(cfg.get("smooth", 0.0)))
    primary = TrajectoryPolicy.load(folder)
    fb = cfg.get("fallback")
    if not fb:
        return primary
    from pendubot_gym.realaigym.protocol import make_policy

    return FallbackPolicy(primary, make_policy(fb["policy"]), after=int(fb.get("after", 10**9)),
                          lost=fb.get("lost", (1.0, 1.0)), max_deviation=float(fb.get("max_deviation", np.inf)))


def evaluate_folder(folder: str | Path, seeds: Sequence[int], log: Any = None) -> dict[str, Any]:
    """The ``evaluation.json`` of a shipped controller folder: RealAIGym's simulation leaderboard v2
    (its scalar results) and the robustness leaderboard v2 at each noise seed of ``seeds`` (scores,
    runs, whether the rotor-inertia category ran), with the overall score's mean and minimum over
    the seeds; ``log(seed, overall)`` after each seed when given."""
    from pendubot_gym.realaigym import protocol as rp

    policy = load_controller(folder)
    sim = rp.simulation_benchmark(policy)
    evaluation: dict[str, Any] = {
        "command": f"python scripts/realaigym.py benchmark {folder}",
        "simulation_v2": {k: float(v) for k, v in sim.items() if not isinstance(v, np.ndarray)},
        "robustness_v2": {}}
    overall = []
    for seed in seeds:
        rob = rp.robustness_benchmark(policy, seed=seed)
        scores = rob.scores()
        evaluation["robustness_v2"][f"seed_{seed}"] = {"scores": scores, "runs": len(rob.runs),
                                                      "include_rotor_inertia": rob.include_rotor_inertia}
        overall.append(scores["overall"])
        if log is not None:
            log(seed, scores["overall"])
    if overall:
        evaluation["robustness_v2"]["overall_mean"] = float(np.mean(overall))
        evaluation["robustness_v2"]["overall_min"] = float(np.min(overall))
    return evaluation
