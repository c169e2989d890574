"""Validated settings of a pendubot env and the per-episode draw, shared by single and batched envs.

:class:`EnvConfig` turns the keyword arguments of ``gym.make`` into checked values once, at
construction, with errors that name the argument. :meth:`EnvConfig.sample_episode` draws one
episode (friction, parameters, start state) from a generator in a fixed order, so an env reset
with seed ``s`` and a batched env's sub-env seeded ``s`` start identically.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pendubot_gym.dynamics import checks, kernel
from pendubot_gym.dynamics.friction import JOINTS, PAPER_LIKE, resolve_friction, validate_coefficients
from pendubot_gym.dynamics.model_file import load_model
from pendubot_gym.dynamics.params import PendubotParams, resolve_params
from pendubot_gym.envs.randomize import Randomization
from pendubot_gym.envs.realism import MAX_DELAY, MAX_TORQUE, DerivativeFilter, validate_compensation, validate_pulses
from pendubot_gym.envs.task import DEFAULT_FALL_LIMITS, DEFAULT_UPRIGHT_REGION, REWARD_KEYS, TASKS, reward_vector

__all__ = [
    "EnvConfig",
    "Episode",
    "RESET_OPTION_KEYS",
    "FRICTION_OBS_SCALE",
    "MAX_VELOCITY_LIMIT",
    "MAX_REWARD",
    "ANGLE_WRAP",
    "MAX_MEASUREMENT_NOISE",
    "MAX_TORQUE",
]

RESET_OPTION_KEYS = ("state", "friction", "params", "torque_pulses")
#: The privileged friction observation is each coefficient divided by this reference (both joints).
FRICTION_OBS_SCALE = np.tile(np.asarray(PAPER_LIKE, dtype=np.float64), 2)
FRICTION_OBS_HIGH = 100.0
#: Largest ``max_velocity`` (rad/s): the float32 observation and its ``Box`` bounds stay finite.
MAX_VELOCITY_LIMIT = float(np.finfo(np.float32).max)
#: Largest magnitude a step's reward may reach (with ``reward_weights`` and ``max_velocity``).
MAX_REWARD = 1e300
#: Angles (rad) of the true state past which a step reduces them to ``[-pi, pi]`` (by a multiple of
#: ``2 pi``, :func:`pendubot_gym.envs.env.wrap_angle`): ``info["state"]`` is unwrapped below, and every
#: step starts well inside the range where the kernel's ``sincos`` is exact (``|x| < 1.6e6`` rad).
#: Start states beyond it are refused.
ANGLE_WRAP = 1e5
#: Largest standard deviation of each measurement noise (rad, rad/s): noisy angles stay finite
#: through the derivative filter.
MAX_MEASUREMENT_NOISE = 1e6


def _positive(name: str, value: Any) -> float:
    return checks.positive(name, value)


def _vector(name: str, value: Any, n: int, nonnegative: bool = True) -> np.ndarray:
    arr = checks.real_array(name, value, (n,))
    if nonnegative and np.any(arr < 0):
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return arr


@dataclass(frozen=True)
class Episode:
    """One episode's draw: the plant in force and where it starts."""

    params: PendubotParams
    friction: np.ndarray  # (2, 6), read-only
    p: np.ndarray  # kernel model vector (kernel.NP,)
    n_substeps: int
    state: np.ndarray  # (4,) float64
    pulses: np.ndarray  # (K, 4)


@dataclass(frozen=True)
class EnvConfig:
    """Checked settings of a pendubot env (see :class:`pendubot_gym.envs.env.PendubotEnv` for meanings)."""

    task: str = "swing_up"
    params: PendubotParams = field(default_factory=lambda: resolve_params(None))
    friction: np.ndarray = field(default_factory=lambda: resolve_friction(None))
    torque_limit: float = 5.0
    control_dt: float = 0.01
    sim_dt: float = 0.001
    randomization: Randomization | None = None
    reward_weights: np.ndarray = field(default_factory=lambda: reward_vector(None))
    initial_state: np.ndarray = field(default_factory=lambda: np.array(TASKS["swing_up"]["state"]))
    init_noise: np.ndarray = field(default_factory=lambda: np.array(TASKS["swing_up"]["noise"]))
    upright_region: np.ndarray = field(default_factory=lambda: np.array(DEFAULT_UPRIGHT_REGION))
    fall_limits: np.ndarray = field(default_factory=lambda: np.array(DEFAULT_FALL_LIMITS))
    terminate_on_fall: bool = False
    max_velocity: float = 200.0
    observe_friction: bool = False
    measurement_noise: np.ndarray = field(default_factory=lambda: np.zeros(2))
    velocity_filter: DerivativeFilter | None = None
    torque_noise: float = 0.0
    torque_response: float | None = None
    delay: int = 0
    torque_pulses: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    actuation_delay: float = 0.0
    #: The elbow motor cancelling its own friction: ``((7,) model g1..g6 and bound (N m), per_episode)``
    #: or ``None`` (off; see :func:`pendubot_gym.envs.realism.validate_compensation`).
    elbow_compensation: tuple[np.ndarray, bool] | None = None

    def compensation_spec(self, episode_friction: np.ndarray) -> np.ndarray | None:
        """The elbow motor's ``(7,)`` model and bound for an episode with this friction ``(2, 6)``."""
        if self.elbow_compensation is None:
            return None
        spec, per_episode = self.elbow_compensation
        if not per_episode:
            return spec
        out = np.array(spec)
        out[:6] = episode_friction[1]
        return out

    @classmethod
    def from_kwargs(
        cls,
        task: str = "swing_up",
        params: str | Mapping[str, Any] | PendubotParams | None = None,
        friction: Mapping[str, Any] | str | None = None,
        torque_limit: float = 5.0,
        control_dt: float = 0.01,
        sim_dt: float = 0.001,
        randomize: Mapping[str, Any] | bool | None = None,
        reward_weights: Mapping[str, float] | None = None,
        initial_state: Sequence[float] | None = None,
        init_noise: Sequence[float] | float | None = None,
        upright_region: Sequence[float] = DEFAULT_UPRIGHT_REGION,
        fall_limits: Sequence[float] = DEFAULT_FALL_LIMITS,
        terminate_on_fall: bool | None = None,
        max_velocity: float = 200.0,
        observe_friction: bool = False,
        measurement_noise: Sequence[float] | float | None = None,
        velocity_filter: bool | Mapping[str, float] | None = None,
        torque_noise: float = 0.0,
        torque_response: float | None = None,
        delay: int = 0,
        torque_pulses: Sequence[Any] | None = None,
        actuation_delay: float | None = None,
        model: str | Any | None = None,
        elbow_compensation: bool | Mapping[str, Any] | None = None,
    ) -> EnvConfig:
        if not isinstance(task, str) or task not in TASKS:
            raise ValueError(f"task must be one of {sorted(TASKS)}, got {task!r}")
        control_dt = _positive("control_dt", control_dt)
        sim_dt = _positive("sim_dt", sim_dt)
        if sim_dt > control_dt * (1 + 1e-9):
            raise ValueError(f"sim_dt ({sim_dt} s) must not exceed control_dt ({control_dt} s)")
        if not control_dt / sim_dt - 1e-9 <= kernel.MAX_SUBSTEPS:
            raise ValueError(
                f"sim_dt ({sim_dt} s) must be at least control_dt / {kernel.MAX_SUBSTEPS} "
                f"({control_dt / kernel.MAX_SUBSTEPS} s): at most kernel.MAX_SUBSTEPS RK4 substeps per control step"
            )
        spec = TASKS[task]
        if init_noise is None:
            init_noise = spec["noise"]
        elif not isinstance(init_noise, (Sequence, np.ndarray, Mapping)) or (
                isinstance(init_noise, np.ndarray) and init_noise.ndim == 0):
            init_noise = [checks.real("init_noise", init_noise)] * 4
        if measurement_noise is None:
            measurement_noise = (0.0, 0.0)
        elif np.isscalar(measurement_noise):
            raise ValueError(
                f"measurement_noise must be (sigma_angle [rad], sigma_velocity [rad/s]), got {measurement_noise!r}"
            )
        torque_noise = checks.real("torque_noise", torque_noise)
        if not torque_noise >= 0:
            raise ValueError(f"torque_noise must be a standard deviation >= 0 N m, got {torque_noise!r}")
        if torque_response is not None:
            torque_response = checks.real("torque_response", torque_response)
            if not (0.0 < torque_response < 2.0):
                raise ValueError(
                    f"torque_response must be in (0, 2) (fraction of the torque error closed per control step), "
                    f"got {torque_response!r}"
                )
        if isinstance(delay, bool) or not isinstance(delay, (int, np.integer)) or not 0 <= delay <= MAX_DELAY:
            raise ValueError(f"delay must be an integer number of control steps in [0, {MAX_DELAY}], got {delay!r}")
        if model is not None:
            # a model file (pendubot_gym.dynamics.model_file) sets the plant: params, friction, delay
            if params is not None or friction is not None:
                raise ValueError("model sets params and friction: pass either model or params/friction")

            loaded = load_model(model)
            params, friction = loaded.params, loaded.env_kwargs()["friction"]
            if actuation_delay is None:
                actuation_delay = loaded.actuation_delay
        actuation_delay = 0.0 if actuation_delay is None else checks.real("actuation_delay", actuation_delay)
        if not 0.0 <= actuation_delay <= MAX_DELAY * control_dt:
            raise ValueError(f"actuation_delay must be in [0, {MAX_DELAY} control steps = "
                             f"{MAX_DELAY * control_dt:g}] s, got {actuation_delay!r}")
        max_velocity = _positive("max_velocity", max_velocity)
        if max_velocity > MAX_VELOCITY_LIMIT:
            raise ValueError(
                f"max_velocity must be <= {MAX_VELOCITY_LIMIT:.4g} rad/s (the float32 range of the observation), "
                f"got {max_velocity!r}"
            )
        weights = reward_vector(reward_weights)
        _check_reward_bound(weights, max_velocity)
        torque_limit = _positive("torque_limit", torque_limit)
        if torque_limit > MAX_TORQUE:
            raise ValueError(f"torque_limit must be at most {MAX_TORQUE:g} N m, got {torque_limit!r}")
        friction = resolve_friction(friction)
        config = cls(
            task=task,
            params=resolve_params(params),
            friction=friction,
            torque_limit=torque_limit,
            control_dt=control_dt,
            sim_dt=sim_dt,
            randomization=Randomization.from_spec(randomize),
            reward_weights=weights,
            initial_state=_vector("initial_state", spec["state"] if initial_state is None else initial_state, 4,
                                  nonnegative=False),
            init_noise=_vector("init_noise", init_noise, 4),
            upright_region=_vector("upright_region", upright_region, 4),
            fall_limits=_vector("fall_limits", fall_limits, 2),
            terminate_on_fall=spec["falls"] if terminate_on_fall is None else checks.flag("terminate_on_fall",
                                                                                           terminate_on_fall),
            max_velocity=max_velocity,
            observe_friction=checks.flag("observe_friction", observe_friction),
            measurement_noise=_vector("measurement_noise", measurement_noise, 2),
            velocity_filter=DerivativeFilter.from_spec(velocity_filter, control_dt),
            torque_noise=torque_noise,
            torque_response=torque_response,
            delay=int(delay),
            torque_pulses=validate_pulses(torque_pulses),
            actuation_delay=float(actuation_delay),
            elbow_compensation=validate_compensation(elbow_compensation, friction[1]),
        )
        config.friction.flags.writeable = False
        config._check_start()
        config._check_substeps()
        return config

    def _check_substeps(self) -> None:
        """The plant needs at most ``kernel.MAX_SUBSTEPS`` RK4 substeps per control step; with
        randomisation, every draw is a valid plant and the plants at the stiffest ends of the
        ranges need at most that many (so no later reset fails)."""
        hint = ("soften the friction (smaller g1 g2 + g4 g5 + g6), use larger inertias or a shorter control_dt "
                f"(at most kernel.MAX_SUBSTEPS = {kernel.MAX_SUBSTEPS} substeps)")
        if self.randomization is None:
            plants, field = [(self.params, self.friction)], "friction and params"
        else:
            plants = self.randomization.check(self.params, self.friction)
            field = "randomize (at the ends of its ranges)"
        for params, friction in plants:
            p = _model(params, friction, "params" if self.randomization is None else "randomize.params")
            try:
                kernel.substeps_for(p, self.control_dt, self.sim_dt, limit=kernel.MAX_SUBSTEPS)
            except ValueError as exc:
                raise ValueError(f"{field}: {exc}: {hint}") from None

    def _check_start(self) -> None:
        """Every start state the noise can draw has speeds within ``max_velocity`` (a faster start
        would end the first step as diverged, its reward taken at that speed) and angles within
        :data:`ANGLE_WRAP`; the measurement noise is at most :data:`MAX_MEASUREMENT_NOISE`."""
        if np.any(self.measurement_noise > MAX_MEASUREMENT_NOISE):
            raise ValueError(
                f"measurement_noise must be at most {MAX_MEASUREMENT_NOISE:g} (rad, rad/s), "
                f"got {self.measurement_noise.tolist()}"
            )
        reach = np.abs(self.initial_state[:2]) + self.init_noise[:2]
        if np.any(reach > ANGLE_WRAP):
            raise ValueError(
                f"initial_state and init_noise: start angles up to {reach.tolist()} rad exceed {ANGLE_WRAP:g} rad "
                "(angles are reduced by multiples of 2 pi past it)"
            )
        top = np.abs(self.initial_state[2:]) + self.init_noise[2:]
        if np.any(top > self.max_velocity):
            raise ValueError(
                f"initial_state and init_noise: start speeds up to {top.tolist()} rad/s exceed "
                f"max_velocity ({self.max_velocity} rad/s)"
            )

    def sample_episode(self, rng: np.random.Generator, options: Mapping[str, Any] | None = None) -> Episode:
        """Draw one episode. Order of draws: randomisation (unless ``options`` fix both friction
        and params), then the start-state noise (unless ``options["state"]`` is given)."""
        if options is not None and not isinstance(options, Mapping):
            raise ValueError(f"reset options must be a mapping or None, got {type(options).__name__}: {options!r}")
        options = dict(options or {})
        unknown = checks.unknown_keys(options, RESET_OPTION_KEYS)
        if unknown:
            raise ValueError(f"unknown reset option(s) {unknown}; known: {list(RESET_OPTION_KEYS)}")
        params, friction = self.params, self.friction
        if self.randomization is not None:
            params, friction = self.randomization.sample(rng, params, friction)
        if "params" in options:
            params = resolve_params(options["params"])
        if "friction" in options:
            friction = _override_friction(friction, options["friction"])
        friction = np.array(friction, dtype=np.float64)
        friction.flags.writeable = False
        if "state" in options:
            state = _vector("options['state']", options["state"], 4, nonnegative=False)
            if np.any(np.abs(state[:2]) > ANGLE_WRAP):
                raise ValueError(
                    f"options['state']: angles {state[:2].tolist()} rad exceed {ANGLE_WRAP:g} rad in magnitude "
                    "(give them modulo 2 pi)"
                )
            if np.any(np.abs(state[2:]) > self.max_velocity):
                raise ValueError(
                    f"options['state']: speeds {state[2:].tolist()} rad/s exceed max_velocity "
                    f"({self.max_velocity} rad/s)"
                )
        else:
            state = self.initial_state + rng.uniform(-self.init_noise, self.init_noise)
        pulses = self.torque_pulses if "torque_pulses" not in options else validate_pulses(options["torque_pulses"])
        given = "friction" in options or "params" in options
        p = (_model(params, friction, "options['params']") if given
             else kernel.model_vector(params.theta, friction, params.rotor))
        # A plant given in the options may need too many substeps; a randomised draw never fails
        # here (its ranges were checked at construction, see _check_substeps).
        try:
            n_substeps = kernel.substeps_for(p, self.control_dt, self.sim_dt,
                                             limit=kernel.MAX_SUBSTEPS if given else None)
        except ValueError as exc:
            raise ValueError(f"options['friction'] / options['params']: {exc} (kernel.MAX_SUBSTEPS)") from None
        return Episode(
            params=params,
            friction=friction,
            p=p,
            n_substeps=n_substeps,
            state=state,
            pulses=pulses,
        )

    @property
    def render_fps(self) -> int:
        """Frames per second of real time, ``1 / control_dt`` rounded (at least 1, at most 1e6)."""
        return max(1, round(min(1.0 / self.control_dt, 1e6)))

    def friction_observation(self, friction: np.ndarray) -> np.ndarray:
        """The privileged friction features ``(12,)``: coefficients over :data:`FRICTION_OBS_SCALE`."""
        return np.clip(np.asarray(friction).reshape(12) / FRICTION_OBS_SCALE, 0.0, FRICTION_OBS_HIGH)


#: Smallest ``det M(qu = 0) / (th1 th2) = 1 - th3^2 / (th1 th2)`` accepted: below, the mass matrix is
#: so nearly singular that ``th1 th2 - th3^2`` loses most of its digits to rounding.
MIN_MASS_MATRIX_CONDITION = 1e-9


def _model(params: PendubotParams, friction: np.ndarray, field: str) -> np.ndarray:
    """The kernel's model vector of a plant, checked: ``th1..th5`` finite and > 0, the mass matrix
    well enough conditioned (:data:`MIN_MASS_MATRIX_CONDITION`) and the height's normaliser finite."""
    try:
        theta = params.theta
    except OverflowError:  # float ** 2 beyond the range
        theta = np.full(5, np.inf)
    with np.errstate(all="ignore"):
        ratio = 1.0 - theta[2] * theta[2] / (theta[0] * theta[1])
        ok = (np.all(np.isfinite(theta)) and np.all(theta > 0) and math.isfinite(theta[0] * theta[1])
              and math.isfinite(theta[3] + theta[4]) and ratio >= MIN_MASS_MATRIX_CONDITION)
    if not ok:
        raise ValueError(
            f"{field}: the lumped parameters th1..th5 = {theta.tolist()} are not a usable plant (each must be finite "
            f"and > 0, th1 th2 and th4 + th5 finite, 1 - th3^2 / (th1 th2) >= {MIN_MASS_MATRIX_CONDITION:g})"
        )
    return kernel.model_vector(theta, friction, params.rotor)  # rotors only add a PSD part to M


def _check_reward_bound(weights: np.ndarray, max_velocity: float) -> None:
    """Refuse weights with which a step's reward could overflow: ``|h| <= 1``, ``|a| <= 1`` and
    speeds ``<= max_velocity`` (a diverged step is scored at its last finite state) bound it by
    ``|w_height| + 2 max_velocity^2 |w_velocity| + |w_torque| + |w_upright| + |w_diverged| + |w_fallen|``."""
    with np.errstate(over="ignore"):
        terms = np.abs(weights) * np.array([1.0, 2.0 * max_velocity * max_velocity, 1.0, 1.0, 1.0, 1.0])
        bound = float(np.sum(terms))
    if not bound <= MAX_REWARD:
        worst = REWARD_KEYS[int(np.argmax(terms))]
        raise ValueError(
            f"reward_weights.{worst} ({float(weights[REWARD_KEYS.index(worst)])!r}) with max_velocity "
            f"({max_velocity!r} rad/s): "
            f"a step's reward could reach {bound:.3g}; keep its magnitude below {MAX_REWARD:g}"
        )


def _override_friction(base: np.ndarray, value: Any) -> np.ndarray:
    """``options["friction"]``: a mapping of joints (missing joints keep ``base``), a ``(2, 6)``
    array, or ``"none"`` / ``"default"`` as the constructor's ``friction`` takes them."""
    out = np.array(base, dtype=np.float64, copy=True)
    if isinstance(value, str):
        try:
            return resolve_friction(value)
        except ValueError:
            raise ValueError(
                f"options['friction'] must be a mapping of joints, a (2, 6) array, 'none' or 'default', got {value!r}"
            ) from None
    if isinstance(value, Mapping):
        unknown = checks.unknown_keys(value, JOINTS)
        if unknown:
            raise ValueError(f"unknown options['friction'] key(s) {unknown}; known: {list(JOINTS)}")
        for j, joint in enumerate(JOINTS):
            if joint in value:
                out[j] = 0.0 if value[joint] is None else validate_coefficients(
                    value[joint], f"options['friction'].{joint}")
        return out
    arr = checks.real_array("options['friction']", value, (2, 6), "(a mapping of joints, a (2, 6) array, 'none')")
    for j, joint in enumerate(JOINTS):
        validate_coefficients(arr[j], f"options['friction'][{j}] ({joint})")
    return arr
