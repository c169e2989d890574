"""A saved Stable-Baselines3 model (plus its ``VecNormalize`` statistics) as a project policy.

A model folder, as written by ``scripts/train.py`` (or by hand), holds ``model.zip``, optionally
``vecnormalize.pkl`` and ``record.json`` (whose ``algo`` names the algorithm; without it the
algorithm is read from the zip's ``data``). :class:`SB3ModelPolicy` normalises the observation with
the frozen statistics (no env needed) and calls the model's deterministic ``predict``::

    policy = SB3ModelPolicy.load("models/ppo_PendubotBalanceRandomized-v0")
    action, _ = policy.predict(obs)          # obs (6,) -> (1,), or (N, 6) -> (N, 1)

Loading needs only SB3 and torch. A model zip pickles some training-only objects (the learning-rate
and clip-range schedules); one saved by another tool may pickle them from a package that is not
installed (the RL Zoo's ``rl_zoo3.utils.SimpleLinearSchedule``): those entries are replaced by a
constant schedule, with a warning, since acting never calls them. :func:`pickled_globals` lists what
a pickle refers to without importing anything. A missing, truncated or otherwise unreadable file
raises :class:`ModelLoadError` (a ``ValueError``) naming the file.
"""

from __future__ import annotations

import base64
import importlib.util
import json
import pickle
import pickletools
import warnings
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from agents.policy import Policy, as_batch

__all__ = ["ModelLoadError", "SB3ModelPolicy", "load_sb3_model", "model_algo", "model_globals", "pickled_globals"]

_ALGOS = ("ppo", "sac", "td3", "a2c", "ddpg", "tqc")
#: Entries of a model zip's ``data`` that only training reads (acting never calls them).
TRAINING_ONLY = ("learning_rate", "lr_schedule", "clip_range", "clip_range_vf", "exploration_schedule")
_STRING_OPS = {"SHORT_BINUNICODE", "BINUNICODE", "BINUNICODE8", "UNICODE", "SHORT_BINSTRING", "BINSTRING", "STRING"}


class ModelLoadError(ValueError):
    """A model folder's file is missing a part, truncated, or needs a module that is not installed."""


def pickled_globals(data: bytes) -> set[str]:
    """``"module.name"`` of every class or function the pickle ``data`` refers to, read with
    :mod:`pickletools` (nothing is imported or executed)."""
    found: set[str] = set()
    memo: dict[int, Any] = {}
    pushed: list[Any] = []  # values pushed by each opcode; only the strings matter
    for op, arg, _ in pickletools.genops(data):
        name = op.name
        if name in _STRING_OPS:
            pushed.append(arg)
        elif name == "MEMOIZE":
            memo[len(memo)] = pushed[-1] if pushed else None
        elif name in ("PUT", "BINPUT", "LONG_BINPUT"):
            memo[arg] = pushed[-1] if pushed else None
        elif name in ("GET", "BINGET", "LONG_BINGET"):
            pushed.append(memo.get(arg))
        elif name in ("GLOBAL", "INST"):
            found.add(str(arg).replace(" ", "."))
        elif name == "STACK_GLOBAL":
            found.add(f"{pushed[-2]}.{pushed[-1]}")
            pushed.append(None)
        else:
            pushed.append(None)
    return found


def _zip_data(zip_path: Path) -> dict[str, Any]:
    try:
        with zipfile.ZipFile(zip_path) as zf:
            return json.loads(zf.read("data"))
    except (OSError, KeyError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise ModelLoadError(f"{zip_path}: not a readable SB3 model zip ({_one_line(exc)})") from exc


def model_globals(zip_path: str | Path) -> dict[str, set[str]]:
    """Per pickled entry of a model zip's ``data``, the globals its pickle refers to."""
    out = {}
    for key, item in _zip_data(Path(zip_path)).items():
        if isinstance(item, dict) and ":serialized:" in item:
            out[key] = pickled_globals(base64.b64decode(item[":serialized:"]))
    return out


def _importable(top: str) -> bool:
    try:
        return importlib.util.find_spec(top) is not None
    except (ImportError, ValueError):  # a finder refusing it counts as absent
        return False


def _missing_modules(names: set[str]) -> set[str]:
    """The top-level packages among ``names`` that cannot be imported here."""
    return {top for top in {n.split(".")[0] for n in names} if not _importable(top)}


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def model_algo(path: str | Path) -> str:
    """The algorithm of a model folder or zip: ``record.json``'s ``algo``, else the zip's policy class."""
    path = Path(path)
    folder = path if path.is_dir() else path.parent
    record = folder / "record.json"
    if record.exists():
        try:
            algo = json.loads(record.read_text()).get("algo")
        except (OSError, ValueError, AttributeError) as exc:
            raise ModelLoadError(f"{record}: not a readable record ({_one_line(exc)})") from exc
        if algo:
            return str(algo).lower()
    zip_path = path / "model.zip" if path.is_dir() else path
    data = _zip_data(zip_path)
    module = data.get("policy_class", {}).get("__module__", "")
    for algo in _ALGOS:
        if f".{algo}." in f"{module}.":
            return algo
    if module.endswith("common.policies"):  # the on-policy algorithms share ActorCriticPolicy
        return "ppo" if "clip_range" in data else "a2c"
    raise ModelLoadError(f"cannot tell the algorithm of {zip_path}; add record.json with an 'algo' key")


def _algo_class(algo: str):
    if algo not in _ALGOS:
        raise ModelLoadError(f"unknown algorithm {algo!r} (known: {', '.join(_ALGOS)})")
    if algo == "tqc":
        if not _importable("sb3_contrib"):
            raise ModelLoadError("a TQC model needs sb3_contrib: pip install -e '.[rl,zoo]' -c constraints.txt")
        from sb3_contrib import TQC

        return TQC
    import stable_baselines3 as sb3

    return getattr(sb3, algo.upper())


def _custom_objects(zip_path: Path) -> dict[str, Any]:
    """Replacements for the training-only entries whose pickles need a package that is not
    installed; any other such entry is an error naming the package."""
    from stable_baselines3.common.utils import ConstantSchedule

    custom: dict[str, Any] = {}
    absent: set[str] = set()
    for key, names in model_globals(zip_path).items():
        missing = _missing_modules(names)
        if not missing:
            continue
        if key not in TRAINING_ONLY:
            raise ModelLoadError(f"{zip_path}: its {key!r} needs {', '.join(sorted(missing))}, which is not installed")
        custom[key] = ConstantSchedule(0.0)
        absent |= missing
    if custom:
        warnings.warn(f"{zip_path}: {', '.join(sorted(custom))} pickled from {', '.join(sorted(absent))} (not "
                      "installed), replaced by a constant schedule: acting does not use them, training would",
                      stacklevel=3)
    return custom


def load_sb3_model(path: str | Path, file: str = "model.zip"):
    """``(model, vecnormalize_or_None)`` from a model folder (``file``: ``model.zip`` or ``best_model.zip``).

    Raises ``FileNotFoundError`` without the zip, :class:`ModelLoadError` when a file cannot be read."""
    path = Path(path)
    zip_path = path / file if path.is_dir() else path
    if not zip_path.is_file():
        raise FileNotFoundError(f"no SB3 model at {zip_path}")
    folder = zip_path.parent
    algo = model_algo(folder if (folder / "record.json").exists() else zip_path)
    cls = _algo_class(algo)
    custom = _custom_objects(zip_path)
    try:
        model = cls.load(zip_path, device="cpu", custom_objects=custom or None)
    except Exception as exc:  # noqa: BLE001  (any failure of a user's file: name the file)
        raise ModelLoadError(f"{zip_path}: not a loadable {algo.upper()} model ({_one_line(exc)})") from exc
    stats_name = "best_vecnormalize.pkl" if zip_path.name.startswith("best") else "vecnormalize.pkl"
    stats_path = folder / stats_name
    if not stats_path.exists() and stats_name != "vecnormalize.pkl":
        stats_path = folder / "vecnormalize.pkl"
    vecnorm = None
    if stats_path.exists():
        try:
            with open(stats_path, "rb") as f:
                vecnorm = pickle.load(f)
        except Exception as exc:  # noqa: BLE001  (a truncated or foreign pickle: name the file)
            raise ModelLoadError(f"{stats_path}: not a readable VecNormalize pickle ({_one_line(exc)})") from exc
        if not hasattr(vecnorm, "normalize_obs"):
            raise ModelLoadError(f"{stats_path}: holds a {type(vecnorm).__name__}, not VecNormalize statistics")
        vecnorm.training = False
        vecnorm.norm_reward = False
    return model, vecnorm


class SB3ModelPolicy(Policy):
    """A trained SB3 model with frozen observation normalisation, behind the project's interface.

    Stateless (MLP policies): ``state`` is passed through to the model and ``episode_start`` is
    forwarded, so recurrent models from ``sb3_contrib`` work too.
    """

    def __init__(self, model: Any, vecnormalize: Any = None, name: str = "sb3") -> None:
        self.model = model
        self.vecnormalize = vecnormalize
        self.name = name
        self.obs_dim = int(np.prod(model.observation_space.shape))

    @classmethod
    def load(cls, path: str | Path, file: str = "model.zip") -> SB3ModelPolicy:
        model, vecnorm = load_sb3_model(path, file)
        return cls(model, vecnorm, name=Path(path).name)

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        """The observation as the model saw it in training (``VecNormalize``'s frozen statistics)."""
        if self.vecnormalize is None or not getattr(self.vecnormalize, "norm_obs", True):
            return obs.astype(np.float32)
        return self.vecnormalize.normalize_obs(obs.astype(np.float32)).astype(np.float32)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        batch, single = as_batch(obs, min_dim=self.obs_dim)
        batch = batch[:, : self.obs_dim]
        action, state = self.model.predict(
            self.normalize(batch), state=state, episode_start=episode_start, deterministic=deterministic
        )
        action = np.clip(np.asarray(action, dtype=np.float32).reshape(batch.shape[0], -1), -1.0, 1.0)
        return (action[0] if single else action), state
