"""Shared test setup: headless SDL so render checks run without a display; the checkout under test
first on every subprocess's path; shared fixtures."""

import os
from pathlib import Path

import pytest

# `python scripts/x.py` and `python -m ...` in a subprocess import this checkout's package (not
# another install of it), as `python -m pytest` from the checkout does in this process.
_ROOT = str(Path(__file__).resolve().parents[1])
os.environ["PYTHONPATH"] = os.pathsep.join([_ROOT, *filter(None, [os.environ.get("PYTHONPATH")])])
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")


class _NoFriction:
    """A config whose friction, randomisation and episode draw must not be touched (neither
    under their own names nor in the plant's group of settings)."""

    def __init__(self, config, where="env.config", forbidden=(
            "friction", "randomization", "sample_episode", "friction_observation")):
        self._config = config
        self._where = where
        self._forbidden = forbidden

    def __getattr__(self, name):
        if name in self._forbidden:
            raise AssertionError(f"the policy read {self._where}.{name}")
        if name == "plant":
            return _NoFriction(self._config.plant, "env.config.plant", ("friction", "model"))
        return getattr(self._config, name)


class _NominalOnlyEnv:
    """An env stand-in that fails on anything but its config's nominal fields."""

    def __init__(self, env):
        self.unwrapped = self
        self.config = _NoFriction(env.unwrapped.config)

    def __getattr__(self, name):
        raise AssertionError(f"the policy read env.{name}")


@pytest.fixture
def nominal_only():
    """Wraps an env so that a controller built from it may read only the nominal model's fields."""
    return _NominalOnlyEnv
