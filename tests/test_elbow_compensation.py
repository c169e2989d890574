"""The env option ``elbow_compensation``: the elbow's motor cancels an estimate of its own friction."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import pendubot_gym  # noqa: F401
from pendubot_gym.dynamics.friction import friction_torque
from pendubot_gym.envs.env import PendubotEnv
from pendubot_gym.envs.realism import DEFAULT_COMPENSATION_BOUND, compensation_torque

ID = "pendubot_gym/PendubotSwingUp-v0"
ELBOW = (0.0, 0.0, 0.0, 0.19, 64.0, 1e-3)
KW = dict(params="dfki_c1", torque_limit=6.0, control_dt=0.002, sim_dt=0.002,
          friction={"actuated": None, "unactuated": ELBOW})


def _run(env, actions, seed=0):
    obs, info = env.reset(seed=seed)
    out = [info]
    for a in actions:
        obs, _, _, _, info = env.step(a)
        out.append(info)
    return out


def test_off_by_default_and_false_changes_nothing():
    assert PendubotEnv(**KW).config.elbow_compensation is None
    actions = np.random.default_rng(0).uniform(-1, 1, (200, 1)).astype(np.float32)
    plain = _run(gym.make(ID, **KW), actions)
    off = _run(gym.make(ID, **KW, elbow_compensation=False), actions)
    assert all(np.array_equal(a["state"], b["state"]) for a, b in zip(plain, off, strict=True))
    assert "elbow_compensation" not in plain[-1]


def test_the_motor_applies_its_model_at_the_observed_speed_within_the_bound():
    env = gym.make(ID, **KW, elbow_compensation={"friction": (0, 0, 0, 2.0, 64.0, 0.0), "bound": 0.3})
    obs, info = env.reset(seed=1)
    assert info["elbow_compensation"] == 0.0
    rng = np.random.default_rng(1)
    seen = []
    for _ in range(300):
        dqu = float(obs[5])
        obs, _, _, _, info = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
        expected = min(max(float(friction_torque(dqu, (0, 0, 0, 2.0, 64.0, 0.0))), -0.3), 0.3)
        assert info["elbow_compensation"] == pytest.approx(expected, rel=1e-12, abs=1e-15)
        seen.append(info["elbow_compensation"])
    assert max(np.abs(seen)) == pytest.approx(0.3)  # the bound was reached
    assert DEFAULT_COMPENSATION_BOUND == 0.5
    spec = np.array([0, 0, 0, 2.0, 64.0, 0.0, 0.3])
    assert compensation_torque(10.0, spec) == 0.3 and compensation_torque(-10.0, spec) == -0.3


def test_cancelling_the_true_friction_removes_the_elbows_losses():
    """A free swing (no shoulder torque) from link 2 raised: the energy the elbow's friction takes."""
    start = {"state": [-np.pi / 2, 1.5, 0.0, 0.0]}
    zero = np.zeros((1500, 1), dtype=np.float32)

    def loss(**extra):
        env = gym.make(ID, **KW, **extra, max_episode_steps=2000)
        env.reset(seed=0, options=start)
        total = 0.0
        for a in zero:
            _, _, _, _, info = env.step(a)
            dqu = info["state"][3]
            total += float(friction_torque(dqu, ELBOW) * dqu) * 0.002
            total -= info.get("elbow_compensation", 0.0) * dqu * 0.002
        return total

    bare, cancelled = loss(), loss(elbow_compensation={"friction": "episode"})
    assert bare > 0.5  # J lost at the elbow
    assert abs(cancelled) < 0.1 * bare


def test_batched_env_matches_the_single_env_bit_for_bit():
    kw = {**KW, "randomize": {"friction": {"unactuated": (0.5, 2.0)}}}
    for comp in (True, {"friction": "episode", "bound": 0.2}):
        single = gym.make(ID, **kw, elbow_compensation=comp)
        venv = gym.make_vec(ID, num_envs=3, vectorization_mode="vector_entry_point", **kw, elbow_compensation=comp)
        _, info = single.reset(seed=11)
        _, vinfo = venv.reset(seed=10)
        assert np.array_equal(vinfo["elbow_compensation"], np.zeros(3))
        rng = np.random.default_rng(2)
        for _ in range(250):
            a = rng.uniform(-1, 1, (3, 1)).astype(np.float32)
            _, _, _, _, info = single.step(a[1])
            _, _, _, _, vinfo = venv.step(a)
            assert np.array_equal(info["state"], vinfo["state"][1])
            assert info["elbow_compensation"] == vinfo["elbow_compensation"][1]
        assert np.any(vinfo["elbow_compensation"] != 0.0)


@pytest.mark.parametrize("spec, needle", [
    ("yes", "elbow_compensation"), ({"bound": -1.0}, "elbow_compensation.bound"),
    ({"friction": (0, 0, 0, -1, 64, 0)}, "elbow_compensation.friction"),
    ({"friction": "true"}, "elbow_compensation.friction"), ({"gain": 1.0}, "elbow_compensation key"),
])
def test_bad_specs_are_refused_naming_the_field(spec, needle):
    with pytest.raises(ValueError, match=needle):
        PendubotEnv(**KW, elbow_compensation=spec)
    with pytest.raises(ValueError, match=needle):
        gym.make_vec(ID, num_envs=2, vectorization_mode="vector_entry_point", **KW, elbow_compensation=spec)
