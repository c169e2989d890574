"""Bad input is refused at construction
or reset with a ValueError naming its field, and nothing non-finite reaches a user."""

from __future__ import annotations

import re

import gymnasium as gym
import numpy as np
import pytest

import pendubot_gym  # noqa: F401  (registers the ids)
from pendubot_gym import PendubotEnv
from pendubot_gym.dynamics.params import PRESETS, mass_matrix_condition, plant_problem

MAX_VELOCITY_LIMIT = float(np.finfo(np.float32).max)

S = "pendubot_gym/PendubotSwingUp-v0"
ZERO = np.zeros(1, dtype=np.float32)


def _raises(needle: str):
    return pytest.raises(ValueError, match=needle.replace("[", r"\[").replace("]", r"\]").replace(".", r"\."))


# -- item 1: non-finite values escape --------------------------------------------------------


def test_reset_state_faster_than_max_velocity_is_refused_naming_the_option():
    env = gym.make(S)
    env.reset(seed=0)  # (Gymnasium's env checker breaks on a step after a failed first reset)
    with _raises("options['state']"):
        env.reset(seed=0, options={"state": [0, 0, 1e300, 0]})
    with _raises("options['state']"):
        env.reset(seed=0, options={"state": [0, 0, 0, -200.5]})
    # at the limit is fine, and the reward stays finite even when that first step diverges
    env.reset(seed=0, options={"state": [0, 0, 200.0, 0]})
    _, reward, terminated, _, info = env.step(ZERO)
    assert np.isfinite(reward)


def test_start_noise_beyond_max_velocity_is_refused():
    with _raises("init_noise"):
        PendubotEnv(init_noise=(0.0, 0.0, 300.0, 0.0))
    with _raises("initial_state"):
        PendubotEnv(initial_state=(0.0, 0.0, 10.0, 0.0), max_velocity=10.02)


def test_reward_weights_that_could_overflow_are_refused_and_large_finite_ones_stay_finite():
    with _raises("reward_weights.velocity"):
        PendubotEnv(reward_weights={"velocity": 1e308})
    with _raises("reward_weights.height"):
        PendubotEnv(reward_weights={"height": 1e308, "upright": 1e308})
    # the bound is the worst case: a diverging episode at the velocity limit stays finite
    env = PendubotEnv(friction="none", max_velocity=30.0, reward_weights={"velocity": 1e290, "diverged": 1e290})
    env.reset(seed=0)
    for _ in range(2000):
        obs, reward, terminated, _, info = env.step(np.ones(1, dtype=np.float32))
        assert np.isfinite(reward) and np.all(np.isfinite(obs))
        if terminated:
            break
    assert info["diverged"]


@pytest.mark.parametrize("spec", [{"zeta": 1e300}, {"wc": 1e300}, {"wc": 1e-300}, {"wc": 1e12, "zeta": 1e-6}])
def test_velocity_filter_that_discretises_to_nonsense_is_refused(spec):
    with _raises("velocity_filter"):
        PendubotEnv(velocity_filter=spec)


def test_velocity_filter_within_the_documented_range_gives_finite_velocities():
    for wc in (1e-3, 10.0, 1e5):  # wc * dt from 1e-5 to 1e3 at 10 ms
        for zeta in (1e-4, 0.7, 1e3):
            env = PendubotEnv(velocity_filter={"wc": wc, "zeta": zeta})
            obs, _ = env.reset(seed=0)
            for _ in range(20):
                obs, reward, *_ = env.step(np.ones(1, dtype=np.float32))
                assert np.all(np.isfinite(obs)) and np.isfinite(reward)


def test_max_velocity_is_kept_in_float32_range():
    with _raises("max_velocity"):
        PendubotEnv(max_velocity=1e300)
    env = PendubotEnv(max_velocity=MAX_VELOCITY_LIMIT)
    assert np.all(np.isfinite(env.observation_space.low)) and np.all(np.isfinite(env.observation_space.high))
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)


# -- item 2: a cap on the RK4 substeps and on the delay --------------------------------------

STIFF = (20, 2e5, 2e4, 50, 2e5, 5)
TINY_INERTIAS = {"preset": "eom2015", "m1": 1e-9, "I1": 1e-12, "I2": 1e-12}


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"friction": {"actuated": STIFF}}, "friction"),
        ({"sim_dt": 1e-9}, "sim_dt"),
        ({"params": TINY_INERTIAS}, "params"),
        ({"delay": 10**9}, "delay"),
        ({"delay": 1001}, "delay"),
    ],
)
def test_settings_needing_too_many_substeps_or_too_long_a_delay_are_refused_at_once(kwargs, needle):
    with _raises(needle):
        PendubotEnv(**kwargs)
    with _raises(needle):
        gym.make_vec(S, num_envs=2, **kwargs)


def test_the_limits_themselves_are_accepted():
    from pendubot_gym.dynamics import kernel

    env = PendubotEnv(sim_dt=0.01 / kernel.MAX_SUBSTEPS, delay=1000)
    env.reset(seed=0)
    assert env.episode.n_substeps == kernel.MAX_SUBSTEPS
    obs, reward, *_ = env.step(ZERO)
    assert np.all(np.isfinite(obs)) and np.isfinite(reward)


def test_substeps_for_raises_above_its_limit_and_keeps_every_count_below():
    from pendubot_gym.dynamics import kernel
    from pendubot_gym.dynamics.params import resolve_params

    theta = resolve_params("eom2015").theta
    p = kernel.model_vector(theta, np.array([STIFF, [0.0] * 6]))
    with _raises("too many RK4 substeps"):
        kernel.substeps_for(p, 0.01, 0.001, limit=kernel.MAX_SUBSTEPS)
    assert kernel.substeps_for(p, 0.01, 0.001) > 8e6  # what an unbounded substep count would run
    with _raises("too many RK4 substeps"):  # not finite: refused even without a limit
        kernel.substeps_for(kernel.model_vector(theta, np.array([(1e300,) * 6, [0.0] * 6])), 0.01, 0.001)
    paper = kernel.model_vector(theta, np.array([(0.02, 200, 20, 0.05, 200, 0.005), [0.0] * 6]))
    doubled = paper * np.r_[np.ones(5), np.full(12, 2.0), np.ones(3)]  # friction doubled, rotors kept
    want = int(np.ceil(0.01 * kernel.stiffness_bound(doubled) / 2.0 - 1e-9))  # the formula as it was
    assert kernel.substeps_for(paper, 0.01, 0.001) == 10 and kernel.substeps_for(doubled, 0.01, 0.001) == want == 34


def test_a_stiff_plant_in_the_reset_options_is_refused_naming_them():
    env = PendubotEnv()
    env.reset(seed=0)
    with _raises("options['friction']"):
        env.reset(options={"friction": {"actuated": STIFF}})
    with _raises("options['params']"):
        env.reset(options={"params": TINY_INERTIAS})


# -- item 3: every error is a ValueError naming its field ------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"friction": {"actuated": (1e300,) * 6}}, "friction"),
        ({"sim_dt": 1e-300}, "sim_dt"),
        ({"velocity_filter": {"wc": 1e-300}}, "velocity_filter.wc"),
        ({"velocity_filter": {"wc": "fast"}}, "velocity_filter.wc"),
        ({"torque_noise": None}, "torque_noise"),
        ({"torque_response": "x"}, "torque_response"),
        ({"reward_weights": {"height": "a"}}, "reward_weights.height"),
        ({"reward_weights": [1, 2]}, "reward_weights"),
        ({"reward_weights": {1: 2.0}}, "reward_weights"),
        ({"randomize": {"params": [1, 2]}}, "randomize.params"),
        ({"randomize": {"params": {"m1": "ab"}}}, "randomize.params.m1"),
        ({"randomize": {"friction": [1, 2]}}, "randomize.friction"),
        ({"randomize": {"friction": {"actuated": (0.5, "2")}}}, "randomize.friction.actuated.scale"),
        ({"randomize": {1: 2, "x": 3}}, "randomize"),
        ({"task": ["swing_up"]}, "task"),
        ({"torque_pulses": 5}, "torque_pulses"),
        ({"torque_pulses": "abcd"}, "torque_pulses"),
        ({"torque_pulses": [(0.0, 0.1, "a", 0.0)]}, "torque_pulses[0]"),
        ({"init_noise": "wide"}, "init_noise"),
        ({"initial_state": [0, 0, 0, None]}, "initial_state"),
        ({"initial_state": [[0, 0], [0]]}, "initial_state"),
        ({"upright_region": (0.3, 0.4, 0.3, 1 + 2j)}, "upright_region"),
        ({"torque_limit": "5"}, "torque_limit"),
        ({"max_velocity": 10**400}, "max_velocity"),
        ({"friction": {"actuated": ["0.02"] * 6}}, "friction.actuated"),
        ({"friction": {1: None, "x": None}}, "friction"),
        ({"params": {"preset": "eom2015", 1: 2.0}}, "params"),
        ({"params": {"m1": 1.0}}, "params"),
    ],
)
def test_bad_arguments_raise_value_errors_naming_the_field(kwargs, needle):
    with _raises(needle):
        PendubotEnv(**kwargs)
    with _raises(needle):
        gym.make_vec(S, num_envs=2, **kwargs)


@pytest.mark.parametrize(
    ("options", "needle"),
    [
        ([1, 2], "options"),
        ("state", "options"),
        ({"state": "up"}, "options['state']"),
        ({"friction": "sticky"}, "options['friction']"),
        ({"friction": {"actuated": "x"}}, "options['friction'].actuated"),
        ({"friction": np.zeros((2, 5))}, "options['friction']"),
        ({"params": 3}, "params"),
        ({"torque_pulses": 7}, "torque_pulses"),
        ({1: 2}, "reset option"),
    ],
)
def test_bad_reset_options_raise_value_errors_naming_them(options, needle):
    env = PendubotEnv()
    env.reset(seed=0)
    with _raises(needle):
        env.reset(options=options)
    venv = gym.make_vec(S, num_envs=2)
    venv.reset(seed=0)
    with _raises(needle):
        venv.reset(options=options)


def test_reset_options_take_the_friction_strings_the_constructor_takes():
    env = PendubotEnv()
    _, info = env.reset(seed=0, options={"friction": "none"})
    assert np.all(info["friction"] == 0.0)
    _, info = env.reset(seed=0, options={"friction": "default"})
    np.testing.assert_array_equal(info["friction"], PendubotEnv().config.friction)
    venv = gym.make_vec(S, num_envs=2)
    _, infos = venv.reset(seed=0, options={"friction": "none"})
    assert np.all(infos["friction"] == 0.0)


@pytest.mark.parametrize("seed", [1.5, -1, True, "3", [0, 1.5], [0, -2], {"a": 1}])
def test_bad_seeds_raise_value_errors_naming_the_seed(seed):
    venv = gym.make_vec(S, num_envs=2)
    with _raises("seed"):
        venv.reset(seed=seed)
    env = PendubotEnv()
    if not isinstance(seed, list):
        with _raises("seed"):
            env.reset(seed=seed)


def test_seeds_that_are_numpy_integers_still_work():
    venv = gym.make_vec(S, num_envs=2)
    obs_a, _ = venv.reset(seed=np.int64(4))
    obs_b, _ = venv.reset(seed=[np.uint32(4), 5])
    np.testing.assert_array_equal(obs_a, obs_b)
    env = PendubotEnv()
    np.testing.assert_array_equal(env.reset(seed=np.int32(5))[0], obs_a[1])


# -- item 4: a randomisation valid at construction never fails a later reset -----------------


@pytest.mark.parametrize(
    ("randomize", "needle"),
    [
        ({"params": {"l1": (0.5, 1.5)}}, "randomize.params"),  # lc1 > l1 for 30 of 200 seeds
        ({"params": {"lc2": (1.0, 1.1)}, "friction": None}, None),  # valid: l2 follows lc2
        ({"params": {"lc1": (1.0, 2.0)}}, "randomize.params"),
        ({"friction": {"actuated": (0.5, 2.0)}}, None),
        ({"friction": {"actuated": {"g3": (10.0, 300.0)}}}, "randomize.friction.actuated"),  # g2 < g3 sometimes
        ({"friction": {"actuated": (1.0, 1e4)}}, "randomize"),  # stiffest draws need > 10,000 substeps
        ({"friction": {"actuated": (1.0, 1e300)}}, "randomize.friction.actuated"),  # top not finite
    ],
)
def test_randomisation_ranges_are_checked_whole_at_construction(randomize, needle):
    if needle is None:
        env = gym.make(S, randomize=randomize)
        for seed in range(200):
            env.reset(seed=seed)
        return
    with _raises(needle):
        gym.make(S, randomize=randomize)
    with _raises(needle):
        gym.make_vec(S, num_envs=4, randomize=randomize)
    from pendubot_gym.envs.sb3 import make_sb3_vec_env

    with _raises(needle):
        make_sb3_vec_env(S, n_envs=4, seed=0, randomize=randomize)


def test_a_range_whose_end_touches_a_limit_never_fails():
    # dfki_c1 has lc1 == l1: lc1 may be scaled up to exactly 1 (and l1 down to exactly 1)
    for distribution in ("log-uniform", "uniform"):
        spec = {"params": {"lc1": (0.5, 1.0), "l1": (1.0, 1.5)}, "distribution": distribution}
        venv = gym.make_vec(S, num_envs=64, params="dfki_c1", randomize=spec, max_episode_steps=2)
        venv.reset(seed=0)
        for _ in range(30):  # autoresets draw new plants
            venv.step(np.zeros((64, 1), dtype=np.float32))
        assert all(p.lc1 <= p.l1 for p in venv.params)


def test_draws_stay_within_their_ranges_and_keep_their_numbers():
    from pendubot_gym.dynamics.params import resolve_params
    from pendubot_gym.envs.randomize import Randomization

    r = Randomization.from_spec({"friction": {"actuated": (0.5, 2.0)}, "params": {"m2": (0.9, 1.1)}})
    p0, f0 = resolve_params("eom2015"), np.array([(0.02, 200, 20, 0.05, 200, 0.005), [0.0] * 6])
    rng_a, rng_b = np.random.default_rng(1), np.random.default_rng(1)
    for _ in range(200):
        params, friction = r.sample(rng_a, p0, f0)
        u = rng_b.uniform(np.log([0.5] * 6 + [0.9]), np.log([2.0] * 6 + [1.1]))
        factors = np.array([float(np.exp(x)) for x in u[:6]])
        np.testing.assert_array_equal(friction[0], f0[0] * factors)  # the draws are unchanged
        assert params.m2 == p0.m2 * float(np.exp(u[6]))


# -- item 5: nonsense is refused, angles stay in the kernel's range --------------------------


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"terminate_on_fall": "no"}, "terminate_on_fall"),
        ({"terminate_on_fall": 0}, "terminate_on_fall"),
        ({"observe_friction": "false"}, "observe_friction"),
        ({"observe_friction": 1}, "observe_friction"),
        ({"torque_limit": True}, "torque_limit"),
        ({"control_dt": np.True_}, "control_dt"),
        ({"velocity_filter": "yes"}, "velocity_filter"),
        ({"randomize": "yes"}, "randomize"),
        ({"initial_state": (2e5, 0.0, 0.0, 0.0)}, "initial_state"),
        ({"init_noise": (1e6, 0.0, 0.0, 0.0)}, "init_noise"),
        ({"measurement_noise": (1e300, 0.0)}, "measurement_noise"),
    ],
)
def test_nonsense_arguments_are_refused(kwargs, needle):
    with _raises(needle):
        PendubotEnv(**kwargs)


def test_flags_take_numpy_booleans_and_parallel_must_be_a_flag():
    env = PendubotEnv(terminate_on_fall=np.True_, observe_friction=np.False_)
    assert env.config.terminate_on_fall is True and env.observation_space.shape == (6,)
    with _raises("parallel"):
        gym.make_vec(S, num_envs=2, parallel="no")


@pytest.mark.parametrize(
    "action",
    [np.array([1 + 1j]), np.array(["0.5"]), np.array([True]), ["0.5"], [None], np.array([0.5], dtype=object)],
)
def test_complex_string_bool_and_object_actions_are_refused(action):
    env = PendubotEnv()
    env.reset(seed=0)
    with _raises("action"):
        env.step(action)
    venv = gym.make_vec(S, num_envs=2)
    venv.reset(seed=0)
    batched = np.array([list(np.atleast_1d(action))] * 2, dtype=np.asarray(action).dtype)
    with _raises("actions"):
        venv.step(batched)
    # integer actions are real numbers and still fine
    env.step(np.array([1]))
    venv.step(np.ones((2, 1), dtype=np.int64))


def test_start_angles_beyond_the_wrap_threshold_are_refused():
    env = PendubotEnv()
    env.reset(seed=0)
    for state in ([2e6, 0, 0, 0], [0, -1.6e6, 0, 0], [1e300, 0, 0, 0]):
        with _raises("options['state']"):
            env.reset(options={"state": state})


def _wrapping_pair(**kwargs):
    """An env started just below the threshold, moving past it, and one started at the same angle
    reduced by a multiple of 2 pi."""
    from pendubot_gym.envs.env import wrap_angle
    from pendubot_gym.envs.settings import ANGLE_WRAP

    qa = ANGLE_WRAP - 0.05
    state = np.array([qa, 0.3, 20.0, -1.0])
    reduced = state.copy()
    reduced[0] = wrap_angle(qa)
    assert abs(reduced[0]) <= np.pi and abs(np.sin(reduced[0]) - np.sin(qa)) < 1e-10
    a, b = PendubotEnv(**kwargs), PendubotEnv(**kwargs)
    a.reset(seed=0, options={"state": state})
    b.reset(seed=0, options={"state": reduced})
    return a, b


@pytest.mark.parametrize("kwargs", [{}, {"velocity_filter": True}])
def test_angles_past_the_threshold_are_reduced_by_a_multiple_of_two_pi(kwargs):
    from pendubot_gym.envs.settings import ANGLE_WRAP

    a, b = _wrapping_pair(**kwargs)
    wrapped = False
    for _ in range(30):
        oa, ra, *_, ia = a.step(np.array([0.3], dtype=np.float32))
        ob, rb, *_, ib = b.step(np.array([0.3], dtype=np.float32))
        assert abs(ia["state"][0]) <= ANGLE_WRAP
        wrapped |= abs(ia["state"][0]) < 100.0
        # the same motion up to the rounding of an angle near 1e5 rad (ulp 1.5e-11)
        d = ia["state"] - ib["state"]
        d[0] = (d[0] + np.pi) % (2 * np.pi) - np.pi  # the same angle, up to a multiple of 2 pi
        np.testing.assert_allclose(d, 0.0, atol=1e-6)
        np.testing.assert_allclose(oa, ob, atol=1e-5)  # with the filter: no velocity spike at the wrap
        assert ra == pytest.approx(rb, abs=1e-6)
    assert wrapped


def test_the_batched_env_wraps_exactly_as_the_single_env():
    from pendubot_gym.envs.settings import ANGLE_WRAP

    state = np.array([ANGLE_WRAP - 0.05, 0.3, 20.0, -1.0])
    for kwargs in ({}, {"velocity_filter": True, "measurement_noise": (0.01, 0.0)}):
        single = PendubotEnv(**kwargs)
        venv = gym.make_vec(S, num_envs=3, **kwargs)
        single.reset(seed=1, options={"state": state})
        venv.reset(seed=[1, 2, 3], options={"state": state})
        for _ in range(30):
            o1, r1, *_, i1 = single.step(np.array([0.3], dtype=np.float32))
            o2, r2, *_, i2 = venv.step(np.full((3, 1), 0.3, dtype=np.float32))
            np.testing.assert_array_equal(i1["state"], i2["state"][0])
            np.testing.assert_array_equal(o1, o2[0])
            assert r1 == r2[0]
        assert abs(i1["state"][0]) < 100.0  # reduced once, then unwrapped again


# -- item 6: copies of an env that has rendered --------------------------------------------


def test_deepcopy_and_pickle_after_render_and_the_copies_render_the_same():
    import copy
    import pickle

    env = gym.make(S, render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.array([0.5], dtype=np.float32))
    frame = env.render()
    for clone in (copy.deepcopy(env), pickle.loads(pickle.dumps(env))):
        np.testing.assert_array_equal(clone.render(), frame)
        o1, r1, *_ = env.step(np.array([0.2], dtype=np.float32))
        o2, r2, *_ = clone.step(np.array([0.2], dtype=np.float32))
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2
        env.reset(seed=0)
        env.step(np.array([0.5], dtype=np.float32))
    venv = gym.make_vec(S, num_envs=2, render_mode="rgb_array")
    venv.reset(seed=0)
    frames = venv.render()
    for clone in (copy.deepcopy(venv), pickle.loads(pickle.dumps(venv))):
        for a, b in zip(clone.render(), frames, strict=True):
            np.testing.assert_array_equal(a, b)


def test_a_renderer_pickles_after_drawing():
    import pickle

    from pendubot_gym.dynamics.params import resolve_params
    from pendubot_gym.envs.render import PendubotRenderer

    renderer = PendubotRenderer(resolve_params("eom2015"), "rgb_array", 100)
    frame = renderer.render(np.array([0.3, 0.2, 0.0, 0.0]), 1.0, 5.0, 0.5)
    clone = pickle.loads(pickle.dumps(renderer))
    np.testing.assert_array_equal(clone.render(np.array([0.3, 0.2, 0.0, 0.0]), 1.0, 5.0, 0.5), frame)


# -- found by the fuzz (tests/test_fuzz.py) ------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"params": {"preset": "eom2015", "m1": 1e300, "l1": 1e300, "lc1": 1e300}}, "params"),  # th1 overflows
        ({"params": {"preset": "eom2015", "g": 1e308, "m2": 1e10}}, "params"),  # th4 + th5 overflows
        ({"params": {"preset": "eom2015", "I1": 1e-300, "I2": 1e-300, "m1": 1e-300}, "friction": "none"}, "params"),
        ({"params": {"preset": "eom2015", "m1": 10**400}}, "params.m1"),
        ({"randomize": {"params": {"g": (1.0, 1e308)}}}, "randomize.params"),
        ({"torque_limit": 1.7e308, "torque_response": 1.9}, "torque_limit"),
        ({"torque_pulses": [(0.0, 1.0, 1.7e308, 0.0)]}, "torque_pulses[0]"),
        ({"init_noise": [[1], [2, 3]]}, "init_noise"),
        ({"randomize": {"friction": {"actuated": [[1], [2, 3]]}}}, "randomize.friction.actuated"),
    ],
)
def test_plants_and_torques_that_overflow_and_ragged_input_are_refused(kwargs, needle):
    with _raises(needle):
        PendubotEnv(**kwargs)


def test_ragged_actions_are_refused_and_a_tiny_control_period_does_not_overflow_the_frame_rate():
    env = PendubotEnv()
    env.reset(seed=0)
    with _raises("action"):
        env.step([[1], [2, 3]])
    tiny = PendubotEnv(control_dt=5e-324, sim_dt=5e-324)
    assert tiny.metadata["render_fps"] == 10**6
    tiny.reset(seed=0)
    obs, reward, *_ = tiny.step(ZERO)
    assert np.all(np.isfinite(obs)) and np.isfinite(reward)
    assert PendubotEnv(control_dt=0.002).metadata["render_fps"] == 500  # as before


def test_booleans_inside_lists_of_numbers_are_refused_too():
    with _raises("initial_state"):
        PendubotEnv(initial_state=[True, 0.0, 0.0, 0.0])
    with _raises("torque_pulses[0]"):
        PendubotEnv(torque_pulses=[(0.0, 0.1, True, 0.0)])
    venv = gym.make_vec(S, num_envs=2)
    venv.reset(seed=0)
    with _raises("actions"):
        venv.step([[True], [0.5]])
    venv.step([[1], [0.5]])  # a list of real numbers is fine


BOOLEAN_COEFFICIENTS = [True, 0, 0, 0.1, 10, 0]


def test_a_boolean_anywhere_in_a_friction_list_is_refused_naming_the_field(tmp_path):
    """Not only all-boolean lists: numpy reads ``[True, 0, ...]`` as ``[1.0, 0.0, ...]``."""
    with _raises("friction.actuated must be numbers g1..g6, not booleans"):
        PendubotEnv(friction={"actuated": BOOLEAN_COEFFICIENTS})
    with _raises("friction.unactuated"):
        gym.make_vec(S, num_envs=2, friction={"unactuated": (0.0, 0.0, 0.0, 0.1, 10.0, np.True_)})
    with _raises("elbow_compensation.friction"):
        PendubotEnv(elbow_compensation={"friction": BOOLEAN_COEFFICIENTS})
    env = PendubotEnv()
    with _raises("options['friction'].actuated"):
        env.reset(seed=0, options={"friction": {"actuated": BOOLEAN_COEFFICIENTS}})
    with _raises("options['friction']"):
        env.reset(seed=0, options={"friction": [BOOLEAN_COEFFICIENTS, [0] * 6]})
    path = tmp_path / "rig.yaml"
    path.write_text("params: eom2015\nfriction: {actuated: [true, 0, 0, 0.1, 10, 0]}\n")
    with _raises(f"model file {path}: friction.actuated"):
        PendubotEnv(model=str(path))
    PendubotEnv(friction={"actuated": [1, 0, 0, 0.1, 10, 0]})  # integers are numbers


@pytest.mark.parametrize("rotor", [{"Ir2": 1e300}, {"Ir2": 1e20}, {"Ir2": 1e9}, {"Ir2": 1e10, "gr2": 1e3}])
def test_rotors_that_make_the_mass_matrix_singular_are_refused(rotor):
    """The elbow rotor adds ``Ir2 (1, -gr2)(1, -gr2)^T``: huge, it leaves ``det M`` to rounding and
    every episode diverges."""
    name = next(iter(rotor))
    for build in (lambda: PendubotEnv(params={"preset": "eom2015", **rotor}),
                  lambda: PendubotEnv().reset(seed=0, options={"params": {"preset": "eom2015", **rotor}})):
        with pytest.raises(ValueError, match=rf"params.*the rotors \(.*{name} = .*nearly singular"):
            build()


def test_the_rotor_check_computes_the_mass_matrix_determinant_and_passes_plausible_rotors():
    """mass_matrix_condition's cancellation-free ``det M`` is numpy's where both are accurate; a
    steeply geared elbow rotor (``M22`` dominant, ``det M`` accurate) and the C.1 rig's pass."""
    plant = PRESETS["eom2015"].replace(Ir1=1e-3, gr1=3.0, Ir2=2e-3, gr2=5.0)
    th, r = plant.theta, plant.rotor
    ratios = []
    for c in (-1.0, 1.0):
        m = np.array([[th[0] + th[1] + 2 * th[2] * c + r[0], th[1] + th[2] * c + r[1]],
                      [th[1] + th[2] * c + r[1], th[1] + r[2]]])
        ratios.append(np.linalg.det(m) / (m[0, 0] * m[1, 1]))
    assert mass_matrix_condition(plant) == pytest.approx(min(ratios), rel=1e-12)
    for plant in (PRESETS["dfki_c1_hw"], PRESETS["eom2015"].replace(Ir1=10.0, gr1=100.0),
                  PRESETS["eom2015"].replace(Ir2=1e-2, gr2=1e12)):
        assert plant_problem(plant) is None
        PendubotEnv(params=plant).reset(seed=0)


def test_elbow_compensation_keys_of_any_type_are_named():
    with pytest.raises(ValueError, match=re.escape("unknown elbow_compensation key(s) ['a', 1]")):
        PendubotEnv(elbow_compensation={1: 0, "a": 0})
    with pytest.raises(ValueError, match=re.escape("unknown elbow_compensation key(s) [(1, 2)]")):
        PendubotEnv(elbow_compensation={(1, 2): 0})
