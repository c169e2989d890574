"""Property-based fuzz of the SB3 adapter (:func:`pendubot_gym.envs.sb3.make_sb3_vec_env`), tried
as a hostile user would, with the env fuzz's mixtures (``tests/test_fuzz.py``) and its profile.

Env id, number of sub-envs, seed, info keys, reward weights (up to 1.7e308) and the env's other
arguments are drawn from valid values, extremes and junk. Whatever is drawn, the adapter either
refuses it at construction with a ``ValueError`` naming the field, or it runs: every
observation and every float32 reward it returns, the episode returns ``VecMonitor`` sums and the
rewards ``VecNormalize`` scales are finite. The adapter refuses exactly what the batched env
refuses, plus the weights whose float32 rewards could overflow.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from hypothesis import event, given
from hypothesis import strategies as st
from stable_baselines3.common.vec_env import VecNormalize
from test_fuzz import FUZZ, KWARGS, any_float, junk, mostly, number

from pendubot_gym.envs.sb3 import FLOAT32_REWARD_MAX, STEP_INFO_KEYS, make_sb3_vec_env
from pendubot_gym.envs.task import REWARD_KEYS

IDS = ["pendubot_gym/PendubotSwingUp-v0", "pendubot_gym/PendubotBalance-v0",
       "pendubot_gym/PendubotSwingUpRandomized-v0"]

#: Reward weights up to float64's largest: the ones whose rewards overflow float32 must be refused.
weight = st.one_of(number(1e-3, 1e3), st.sampled_from([1e30, 3.4e32, 1e36, 3.4e38, 1e39, 1e300, 1.7e308, -1e300]),
                   st.floats(1e20, 1.7e308))
reward_weights = mostly(st.dictionaries(st.sampled_from(list(REWARD_KEYS)), weight, max_size=4),
                        st.one_of(junk, st.just({"speed": 1.0})), k=6)
info_keys = mostly(st.lists(st.sampled_from(STEP_INFO_KEYS), max_size=3, unique=True).map(tuple),
                   st.one_of(junk, st.just(("nope",)), st.just("state")), k=6)
n_envs = mostly(st.integers(1, 3), st.one_of(st.integers(-2, 0), st.just(10**7), junk, any_float), k=8)
seed = mostly(st.one_of(st.integers(0, 2**31), st.none()), st.one_of(st.integers(-3, -1), junk, any_float), k=8)
max_steps = mostly(st.integers(1, 6), st.one_of(st.integers(-1, 0), junk), k=8)
#: a few of the env fuzz's arguments besides (its reward_weights replaced by the wider ones above)
others = st.lists(st.sampled_from(sorted(set(KWARGS) - {"reward_weights"})), max_size=3, unique=True).flatmap(
    lambda keys: st.fixed_dictionaries({k: KWARGS[k] for k in keys}))


def _build(env_id, n, s, keys, steps, weights, kwargs):
    """The adapter, or ``None`` after a ValueError naming one of the fields given."""
    given_kwargs = dict(kwargs, max_episode_steps=steps)
    if weights is not None:
        given_kwargs["reward_weights"] = weights
    names = ["n_envs", "num_envs", "seed", "info_keys", *given_kwargs]
    try:
        return make_sb3_vec_env(env_id, n_envs=n, seed=s, info_keys=keys, **given_kwargs)
    except ValueError as exc:
        assert any(name in str(exc) for name in names), f"{exc!r} names none of {names}"
        return None


def _batched_accepts(env_id, n, weights, steps, kwargs) -> bool:
    kw = dict(kwargs, max_episode_steps=steps)
    if weights is not None:
        kw["reward_weights"] = weights
    try:
        gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kw)
    except (ValueError, TypeError):
        return False
    return True


def _float32_safe(weights, kwargs, steps) -> bool:
    """Whether the weights' reward bound (as the env computes it) fits float32 over an episode."""
    w = {"height": 1.0, "velocity": 0.0, "torque": 0.0, "upright": 0.0, "diverged": 0.0, "fallen": 0.0}
    w.update(weights or {})
    v = kwargs.get("max_velocity", 200.0)
    with np.errstate(over="ignore"):
        bound = sum(abs(w[k]) * (2 * v * v if k == "velocity" else 1.0) for k in REWARD_KEYS)
    return bound <= FLOAT32_REWARD_MAX / min(steps or 1, 10**9)  # the adapter's episode bound


@FUZZ
@given(env_id=st.sampled_from(IDS), n=n_envs, s=seed, keys=info_keys, steps=max_steps, weights=reward_weights,
       kwargs=others, n_steps=st.integers(1, 10))
def test_sb3_adapter_refuses_with_the_field_named_or_gives_finite_float32_rewards(
        env_id, n, s, keys, steps, weights, kwargs, n_steps):
    vec = _build(env_id, n, s, keys, steps, weights, kwargs)
    event("built" if vec is not None else "refused")
    if vec is None:
        return
    # accepted: the batched env accepts it too, and its rewards fit float32 over an episode
    assert _batched_accepts(env_id, n, weights, steps, kwargs)
    assert _float32_safe(weights, kwargs, steps), f"weights {weights} accepted though float32 overflows"
    norm = VecNormalize(vec, gamma=0.99)
    obs = norm.reset()
    assert np.all(np.isfinite(obs))
    rng = np.random.default_rng(0)
    low, high = vec.action_space.low, vec.action_space.high
    for _ in range(n_steps):
        actions = rng.uniform(low, high, (vec.num_envs, *vec.action_space.shape)).astype(np.float32)
        obs, reward, done, infos = norm.step(actions)
        raw = norm.get_original_reward()
        assert raw.dtype == np.float32 and np.all(np.isfinite(raw)), raw
        assert np.all(np.isfinite(reward)) and np.all(np.isfinite(obs)), (reward, obs)
        assert done.dtype == np.bool_ and len(infos) == vec.num_envs
        for info in infos:
            if "episode" in info:
                event("episode ended")
                assert math.isfinite(info["episode"]["r"]), info
            for key in keys:
                assert key in info, (key, info)
    event("stepped")
    norm.close()


def test_huge_reward_weights_are_refused_naming_the_weight():
    """Each weight alone at a size the env accepts (float64 rewards) but whose float32 reward
    overflows: refused by the adapter, the weight named; 1e20 is accepted."""
    for key in REWARD_KEYS:
        gym.make_vec("pendubot_gym/PendubotSwingUp-v0", num_envs=2, reward_weights={key: 1e36})
        make_sb3_vec_env("pendubot_gym/PendubotSwingUp-v0", n_envs=2, reward_weights={key: 1e20})
        try:
            make_sb3_vec_env("pendubot_gym/PendubotSwingUp-v0", n_envs=2, reward_weights={key: 1e36})
        except ValueError as exc:
            assert f"reward_weights.{key}" in str(exc) and "float32" in str(exc), exc
        else:
            raise AssertionError(f"reward_weights.{key} = 1e36 accepted")
