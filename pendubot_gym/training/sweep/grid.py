"""A sweep's grid: its cells (algorithm x env id x training randomisation x seed) and how each
trains and is evaluated, read from a YAML file (configs/sweep/*.yml) and checked before any work.

The file (every key but ``study``, ``algos`` and ``seeds`` has a default)::

    study: ppo_swingup                  # Optuna study name (one grid per study)
    algos: [ppo]                        # scripts/train.py's --algo choices
    envs: [pendubot_gym/PendubotSwingUp-v0]
    seeds: [0, 1, 2, 3, 4]
    configs: {ppo: configs/ppo.yml}     # RL Zoo file per algo (default: train.py's configs/<algo>.yml)
    train:                              # named training randomisations: env kwargs merged over the
      nominal: {}                       # config entry's env_kwargs (train.py --env-kwargs)
      shoulder_0.5-2: {randomize: {friction: {actuated: [0.5, 2.0]}, distribution: log-uniform}}
    total_steps: null                   # env steps per cell (default: the config's n_timesteps)
    hyperparams: {}                     # merged over every config entry (train.py --hyperparams)
    train_args: [--eval-env-kwargs, '{}']   # further train.py options, the same for every cell
    evaluation: {...}                   # pendubot_gym.training.sweep.evalset.EvalSet's fields

A cell's identity is ``(algo, env, train, seed)``; its key (:meth:`Cell.key`) names its folder.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import yaml

from pendubot_gym.training.sweep.evalset import EvalSet

__all__ = ["Cell", "Grid", "load_grid", "grid_from_mapping"]

_KEYS = {"study", "algos", "envs", "seeds", "configs", "train", "total_steps", "hyperparams", "train_args",
         "evaluation"}
_NAME = re.compile(r"^[A-Za-z0-9_.+-]+$")


@dataclass(frozen=True, order=True)
class Cell:
    """One training run and its evaluation: the grid's unit of work (one Optuna trial)."""

    algo: str
    env: str
    train: str  # name of the training randomisation (a key of Grid.train)
    seed: int

    def key(self) -> str:
        """``<algo>_<EnvName>_<train>_s<seed>``: the cell's folder name and id in tables."""
        return f"{self.algo}_{self.env.split('/')[-1]}_{self.train}_s{self.seed}"

    def params(self) -> dict[str, Any]:
        """The cell as Optuna trial parameters."""
        return {"algo": self.algo, "env": self.env, "train": self.train, "seed": self.seed}


@dataclass(frozen=True)
class Grid:
    study: str
    algos: tuple[str, ...]
    envs: tuple[str, ...]
    seeds: tuple[int, ...]
    train: dict[str, dict[str, Any]]
    configs: dict[str, str] = field(default_factory=dict)
    total_steps: int | None = None
    hyperparams: dict[str, Any] = field(default_factory=dict)
    train_args: tuple[str, ...] = ()
    evaluation: EvalSet = field(default_factory=EvalSet)

    def cells(self) -> list[Cell]:
        """Every cell, in a fixed order (algo, env, train setting, seed as listed)."""
        return [Cell(a, e, t, s) for a in self.algos for e in self.envs for t in self.train for s in self.seeds]

    def __iter__(self) -> Iterator[Cell]:
        return iter(self.cells())

    def choices(self) -> dict[str, list[Any]]:
        """Each trial parameter's choices (Optuna categorical distributions)."""
        return {"algo": list(self.algos), "env": list(self.envs), "train": list(self.train),
                "seed": list(self.seeds)}

    def to_json(self) -> str:
        """Canonical JSON of the grid (stored in the study; a worker with another grid is refused)."""
        data = asdict(self)
        return json.dumps(data, sort_keys=True, separators=(",", ":"))

    def train_argv(self, cell: Cell, out: str | Path) -> list[str]:
        """scripts/train.py's command line of ``cell`` writing to ``out``."""
        argv = ["--algo", cell.algo, "--env", cell.env, "--seed", str(cell.seed), "--out", str(out)]
        if cell.algo in self.configs:
            argv += ["--config", self.configs[cell.algo]]
        if self.train[cell.train]:
            argv += ["--env-kwargs", json.dumps(self.train[cell.train], sort_keys=True)]
        if self.hyperparams:
            argv += ["--hyperparams", json.dumps(self.hyperparams, sort_keys=True)]
        if self.total_steps is not None:
            argv += ["--total-steps", str(self.total_steps)]
        return [*argv, "--no-progress", *self.train_args]


def _list(data: dict[str, Any], key: str, kind: type, source: str, default: Any = None) -> tuple:
    value = data.get(key, default)
    if value is None:
        raise ValueError(f"{source}: '{key}' is required (a list)")
    if isinstance(value, kind) and not isinstance(value, bool):
        value = [value]
    if not isinstance(value, list) or not value:
        raise ValueError(f"{source}: '{key}' must be a non-empty list, got {value!r}")
    for v in value:
        if not isinstance(v, kind) or isinstance(v, bool):
            raise ValueError(f"{source}: every entry of '{key}' must be a {kind.__name__}, got {v!r}")
    if len(set(value)) != len(value):
        raise ValueError(f"{source}: '{key}' lists an entry twice: {value!r}")
    return tuple(value)


def _string_keys(value: Any, where: str, source: str) -> None:
    """Every mapping key in ``value`` (recursively) is a string: the grid's JSON is canonical
    (sorted keys), and YAML reads ``1:``, ``1.5:``, ``yes:`` or ``null:`` as other types."""
    if isinstance(value, dict):
        for key, item in value.items():
            if not isinstance(key, str):
                at = f" in {where}" if where else ""
                raise ValueError(f"{source}: key {key!r}{at} is not a string but a {type(key).__name__}; every key "
                                 "must be a string (quote it in the YAML file)")
            _string_keys(item, f"{where}.{key}" if where else key, source)
    elif isinstance(value, list):
        for i, item in enumerate(value):
            _string_keys(item, f"{where}[{i}]", source)


def grid_from_mapping(data: Any, source: str = "grid") -> Grid:
    """A :class:`Grid` from a parsed YAML mapping; ``ValueError`` naming the field otherwise (a
    key that is not a string included). The algorithms, env ids and configs are checked by
    :func:`pendubot_gym.cli.sweep.check_grid` (they need SB3)."""
    if not isinstance(data, dict):
        raise ValueError(f"{source}: not a mapping of grid fields")
    _string_keys(data, "", source)
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise ValueError(f"{source}: unknown field(s) {', '.join(map(str, unknown))}; the fields are "
                         f"{', '.join(sorted(_KEYS))}")
    study = data.get("study")
    if not isinstance(study, str) or not _NAME.match(study):
        raise ValueError(f"{source}: 'study' must be a name of letters, digits and _.+-, got {study!r}")
    algos = _list(data, "algos", str, source)
    envs = _list(data, "envs", str, source, ["pendubot_gym/PendubotSwingUp-v0"])
    seeds = _list(data, "seeds", int, source)
    if min(seeds) < 0:
        raise ValueError(f"{source}: 'seeds' must be >= 0, got {list(seeds)}")
    train = data.get("train", {"nominal": {}})
    if not isinstance(train, dict) or not train:
        raise ValueError(f"{source}: 'train' must be a non-empty mapping of names to env kwargs")
    for name, kwargs in train.items():
        if not isinstance(name, str) or not _NAME.match(name):
            raise ValueError(f"{source}: train setting name {name!r} must be letters, digits and _.+-")
        if kwargs is not None and not isinstance(kwargs, dict):
            raise ValueError(f"{source}: train.{name} must be a mapping of env kwargs, got {kwargs!r}")
    train = {str(k): dict(v or {}) for k, v in train.items()}
    configs = data.get("configs") or {}
    if not isinstance(configs, dict) or not all(isinstance(v, str) for v in configs.values()):
        raise ValueError(f"{source}: 'configs' must map algorithm names to RL Zoo YAML files")
    extra = sorted(set(configs) - set(algos))
    if extra:
        raise ValueError(f"{source}: 'configs' names {', '.join(extra)}, not in 'algos'")
    total = data.get("total_steps")
    if total is not None and (not isinstance(total, int) or isinstance(total, bool) or total < 1):
        raise ValueError(f"{source}: 'total_steps' must be a positive integer or null, got {total!r}")
    hyper = data.get("hyperparams") or {}
    if not isinstance(hyper, dict):
        raise ValueError(f"{source}: 'hyperparams' must be a mapping, got {hyper!r}")
    targs = data.get("train_args") or []
    if not isinstance(targs, list) or not all(isinstance(a, str) for a in targs):
        raise ValueError(f"{source}: 'train_args' must be a list of strings (train.py options)")
    for forbidden in ("--algo", "--env", "--seed", "--out", "--env-kwargs", "--config", "--hyperparams",
                      "--total-steps"):
        if any(a == forbidden or a.startswith(forbidden + "=") for a in targs):
            raise ValueError(f"{source}: 'train_args' may not give {forbidden} (the grid sets it per cell)")
    evaluation = EvalSet.from_mapping(data.get("evaluation") or {}, f"{source}: evaluation")
    return Grid(study, algos, envs, seeds, train, dict(configs), total, dict(hyper), tuple(targs), evaluation)


def load_grid(path: str | Path) -> Grid:
    """The grid of a YAML file; ``ValueError`` naming the file and the field."""
    try:
        with open(path) as f:
            data = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"grid {path}: {' '.join(str(exc).split())}") from exc
    return grid_from_mapping(data, f"grid {path}")
