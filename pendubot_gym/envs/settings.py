"""Validated settings of a pendubot env, grouped by concern, and the per-episode draw.

The env's keyword arguments (``gym.make(id, **kwargs)``, one table in the docstring of
:class:`pendubot_gym.envs.env.PendubotEnv`) are a flat facade over groups of checked settings,
each a frozen dataclass whose ``from_kwargs`` checks its own arguments, with errors that name the
argument:

* ``plant`` (:class:`PlantSettings`): ``params``, ``friction``, ``model``, ``control_dt``, ``sim_dt``,
  ``max_velocity``;
* ``task`` (:class:`TaskSettings`): ``task``, ``initial_state``, ``init_noise``, ``upright_region``,
  ``fall_limits``, ``terminate_on_fall``;
* ``reward`` (:class:`RewardSettings`): ``reward_weights``;
* ``sensors`` (:class:`SensorSettings`): ``measurement_noise``, ``velocity_filter``, ``delay``,
  ``observe_friction``;
* ``actuator`` (:class:`ActuatorSettings`): ``torque_limit``, ``torque_noise``, ``torque_response``,
  ``actuation_delay``, ``torque_pulses``, ``elbow_compensation``;
* ``randomization`` (:class:`~pendubot_gym.envs.randomize.Randomization`): ``randomize``.

:meth:`EnvConfig.from_kwargs` hands each argument to its group (:data:`ARGUMENTS`, read from the
groups' ``from_kwargs`` signatures) and refuses an unknown one, naming the closest valid names.
Settings every group needs come from the plant (``control_dt``, ``max_velocity``, the
configured friction, the model file). Each setting also reads back under its argument's name:
``config.torque_limit`` is ``config.actuator.torque_limit`` (``config.task`` is the group; the
task's name is ``config.task.name``).

:meth:`EnvConfig.sample_episode` draws one episode (friction, parameters, start state) from a
generator in a fixed order, so an env reset with seed ``s`` and a batched env's sub-env seeded
``s`` start identically.
"""

from __future__ import annotations

import difflib
import inspect
import math
import os
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from pendubot_gym.dynamics import checks, kernel
from pendubot_gym.dynamics.friction import JOINTS, PAPER_LIKE, resolve_friction, validate_coefficients
from pendubot_gym.dynamics.model_file import ModelFile, load_model
from pendubot_gym.dynamics.params import PendubotParams, plant_problem, resolve_params
from pendubot_gym.envs.randomize import Randomization
from pendubot_gym.envs.realism import MAX_DELAY, MAX_TORQUE, DerivativeFilter, validate_compensation, validate_pulses
from pendubot_gym.envs.registry import IdDefault
from pendubot_gym.envs.task import DEFAULT_FALL_LIMITS, DEFAULT_UPRIGHT_REGION, REWARD_KEYS, TASKS, reward_vector

__all__ = [
    "EnvConfig",
    "PlantSettings",
    "TaskSettings",
    "RewardSettings",
    "SensorSettings",
    "ActuatorSettings",
    "ARGUMENTS",
    "UnknownArgumentError",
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


# -- the groups ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class PlantSettings:
    """The plant and its integration.

    ``params``: the physical parameters (rotor inertias and gear ratios in ``params.rotor``);
    ``friction``: eq. (7) coefficients ``g1..g6`` ``(2, 6)`` (rows: actuated, unactuated joint),
    read-only; ``control_dt`` (s): the control period, the torque held over it; ``sim_dt`` (s): the
    largest RK4 substep; ``max_velocity`` (rad/s): the divergence limit of the integration and the
    bound of the observed speeds; ``model``: the model file that set ``params`` and ``friction``
    (and the actuator's default ``actuation_delay``), or ``None``.
    """

    params: PendubotParams
    friction: np.ndarray
    control_dt: float
    sim_dt: float
    max_velocity: float
    model: ModelFile | None = None

    @classmethod
    def from_kwargs(
        cls,
        params: str | Mapping[str, Any] | PendubotParams | None = None,
        friction: Mapping[str, Any] | str | None = None,
        model: str | os.PathLike | None = None,
        control_dt: float = 0.01,
        sim_dt: float = 0.001,
        max_velocity: float = 200.0,
    ) -> PlantSettings:
        control_dt = _positive("control_dt", control_dt)
        sim_dt = _positive("sim_dt", sim_dt)
        if sim_dt > control_dt * (1 + 1e-9):
            raise ValueError(f"sim_dt ({sim_dt} s) must not exceed control_dt ({control_dt} s)")
        if not control_dt / sim_dt - 1e-9 <= kernel.MAX_SUBSTEPS:
            raise ValueError(
                f"sim_dt ({sim_dt} s) must be at least control_dt / {kernel.MAX_SUBSTEPS} "
                f"({control_dt / kernel.MAX_SUBSTEPS} s): at most kernel.MAX_SUBSTEPS RK4 substeps per control step"
            )
        given = {name: value for name, value in (("params", params), ("friction", friction))
                 if value is not None and not isinstance(value, IdDefault)}
        loaded = None
        if model is not None:
            # a model file (pendubot_gym.dynamics.model_file) sets the plant: params, friction, delay;
            # it replaces a registered id's plant (IdDefault), not one the call passes
            if given:
                raise ValueError(f"model sets params and friction: pass either model or {' and '.join(given)}, "
                                 "not both")
            if not isinstance(model, (str, os.PathLike)):
                raise ValueError(f"model must be the path of a model file or a shipped model's name, got "
                                 f"{type(model).__name__}: {model!r}")
            loaded = load_model(model)
            params, friction = loaded.params, loaded.env_kwargs()["friction"]
        max_velocity = _positive("max_velocity", max_velocity)
        if max_velocity > MAX_VELOCITY_LIMIT:
            raise ValueError(
                f"max_velocity must be <= {MAX_VELOCITY_LIMIT:.4g} rad/s (the float32 range of the observation), "
                f"got {max_velocity!r}"
            )
        friction = resolve_friction(friction)
        friction.flags.writeable = False
        return cls(params=resolve_params(params), friction=friction, control_dt=control_dt, sim_dt=sim_dt,
                   max_velocity=max_velocity, model=loaded)


@dataclass(frozen=True)
class TaskSettings:
    """The task: where episodes start, the upright region and when an episode ends.

    ``name``: ``"swing_up"`` or ``"balance"``; ``initial_state`` ``(qa, qu, dqa, dqu)`` (rad, rad/s;
    ``qa`` from the horizontal, ``qu`` relative to link 1) and ``init_noise``, the half-widths of
    its uniform noise ``(4,)``; ``upright_region`` ``(r_qa, r_qu, r_dqa, r_dqu)`` (rad, rad/s);
    ``fall_limits`` ``(qa, qu)`` (rad) and ``terminate_on_fall``: whether leaving them ends the
    episode.
    """

    name: str
    initial_state: np.ndarray
    init_noise: np.ndarray
    upright_region: np.ndarray
    fall_limits: np.ndarray
    terminate_on_fall: bool

    @classmethod
    def from_kwargs(
        cls,
        plant: PlantSettings,
        /,
        task: str = "swing_up",
        initial_state: Sequence[float] | None = None,
        init_noise: Sequence[float] | float | None = None,
        upright_region: Sequence[float] = DEFAULT_UPRIGHT_REGION,
        fall_limits: Sequence[float] = DEFAULT_FALL_LIMITS,
        terminate_on_fall: bool | None = None,
    ) -> TaskSettings:
        """The task's arguments; every start the noise can draw must lie within ``plant.max_velocity``."""
        if not isinstance(task, str) or task not in TASKS:
            raise ValueError(f"task must be one of {sorted(TASKS)}, got {task!r}")
        spec = TASKS[task]
        if init_noise is None:
            init_noise = spec["noise"]
        elif not isinstance(init_noise, (Sequence, np.ndarray, Mapping)) or (
                isinstance(init_noise, np.ndarray) and init_noise.ndim == 0):
            init_noise = [checks.real("init_noise", init_noise)] * 4
        settings = cls(
            name=task,
            initial_state=_vector("initial_state", spec["state"] if initial_state is None else initial_state, 4,
                                  nonnegative=False),
            init_noise=_vector("init_noise", init_noise, 4),
            upright_region=_vector("upright_region", upright_region, 4),
            fall_limits=_vector("fall_limits", fall_limits, 2),
            terminate_on_fall=spec["falls"] if terminate_on_fall is None else checks.flag("terminate_on_fall",
                                                                                           terminate_on_fall),
        )
        if np.any(settings.upright_region[:2] > math.pi) or np.any(settings.fall_limits > math.pi):
            raise ValueError("angles of upright_region and fall_limits must be <= pi rad")
        settings._check_start(plant.max_velocity)
        return settings

    def _check_start(self, max_velocity: float) -> None:
        """Every start state the noise can draw has speeds within ``max_velocity`` (a faster start
        would end the first step as diverged, its reward taken at that speed) and angles within
        :data:`ANGLE_WRAP`."""
        reach = np.abs(self.initial_state[:2]) + self.init_noise[:2]
        if np.any(reach > ANGLE_WRAP):
            raise ValueError(
                f"initial_state and init_noise: start angles up to {reach.tolist()} rad exceed {ANGLE_WRAP:g} rad "
                "(angles are reduced by multiples of 2 pi past it)"
            )
        top = np.abs(self.initial_state[2:]) + self.init_noise[2:]
        if np.any(top > max_velocity):
            raise ValueError(
                f"initial_state and init_noise: start speeds up to {top.tolist()} rad/s exceed "
                f"max_velocity ({max_velocity} rad/s)"
            )


@dataclass(frozen=True)
class RewardSettings:
    """The reward's weights ``(6,)`` in the order of :data:`pendubot_gym.envs.task.REWARD_KEYS`."""

    weights: np.ndarray

    @classmethod
    def from_kwargs(cls, plant: PlantSettings, /, reward_weights: Mapping[str, float] | None = None) -> RewardSettings:
        """The weights merged into the defaults; refused if a step's reward could overflow at
        speeds up to ``plant.max_velocity``."""
        weights = reward_vector(reward_weights)
        _check_reward_bound(weights, plant.max_velocity)
        return cls(weights=weights)


@dataclass(frozen=True)
class SensorSettings:
    """What the sensors report: the true state through noise, the derivative filter and a delay.

    ``measurement_noise`` ``(sigma_angle rad, sigma_velocity rad/s)``; ``velocity_filter``:
    velocities estimated from the measured angles by eq. (50), or ``None`` (measured); ``delay``:
    control steps; ``observe_friction``: the 12 normalised friction coefficients appended to the
    observation.
    """

    measurement_noise: np.ndarray
    velocity_filter: DerivativeFilter | None
    delay: int
    observe_friction: bool

    @classmethod
    def from_kwargs(
        cls,
        plant: PlantSettings,
        /,
        measurement_noise: Sequence[float] | None = None,
        velocity_filter: bool | Mapping[str, float] | None = None,
        delay: int = 0,
        observe_friction: bool = False,
    ) -> SensorSettings:
        """The sensors' arguments; the filter is discretised at ``plant.control_dt``."""
        if measurement_noise is None:
            measurement_noise = (0.0, 0.0)
        elif np.isscalar(measurement_noise):
            raise ValueError(
                f"measurement_noise must be (sigma_angle [rad], sigma_velocity [rad/s]), got {measurement_noise!r}"
            )
        if isinstance(delay, bool) or not isinstance(delay, (int, np.integer)) or not 0 <= delay <= MAX_DELAY:
            raise ValueError(f"delay must be an integer number of control steps in [0, {MAX_DELAY}], got {delay!r}")
        noise = _vector("measurement_noise", measurement_noise, 2)
        # noisy angles must stay finite through the derivative filter
        if np.any(noise > MAX_MEASUREMENT_NOISE):
            raise ValueError(
                f"measurement_noise must be at most {MAX_MEASUREMENT_NOISE:g} (rad, rad/s), got {noise.tolist()}"
            )
        return cls(
            measurement_noise=noise,
            velocity_filter=DerivativeFilter.from_spec(velocity_filter, plant.control_dt),
            delay=int(delay),
            observe_friction=checks.flag("observe_friction", observe_friction),
        )


@dataclass(frozen=True)
class ActuatorSettings:
    """The shoulder motor and the torques acting on the joints besides it.

    ``torque_limit`` (N m): the torque of action 1; ``torque_noise`` (N m): the standard deviation
    of Gaussian noise on the commanded torque; ``torque_response``: ``k`` of the first-order
    response ``tau += k (tau_cmd - tau)`` per control step, or ``None`` (immediate);
    ``actuation_delay`` (s): how late a command reaches the joint; ``torque_pulses`` ``(K, 4)``:
    external pulses ``(t_start s, duration s, tau_a N m, tau_u N m)``; ``elbow_compensation``: the
    elbow motor cancelling its own friction, ``((7,) model g1..g6 and bound (N m), per_episode)``
    or ``None`` (off; see :func:`pendubot_gym.envs.realism.validate_compensation`).
    """

    torque_limit: float
    torque_noise: float
    torque_response: float | None
    actuation_delay: float
    torque_pulses: np.ndarray
    elbow_compensation: tuple[np.ndarray, bool] | None

    @classmethod
    def from_kwargs(
        cls,
        plant: PlantSettings,
        /,
        torque_limit: float = 5.0,
        torque_noise: float = 0.0,
        torque_response: float | None = None,
        actuation_delay: float | None = None,
        torque_pulses: Sequence[Any] | None = None,
        elbow_compensation: bool | Mapping[str, Any] | None = None,
    ) -> ActuatorSettings:
        """The actuator's arguments; ``actuation_delay`` defaults to the model file's (else 0) and
        is bounded in control steps of ``plant.control_dt``; the elbow compensator's default model
        is the plant's configured elbow friction."""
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
        name = "actuation_delay"
        if actuation_delay is None and plant.model is not None:
            actuation_delay = plant.model.actuation_delay
            name = f"actuation_delay of {plant.model.source} (pass actuation_delay to override it)"
        actuation_delay = 0.0 if actuation_delay is None else checks.real("actuation_delay", actuation_delay)
        control_dt = plant.control_dt
        if not 0.0 <= actuation_delay <= MAX_DELAY * control_dt:
            raise ValueError(f"{name} must be in [0, {MAX_DELAY} control steps = "
                             f"{MAX_DELAY * control_dt:g}] s, got {actuation_delay!r}")
        torque_limit = _positive("torque_limit", torque_limit)
        if torque_limit > MAX_TORQUE:
            raise ValueError(f"torque_limit must be at most {MAX_TORQUE:g} N m, got {torque_limit!r}")
        return cls(
            torque_limit=torque_limit,
            torque_noise=torque_noise,
            torque_response=torque_response,
            actuation_delay=float(actuation_delay),
            torque_pulses=validate_pulses(torque_pulses),
            elbow_compensation=validate_compensation(elbow_compensation, plant.friction[1]),
        )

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


#: The groups of :class:`EnvConfig` built from keyword arguments, in the order they are built.
_GROUPS: dict[str, type] = {
    "plant": PlantSettings,
    "task": TaskSettings,
    "reward": RewardSettings,
    "sensors": SensorSettings,
    "actuator": ActuatorSettings,
}


def _arguments(from_kwargs: Callable[..., Any]) -> list[str]:
    """The keyword arguments a group's ``from_kwargs`` takes (not the positional-only plant)."""
    return [name for name, p in inspect.signature(from_kwargs).parameters.items()
            if p.kind is inspect.Parameter.POSITIONAL_OR_KEYWORD]


#: Every keyword argument of the env's settings and the attribute of :class:`EnvConfig` (the
#: group) that takes it.
ARGUMENTS: dict[str, str] = {
    **{name: group for group, settings in _GROUPS.items() for name in _arguments(settings.from_kwargs)},
    "randomize": "randomization",
}


class UnknownArgumentError(TypeError, ValueError):
    """A keyword argument the env does not take (a ``TypeError`` as Python raises for one, and a
    ``ValueError`` as every other bad argument of the env)."""


def _unknown_arguments(names: Sequence[str], known: Collection[str]) -> UnknownArgumentError:
    """The error for ``names``: each with the closest of ``known`` (difflib), or, when none is
    close, every name ``known``."""
    parts, lost = [], False
    for name in names:
        close = [repr(c) for c in difflib.get_close_matches(name, known, n=3)]
        hint = f"{', '.join(close[:-1])} or {close[-1]}" if len(close) > 1 else "".join(close)
        parts.append(f"{name!r} (did you mean {hint}?)" if close else repr(name))
        lost |= not close
    listing = f"the arguments are {', '.join(sorted(known))}, " if lost else ""
    return UnknownArgumentError(
        f"unknown pendubot env argument{'s' if len(parts) > 1 else ''} {', '.join(parts)}; "
        f"{listing}their table is in PendubotEnv's docstring"
    )


#: The fields of a group that read back under another name than their argument's.
_RENAMED = {"reward_weights": "weights"}


def _view() -> Any:
    """A field of :class:`EnvConfig` that repeats a group's setting under its argument's name, set
    from the group at construction (a plain attribute: the step reads these)."""
    return field(init=False, repr=False, compare=False)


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
    """Checked settings of a pendubot env, by group (see the module docstring; the arguments'
    meanings are in the table of :class:`pendubot_gym.envs.env.PendubotEnv`). Build one with
    :meth:`from_kwargs`."""

    plant: PlantSettings
    task: TaskSettings
    reward: RewardSettings
    sensors: SensorSettings
    actuator: ActuatorSettings
    randomization: Randomization | None = None

    # each setting under its argument's name (config.torque_limit is config.actuator.torque_limit)
    params: PendubotParams = _view()
    friction: np.ndarray = _view()
    control_dt: float = _view()
    sim_dt: float = _view()
    max_velocity: float = _view()
    initial_state: np.ndarray = _view()
    init_noise: np.ndarray = _view()
    upright_region: np.ndarray = _view()
    fall_limits: np.ndarray = _view()
    terminate_on_fall: bool = _view()
    reward_weights: np.ndarray = _view()
    measurement_noise: np.ndarray = _view()
    velocity_filter: DerivativeFilter | None = _view()
    delay: int = _view()
    observe_friction: bool = _view()
    torque_limit: float = _view()
    torque_noise: float = _view()
    torque_response: float | None = _view()
    actuation_delay: float = _view()
    torque_pulses: np.ndarray = _view()
    elbow_compensation: tuple[np.ndarray, bool] | None = _view()

    def __post_init__(self) -> None:
        for f in fields(self):
            if not f.init:
                group = getattr(self, ARGUMENTS[f.name])
                object.__setattr__(self, f.name, getattr(group, _RENAMED.get(f.name, f.name)))

    @classmethod
    def from_kwargs(cls, env_arguments: Collection[str] = (), /, **kwargs: Any) -> EnvConfig:
        """The settings of the env's keyword arguments (those of :data:`ARGUMENTS`; every one
        optional). ``env_arguments``: the calling env's own argument names (``render_mode``, ...),
        offered with the others when an argument is unknown (:class:`UnknownArgumentError`).

        The plant is built first (the other groups read it), then the task, reward, sensors,
        actuator and randomisation; last, the plant and every randomised draw are checked to need
        at most ``kernel.MAX_SUBSTEPS`` RK4 substeps per control step.
        """
        unknown = [name for name in kwargs if name not in ARGUMENTS]
        if unknown:
            raise _unknown_arguments(unknown, [*ARGUMENTS, *env_arguments])
        parts: dict[str, dict[str, Any]] = {group: {} for group in _GROUPS}
        for name, value in kwargs.items():
            if ARGUMENTS[name] in parts:  # (randomize: the one argument of the randomisation)
                parts[ARGUMENTS[name]][name] = value
        plant = PlantSettings.from_kwargs(**parts["plant"])
        config = cls(
            plant=plant,
            task=TaskSettings.from_kwargs(plant, **parts["task"]),
            reward=RewardSettings.from_kwargs(plant, **parts["reward"]),
            sensors=SensorSettings.from_kwargs(plant, **parts["sensors"]),
            actuator=ActuatorSettings.from_kwargs(plant, **parts["actuator"]),
            randomization=Randomization.from_spec(kwargs.get("randomize")),
        )
        config._check_substeps()
        return config

    def compensation_spec(self, episode_friction: np.ndarray) -> np.ndarray | None:
        """The elbow motor's ``(7,)`` model and bound for an episode with this friction ``(2, 6)``."""
        return self.actuator.compensation_spec(episode_friction)

    def _check_substeps(self) -> None:
        """The plant needs at most ``kernel.MAX_SUBSTEPS`` RK4 substeps per control step; with
        randomisation, every draw is a valid plant and the plants at the stiffest ends of the
        ranges need at most that many (so no later reset fails)."""
        plant = self.plant
        hint = ("soften the friction (smaller g1 g2 + g4 g5 + g6), use larger inertias or a shorter control_dt "
                f"(at most kernel.MAX_SUBSTEPS = {kernel.MAX_SUBSTEPS} substeps)")
        if self.randomization is None:
            plants, what = [(plant.params, plant.friction)], "friction and params"
            if plant.model is not None:
                what = f"the friction and params of {plant.model.source}"
        else:
            what = "randomize (at the ends of its ranges)"
            try:
                plants = self.randomization.check(plant.params, plant.friction)
            except ValueError as exc:
                if plant.model is None:
                    raise
                raise ValueError(f"{exc} (on the plant of {plant.model.source})") from None
            if plant.model is not None:
                what += f" on the plant of {plant.model.source}"
        for params, friction in plants:
            p = _model(params, friction, ("randomize.params" if self.randomization is not None else "params")
                       + ("" if plant.model is None else f" on the plant of {plant.model.source}"))
            try:
                kernel.substeps_for(p, plant.control_dt, plant.sim_dt, limit=kernel.MAX_SUBSTEPS)
            except ValueError as exc:
                raise ValueError(f"{what}: {exc}: {hint}") from None

    def sample_episode(self, rng: np.random.Generator, options: Mapping[str, Any] | None = None) -> Episode:
        """Draw one episode. Order of draws: randomisation (unless ``options`` fix both friction
        and params), then the start-state noise (unless ``options["state"]`` is given)."""
        if options is not None and not isinstance(options, Mapping):
            raise ValueError(f"reset options must be a mapping or None, got {type(options).__name__}: {options!r}")
        options = dict(options or {})
        unknown = checks.unknown_keys(options, RESET_OPTION_KEYS)
        if unknown:
            raise ValueError(f"unknown reset option(s) {unknown}; known: {list(RESET_OPTION_KEYS)}")
        plant, task = self.plant, self.task
        params, friction = plant.params, plant.friction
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
            if np.any(np.abs(state[2:]) > plant.max_velocity):
                raise ValueError(
                    f"options['state']: speeds {state[2:].tolist()} rad/s exceed max_velocity "
                    f"({plant.max_velocity} rad/s)"
                )
        else:
            state = task.initial_state + rng.uniform(-task.init_noise, task.init_noise)
        pulses = (self.actuator.torque_pulses if "torque_pulses" not in options
                  else validate_pulses(options["torque_pulses"]))
        given = "friction" in options or "params" in options
        p = (_model(params, friction, "options['params']") if given
             else kernel.model_vector(params.theta, friction, params.rotor))
        # A plant given in the options may need too many substeps; a randomised draw never fails
        # here (its ranges were checked at construction, see _check_substeps).
        try:
            n_substeps = kernel.substeps_for(p, plant.control_dt, plant.sim_dt,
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
        return max(1, round(min(1.0 / self.plant.control_dt, 1e6)))

    def friction_observation(self, friction: np.ndarray) -> np.ndarray:
        """The privileged friction features ``(12,)``: coefficients over :data:`FRICTION_OBS_SCALE`."""
        return np.clip(np.asarray(friction).reshape(12) / FRICTION_OBS_SCALE, 0.0, FRICTION_OBS_HIGH)


def _model(params: PendubotParams, friction: np.ndarray, name: str) -> np.ndarray:
    """The kernel's model vector of a plant, checked (:func:`pendubot_gym.dynamics.params.plant_problem`:
    ``th1..th5`` finite and > 0, the mass matrix, rotors included, well enough conditioned)."""
    problem = plant_problem(params)
    if problem:
        raise ValueError(f"{name}: {problem}")
    return kernel.model_vector(params.theta, friction, params.rotor)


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
