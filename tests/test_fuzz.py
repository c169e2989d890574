"""Property-based fuzz of the envs, tried as a hostile user would.

Constructor arguments, reset options, seeds and actions are drawn from mixtures of valid values,
extreme numbers (0, tiny, huge, NaN, inf) and wrong types. Whatever is drawn, the env either
refuses it with a ``ValueError`` whose message names the field (one of the arguments or options
given, or the action), or it runs and every observation, reward and state it returns is finite,
with the observation inside the observation space. The batched env is held to the same, and its
sub-env 0 to the single env's numbers. Derandomised, so that CI runs the same cases every time.
"""

from __future__ import annotations

import math
import os

import gymnasium as gym
import numpy as np
from hypothesis import HealthCheck, event, find, given, settings
from hypothesis import strategies as st

import pendubot_gym  # noqa: F401  (registers the ids)
from pendubot_gym import PendubotEnv, PendubotVectorEnv

#: ``PENDUBOT_FUZZ_EXAMPLES=5000 python -m pytest tests/test_fuzz.py`` explores further, with random
#: cases (CI runs the fixed 250 per property, about ten seconds each).
_EXPLORE = os.environ.get("PENDUBOT_FUZZ_EXAMPLES")
#: longest a generated case may take when exploring (ms)
DEADLINE = 2000
FUZZ = settings(
    # exploring, a case over 2 s fails (DEADLINE: a call of the library must answer within it); CI's
    # fixed cases are not timed (its machines' load varies, and the first case loads the simulator)
    max_examples=int(_EXPLORE) if _EXPLORE else 250, deadline=DEADLINE if _EXPLORE else None,
    derandomize=not _EXPLORE, database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

# -- values ------------------------------------------------------------------------------------

EXTREMES = [0.0, -0.0, 5e-324, 1e-300, 1e-9, 1e-3, 0.5, 1.0, 2.0, 1e3, 1e9, 1e300, 1.7e308, -1.0, -1e300,
            math.nan, math.inf, -math.inf]
JUNK = [None, "x", "0.5", "none", True, False, [1, 2], {"a": 1}, 1 + 1j, (), [[1], [2, 3]], b"1", 10**400]

junk = st.sampled_from(JUNK)
any_float = st.one_of(st.sampled_from(EXTREMES), st.floats(allow_nan=True, allow_infinity=True))
hostile = st.one_of(junk, any_float)


def mostly(valid: st.SearchStrategy, bad: st.SearchStrategy = hostile, k: int = 8) -> st.SearchStrategy:
    """``valid`` about ``k`` times in ``k + 1``, else ``bad``: most drawn envs are built and stepped."""
    return st.sampled_from([True] * k + [False]).flatmap(lambda good: valid if good else bad)


def sensible(lo: float, hi: float) -> st.SearchStrategy:
    """A number in [lo, hi], log-spread when lo > 0."""
    return st.floats(math.log(lo), math.log(hi)).map(math.exp) if lo > 0 else st.floats(lo, hi)


def number(lo: float, hi: float) -> st.SearchStrategy:
    """A number in [lo, hi], or now and then an extreme value or junk."""
    return mostly(sensible(lo, hi), st.one_of(any_float, st.integers(-3, 10**6), junk))


def vector(n: int, lo: float, hi: float) -> st.SearchStrategy:
    return mostly(st.lists(sensible(lo, hi), min_size=n, max_size=n),
                  st.one_of(st.lists(number(lo, hi), max_size=n + 2), junk), k=4)


def pair(lo: float, hi: float) -> st.SearchStrategy:
    ordered = st.tuples(sensible(lo, hi), sensible(lo, hi)).map(lambda t: tuple(sorted(t)))
    return mostly(ordered, st.one_of(vector(2, lo, hi), junk), k=3)


PARAM_FIELDS = ("m1", "m2", "l1", "lc1", "lc2", "I1", "I2", "g", "l2")
coefficients = mostly(
    st.one_of(st.tuples(number(1e-3, 0.1), number(10, 400), number(1, 40), number(1e-3, 0.1), number(10, 400),
                        number(1e-4, 0.05)).map(list), st.none()),
    st.one_of(vector(6, 0.0, 1.0), junk), k=3,
)
friction = mostly(
    st.one_of(st.sampled_from([None, "none", "default"]),
              st.fixed_dictionaries({}, optional={"actuated": coefficients, "unactuated": coefficients})),
    st.one_of(junk, st.just({"elbow": None})), k=3,
)
params = mostly(
    st.one_of(st.sampled_from(["eom2015", "dfki_c1"]),
              st.fixed_dictionaries({"preset": st.sampled_from(["eom2015", "dfki_c1"])},
                                    optional={k: number(1e-4, 2) for k in PARAM_FIELDS})),
    st.one_of(junk, st.just("nope"), st.just({"m1": 1.0})), k=3,
)
randomize = mostly(
    st.one_of(
        st.booleans(),
        st.fixed_dictionaries({}, optional={
            "friction": st.fixed_dictionaries({}, optional={
                "actuated": st.one_of(pair(0.1, 10), st.fixed_dictionaries(
                    {}, optional={"scale": pair(0.1, 10), "g3": pair(1, 100), "g6": pair(0, 0.1)})),
                "unactuated": st.one_of(pair(0.1, 10), st.fixed_dictionaries({}, optional={"g6": pair(0, 1e-3)})),
            }),
            "params": st.fixed_dictionaries({}, optional={k: pair(0.3, 3) for k in PARAM_FIELDS}),
            "distribution": mostly(st.sampled_from(["uniform", "log-uniform"]), st.just("gauss")),
        })),
    st.one_of(junk, st.just({"params": [1, 2]}), st.just({"weather": 1})), k=3,
)
pulse = mostly(st.one_of(st.tuples(number(0, 0.1), number(1e-3, 0.1), number(-5, 5), number(-5, 5)),
                         st.fixed_dictionaries({"t_start": number(0, 0.1), "duration": number(1e-3, 1)},
                                               optional={"tau_a": number(-5, 5), "tau_u": number(-1, 1)})),
               junk)
pulses = mostly(st.one_of(st.none(), st.lists(pulse, max_size=3)), junk, k=3)
flag = mostly(st.booleans(), st.one_of(junk, st.integers(0, 1)))

#: Constructor arguments: each is left out or drawn from its mixture.
KWARGS = {
    "task": mostly(st.sampled_from(["swing_up", "balance"]), st.one_of(junk, st.just("juggle"))),
    "params": params,
    "friction": friction,
    "torque_limit": number(0.1, 20),
    "control_dt": number(1e-3, 0.05),
    "sim_dt": number(1e-4, 0.01),
    "randomize": randomize,
    "reward_weights": mostly(st.dictionaries(st.sampled_from(
        ["height", "velocity", "torque", "upright", "diverged", "fallen"]), number(1e-3, 1e3), max_size=3),
        st.one_of(junk, st.just({"speed": 1.0}))),
    "initial_state": vector(4, -4, 4),
    "init_noise": st.one_of(vector(4, 0, 3), number(0, 1)),
    "upright_region": vector(4, 0, 3),
    "fall_limits": vector(2, 0, 3),
    "terminate_on_fall": st.one_of(flag, st.none()),
    "max_velocity": number(1, 1e4),
    "observe_friction": flag,
    "measurement_noise": st.one_of(pair(0, 0.1), junk),
    "velocity_filter": st.one_of(flag, st.fixed_dictionaries({}, optional={"wc": number(1, 1e3),
                                                                            "zeta": number(0.1, 10)})),
    "torque_noise": number(0, 1),
    "torque_response": st.one_of(st.none(), number(0.01, 1.99)),
    "delay": mostly(st.integers(0, 5), st.one_of(st.integers(-2, 2000), junk, any_float)),
    "torque_pulses": pulses,
}
#: A few arguments at a time, so that most draws build an env (each argument is now and then bad).
kwargs_strategy = st.lists(st.sampled_from(sorted(KWARGS)), max_size=6, unique=True).flatmap(
    lambda keys: st.fixed_dictionaries({k: KWARGS[k] for k in keys}))

options_strategy = mostly(
    st.one_of(st.none(), st.fixed_dictionaries({}, optional={
        "state": vector(4, -4, 4),
        "friction": friction,
        "params": params,
        "torque_pulses": pulses,
    })),
    st.one_of(junk, st.just({"teleport": True})), k=3,
)
seed_strategy = mostly(st.one_of(st.integers(0, 2**40), st.none()), st.one_of(st.integers(-5, -1), junk, any_float))
action_value = mostly(st.floats(-1.5, 1.5), st.one_of(any_float, st.integers(-3, 3)))
action_strategy = mostly(
    st.lists(action_value, min_size=1, max_size=1).map(lambda v: np.array(v, dtype=np.float64)),
    st.one_of(
        st.lists(action_value, min_size=0, max_size=3),
        junk,
        st.sampled_from([np.array([True]), np.array(["0.1"]), np.array([0.1 + 0j]), np.array([0.1], dtype=object),
                         np.zeros((1, 1)), np.float32(0.2)]),
    ), k=4,
)


# -- the properties ------------------------------------------------------------------------------


def _named(exc: ValueError, names) -> bool:
    message = str(exc)
    return any(name in message for name in names)


def _construct(make, kwargs):
    """The env, or ``None`` after a ValueError that names one of ``kwargs``."""
    try:
        return make(**kwargs)
    except ValueError as exc:
        assert _named(exc, kwargs), f"{exc!r} names none of {sorted(kwargs)}"
        return None


def _reset(env, seed, options):
    """The first observation and info, or ``None`` after a ValueError naming the seed or options."""
    try:
        return env.reset(seed=seed, options=options)
    except ValueError as exc:
        names = ["seed", "options", *(options if isinstance(options, dict) else ())]
        assert _named(exc, names), f"{exc!r} names neither the seed nor the options {options!r}"
        return None


def _assert_finite(env, obs, reward, state):
    assert np.all(np.isfinite(obs)), obs
    assert np.all(np.isfinite(reward)), reward
    assert np.all(np.isfinite(state)), state
    space = env.observation_space
    assert obs.shape == space.shape and np.all(obs >= space.low) and np.all(obs <= space.high), obs


@FUZZ
@given(kwargs=kwargs_strategy, seed=seed_strategy, options=options_strategy,
       actions=st.lists(action_strategy, min_size=1, max_size=8))
def test_single_env_refuses_with_the_field_named_or_stays_finite(kwargs, seed, options, actions):
    env = _construct(PendubotEnv, kwargs)
    event("built" if env is not None else "refused")
    if env is None:
        return
    assert np.all(np.isfinite(env.observation_space.low)) and np.all(np.isfinite(env.observation_space.high))
    out = _reset(env, seed, options)
    if out is None:
        out = env.reset(seed=0)  # a refused reset leaves the env usable
    obs, info = out
    _assert_finite(env, obs, 0.0, info["state"])
    for action in actions:
        try:
            obs, reward, terminated, truncated, info = env.step(action)
        except ValueError as exc:
            assert _named(exc, ["action"]), f"{exc!r} does not name the action {action!r}"
            continue
        _assert_finite(env, obs, reward, info["state"])
        event("stepped")
        if info["diverged"]:
            event("diverged")
        assert isinstance(reward, float) and isinstance(terminated, bool)
        assert info["diverged"] == ("divergence" in info)
        if terminated:
            break


batched_action = st.one_of(
    st.just("valid"), st.just("valid"), st.just("nan_row"), st.just("wrong_shape"), st.just("bool"),
    st.just("complex"), st.just("list_of_str"),
)


def _batched_actions(kind, n, rng):
    a = rng.uniform(-1.5, 1.5, (n, 1)).astype(np.float32)
    if kind == "nan_row":
        a[rng.integers(n)] = np.nan
    elif kind == "wrong_shape":
        a = a[:, 0]
    elif kind == "bool":
        a = a > 0
    elif kind == "complex":
        a = a + 0j
    elif kind == "list_of_str":
        a = [["0.1"]] * n
    return a


@FUZZ
@given(kwargs=kwargs_strategy, n=st.integers(1, 4), seed=st.one_of(st.integers(0, 2**40), seed_strategy),
       options=options_strategy, kinds=st.lists(batched_action, min_size=1, max_size=8))
def test_batched_env_refuses_with_the_field_named_or_stays_finite_and_matches_the_single_env(
        kwargs, n, seed, options, kinds):
    venv = _construct(lambda **kw: PendubotVectorEnv(num_envs=n, max_episode_steps=5, **kw), kwargs)
    single = _construct(PendubotEnv, kwargs)
    assert (venv is None) == (single is None), "the batched and the single env disagree on the arguments"
    if venv is None:
        return
    out = _reset(venv, seed, options)
    plain_seed = isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0
    if out is None:
        seed, options, plain_seed = 0, None, True
        out = venv.reset(seed=0)
    obs, infos = out
    _assert_finite(venv, obs, 0.0, infos["state"])
    twin = plain_seed and single is not None
    if twin:
        obs1, _ = single.reset(seed=seed, options=options)
        np.testing.assert_array_equal(obs1, obs[0])
    rng = np.random.default_rng(0)
    for kind in kinds:
        actions = _batched_actions(kind, n, rng)
        try:
            obs, reward, terminated, truncated, infos = venv.step(actions)
        except ValueError as exc:
            assert kind != "valid", f"valid actions refused: {exc!r}"
            assert _named(exc, ["actions"]), f"{exc!r} does not name the actions"
            continue
        assert kind == "valid", f"{kind} actions accepted"
        _assert_finite(venv, obs, reward, infos["state"])
        if twin:
            event("compared with the single env")
            o1, r1, te1, tr1, i1 = single.step(actions[0])
            np.testing.assert_allclose(i1["state"], infos["state"][0], rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(o1, obs[0], rtol=1e-6, atol=1e-6)
            twin = not (te1 or terminated[0] or truncated[0])  # the vector env restarts on the next step


def test_the_fuzz_reaches_working_envs_with_many_arguments_and_refusals():
    """The strategies are neither all refused nor all accepted (else the properties say little)."""
    quick = settings(derandomize=True, database=None, max_examples=2000, deadline=None)
    many = find(kwargs_strategy, lambda kw: len(kw) >= 5 and _construct(PendubotEnv, kw) is not None, settings=quick)
    assert len(many) >= 5
    refused = find(kwargs_strategy, lambda kw: _construct(PendubotEnv, kw) is None, settings=quick)
    assert refused


def test_gym_make_errors_name_the_field_too():
    """Through ``gym.make`` and ``gym.make_vec`` (Gymnasium's wrappers pass our errors on)."""
    for kwargs in ({"torque_noise": None}, {"reward_weights": [1]}, {"randomize": {"params": {"l1": (0.5, 1.5)}}}):
        name = next(iter(kwargs))
        for make in (lambda kw: gym.make("pendubot_gym/PendubotSwingUp-v0", **kw),
                     lambda kw: gym.make_vec("pendubot_gym/PendubotSwingUp-v0", num_envs=2, **kw)):
            try:
                make(kwargs)
            except ValueError as exc:
                assert name in str(exc)
            else:
                raise AssertionError(f"{kwargs} accepted")
