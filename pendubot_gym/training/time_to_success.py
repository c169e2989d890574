"""Wall-clock time to a working policy (``pendubot benchmark training``): trainings of a recipe over
several seeds, each evaluated at regular checkpoints of its training clock on a fixed set of
seeded episodes, and where each training's seconds go.

A recipe is an algorithm and an RL Zoo file (:mod:`pendubot_gym.training.zoo`) read for one env
id; it trains as ``pendubot train`` does (:func:`pendubot_gym.training.train.build_model`: the
same env, vectorisation, normalisation and algorithm) and is evaluated on that id's standard env
(no env kwargs: the start-state or episode-length settings of the training entry do not apply).

Clocks (``time.perf_counter``, seconds):

* the **training clock** runs from the start of ``learn`` and stops during each evaluation, so a
  checkpoint's time is the training wall time spent up to it; model construction and the env's
  first compiled step (a warm-up run before the clock starts) are outside;
* every ``interval`` s of the training clock the callback :class:`TimeToSuccess` pauses, builds
  the policy as trained so far (:class:`~pendubot_gym.policies.sb3.SB3ModelPolicy` over the live
  model and the current normalisation statistics) and scores it on ``episodes`` episodes seeded
  ``eval_seed, eval_seed+1, ...`` (:func:`pendubot_gym.benchmarks.evaluation.score_batched`: the
  rollout loop on one batched env, the env's success rule); its wall time is reported apart;
* the **profile** splits the training clock by timers hooked on the training: env stepping (a
  ``VecEnvWrapper`` timing ``step_wait`` and ``reset`` of the vectorised env, below the
  normalisation), rollout collection (SB3's ``on_rollout_start`` to ``on_rollout_end`` callbacks;
  less the env's share, it is the policy's inference with the buffer's bookkeeping and the
  normalisation), gradient updates (``on_rollout_end`` to the next ``on_rollout_start`` or the end:
  the algorithm's ``train()`` and its logging), the rest overhead.

A training stops at the first checkpoint at or above ``target`` (unless ``keep_going``), when its
training clock passes ``budget`` s, or after the recipe's ``n_timesteps`` (or ``max_steps``).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from pendubot_gym.benchmarks.evaluation import score_batched
from pendubot_gym.policies.sb3 import SB3ModelPolicy
from pendubot_gym.training.train import FINAL_EVAL_SEED, TrainOptions, build_model, prepare

__all__ = ["Recipe", "Checkpoint", "SeedRun", "Profile", "train_to_success", "run_recipe", "summarise",
           "PROFILE_PARTS"]

#: The parts of the profile, in the order the report gives them.
PROFILE_PARTS = ("env_step", "inference", "gradient", "evaluation", "overhead")


@dataclass(frozen=True)
class Recipe:
    """What to train: ``algo`` from the zoo file ``config`` (a path or a shipped file's name,
    ``ppo``, ``ppo_fast``) for ``env`` (a registered id); ``hyperparams`` override the entry;
    ``threads``: torch's CPU threads; ``label`` names it in the report (default ``algo:config``)."""

    algo: str
    config: str
    env: str
    hyperparams: dict[str, Any] | None = None
    threads: int = 1
    label: str | None = None

    @property
    def name(self) -> str:
        return self.label or f"{self.algo}:{os.path.basename(self.config).removesuffix('.yml')}"


@dataclass(frozen=True)
class Checkpoint:
    """One evaluation: training clock (s), env steps so far, success rate (0..1), its wall time
    (s), the mean return of its episodes, and the training's CPU time so far (s, this process's,
    evaluations excluded: on a loaded machine close to what the training clock would read on an
    idle one, one thread being used)."""

    train_s: float
    steps: int
    success: float
    eval_s: float
    mean_return: float
    cpu_s: float = float("nan")


@dataclass
class Profile:
    """Where a training's wall time went (s): see the module docstring for each part."""

    env_step: float = 0.0
    inference: float = 0.0
    gradient: float = 0.0
    evaluation: float = 0.0
    overhead: float = 0.0

    @property
    def total(self) -> float:
        return sum(getattr(self, p) for p in PROFILE_PARTS)

    def shares(self) -> dict[str, float]:
        """Each part's share (0..1) of the total wall time."""
        total = self.total or 1.0
        return {p: getattr(self, p) / total for p in PROFILE_PARTS}


@dataclass
class SeedRun:
    """One training of a recipe: its checkpoints, the training clock and env steps at the first
    checkpoint at or above the target (``None``: never) and the training's CPU time then (see
    :class:`Checkpoint`), the training's total clock, CPU time and steps,
    env-steps per second of training clock, its profile, the load average (1 min) before and after."""

    recipe: str
    env: str
    seed: int
    checkpoints: list[Checkpoint] = field(default_factory=list)
    reached_s: float | None = None
    reached_steps: int | None = None
    reached_cpu_s: float | None = None
    train_s: float = 0.0
    cpu_s: float = 0.0
    steps: int = 0
    steps_per_s: float = 0.0
    profile: Profile = field(default_factory=Profile)
    load: tuple[float, float] = (0.0, 0.0)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _timed_env_class() -> type:
    """A ``VecEnvWrapper`` that adds the wall time of its ``step_wait`` and ``reset`` to ``seconds``."""
    # optional dependency (the rl extra)
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class TimedVecEnv(VecEnvWrapper):
        def __init__(self, venv: Any) -> None:
            super().__init__(venv)
            self.seconds = 0.0

        def reset(self) -> Any:
            t = time.perf_counter()
            obs = self.venv.reset()
            self.seconds += time.perf_counter() - t
            return obs

        def step_wait(self) -> Any:
            t = time.perf_counter()
            out = self.venv.step_wait()
            self.seconds += time.perf_counter() - t
            return out

    return TimedVecEnv


def _callback_class() -> type:
    """SB3's ``BaseCallback`` subclass :class:`TimeToSuccess` (built on first use: SB3 is optional)."""
    # optional dependency (the rl extra)
    from stable_baselines3.common.callbacks import BaseCallback

    class TimeToSuccess(BaseCallback):
        """Evaluate every ``interval`` s of training clock; stop at the target or the budget."""

        def __init__(self, env_id: str, interval: float, episodes: int, eval_seed: int, target: float,
                     budget: float, keep_going: bool, on_checkpoint: Callable[[Checkpoint], None] | None) -> None:
            super().__init__()
            self.env_id, self.interval, self.episodes, self.eval_seed = env_id, interval, episodes, eval_seed
            self.target, self.budget, self.keep_going = target, budget, keep_going
            self.on_checkpoint = on_checkpoint
            self.checkpoints: list[Checkpoint] = []
            self.eval_s = 0.0
            self.rollout_s = 0.0
            self.eval_in_rollout = 0.0
            self.gradient_s = 0.0
            self.reached: Checkpoint | None = None

        def cpu_clock(self) -> float:
            """The training's CPU time: process time since the start less the evaluations'."""
            return time.process_time() - self.cpu0 - self.eval_cpu

        def clock(self) -> float:
            """The training clock: wall time since the start less the evaluations'."""
            return time.perf_counter() - self.t0 - self.eval_s

        def _on_training_start(self) -> None:
            self.t0 = time.perf_counter()
            self.cpu0, self.eval_cpu = time.process_time(), 0.0
            self.next_eval = self.interval
            self.mark, self.eval_mark, self.in_rollout = self.t0, 0.0, False
            self.after_rollout: float | None = None

        def _on_rollout_start(self) -> None:
            now = time.perf_counter()
            if self.after_rollout is not None:
                self.gradient_s += now - self.after_rollout
            self.after_rollout = None
            self.mark, self.eval_mark, self.in_rollout = now, self.eval_s, True

        def _on_rollout_end(self) -> None:
            now = time.perf_counter()
            self.rollout_s += now - self.mark
            self.eval_in_rollout += self.eval_s - self.eval_mark
            self.after_rollout, self.in_rollout = now, False

        def _on_training_end(self) -> None:
            # a stop from _on_step leaves the rollout without its on_rollout_end
            if self.in_rollout:
                self._on_rollout_end()
            if self.after_rollout is not None:
                self.gradient_s += time.perf_counter() - self.after_rollout
                self.after_rollout = None

        def evaluate(self, at: tuple[float, float] | None = None) -> Checkpoint:
            """A checkpoint now (``at``: the training and CPU clocks it stands for, after the training)."""
            t, cpu = time.perf_counter(), time.process_time()
            clock, cpu_clock = at if at is not None else (t - self.t0 - self.eval_s, self.cpu_clock())
            policy = SB3ModelPolicy(self.model, self.model.get_vec_normalize_env(), name="training")
            rate, mean_return = score_batched(policy, self.env_id, self.episodes, self.eval_seed)
            spent = time.perf_counter() - t
            self.eval_s += spent
            self.eval_cpu += time.process_time() - cpu
            point = Checkpoint(round(clock, 3), int(self.num_timesteps), rate, round(spent, 3), round(mean_return, 1),
                               round(cpu_clock, 3))
            self.checkpoints.append(point)
            if self.reached is None and rate >= self.target:
                self.reached = point
            if self.on_checkpoint is not None:
                self.on_checkpoint(point)
            return point

        def _on_step(self) -> bool:
            clock = self.clock()
            if clock < self.next_eval and clock < self.budget:
                return True
            while self.next_eval <= clock:
                self.next_eval += self.interval
            self.evaluate()
            if self.reached is not None and not self.keep_going:
                return False
            return clock < self.budget

    return TimeToSuccess


def _warm_up(env_id: str, env_kwargs: dict[str, Any]) -> None:
    """Step the batched env of ``env_id`` once: the compiled kernel loads before any clock starts."""
    env = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", parallel=False, **env_kwargs)
    try:
        env.reset(seed=0)
        env.step(np.zeros((2, 1), np.float32))
    finally:
        env.close()


def train_to_success(recipe: Recipe, seed: int, budget: float, interval: float, episodes: int = 100,
                     eval_seed: int = FINAL_EVAL_SEED, target: float = 0.95, keep_going: bool = False,
                     max_steps: int | None = None, on_checkpoint: Callable[[Checkpoint], None] | None = None
                     ) -> SeedRun:
    """One training of ``recipe`` with ``seed``, evaluated every ``interval`` s of its training
    clock on ``episodes`` episodes of the standard ``recipe.env`` (seeds from ``eval_seed``)
    until the ``target`` success rate (0..1), ``budget`` s of training clock or its steps
    (``max_steps``, default the entry's ``n_timesteps``); a last evaluation at the end when the
    last checkpoint is older than the final clock. ``on_checkpoint(point)`` after each evaluation."""
    # optional dependency (the rl extra)
    import torch

    options = TrainOptions(algo=recipe.algo, env=recipe.env, config=recipe.config, eval_env_kwargs={},
                           hyperparams=recipe.hyperparams, seed=seed, total_steps=max_steps,
                           threads=recipe.threads, progress=False, eval_freq=0, checkpoint_freq=0,
                           final_eval_episodes=0)
    plan = prepare(options)
    _warm_up(recipe.env, plan.env_kwargs)
    timed: list[Any] = []

    def wrap(venv: Any) -> Any:
        timed.append(_timed_env_class()(venv))
        return timed[0]

    load_start = os.getloadavg()[0]
    model, venv, eval_env, _ = build_model(plan, wrap_env=wrap)
    eval_env.close()
    callback = _callback_class()(recipe.env, interval, episodes, eval_seed, target, budget, keep_going,
                                 on_checkpoint)
    threads_before = torch.get_num_threads()
    try:
        model.learn(total_timesteps=plan.total, callback=callback, progress_bar=False)
        wall = time.perf_counter() - callback.t0
        cpu = callback.cpu_clock()
        eval_during = callback.eval_s
        last = callback.checkpoints[-1] if callback.checkpoints else None
        if (last is None or last.steps < model.num_timesteps) and (callback.reached is None or keep_going):
            callback.evaluate(at=(wall - eval_during, cpu))
    finally:
        venv.close()
        torch.set_num_threads(threads_before)
    train_s = wall - eval_during
    env_s = timed[0].seconds
    inference = max(callback.rollout_s - callback.eval_in_rollout - env_s, 0.0)
    evaluation = sum(c.eval_s for c in callback.checkpoints)
    profile = Profile(env_step=env_s, inference=inference, gradient=callback.gradient_s, evaluation=evaluation,
                      overhead=max(train_s - env_s - inference - callback.gradient_s, 0.0))
    reached = callback.reached
    run = SeedRun(recipe.name, recipe.env, seed, list(callback.checkpoints),
                  reached.train_s if reached else None, reached.steps if reached else None,
                  reached.cpu_s if reached else None, round(train_s, 3), round(cpu, 3), int(model.num_timesteps),
                  round(model.num_timesteps / max(train_s, 1e-9), 1), profile, (load_start, os.getloadavg()[0]))
    return run


def run_recipe(recipe: Recipe, seeds: list[int], budget: float, interval: float, episodes: int = 100,
               eval_seed: int = FINAL_EVAL_SEED, target: float = 0.95, keep_going: bool = False,
               max_steps: int | None = None, on_run: Callable[[SeedRun], None] | None = None,
               on_checkpoint: Callable[[Checkpoint], None] | None = None) -> list[SeedRun]:
    """:func:`train_to_success` for each seed, one after the other; ``on_run(run)`` after each."""
    runs = []
    for seed in seeds:
        run = train_to_success(recipe, seed, budget, interval, episodes, eval_seed, target, keep_going, max_steps,
                               on_checkpoint)
        runs.append(run)
        if on_run is not None:
            on_run(run)
    return runs


def summarise(runs: list[SeedRun]) -> dict[str, Any]:
    """The seeds' time to the target: median and worst training clock (s), median CPU time (s) and env steps over the
    seeds that got there (a seed that never did counts as infinitely slow in the median: the
    median is ``None`` when half or more never got there), the seeds that never did, the median
    env-steps per second of training clock, the lowest and highest load average (1 min) seen at a
    training's start or end."""
    times = sorted(r.reached_s if r.reached_s is not None else math.inf for r in runs)
    cpu = sorted(r.reached_cpu_s if r.reached_cpu_s is not None else math.inf for r in runs)
    steps = sorted(r.reached_steps if r.reached_steps is not None else math.inf for r in runs)
    never = [r.seed for r in runs if r.reached_s is None]

    def median(values: list[float]) -> float | None:
        m = float(np.median(values)) if values else math.inf
        return None if math.isinf(m) or math.isnan(m) else m

    return {
        "seeds": [r.seed for r in runs],
        "reached": len(runs) - len(never),
        "median_s": median(times),
        "worst_s": None if never or not runs else max(times),
        "median_cpu_s": median(cpu),
        "median_steps": None if median(steps) is None else int(round(median(steps))),
        "worst_steps": None if never or not runs else max(steps),
        "never": never,
        "steps_per_s": float(np.median([r.steps_per_s for r in runs])) if runs else None,
        "load": [min(min(r.load) for r in runs), max(max(r.load) for r in runs)] if runs else None,
    }
