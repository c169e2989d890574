"""Files the package reads at run time, installed with it and found by :mod:`importlib.resources`
(so they are there in a wheel install as in a source checkout):

* ``reference.yaml``: the reference policy's gains and settings per design (:mod:`agents.reference`);
* ``models/<name>.yaml``: the shipped model files of real rigs (:mod:`pendubot_gym.dynamics.model_file`),
  loadable by name: ``gym.make(env_id, model="dfki_c1_identified")``;
* ``zoo/<algo>.yml``: the RL Zoo hyperparameter files ``pendubot train`` uses by default
  (:mod:`pendubot_gym.training.zoo`), and ``zoo/ppo_fast.yml``, the PPO recipe tuned for training
  wall time (``--config ppo_fast``); ``python -m rl_zoo3.train -conf`` takes them too.

The functions return real file paths: the package is installed as files (no zip import).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["data_path", "reference_config", "model_file", "model_names", "zoo_config", "zoo_algos"]


def data_path(*parts: str) -> Path:
    """The path of ``parts`` under this package's data folder (it may not exist)."""
    return Path(str(resources.files(__name__).joinpath(*parts)))


def reference_config() -> Path:
    """The reference policy's configuration file."""
    return data_path("reference.yaml")


def model_names() -> list[str]:
    """Names of the shipped model files (``dfki_c1_identified``, ...), sorted."""
    return sorted(p.stem for p in data_path("models").glob("*.yaml"))


def model_file(name: str) -> Path | None:
    """The shipped model file called ``name`` (without ``.yaml``), or ``None``."""
    path = data_path("models", f"{name}.yaml")
    return path if path.is_file() else None


def zoo_algos() -> list[str]:
    """Names of the shipped RL Zoo files (``ppo``, ``ppo_fast``, ``sac``, ``td3``), sorted."""
    return sorted(p.stem for p in data_path("zoo").glob("*.yml"))


def zoo_config(algo: str) -> Path | None:
    """The shipped RL Zoo file of ``algo``, or ``None``."""
    path = data_path("zoo", f"{algo}.yml")
    return path if path.is_file() else None
