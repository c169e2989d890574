"""The pendubot batched: ``N`` independent sub-envs stepped together by the compiled kernel.

:class:`PendubotVectorEnv` is a :class:`gymnasium.vector.VectorEnv` after Gymnasium's
``CartPoleVectorEnv``, and the ``vector_entry_point`` of every registered id, so
``gym.make_vec(id, num_envs=N)`` builds it. Its sub-env ``i`` is the single
:class:`~pendubot_gym.envs.env.PendubotEnv` made with the same arguments:

* the same physics and task: each step runs ``kernel.integrate_batch`` and then
  :func:`pendubot_gym.envs.env.finish_batch` (``task.evaluate`` with the divergence rule, and the
  observation), the functions the single env calls, per row; over numba's threads
  (``integrate_batch_parallel``, ``finish_batch_parallel``) when there are enough rows;
* the same per-episode draw: :meth:`EnvConfig.sample_episode` per sub-env, so friction,
  parameters and start state are randomised per sub-env;
* the same realism options, in the same order (torque response, torque noise, pulses,
  integration, measurement noise or derivative filter, delay);
* the same random streams: sub-env ``i`` owns a generator seeded like a single env's, and draws
  from it exactly what the single env draws from its ``np_random``. After ``reset(seed=s)``
  sub-env ``i`` follows a single env reset with ``seed=s + i`` for the same actions.

Episodes end as in the single env (a fall in the balance task, divergence) or are truncated
after ``max_episode_steps`` steps (``make_vec`` passes the id's 1000). Finished sub-envs are
reset on the following step (``AutoresetMode.NEXT_STEP``): that step ignores their action and
returns their first observation, reward 0 and no termination.

``infos`` follows Gymnasium's vector convention (arrays over sub-envs, ``"_key"`` masks):
``state``, ``time``, ``upright``, ``diverged``, ``torque``, ``external_torque`` and the reward's
terms ``reward_height``, ... (as the single env's; a restarting sub-env's are 0) every step;
``divergence`` for sub-envs that diverged; ``friction`` and ``params`` for sub-envs whose
episode starts in that call (every sub-env after ``reset``). The episodes in force are also in
:attr:`PendubotVectorEnv.friction` and :attr:`PendubotVectorEnv.params`.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numba
import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from pendubot_gym.dynamics import checks, kernel
from pendubot_gym.envs.env import (
    finish_batch,
    finish_batch_parallel,
    make_spaces,
    observe_batch,
    observe_batch_parallel,
    step_outcome,
    task_vector,
)
from pendubot_gym.envs.realism import ActuationDelay, Actuator, DelayLine, compensation_torques, pulse_torques
from pendubot_gym.envs.render import PendubotRenderer
from pendubot_gym.envs.settings import EnvConfig
from pendubot_gym.envs.task import REWARD_INFO_KEYS

__all__ = ["PendubotVectorEnv", "PARALLEL_MIN_ENVS"]

#: From this many sub-envs on, the step may run over numba's threads. Measured on 2 idle cores
#: (10 ms steps): 8 sub-envs 37 us serial / 32 us threaded, 16: 57 / 40, 64: 182 / 84; below,
#: launching the threads costs about what it saves, and on busy cores it can cost far more.
PARALLEL_MIN_ENVS = 16
#: With ``parallel=None``, every this many steps one step runs the other way (threads or not) and
#: the faster way is kept: on a machine whose cores are busy with other work, waiting for a
#: descheduled thread can cost milliseconds, and the serial loop is then faster.
_PROBE_EVERY = 50

_DIVERGENCE = {kernel.STATUS_NONFINITE: "nonfinite", kernel.STATUS_VELOCITY_LIMIT: "velocity_limit"}

# numba's "workqueue" threading layer (its fallback when neither OpenMP nor TBB is installed) is
# not thread-safe: two Python threads launching parallel regions at once abort the process. Until
# the layer is known (after the first launch), and for good if it is workqueue, launches are
# serialised by a lock, and a step that finds the lock taken runs its loop serially instead (the
# same numbers, see ``parallel``). With OpenMP or TBB nothing is locked.
_LAUNCH_LOCK = threading.Lock()
_THREAD_SAFE_LAYER = False


def _launch(parallel_fn, serial_fn, args: tuple) -> None:
    """``parallel_fn(*args)``, or ``serial_fn(*args)`` when another thread is inside a parallel
    region of numba's workqueue layer."""
    global _THREAD_SAFE_LAYER
    if _THREAD_SAFE_LAYER:
        parallel_fn(*args)
        return
    if not _LAUNCH_LOCK.acquire(blocking=False):
        serial_fn(*args)
        return
    try:
        parallel_fn(*args)
        _THREAD_SAFE_LAYER = numba.threading_layer() != "workqueue"
    finally:
        _LAUNCH_LOCK.release()


class _NormalStreams:
    """One generator per sub-env and the standard normals drawn from it ahead, in blocks.

    A single env draws its per-step noise one or two numbers at a time; drawing ``k`` numbers
    at once gives the same numbers in the same order. So each sub-env's normals are drawn
    ``length`` at a time and handed out in order (:meth:`take`), which costs a few Python calls
    per sub-env per ``length`` numbers instead of a few per step. Before anything else uses a
    sub-env's generator (a new episode's draw), :meth:`generator` rewinds it to just after the
    normals handed out, so each generator's sequence is exactly a single env's.
    """

    def __init__(self, n: int, length: int = 512) -> None:
        self.gens: list[np.random.Generator | None] = [None] * n
        self._n = n
        self._length = length
        self._buf: np.ndarray | None = None  # (n, length), allocated on the first take
        self._pos = np.full(n, length, dtype=np.int64)  # next number to hand out
        self._lead = np.zeros(n, dtype=np.int64)  # numbers in the block drawn before _start
        self._start: list[dict | None] = [None] * n  # generator state before the block's draw

    def seed(self, i: int, seed: int | None) -> None:
        """Give sub-env ``i`` a generator made as ``gym.Env.reset(seed=seed)`` makes one."""
        self.gens[i] = seeding.np_random(seed)[0]
        self._start[i] = None
        self._pos[i] = self._length
        self._lead[i] = 0

    def generator(self, i: int) -> np.random.Generator:
        """Sub-env ``i``'s generator, positioned just after the normals handed out so far."""
        if self.gens[i] is None:
            self.seed(i, None)
        gen = self.gens[i]
        start = self._start[i]
        if start is not None:
            gen.bit_generator.state = start
            skip = int(self._pos[i] - self._lead[i])
            if skip:
                gen.standard_normal(skip)
            self._start[i] = None
            self._pos[i] = self._length
            self._lead[i] = 0
        return gen

    def _refill(self, i: int) -> None:
        """Keep sub-env ``i``'s unused numbers and draw the block full behind them."""
        if self.gens[i] is None:
            self.seed(i, None)
        gen = self.gens[i]
        left = int(self._length - self._pos[i])
        if left:
            self._buf[i, :left] = self._buf[i, self._pos[i]:].copy()
        self._start[i] = gen.bit_generator.state
        gen.standard_normal(out=self._buf[i, left:])
        self._lead[i] = left
        self._pos[i] = 0

    def take(self, rows: np.ndarray | None, k: int) -> np.ndarray:
        """The next ``k`` normals of each sub-env in ``rows`` (``None``: all), ``(len(rows), k)``."""
        if self._buf is None:
            self._buf = np.zeros((self._n, self._length))
        pos = self._pos if rows is None else self._pos[rows]
        short = pos + k > self._length
        if short.any():
            for i in np.flatnonzero(short) if rows is None else rows[short]:
                self._refill(int(i))
            pos = self._pos if rows is None else self._pos[rows]
        cols = pos[:, None] + np.arange(k)
        if rows is None:
            out = np.take_along_axis(self._buf, cols, axis=1)
            self._pos += k
        else:
            out = self._buf[rows[:, None], cols]
            self._pos[rows] += k
        return out


class PendubotVectorEnv(VectorEnv):
    """``num_envs`` pendubots stepped together; sub-env ``i`` behaves as a :class:`PendubotEnv`.

    Args:
        num_envs: number of sub-envs.
        max_episode_steps: truncate episodes after this many steps (``None``: never; ``make_vec``
            passes the registered id's limit).
        render_mode: ``None`` or ``"rgb_array"`` (one frame per sub-env).
        parallel: ``True``/``False``: run the step over numba's threads or not. ``None``
            (default): not below :data:`PARALLEL_MIN_ENVS` sub-envs; from there on, whichever way
            is measured faster while stepping. The results are the same bit for bit either way.
            Under numba's ``workqueue`` threading layer (no OpenMP or TBB installed), which aborts
            when two threads launch parallel regions at once, envs in different Python threads
            take turns: a step that would wait runs serially instead.
        **kwargs: the single env's arguments (see :class:`PendubotEnv`).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        parallel: bool | None = None,
        **kwargs: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if max_episode_steps is not None and (
            isinstance(max_episode_steps, bool)
            or not isinstance(max_episode_steps, (int, np.integer))
            or max_episode_steps < 1
        ):
            raise ValueError(f"max_episode_steps must be None or an integer >= 1, got {max_episode_steps!r}")
        own = ("num_envs", "max_episode_steps", "render_mode", "parallel")
        self.config = cfg = EnvConfig.from_kwargs(own, **kwargs)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        n = self.num_envs = int(num_envs)
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": cfg.render_fps}
        self._auto_parallel = parallel is None and n >= PARALLEL_MIN_ENVS
        self.parallel = n >= PARALLEL_MIN_ENVS if parallel is None else checks.flag("parallel", parallel)
        self._step_cost: dict[bool, float | None] = {False: None, True: None}  # EMA, s per step
        self._warm = {False: False, True: False}
        self._n_steps = 0
        self._probe_interval = _PROBE_EVERY

        self.single_observation_space, self.single_action_space = make_spaces(cfg)
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)

        # Per-episode draw of each sub-env.
        self._p = np.zeros((n, kernel.NP))
        self._h = np.full(n, cfg.control_dt)
        self._n_substeps = np.ones(n, dtype=np.int64)
        self._friction = np.zeros((n, 2, 6))
        self._params: list = [cfg.params] * n
        self._pulses = np.zeros((n, 0, 4))
        # Per-step state.
        self._x = np.zeros((n, 4))
        self._time = np.zeros(n)
        self._steps = np.zeros(n, dtype=np.int64)
        self._actuator = Actuator((n,), cfg.torque_limit, cfg.torque_response)
        self._torque = self._actuator.tau  # the response's state (the commanded torque), N m
        self._applied = np.zeros(n)
        self._ext = np.zeros((n, 2))
        self._compensation = np.zeros(n)  # the elbow motor's torque (elbow_compensation), N m
        self._compensation_spec = np.zeros((n, 8))  # its model g1..g6, bound and Coulomb form per sub-env
        self._filter_state = np.zeros((n, 2, 2))
        self._delay = DelayLine(cfg.delay, (n, 4))
        self._act = ActuationDelay(cfg.actuation_delay, cfg.control_dt, (n,)) if cfg.actuation_delay else None
        # each sub-env's substeps of the two parts of a step under the actuation delay
        self._act_n1, self._act_n2 = np.zeros(n, dtype=np.int64), np.ones(n, dtype=np.int64)
        self._act_h1, self._act_h2 = np.zeros(n), np.full(n, cfg.control_dt)
        self._obs = np.zeros((n, *self.single_observation_space.shape), dtype=np.float32)
        self._autoreset = np.zeros(n, dtype=bool)
        # Outputs of the compiled step.
        self._status = np.zeros(n, dtype=np.int64)
        self._shift = np.zeros((n, 2))  # multiples of 2 pi the last step took off the angles (ANGLE_WRAP)
        self._uu = np.zeros(n)
        self._task = task_vector(cfg)
        self._streams = _NormalStreams(n)
        sq, sv = cfg.measurement_noise
        self._plain_sensors = sq == 0.0 and sv == 0.0 and cfg.velocity_filter is None
        self._has_reset = False
        self._renderers: list | None = None

    # -- Gymnasium API -------------------------------------------------------------------------

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start new episodes: all sub-envs, or those in ``options["reset_mask"]`` (bool ``(N,)``).

        ``seed``: ``None`` (continue each sub-env's generator, or seed it from the OS the first
        time), an int ``s`` (sub-env ``i`` gets ``s + i``) or one seed per sub-env. The other
        ``options`` (``state``, ``friction``, ``params``, ``torque_pulses``) apply to every
        sub-env reset, as in :meth:`PendubotEnv.reset`.
        """
        n = self.num_envs
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_)):
            seed = checks.seed("seed", seed)
            super().reset(seed=seed)
            seeds: list[int | None] = [seed + i for i in range(n)]
        elif seed is None:
            seeds = [None] * n
        else:
            if isinstance(seed, (str, bytes, Mapping)) or not isinstance(seed, (Sequence, np.ndarray)):
                raise ValueError(f"seed must be None, an integer >= 0 or one per sub-env ({n}), got {seed!r}")
            seeds = [checks.seed(f"seed[{i}]", s) for i, s in enumerate(seed)]
            if len(seeds) != n:
                raise ValueError(f"reset(seed=...) takes one seed per sub-env ({n}), got {len(seeds)}")
        if options is not None and not isinstance(options, Mapping):
            raise ValueError(f"reset options must be a mapping or None, got {type(options).__name__}: {options!r}")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            rows = np.arange(n)
        else:
            mask = np.asarray(mask)
            if mask.shape != (n,) or mask.dtype != np.bool_ or not mask.any():
                raise ValueError(f"options['reset_mask'] must be a bool array of shape ({n},) with a True entry")
            rows = np.flatnonzero(mask)
        self.reset_subenvs(rows, [seeds[i] for i in rows], options or None)
        return self._obs.copy(), self._reset_infos(rows)

    def reset_subenvs(
        self,
        rows: Sequence[int] | np.ndarray,
        seeds: Sequence[int | None] | None = None,
        options: Mapping[str, Any] | Sequence[Mapping[str, Any] | None] | None = None,
    ) -> None:
        """Start new episodes in the sub-envs ``rows`` now; their next step is an ordinary step.

        ``seeds``: one per row (``None`` continues that sub-env's generator); ``options``: one
        mapping for all rows or one per row. This is how same-step autoreset (the SB3 adapter)
        and per-sub-env options are built; :attr:`observations` holds the new observations.
        """
        raw = np.asarray(rows)
        if raw.size and raw.dtype.kind not in "iu":
            raise ValueError(f"rows must be sub-env indices (integers), got {rows!r}")
        rows = raw.astype(np.int64).reshape(-1)
        if rows.size and (rows.min() < 0 or rows.max() >= self.num_envs):
            raise ValueError(f"sub-env indices (rows) must be in [0, {self.num_envs}), got {rows.tolist()}")
        if not self._has_reset and np.unique(rows).size < self.num_envs:
            raise ResetNeeded("reset all sub-envs once before resetting some of them")
        seeds = [None] * rows.size if seeds is None else [checks.seed(f"seeds[{i}]", s) for i, s in enumerate(seeds)]
        if options is None or isinstance(options, Mapping):
            options = [options] * rows.size
        else:
            options = list(options)
            for i, opts in enumerate(options):
                if opts is not None and not isinstance(opts, Mapping):
                    raise ValueError(f"options[{i}] must be a mapping or None, got {opts!r}")
        if len(seeds) != rows.size or len(options) != rows.size:
            raise ValueError("reset_subenvs takes one seed and one options mapping per row")
        self._reset_rows(rows, seeds, options)
        self._has_reset = True

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if not self._has_reset:
            raise ResetNeeded("call reset() before step()")
        a = self._checked_actions(actions)
        cfg = self.config
        n = self.num_envs
        restart = np.flatnonzero(self._autoreset) if self._autoreset.any() else None
        stepping = None if restart is None else np.flatnonzero(~self._autoreset)

        # the motor: response, noise (restarting sub-envs draw none), limit
        noise = cfg.torque_noise * self._streams.take(stepping, 1)[:, 0] if cfg.torque_noise > 0.0 else None
        tau = self._actuator.step(a * cfg.torque_limit, noise, stepping, out=self._applied)
        early = None
        if self._act is not None:  # the torques sent before reach the joints now (see ActuationDelay)
            early, late = self._act.push(tau)
            tau[:] = late
        ua, uu = tau, self._uu
        ext_a = 0.0
        if self._pulses.shape[1]:
            ext_a, ext_u = pulse_torques(self._pulses, self._time)
            self._ext[:, 0] = ext_a
            self._ext[:, 1] = ext_u
            ua = tau + ext_a
            uu = ext_u
        if cfg.elbow_compensation is not None:
            # each elbow motor, from the elbow speed its encoder reported (the last observation)
            compensation_torques(self._obs[:, 5].astype(np.float64), self._compensation_spec, self._compensation)
            uu = uu + self._compensation
        h, n_sub, first_bad = self._h, self._n_substeps, None
        if early is not None:
            n1, h1, h, n_sub = self._act_n1, self._act_h1, self._act_h2, self._act_n2
            if self._act.split:
                status1 = np.empty(n, dtype=np.int64)
                kernel.integrate_batch(self._x, early + ext_a, uu, self._p, h1, n1, cfg.max_velocity, status1)
                if (status1 != kernel.STATUS_OK).any():  # rare: keep those rows still in the second part
                    first_bad = np.flatnonzero(status1 != kernel.STATUS_OK)
                    n_sub = n_sub.copy()
                    n_sub[first_bad] = 0
                    kept_obs = self._obs[first_bad].copy()

        reward = np.empty(n)
        terms = np.empty((n, len(REWARD_INFO_KEYS)))
        upright = np.empty(n, dtype=bool)
        terminated = np.empty(n, dtype=bool)
        plain = self._plain_sensors and not cfg.delay
        # Integrate every row, then evaluate and (plain sensors) observe it; a row that diverges
        # keeps its state and last observation.
        self._run_advance(
            (self._x, ua, uu, self._p, h, n_sub, cfg.max_velocity, self._status),
            (self._x, self._status, a, self._p, cfg.max_velocity, self._task, cfg.terminate_on_fall,
             reward, terms, upright, terminated, self._obs, plain, self._shift),
        )
        if first_bad is not None:  # diverged in the first part of the step: that step's outcome
            for i in first_bad:
                self._status[i] = status1[i]
                reward[i], upright[i], terminated[i] = step_outcome(self._x[i], status1[i], a[i], self._p[i],
                                                                    self._task, cfg.terminate_on_fall, terms[i])
            self._obs[first_bad] = kept_obs
        self._time += cfg.control_dt
        diverged = self._status != kernel.STATUS_OK
        any_diverged = bool(diverged.any())
        if not plain:
            # Sensors and delay: diverged sub-envs draw no sensor noise and repeat their last
            # observation (as the single env); restarting ones are overwritten below.
            measuring = stepping
            if any_diverged:
                measuring = np.flatnonzero(~(diverged | self._autoreset))
            measured = self._measure(measuring)
            if cfg.delay:
                measured = self._delay.push(measured)
            kept = self._obs[diverged] if any_diverged else None
            if self.parallel:
                _launch(observe_batch_parallel, observe_batch, (measured, cfg.max_velocity, self._obs))
            else:
                observe_batch(measured, cfg.max_velocity, self._obs)
            if any_diverged:
                self._obs[diverged] = kept

        self._steps += 1
        if self.max_episode_steps is None:
            truncated = np.zeros(n, dtype=bool)
        else:
            truncated = self._steps >= self.max_episode_steps
        if restart is not None:
            self._reset_rows(restart, [None] * restart.size, [None] * restart.size)
            reward[restart] = 0.0
            upright[restart] = False
            terminated[restart] = False
            truncated[restart] = False
            diverged[restart] = False
            any_diverged = bool(diverged.any())
        self._autoreset = terminated | truncated
        infos = self._step_infos(upright, diverged, any_diverged, restart, terms)
        return self._obs.copy(), reward, terminated, truncated, infos

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One ``(H, W, 3)`` frame per sub-env with ``render_mode="rgb_array"``."""
        if self.render_mode is None:
            gym.logger.warn(
                "You are calling render method without specifying any render mode. "
                'Set render_mode at construction, e.g. gym.make_vec("pendubot_gym/PendubotSwingUp-v0", '
                'num_envs=2, render_mode="rgb_array")'
            )
            return None

        if self._renderers is None:
            self._renderers = [None] * self.num_envs
        frames = []
        for i in range(self.num_envs):
            renderer = self._renderers[i]
            if renderer is None or renderer.params != self._params[i]:
                if renderer is not None:
                    renderer.close()
                renderer = self._renderers[i] = PendubotRenderer(
                    self._params[i], self.render_mode, self.metadata["render_fps"]
                )
            frames.append(renderer.render(self._x[i], self._torque[i], self.config.torque_limit, self._time[i]))
        return tuple(frames)

    def __getstate__(self) -> dict[str, Any]:
        # pygame's modules and surfaces do not pickle: a copy (pickle, copy.deepcopy) draws afresh
        state = self.__dict__.copy()
        state["_renderers"] = None
        return state

    def close_extras(self, **kwargs: Any) -> None:
        if self._renderers is not None:
            for renderer in self._renderers:
                if renderer is not None:
                    renderer.close()
            self._renderers = None

    # -- what is in force ------------------------------------------------------------------------

    @property
    def state(self) -> np.ndarray:
        """True states ``(N, 4)`` ``(qa, qu, dqa, dqu)`` (a copy)."""
        return self._x.copy()

    @property
    def observations(self) -> np.ndarray:
        """The latest observation of each sub-env ``(N, D)`` (a copy)."""
        return self._obs.copy()

    @property
    def friction(self) -> np.ndarray:
        """Friction coefficients ``(N, 2, 6)`` of each sub-env's episode (a copy)."""
        return self._friction.copy()

    @property
    def params(self) -> list:
        """The :class:`PendubotParams` of each sub-env's episode."""
        return list(self._params)

    @property
    def model_vectors(self) -> np.ndarray:
        """The kernel model vectors ``(N, kernel.NP)`` of each sub-env's episode (a copy)."""
        return self._p.copy()

    @property
    def n_substeps(self) -> np.ndarray:
        """RK4 substeps per control step of each sub-env's episode (a copy)."""
        return self._n_substeps.copy()

    # -- helpers ---------------------------------------------------------------------------------

    def _checked_actions(self, actions: Any) -> np.ndarray:
        """Actions as float64 ``(N,)`` clipped to ``[-1, 1]``; ``ValueError`` unless ``(N, 1)`` finite."""
        try:
            raw = actions if isinstance(actions, np.ndarray) else np.asarray(actions)
        except (TypeError, ValueError):  # ragged
            raise ValueError(f"actions must be a real numeric array of shape ({self.num_envs}, 1)") from None
        if raw.dtype.kind not in "fiu" or (raw is not actions and checks.has_bool(actions)):
            # booleans (also inside a list of numbers), strings, complex numbers, objects
            raise ValueError(
                f"actions must be a real numeric array of shape ({self.num_envs}, 1), got dtype {raw.dtype}")
        arr = raw.astype(np.float64, copy=False)
        if arr.shape != (self.num_envs, 1):
            raise ValueError(f"actions must have shape ({self.num_envs}, 1), got shape {np.shape(actions)}")
        a = arr[:, 0]
        finite = np.isfinite(a)
        if not finite.all():
            bad = np.flatnonzero(~finite)
            raise ValueError(f"actions must be finite; sub-env(s) {bad[:10].tolist()} got {a[bad[:10]].tolist()}")
        return np.clip(a, -1.0, 1.0)

    def _run_advance(self, integrate_args: tuple, finish_args: tuple) -> None:
        """The compiled step over all rows, with or without threads (see ``parallel``).

        In the automatic mode the way in use is timed every step (a moving average) and the
        other way once every ``_probe_interval`` steps; the faster is kept. A probe that loses
        clearly doubles the interval (up to 64 times the first), so a way that is much slower
        on this machine costs little.
        """
        if not self._auto_parallel:
            self._run_way(self.parallel, integrate_args, finish_args)
            return
        self._n_steps += 1
        probe = self._n_steps % self._probe_interval == 0
        use = self.parallel != probe
        t0 = time.perf_counter()
        self._run_way(use, integrate_args, finish_args)
        cost = time.perf_counter() - t0
        if not self._warm[use]:  # the first call may compile or start the threads
            self._warm[use] = True
            return
        old = self._step_cost[use]
        self._step_cost[use] = cost if old is None or probe else old + 0.2 * (cost - old)
        current, other = self._step_cost[self.parallel], self._step_cost[not self.parallel]
        if probe and current is not None and other is not None:
            if other < current:
                self.parallel = not self.parallel
                self._probe_interval = _PROBE_EVERY
            elif other > 1.5 * current:
                self._probe_interval = min(2 * self._probe_interval, 64 * _PROBE_EVERY)

    @staticmethod
    def _run_way(parallel: bool, integrate_args: tuple, finish_args: tuple) -> None:
        if parallel:
            _launch(kernel.integrate_batch_parallel, kernel.integrate_batch, integrate_args)
            _launch(finish_batch_parallel, finish_batch, finish_args)
        else:
            kernel.integrate_batch(*integrate_args)
            finish_batch(*finish_args)

    def _measure(self, rows: np.ndarray | None) -> np.ndarray:
        """Sensor readings ``(N, 4)`` before the delay; noise is drawn for ``rows`` only (``None``: all).

        Per sub-env the draws are the single env's: angle noise (2), then velocity noise (2).
        """
        if self._plain_sensors:
            return self._x
        cfg = self.config
        sq, sv = cfg.measurement_noise
        measured = self._x.copy()
        sel = slice(None) if rows is None else rows
        if sq > 0.0:
            measured[sel, :2] += sq * self._streams.take(rows, 2)
        if cfg.velocity_filter is not None:
            if self._shift.any():  # an angle was reduced by a multiple of 2 pi: the filter follows
                self._filter_state -= cfg.velocity_filter.rest_state(self._shift)
            measured[:, 2:] = cfg.velocity_filter.step(self._filter_state, measured[:, :2])
        elif sv > 0.0:
            measured[sel, 2:] += sv * self._streams.take(rows, 2)
        return measured

    def _reset_rows(
        self, rows: np.ndarray, seeds: Sequence[int | None], options: Sequence[Mapping[str, Any] | None]
    ) -> None:
        """Start a new episode in each sub-env of ``rows`` (as :meth:`PendubotEnv.reset`)."""
        cfg = self.config
        streams = self._streams
        pulses = []
        for i, seed, opts in zip(rows.tolist(), seeds, options, strict=True):
            if seed is not None:
                streams.seed(i, seed)
            ep = cfg.sample_episode(streams.generator(i), opts)
            self._x[i] = ep.state
            self._p[i] = ep.p
            self._n_substeps[i] = ep.n_substeps
            self._h[i] = cfg.control_dt / ep.n_substeps
            if self._act is not None:
                (self._act_n1[i], self._act_h1[i], self._act_n2[i],
                 self._act_h2[i]) = self._act.substeps(ep.n_substeps)
            self._friction[i] = ep.friction
            self._params[i] = ep.params
            pulses.append(ep.pulses)
        self._set_pulses(rows, pulses)
        self._time[rows] = 0.0
        if self._act is not None:
            self._act.fill(rows)
        self._steps[rows] = 0
        self._torque[rows] = 0.0
        self._applied[rows] = 0.0
        self._ext[rows] = 0.0
        self._compensation[rows] = 0.0
        if cfg.elbow_compensation is not None:
            for i in rows.tolist():
                self._compensation_spec[i] = cfg.compensation_spec(self._friction[i])
        self._autoreset[rows] = False
        if cfg.observe_friction:
            self._obs[rows, 6:] = np.array([cfg.friction_observation(self._friction[i]) for i in rows])
        # The first measurement, as the single env's reset: filter at rest on the true angles.
        if cfg.velocity_filter is not None:
            self._filter_state[rows] = cfg.velocity_filter.rest_state(self._x[rows, :2])
        measured = self._x[rows].copy()
        sq, sv = cfg.measurement_noise
        if sq > 0.0:
            measured[:, :2] += sq * self._streams.take(rows, 2)
        if cfg.velocity_filter is not None:
            z = self._filter_state[rows]
            measured[:, 2:] = cfg.velocity_filter.step(z, measured[:, :2])
            self._filter_state[rows] = z
        elif sv > 0.0:
            measured[:, 2:] += sv * self._streams.take(rows, 2)
        if cfg.delay:
            self._delay.fill_rows(rows, measured)
        obs = self._obs[rows]
        observe_batch(measured, cfg.max_velocity, obs)
        self._obs[rows] = obs

    def _set_pulses(self, rows: np.ndarray, pulses: list[np.ndarray]) -> None:
        """Store each row's pulses in the ``(N, K, 4)`` table; unused slots never fire."""
        k = max([self._pulses.shape[1], *(p.shape[0] for p in pulses)])
        if k == 0:
            return
        if k > self._pulses.shape[1]:
            table = np.zeros((self.num_envs, k, 4))
            table[:, :, 0] = np.inf
            table[:, : self._pulses.shape[1]] = self._pulses
            self._pulses = table
        for i, p in zip(rows.tolist(), pulses, strict=True):
            self._pulses[i] = (np.inf, 1.0, 0.0, 0.0)
            self._pulses[i, : p.shape[0]] = p
        if not np.isfinite(self._pulses[:, :, 0]).any():
            self._pulses = np.zeros((self.num_envs, 0, 4))

    def _reset_infos(self, rows: np.ndarray) -> dict[str, Any]:
        """The infos of ``reset``: as a step's, for ``rows`` only, with ``friction`` and ``params``."""
        n = self.num_envs
        mask = np.zeros(n, dtype=bool)
        mask[rows] = True
        infos = {
            "state": self._x.copy(),
            "time": self._time.copy(),
            "upright": np.zeros(n, dtype=bool),
            "diverged": np.zeros(n, dtype=bool),
            "torque": self._applied.copy(),
            "external_torque": self._ext.copy(),
        }
        if self.config.elbow_compensation is not None:
            infos["elbow_compensation"] = self._compensation.copy()
        for key in list(infos):
            infos[f"_{key}"] = mask.copy()
        self._add_episode_infos(infos, rows)
        return infos

    def _step_infos(
        self, upright: np.ndarray, diverged: np.ndarray, any_diverged: bool, restart: np.ndarray | None,
        terms: np.ndarray,
    ) -> dict[str, Any]:
        """A step's infos; ``terms`` ``(N, 6)``: each sub-env's reward terms (REWARD_KEYS)."""
        n = self.num_envs
        infos = {
            "state": self._x.copy(),
            "time": self._time.copy(),
            "upright": upright,
            "diverged": diverged,
            "torque": self._applied.copy(),
            "external_torque": self._ext.copy(),
        }
        if self.config.elbow_compensation is not None:
            infos["elbow_compensation"] = self._compensation.copy()
        if restart is not None:  # restarted sub-envs: reward 0, so every term 0
            terms[restart] = 0.0
        infos.update(zip(REWARD_INFO_KEYS, terms.T, strict=True))
        # every key's mask a row of one block, filled in C (np.ones costs a Python call per array)
        masks = np.empty((len(infos), n), dtype=bool)
        masks.fill(True)
        infos.update(zip([f"_{key}" for key in infos], masks, strict=True))
        if any_diverged:
            divergence = np.full(n, None, dtype=object)
            for i in np.flatnonzero(diverged):
                divergence[i] = _DIVERGENCE[int(self._status[i])]
            infos["divergence"] = divergence
            infos["_divergence"] = diverged.copy()
        if restart is not None:
            self._add_episode_infos(infos, restart)
        return infos

    def _add_episode_infos(self, infos: dict[str, Any], rows: np.ndarray) -> None:
        n = self.num_envs
        mask = np.zeros(n, dtype=bool)
        mask[rows] = True
        friction = np.zeros((n, 2, 6))
        friction[rows] = self._friction[rows]
        params = np.full(n, None, dtype=object)
        for i in rows.tolist():
            params[i] = self._params[i]
        infos["friction"] = friction
        infos["_friction"] = mask
        infos["params"] = params
        infos["_params"] = mask.copy()
