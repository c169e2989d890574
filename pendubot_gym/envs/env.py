"""The pendubot with friction as a Gymnasium environment."""

from __future__ import annotations

import functools
import math
from typing import Any

import gymnasium as gym
import numba as nb
import numpy as np
from gymnasium import spaces

from pendubot_gym.dynamics import checks, kernel
from pendubot_gym.envs.realism import (
    ActuationDelay,
    DelayLine,
    compensation_torque,
    noisy_torque,
    pulse_torques,
    respond,
)
from pendubot_gym.envs.render import PendubotRenderer
from pendubot_gym.envs.settings import ANGLE_WRAP, FRICTION_OBS_HIGH, EnvConfig, Episode
from pendubot_gym.envs.task import REWARD_INFO_KEYS, evaluate_cs
from pendubot_gym.envs.task import task_vector as pack_task

__all__ = [
    "PendubotEnv",
    "make_spaces",
    "task_vector",
    "step_outcome",
    "wrap_angle",
    "ANGLE_WRAP",
    "finish_batch",
    "finish_batch_parallel",
    "observe",
    "observe_batch",
    "observe_batch_parallel",
]

_jit = nb.njit(cache=True, nogil=True)
_pjit = nb.njit(cache=True, nogil=True, parallel=True)
_TWO_PI = 2.0 * math.pi


# -- the compiled step, shared by PendubotEnv and PendubotVectorEnv -----------------------------
#
# One control step of the true plant and its task: kernel.integrate, then task.evaluate with the
# divergence rule (step_outcome: state kept, not fallen, -w_diverged, terminated). The batched env
# runs kernel.integrate_batch[_parallel] and then finish_batch[_parallel], which call the same
# scalar functions per row, so a sub-env of the batched env steps exactly like a single env.


@_jit
def step_outcome(x: np.ndarray, status: int, a: float, p: np.ndarray, task: np.ndarray, falls: bool,
                 terms: np.ndarray):
    """Reward, upright flag and termination of a step that ended in ``x`` with integration ``status``.

    ``task`` is :func:`task_vector` (reward weights, upright region, fall limits in one array). On
    divergence (``status`` not :data:`kernel.STATUS_OK`; ``x`` then holds the last finite state)
    the reward is the step's without the fall penalty minus the ``diverged`` weight, and the
    episode terminates. The reward's terms go to ``terms`` ``(6,)`` (order of
    :data:`pendubot_gym.envs.task.REWARD_KEYS`; they add up to the reward in that order).
    """
    return _step_outcome_cs(x, math.sin(x[0]), math.cos(x[0]), math.sin(x[1]), math.cos(x[1]), status, a, p, task,
                            falls, terms)


@_jit
def _step_outcome_cs(x, sa, ca, su, cu, status, a, p, task, falls, terms):
    if status != kernel.STATUS_OK:
        reward, upright, _ = evaluate_cs(x, sa, ca, su, cu, a, p, task, False, terms)
        terms[4] = -task[4]
        return reward + terms[4], upright, True
    return evaluate_cs(x, sa, ca, su, cu, a, p, task, falls, terms)


@_jit
def wrap_angle(q: float) -> float:
    """``q`` (rad) reduced to ``[-pi, pi]``: ``fmod`` by the float64 ``2 pi`` is exact, so the result
    is off the true reduction by ``k (2 pi - fl(2 pi))``, ``|q| 3.9e-17``: under half an ulp of ``q``."""
    r = np.fmod(q, _TWO_PI)
    if r > math.pi:
        r -= _TWO_PI
    elif r < -math.pi:
        r += _TWO_PI
    return r


@_jit
def _wrap_state(x, shift) -> bool:
    """Reduce each angle of ``x`` past :data:`ANGLE_WRAP` to ``[-pi, pi]``, the multiple of ``2 pi``
    taken off into ``shift`` ``(2,)`` (0 for an angle left alone); ``True`` if one was reduced."""
    wrapped = False
    for j in range(2):
        q = x[j]
        if abs(q) > ANGLE_WRAP:
            r = wrap_angle(q)
            shift[j] = q - r
            x[j] = r
            wrapped = True
        else:
            shift[j] = 0.0
    return wrapped


@_jit
def _step_outcome_wrap(x, status, a, p, task, falls):
    """:func:`step_outcome`, then (a finite step) angles past :data:`ANGLE_WRAP` reduced (see
    :func:`_wrap_state`): the single env's step without the derivative filter. Returns the
    reward, upright flag, termination and the reward's terms as a tuple of six floats (order of
    :data:`pendubot_gym.envs.task.REWARD_KEYS`): handed back as Python floats in the call's
    result, they cost the step less than an output array read afterwards."""
    terms = np.empty(6)
    reward, upright, terminated = step_outcome(x, status, a, p, task, falls, terms)
    if status == kernel.STATUS_OK and (abs(x[0]) > ANGLE_WRAP or abs(x[1]) > ANGLE_WRAP):
        _wrap_state(x, np.empty(2))
    return reward, upright, terminated, (terms[0], terms[1], terms[2], terms[3], terms[4], terms[5])


@_jit
def _step_outcome_wrap_shift(x, status, a, p, task, falls, shift):
    """:func:`_step_outcome_wrap` that also writes the multiples of ``2 pi`` taken off into
    ``shift`` ``(2,)`` (zeros when none), for the derivative filter to follow."""
    terms = np.empty(6)
    reward, upright, terminated = step_outcome(x, status, a, p, task, falls, terms)
    if status == kernel.STATUS_OK:
        _wrap_state(x, shift)
    else:
        shift[0] = 0.0
        shift[1] = 0.0
    return reward, upright, terminated, (terms[0], terms[1], terms[2], terms[3], terms[4], terms[5])


@_jit
def _finish_row(i, x, status, a, p, v_max, task, falls, reward, terms, upright, terminated, obs, write_obs, shift):
    # The sines and cosines serve the reward, the upright test and (plain sensors) the observation.
    xi = x[i]
    sa = math.sin(xi[0])
    ca = math.cos(xi[0])
    su = math.sin(xi[1])
    cu = math.cos(xi[1])
    reward[i], upright[i], terminated[i] = _step_outcome_cs(xi, sa, ca, su, cu, status[i], a[i], p[i], task, falls,
                                                             terms[i])
    if status[i] == kernel.STATUS_OK:
        if _wrap_state(xi, shift[i]):  # (rare) observed as the single env does: from the reduced angles
            sa = math.sin(xi[0])
            ca = math.cos(xi[0])
            su = math.sin(xi[1])
            cu = math.cos(xi[1])
        if write_obs:
            _observe_cs(ca, sa, cu, su, xi[2], xi[3], v_max, obs[i])
    else:
        shift[i, 0] = 0.0
        shift[i, 1] = 0.0


@_jit
def finish_batch(x, status, a, p, v_max, task, falls, reward, terms, upright, terminated, obs, write_obs,
                 shift) -> None:
    """After ``kernel.integrate_batch``: :func:`step_outcome` of each row into ``reward``, the
    reward's terms ``(N, 6)`` into ``terms``, ``upright`` and ``terminated``, and with ``write_obs`` (sensors without noise, filter or delay) the observation
    of each row that did not diverge into ``obs`` ``(N, D)``; a diverged row keeps its last one.
    Then angles past :data:`ANGLE_WRAP` are reduced, the multiples of ``2 pi`` taken off in
    ``shift`` ``(N, 2)`` (zeros elsewhere).

    (A second pass rather than one loop with the integration: measured faster, the fused loop
    body compiles worse.)
    """
    for i in range(x.shape[0]):
        _finish_row(i, x, status, a, p, v_max, task, falls, reward, terms, upright, terminated, obs, write_obs,
                    shift)


@_pjit
def finish_batch_parallel(x, status, a, p, v_max, task, falls, reward, terms, upright, terminated, obs, write_obs,
                          shift) -> None:
    """:func:`finish_batch` with the rows shared out over numba's threads (same results)."""
    for i in nb.prange(x.shape[0]):
        _finish_row(i, x, status, a, p, v_max, task, falls, reward, terms, upright, terminated, obs, write_obs,
                    shift)


@_jit
def observe(measured: np.ndarray, v_max: float, out: np.ndarray) -> None:
    """The observation's first six entries from a measured ``(qa, qu, dqa, dqu)``, written to ``out`` (float32)."""
    _observe_cs(math.cos(measured[0]), math.sin(measured[0]), math.cos(measured[1]), math.sin(measured[1]),
                measured[2], measured[3], v_max, out)


@_jit
def _observe_cs(ca, sa, cu, su, dqa, dqu, v_max, out) -> None:
    out[0] = ca
    out[1] = sa
    out[2] = cu
    out[3] = su
    out[4] = min(max(dqa, -v_max), v_max)
    out[5] = min(max(dqu, -v_max), v_max)


@_jit
def observe_batch(measured: np.ndarray, v_max: float, out: np.ndarray) -> None:
    """:func:`observe` for each row of ``measured`` ``(N, 4)`` into ``out`` ``(N, D)``."""
    for i in range(measured.shape[0]):
        observe(measured[i], v_max, out[i])


@_pjit
def observe_batch_parallel(measured: np.ndarray, v_max: float, out: np.ndarray) -> None:
    """:func:`observe_batch` over numba's threads."""
    for i in nb.prange(measured.shape[0]):
        observe(measured[i], v_max, out[i])


def task_vector(cfg: EnvConfig) -> np.ndarray:
    """The task settings :func:`step_outcome` takes (:func:`pendubot_gym.envs.task.task_vector` of ``cfg``)."""
    return pack_task(cfg.reward.weights, cfg.task.upright_region, cfg.task.fall_limits)


def make_spaces(cfg: EnvConfig) -> tuple[spaces.Box, spaces.Box]:
    """The observation and action spaces of one pendubot env with settings ``cfg``."""
    vmax = np.float32(cfg.max_velocity)
    high = np.array([1, 1, 1, 1, vmax, vmax], dtype=np.float32)
    low = -high
    if cfg.observe_friction:
        low = np.concatenate([low, np.zeros(12, dtype=np.float32)])
        high = np.concatenate([high, np.full(12, FRICTION_OBS_HIGH, dtype=np.float32)])
    return spaces.Box(low, high, dtype=np.float32), spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)


class PendubotEnv(gym.Env[np.ndarray, np.ndarray]):
    """
    ## Description

    The pendubot of Eom & Chwa, "Robust swing-up and balancing control using a nonlinear
    disturbance observer for the pendubot system with dynamic friction", IEEE T-RO 31(2), 2015:
    a two-link pendulum in a vertical plane with a motor at the shoulder only, and the friction
    model of their eq. (7) on the joints. The task is to swing the links up from hanging and
    balance them upright (``swing_up``), or only to balance them (``balance``).

    Coordinates are the paper's: ``qa`` is the shoulder link's angle from the horizontal
    (counter-clockwise positive), ``qu`` the elbow angle relative to link 1. Hanging at rest is
    ``(qa, qu) = (-pi/2, 0)``, upright ``(pi/2, 0)``. The dynamics are eq. (3),
    ``M(q) ddq + C(q, dq) dq + G(q) + f(dq) = (tau + tau_ext_a, tau_ext_u)``, integrated with
    classical RK4 at ``sim_dt`` with the torque held over each control period ``control_dt``.
    When friction is so stiff near zero speed that RK4 would be unstable at ``sim_dt``, the
    period is split into more substeps (see ``pendubot_gym.dynamics.kernel.substeps_for``).

    ## Action Space

    ``Box(-1, 1, (1,), float32)``: the shoulder torque as a fraction of ``torque_limit``. Finite
    actions outside ``[-1, 1]`` are clipped; non-finite, non-real (bool, string, complex, object)
    or wrongly shaped actions raise ``ValueError``.

    ## Observation Space

    ``Box((6,), float32)`` (``(18,)`` with ``observe_friction=True``):

    | Num | Observation                  | Min           | Max           |
    |-----|------------------------------|---------------|---------------|
    | 0   | ``cos qa``                   | -1            | 1             |
    | 1   | ``sin qa``                   | -1            | 1             |
    | 2   | ``cos qu``                   | -1            | 1             |
    | 3   | ``sin qu``                   | -1            | 1             |
    | 4   | ``dqa`` (rad/s)              | -max_velocity | max_velocity  |
    | 5   | ``dqu`` (rad/s)              | -max_velocity | max_velocity  |
    | 6-17| friction ``g1..g6`` of each joint / ``(0.02, 200, 20, 0.05, 200, 0.005)`` | 0 | 100 |

    The observation is what the sensors report: with the realism options it carries noise, the
    filtered velocity estimate and the delay. The true state is in ``info["state"]``.

    ## Rewards

    Dense, per control step, from the true state after the step (weights: ``reward_weights``)::

        r = height * h - velocity * (dqa^2 + dqu^2) - torque * a^2 + upright * [upright]

    where ``h = (th4 sin qa + th5 sin(qa + qu)) / (th4 + th5)`` is the potential energy
    normalised to ``[-1, 1]`` and ``a`` the normalised action. Defaults: ``height=1``,
    ``velocity=1e-3``, ``torque=1e-2``, ``upright=1``. A diverging step gets ``-diverged``
    (default 100); a fall in the balance task ``-fallen`` more (default 0).

    Each step's ``info`` holds the terms of its reward, signed as they enter it:
    ``reward_height`` (``height * h``), ``reward_velocity``, ``reward_torque``, ``reward_upright``,
    ``reward_diverged`` and ``reward_fallen`` (``pendubot_gym.envs.task.REWARD_INFO_KEYS``); added
    in that order they give the reward exactly.

    ## Starting State

    ``swing_up``: ``(-pi/2, 0, 0, 0)`` plus uniform noise of half-width 0.05 on each component.
    ``balance``: ``(pi/2, 0, 0, 0)`` plus the same noise. ``initial_state`` and ``init_noise``
    change them; ``reset(options={"state": (qa, qu, dqa, dqu)})`` starts exactly there.

    ## Episode End

    1. Termination (balance task, or ``terminate_on_fall=True``): the arm leaves the fall limits,
       ``|wrap(qa - pi/2)| > 0.8`` or ``|wrap(qu)| > 0.8`` rad (``fall_limits``).
    2. Termination: the integration diverges (a non-finite state or a speed above
       ``max_velocity``); the state stays at the last finite one, the observation repeats the last
       one, and ``info["diverged"]`` is ``True``.
    3. Truncation: 10 s (1000 steps of the default 10 ms) through the registered ``TimeLimit``.
       Pass ``max_episode_steps`` to ``gym.make`` when you change ``control_dt``.

    ``info`` holds ``state`` (true ``(qa, qu, dqa, dqu)``, float64, angles unwrapped; an angle
    that grows past ``ANGLE_WRAP = 1e5`` rad in magnitude is reduced to ``[-pi, pi]`` by a multiple
    of ``2 pi`` after that step, so that every step starts well within the range where the
    kernel's ``sincos`` is exact, ``|x| < 1.6e6``; start states beyond ``1e5`` rad are refused), ``time``
    (s), ``upright`` (the switching region of the paper's section V-B,
    ``|qa - pi/2| <= 0.35, |qu| <= 0.4, |dqa| <= 0.3, |dqu| <= 0.3``; ``upright_region``),
    ``torque`` (applied shoulder torque at the end of the step, N m; with ``actuation_delay`` the
    one sent that many seconds before), ``external_torque`` (pulses on each joint, N m),
    ``friction`` (``(2, 6)`` coefficients in force this episode, rows actuated/unactuated),
    ``params`` (the :class:`PendubotParams` in force) and ``diverged``; with ``elbow_compensation``
    also ``elbow_compensation`` (the elbow motor's torque this step, N m).

    ## Arguments

    Keyword arguments only, each optional; each lands in one group of settings of
    ``env.config`` (:class:`pendubot_gym.envs.settings.EnvConfig`, column "Group") and reads
    back checked as ``env.config.<argument>`` (``config.task`` is the task group, the task
    ``config.task.name``). An unknown argument raises a ``ValueError`` (also a ``TypeError``)
    naming it and the closest valid names.

    | Argument            | Group     | Default        | Meaning |
    |---------------------|-----------|----------------|---------|
    | ``params``          | plant     | ``"eom2015"``  | preset name (``"eom2015"``, ``"dfki_c1"``), a mapping of ``m1, m2, l1, lc1, lc2, I1, I2, g, l2`` (optionally with ``"preset"`` to override one), or ``PendubotParams`` |
    | ``friction``        | plant     | paper-like on the shoulder | ``{"actuated": g1..g6 or None, "unactuated": g1..g6 or None}``; default ``(0.02, 200, 20, 0.05, 200, 0.005)`` on the shoulder, none on the elbow; ``"none"`` for a frictionless plant |
    | ``coulomb``         | plant     | ``"tanh"``     | the Coulomb term of the friction: ``"tanh"`` (eq. (7), ``g4 tanh(g5 v)``) or ``"atan"`` (``g4 atan(g5 v)``: RealAIGym's ``b v + cf atan(100 v)`` is ``(0, 0, 0, cf, 100, b)`` exactly; the C.1 id's law) |
    | ``model``           | plant     | ``None``       | a model file (``pendubot_gym.sysid``, e.g. an identified rig): sets ``params``, ``friction``, ``coulomb`` and ``actuation_delay`` |
    | ``control_dt``      | plant     | 0.01           | s, control period (torque held) |
    | ``sim_dt``          | plant     | 0.001          | s, largest RK4 substep |
    | ``max_velocity``    | plant     | 200.0          | rad/s, observation bound and divergence limit |
    | ``task``            | task      | ``"swing_up"`` | ``"swing_up"`` or ``"balance"`` |
    | ``initial_state``, ``init_noise`` | task | by task | start and uniform half-widths (rad, rad/s) |
    | ``upright_region``  | task      | ``(0.35, 0.4, 0.3, 0.3)`` | rad, rad, rad/s, rad/s |
    | ``fall_limits``, ``terminate_on_fall`` | task | ``(0.8, 0.8)``, by task | rad |
    | ``reward_weights``  | reward    | see Rewards    | mapping of ``height, velocity, torque, upright, diverged, fallen`` |
    | ``measurement_noise``| sensors  | ``(0, 0)``     | Gaussian std of measured angles (rad) and velocities (rad/s) |
    | ``velocity_filter`` | sensors   | ``None``       | ``True`` (``wc=10 rad/s, zeta=0.7``) or ``{"wc", "zeta"}``: velocities from measured angles by eq. (50) |
    | ``delay``           | sensors   | 0              | measurement delay, control steps |
    | ``observe_friction``| sensors   | ``False``      | append the 12 normalised friction coefficients |
    | ``torque_limit``    | actuator  | 5.0            | N m |
    | ``torque_noise``    | actuator  | 0.0            | Gaussian std added to the commanded torque (N m) |
    | ``torque_response`` | actuator  | ``None``       | first-order response ``tau += k (tau_cmd - tau)`` per control step, ``k`` in (0, 2) |
    | ``actuation_delay`` | actuator  | 0.0 (the model file's with ``model``) | s: the torque of a step reaches the joint this late (any multiple or fraction of ``control_dt``; zero before the first command) |
    | ``torque_pulses``   | actuator  | ``None``       | external pulses ``(t_start s, duration s, tau_a N m, tau_u N m)``, held per control step |
    | ``elbow_compensation`` | actuator | ``None``     | the elbow's own motor cancels its friction (RealAIGym's rig): ``True`` or ``{"friction": g1..g6, "bound": N m}``; each step it applies ``clip(f(dqu), +-bound)`` on the elbow, ``f`` its model (default: the configured elbow friction, not the episode's draw), ``dqu`` the observation's elbow speed, bound 0.5 N m by default |
    | ``randomize``       | randomization | ``None``   | per-episode ranges, see ``pendubot_gym.envs.randomize``; ``True`` is the default of the ``…Randomized`` ids |
    | ``render_mode``     | (the env) | ``None``       | ``"human"`` or ``"rgb_array"`` |

    ``reset(options=...)`` takes ``state``, ``friction`` (mapping of joints, ``(2, 6)``, ``"none"``
    or ``"default"``), ``params`` and ``torque_pulses`` for that episode, overriding the
    randomised values.

    ## Checked input

    A bad argument, reset option, seed or action raises ``ValueError`` naming it: booleans,
    strings and complex numbers are not numbers, flags must be booleans. Everything that can be
    checked at construction is, including the whole of each randomisation range (its corners),
    so that no later reset fails. Limits: at most ``kernel.MAX_SUBSTEPS`` (10,000) RK4 substeps
    per control step, ``delay <= 1000``, ``max_velocity`` within float32, reward weights with
    which a step's reward stays below 1e300, torques ``<= 1e300`` N m, measurement noise
    ``<= 1e6``, a derivative filter whose discretisation holds up, start speeds within
    ``max_velocity`` and start angles within ``ANGLE_WRAP`` (1e5 rad).

    ## Version History

    * v0: first release.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 100}

    def __init__(self, *, render_mode: str | None = None, **kwargs: Any) -> None:
        self.config = EnvConfig.from_kwargs(("render_mode",), **kwargs)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": self.config.render_fps}
        cfg = self.config

        self.observation_space, self.action_space = make_spaces(cfg)

        self._x = np.zeros(4)
        self._time = 0.0
        self._torque = 0.0
        self._applied = 0.0
        self._ext = (0.0, 0.0)
        self._compensation = 0.0
        self._h = cfg.control_dt
        self._task = task_vector(cfg)
        self._delay = DelayLine(cfg.delay, (4,))
        self._act = ActuationDelay(cfg.actuation_delay, cfg.control_dt, ()) if cfg.actuation_delay else None
        self._filter_state = np.zeros((2, 2))
        # Preallocated per-step buffers: the observation (also the last one, repeated on
        # divergence), the measurement and the sensor noise draws.
        self._obs = np.zeros(self.observation_space.shape, dtype=np.float32)
        self._measured = np.zeros(4)
        self._noise = np.zeros(2)
        # The compiled outcome of a step; with the derivative filter it also reports the multiples of
        # 2 pi an angle past ANGLE_WRAP lost, so that the filter follows (see _measure).
        self._shift = np.zeros(2)
        self._terms = (0.0,) * len(REWARD_INFO_KEYS)  # the last step's reward terms (REWARD_KEYS)
        self._compensating = cfg.elbow_compensation is not None
        self._outcome = _step_outcome_wrap
        if cfg.velocity_filter is not None:
            self._outcome = functools.partial(_step_outcome_wrap_shift, shift=self._shift)
        sq, sv = cfg.measurement_noise
        self._plain_sensors = sq == 0.0 and sv == 0.0 and cfg.velocity_filter is None
        self._renderer = None
        self.episode: Episode = cfg.sample_episode(np.random.default_rng(0))

    # -- Gymnasium API -------------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=checks.seed("seed", seed))
        cfg = self.config
        self.episode = cfg.sample_episode(self.np_random, options)
        self._x[:] = self.episode.state
        self._time = 0.0
        self._torque = 0.0
        self._applied = 0.0
        self._ext = (0.0, 0.0)
        self._compensation = 0.0
        self._compensation_spec = cfg.compensation_spec(self.episode.friction)
        self._h = cfg.control_dt / self.episode.n_substeps
        if self._act is not None:
            self._act.fill()
            self._act_steps = self._act.substeps(self.episode.n_substeps)
        if cfg.observe_friction:
            self._obs[6:] = cfg.friction_observation(self.episode.friction)
        if cfg.velocity_filter is not None:
            self._filter_state = cfg.velocity_filter.rest_state(self._x[:2])
            self._shift[:] = 0.0
        measured = self._measure()
        self._delay.fill(measured)
        observe(measured, cfg.max_velocity, self._obs)
        if self.render_mode == "human":
            self.render()
        return self._obs.copy(), self._info(upright=False, diverged=False, reward_terms=False)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = _checked_action(action)
        cfg = self.config
        ep = self.episode
        tau_cmd = a * cfg.torque_limit
        if cfg.torque_response is None:
            self._torque = tau_cmd
        else:
            self._torque = respond(self._torque, tau_cmd, cfg.torque_response)
        tau = self._torque
        if cfg.torque_noise > 0.0:
            tau = noisy_torque(tau, cfg.torque_noise * self.np_random.standard_normal(), cfg.torque_limit)
        ext_a = ext_u = 0.0
        if ep.pulses.shape[0]:
            ext_a, ext_u = (float(v) for v in pulse_torques(ep.pulses, self._time))
            self._ext = (ext_a, ext_u)
        self._applied = tau
        if cfg.elbow_compensation is not None:
            # the elbow motor, from the elbow speed its encoder reported (the last observation)
            self._compensation = compensation_torque(float(self._obs[5]), self._compensation_spec)
            ext_u = ext_u + self._compensation
        # Two calls rather than one fused kernel: compiled into one function with the task, the
        # integration's trigonometry is optimised differently and stops matching the batched env's
        # kernel.integrate_batch bit for bit.
        if self._act is None:
            status = kernel.integrate(self._x, tau + ext_a, ext_u, ep.p, self._h, ep.n_substeps, cfg.max_velocity)
        else:  # the torques sent before reach the joint now: one or two parts of the step
            early, late = self._act.push(tau)
            n1, h1, n2, h2 = self._act_steps
            status = kernel.STATUS_OK
            if n1:
                status = kernel.integrate(self._x, float(early) + ext_a, ext_u, ep.p, float(h1), int(n1),
                                          cfg.max_velocity)
            if status == kernel.STATUS_OK:
                status = kernel.integrate(self._x, float(late) + ext_a, ext_u, ep.p, float(h2), int(n2),
                                          cfg.max_velocity)
            self._applied = float(late)
        reward, upright, terminated, self._terms = self._outcome(self._x, status, a, ep.p, self._task,
                                                                 cfg.terminate_on_fall)
        self._time += cfg.control_dt
        if status != kernel.STATUS_OK:
            # The state stays at the last finite one; the observation repeats.
            info = self._info(upright=bool(upright), diverged=True)
            info["divergence"] = "nonfinite" if status == kernel.STATUS_NONFINITE else "velocity_limit"
            return self._obs.copy(), float(reward), True, False, info
        measured = self._measure()
        if cfg.delay:
            measured = self._delay.push(measured)
        observe(measured, cfg.max_velocity, self._obs)
        if self.render_mode == "human":
            self.render()
        return self._obs.copy(), float(reward), bool(terminated), False, self._info(upright=bool(upright), diverged=False)

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn(
                "You are calling render method without specifying any render mode. "
                'Set render_mode at construction, e.g. gym.make("pendubot_gym/PendubotSwingUp-v0", '
                'render_mode="rgb_array")'
            )
            return None
        if self._renderer is None:

            self._renderer = PendubotRenderer(self.episode.params, self.render_mode, self.metadata["render_fps"])
        return self._renderer.render(self._x, self._torque, self.config.torque_limit, self._time)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self) -> dict[str, Any]:
        # pygame's modules and surfaces do not pickle: a copy (pickle, copy.deepcopy) draws afresh
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state

    # -- helpers ---------------------------------------------------------------------------------

    @property
    def state(self) -> np.ndarray:
        """The true state ``(qa, qu, dqa, dqu)`` (a copy)."""
        return self._x.copy()

    def _measure(self) -> np.ndarray:
        """What the sensors report this step: angles and velocities, before the delay.

        Returns the true state itself when no sensor option is on, else a reused buffer. The
        draws from ``np_random`` are, in order: angle noise (2), then velocity noise (2).
        """
        if self._plain_sensors:
            return self._x
        cfg = self.config
        measured = self._measured
        measured[:] = self._x
        sq, sv = cfg.measurement_noise
        if sq > 0.0:
            measured[:2] += sq * self.np_random.standard_normal(out=self._noise)
        if cfg.velocity_filter is not None:
            if self._shift[0] != 0.0 or self._shift[1] != 0.0:  # an angle was reduced: the filter follows
                self._filter_state -= cfg.velocity_filter.rest_state(self._shift)
                self._shift[:] = 0.0
            measured[2:] = cfg.velocity_filter.step(self._filter_state, measured[:2])
        elif sv > 0.0:
            measured[2:] += sv * self.np_random.standard_normal(out=self._noise)
        return measured

    def _info(self, upright: bool, diverged: bool, reward_terms: bool = True) -> dict[str, Any]:
        info = {
            "state": self._x.copy(),
            "time": self._time,
            "upright": upright,
            "diverged": diverged,
            "torque": self._applied,
            "external_torque": self._ext,
            "friction": self.episode.friction.copy(),
            "params": self.episode.params,
        }
        if self._compensating:
            info["elbow_compensation"] = self._compensation
        if reward_terms:  # a step's: the terms the compiled step wrote (the keys: REWARD_INFO_KEYS, tested)
            (info["reward_height"], info["reward_velocity"], info["reward_torque"], info["reward_upright"],
             info["reward_diverged"], info["reward_fallen"]) = self._terms
        return info


def _checked_action(action: Any) -> float:
    """The action as a float in ``[-1, 1]``; ``ValueError`` when it is not one finite real number
    (booleans, strings, complex numbers and objects are refused, not converted)."""
    if isinstance(action, np.ndarray):
        arr = action
    else:
        try:
            arr = np.asarray(action)
        except (TypeError, ValueError):  # ragged
            raise ValueError(f"action must be a real number (float array of shape (1,)), got {action!r}") from None
    if arr.dtype.kind not in "fiu" or (arr is not action and checks.has_bool(action)):
        raise ValueError(f"action must be a real number (float array of shape (1,)), got dtype {arr.dtype}: {action!r}")
    if arr.shape != (1,):
        raise ValueError(f"action must have shape (1,), got shape {np.shape(action)}")
    a = float(arr[0])
    if not math.isfinite(a):
        raise ValueError(f"action must be finite, got {a!r}")
    return min(max(a, -1.0), 1.0)


