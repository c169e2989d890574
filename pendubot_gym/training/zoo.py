"""RL Zoo hyperparameter files: find, read and check an entry, split it into this package's
settings and the algorithm's keyword arguments (schedules, action noise, policy kwargs).

A file has one top-level key per env id (the same file drives ``python -m rl_zoo3.train -conf``).
An entry gives ``n_timesteps``, ``policy``, ``n_envs``, ``normalize``, ``env_kwargs``,
``policy_kwargs`` (a Python string as in the zoo), ``lin_<x>`` schedules, ``noise_type`` /
``noise_std`` and the algorithm's own arguments. The shipped files (``ppo``, ``sac``, ``td3``) are
package data (:func:`pendubot_gym.data.zoo_config`).

Every mistake in a file or an override raises :class:`ConfigError` (a ``ValueError``) naming it.
"""

from __future__ import annotations

import difflib
import functools
import inspect
import operator
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from pendubot_gym import data

__all__ = ["ALGOS", "ZOO_KEYS", "ConfigError", "algo_class", "resolve_config", "load_zoo_entry", "check_keys",
           "check_values", "linear_schedule", "split_hyperparams"]

#: The algorithms ``pendubot train`` runs (``tqc``: sb3_contrib).
ALGOS = ("ppo", "sac", "td3", "a2c", "ddpg", "tqc")
#: Keys of a zoo entry that are not arguments of the algorithm.
ZOO_KEYS = ("n_timesteps", "n_envs", "normalize", "env_kwargs", "policy", "frame_stack", "env_wrapper",
            "vec_env_wrapper", "callback", "monitor_kwargs", "noise_type", "noise_std")


class ConfigError(ValueError):
    """A zoo file, entry or hyperparameter that cannot be used (the message names it)."""


def algo_class(name: str) -> type:
    """The SB3 (or sb3_contrib) class of an algorithm name."""
    name = name.lower()
    if name == "tqc":
        from sb3_contrib import TQC  # optional dependency (the zoo extra), imported when asked for

        return TQC
    import stable_baselines3 as sb3  # optional dependency (the rl extra), imported when asked for

    return getattr(sb3, name.upper())


def resolve_config(config: str | Path | None, algo: str) -> Path | None:
    """The zoo file to read: ``config`` as a path; a shipped file's name (``ppo``, ``sac``, ``td3``)
    when no such path exists; without ``config``, the shipped file of ``algo`` (``None`` if none)."""
    if config is None:
        return data.zoo_config(algo)
    path = Path(config)
    if not path.exists() and path.name == str(config):
        shipped = data.zoo_config(str(config).removesuffix(".yml"))
        if shipped is not None:
            return shipped
    return path


def load_zoo_entry(path: str | Path | None, env_id: str) -> dict[str, Any]:
    """The entry of ``env_id`` in a zoo YAML file (``{}`` without a file)."""
    if path is None:
        return {}
    try:
        with open(path) as f:
            entries = yaml.safe_load(f) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"--config {path}: {' '.join(str(exc).split())}") from exc
    if not isinstance(entries, dict):
        raise ConfigError(f"--config {path}: not a mapping of env ids to entries")
    if env_id not in entries:
        raise ConfigError(f"--config {path} has no entry for {env_id!r}; it has {', '.join(sorted(entries))}")
    entry = entries[env_id] or {}
    if not isinstance(entry, dict):
        raise ConfigError(f"--config {path}: the entry of {env_id!r} is not a mapping")
    return dict(entry)


def check_keys(entry: Mapping[str, Any], algo: str, source: str) -> None:
    """Every key of a zoo entry is a zoo setting or an argument of the algorithm, else a
    :class:`ConfigError` naming the key and ``source``."""
    known = set(ZOO_KEYS) | set(inspect.signature(algo_class(algo).__init__).parameters) - {"self", "env"}
    for key in entry:
        if key not in known:
            close = difflib.get_close_matches(str(key), sorted(known), n=2)
            hint = f" (did you mean {' or '.join(close)}?)" if close else ""
            raise ConfigError(f"{source}: {key!r} is neither an RL Zoo setting nor an argument of "
                              f"{algo.upper()}{hint}")


#: The ranges of the common hyperparameters: ``name: (kind, low, high, inclusive low, what)``, kind
#: ``"float"`` (a number; a ``lin_<x>`` schedule where the zoo takes one) or ``"int"``.
_RANGES: dict[str, tuple[str, float, float, bool, str]] = {
    "gamma": ("float", 0.0, 1.0, False, "a discount factor"),
    "gae_lambda": ("float", 0.0, 1.0, True, "GAE's lambda"),
    "tau": ("float", 0.0, 1.0, False, "the soft update coefficient"),
    "learning_rate": ("float", 0.0, np.inf, False, "a step size"),
    "clip_range": ("float", 0.0, np.inf, False, "PPO's clip range"),
    "clip_range_vf": ("float", 0.0, np.inf, False, "the value clip range"),
    "ent_coef": ("float", 0.0, np.inf, True, "the entropy coefficient"),
    "vf_coef": ("float", 0.0, np.inf, True, "the value loss coefficient"),
    "max_grad_norm": ("float", 0.0, np.inf, False, "the gradient clip"),
    "target_kl": ("float", 0.0, np.inf, False, "the KL target"),
    "target_policy_noise": ("float", 0.0, np.inf, True, "a noise scale"),
    "target_noise_clip": ("float", 0.0, np.inf, True, "a noise clip"),
    "noise_std": ("float", 0.0, np.inf, True, "a noise scale"),
    "n_timesteps": ("float", 1.0, np.inf, True, "a number of steps"),
    "n_envs": ("int", 1, np.inf, True, "a number of envs"),
    "n_steps": ("int", 1, np.inf, True, "a number of steps"),
    "batch_size": ("int", 1, np.inf, True, "a batch size"),
    "n_epochs": ("int", 1, np.inf, True, "a number of epochs"),
    "buffer_size": ("int", 1, np.inf, True, "a buffer size"),
    "learning_starts": ("int", 0, np.inf, True, "a number of steps"),
    "policy_delay": ("int", 1, np.inf, True, "a number of updates"),
}
#: Values of these that are no number but a valid setting (no clip, no KL target).
_WORDS = {"clip_range_vf": (None,), "target_kl": (None,)}


def check_values(entry: Mapping[str, Any], source: str, algo: str | None = None) -> None:
    """The type and range of each common hyperparameter of ``entry`` (:data:`_RANGES`: a discount
    in (0, 1], a positive batch size, ...), checked before anything is built: a value out of range
    trains to NaN instead of failing. ``ent_coef: auto`` only for ``algo`` sac or tqc (any algo
    when None). :class:`ConfigError` naming ``source``, the key and the range."""
    for key, (kind, low, high, inclusive, what) in _RANGES.items():
        if key not in entry:
            continue
        value = entry[key]
        if key == "ent_coef" and isinstance(value, str) and (value == "auto" or value.startswith("auto_")):
            if algo is not None and algo not in ("sac", "tqc"):
                raise ConfigError(f"{source}: ent_coef {value!r} (automatic entropy) is SAC's and TQC's, not "
                                  f"{algo.upper()}'s: give a number >= 0")
            continue
        if value in _WORDS.get(key, ()):
            continue
        number = value
        if kind == "float" and isinstance(value, str) and value.startswith("lin_"):
            number = value.split("_", 1)[1]
        if isinstance(number, str) and kind == "float":
            try:
                number = float(number)
            except ValueError:
                number = None
        ok_type = (isinstance(number, (int, float, np.integer, np.floating)) and not isinstance(number, bool)
                   and (kind == "float" or float(number).is_integer()))
        span = f"{'[' if inclusive else '('}{low:g}, {high:g}{']' if np.isfinite(high) else ')'}"
        if not ok_type:
            raise ConfigError(f"{source}: {key} must be {'an integer' if kind == 'int' else 'a number'} in {span} "
                              f"({what}), got {value!r}")
        if not (low <= number <= high if inclusive else low < number <= high) or not np.isfinite(number):
            raise ConfigError(f"{source}: {key} {value!r} is out of range: {what} in {span}")


def linear_schedule(initial: float) -> Callable[[float], float]:
    """The RL Zoo's ``lin_<initial>``: ``progress_remaining * initial`` (1 -> 0 over the run), the
    same float for every progress value as ``rl_zoo3.utils.linear_schedule`` (tested). Built from
    the standard library (``functools.partial`` of ``operator.mul``) so that the saved model pickles
    no reference to rl_zoo3 or to this package and loads with SB3 alone; SB3's own
    ``LinearSchedule(initial, 0, 1)`` rounds differently (``initial + (1 - p) (0 - initial)``) and
    would change the training of the shipped models."""
    return functools.partial(operator.mul, float(initial))


def _schedule(value: Any) -> Any:
    if isinstance(value, str) and value.startswith("lin_"):
        return linear_schedule(float(value.split("_", 1)[1]))
    return value


def split_hyperparams(entry: Mapping[str, Any], n_actions: int = 1) -> tuple[dict[str, Any], dict[str, Any]]:
    """Zoo entry -> (this package's settings: ``n_timesteps``, ``n_envs``, ``policy``,
    ``env_kwargs``, ``normalize``, ``normalize_kwargs``; keyword arguments of the algorithm).
    A value that cannot be converted raises ``ValueError``, ``TypeError``, ``SyntaxError`` or
    ``NameError`` (from the zoo's Python strings)."""
    entry = dict(entry)
    for key in ("frame_stack", "env_wrapper", "vec_env_wrapper", "callback"):
        if entry.get(key):
            raise ValueError(f"zoo key {key!r} is not supported by pendubot train (use rl_zoo3.train)")
    settings: dict[str, Any] = {
        "n_timesteps": int(float(entry.get("n_timesteps", 100_000))),
        "n_envs": int(entry.get("n_envs", 1)),
        "policy": entry.get("policy", "MlpPolicy"),
        "env_kwargs": dict(entry.get("env_kwargs") or {}),
        "normalize": False,
        "normalize_kwargs": {},
    }
    norm = entry.get("normalize", False)
    if isinstance(norm, str):
        norm = eval(norm)  # noqa: S307  (the zoo's format: "dict(norm_obs=True, norm_reward=False)")
    if isinstance(norm, dict):
        settings["normalize"], settings["normalize_kwargs"] = True, dict(norm)
    else:
        settings["normalize"] = bool(norm)
    kwargs = {k: v for k, v in entry.items() if k not in ZOO_KEYS}
    if "gamma" in kwargs and settings["normalize"]:
        settings["normalize_kwargs"]["gamma"] = kwargs["gamma"]
    if isinstance(kwargs.get("policy_kwargs"), str):
        # optional dependency (the rl extra); the zoo's strings name e.g. nn.Tanh
        import torch.nn as nn  # noqa: F401

        kwargs["policy_kwargs"] = eval(kwargs["policy_kwargs"])
    for key in ("learning_rate", "clip_range", "clip_range_vf"):
        if key in kwargs:
            kwargs[key] = _schedule(kwargs[key])
    if isinstance(kwargs.get("train_freq"), list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    if entry.get("noise_type"):
        # optional dependency (the rl extra)
        from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

        std = float(entry["noise_std"]) * np.ones(n_actions)
        cls = NormalActionNoise if "normal" in entry["noise_type"] else OrnsteinUhlenbeckActionNoise
        kwargs["action_noise"] = cls(mean=np.zeros(n_actions), sigma=std)
    return settings, kwargs
