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
    """A config whose friction, randomisation and episode draw must not be touched."""

    def __init__(self, config):
        self._config = config

    def __getattr__(self, name):
        if name in ("friction", "randomization", "sample_episode", "friction_observation"):
            raise AssertionError(f"the policy read env.config.{name}")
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
