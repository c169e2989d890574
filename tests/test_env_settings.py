"""The env's settings: groups behind the flat keyword arguments of ``gym.make``, the same episodes as
before they were grouped, unknown arguments named with the closest valid ones, and the reward's
terms in ``info`` adding up to the reward."""

from __future__ import annotations

import json
import re

import golden_env_settings as golden
import gymnasium as gym
import numpy as np
import pytest

import pendubot_gym  # noqa: F401  (registers the ids)
from pendubot_gym import PendubotEnv, PendubotVectorEnv
from pendubot_gym.dynamics.friction import resolve_friction
from pendubot_gym.dynamics.model_file import load_model
from pendubot_gym.dynamics.params import resolve_params
from pendubot_gym.envs.registry import ENV_IDS
from pendubot_gym.envs.settings import (
    ARGUMENTS,
    ActuatorSettings,
    EnvConfig,
    PlantSettings,
    SensorSettings,
    TaskSettings,
    UnknownArgumentError,
)
from pendubot_gym.envs.task import REWARD_INFO_KEYS, REWARD_KEYS

ZERO = np.zeros(1, dtype=np.float32)


def test_seeded_episodes_of_every_id_with_the_realism_options_are_those_recorded_before_the_grouping():
    stored = json.loads(golden.GOLDEN.read_text())["sha256"]
    got = golden.digests()
    assert sorted(got) == sorted(stored)
    changed = [name for name in stored if got[name] != stored[name]]
    assert not changed, f"runs that changed: {changed}"


# -- the grouped settings ------------------------------------------------------------------------


def test_every_argument_reads_back_under_its_name_from_its_group():
    cfg = EnvConfig.from_kwargs(task="balance", torque_limit=3.0, delay=2, reward_weights={"upright": 4.0},
                                randomize=True, measurement_noise=(0.01, 0.02), velocity_filter=True)
    assert cfg.task.name == "balance" and cfg.task.terminate_on_fall is True
    fields = {"reward_weights": "weights"}
    for name, group in ARGUMENTS.items():
        if name in ("task", "model", "randomize"):  # the group itself, a shortcut, the group itself
            continue
        assert getattr(cfg, name) is getattr(getattr(cfg, group), fields.get(name, name)), name
    assert cfg.torque_limit == 3.0 and cfg.delay == 2 and cfg.reward_weights[REWARD_KEYS.index("upright")] == 4.0
    assert cfg.randomization is not None and cfg.velocity_filter is not None


def test_the_argument_table_of_the_docstring_names_every_argument():
    table = PendubotEnv.__doc__.split("## Arguments")[1].split("##")[0]
    documented = set()
    for row in map(str.strip, table.splitlines()):
        if row.startswith("| ``"):
            documented |= set(re.findall(r"``(\w+)``", row.split("|")[1]))
    assert documented == {*ARGUMENTS, "render_mode"}


def test_a_model_file_sets_the_plant_and_the_actuators_delay():
    cfg = EnvConfig.from_kwargs(model=golden.MODEL)
    assert cfg.plant.model is not None and cfg.params == cfg.plant.model.params
    assert cfg.actuation_delay == cfg.plant.model.actuation_delay > 0
    assert EnvConfig.from_kwargs(model=golden.MODEL, actuation_delay=0.0).actuation_delay == 0.0
    for kwargs, needle in (({"model": golden.MODEL, "params": "eom2015"}, "model"), ({"model": 3}, "model")):
        with pytest.raises(ValueError, match=needle):
            EnvConfig.from_kwargs(**kwargs)


def test_each_group_checks_its_own_arguments_naming_them():
    plant = PlantSettings.from_kwargs()
    cases = [
        (lambda: PlantSettings.from_kwargs(control_dt=0.0), "control_dt"),
        (lambda: PlantSettings.from_kwargs(max_velocity=1e300), "max_velocity"),
        (lambda: TaskSettings.from_kwargs(plant, task="juggle"), "task"),
        (lambda: TaskSettings.from_kwargs(plant, upright_region=(4.0, 0.4, 0.3, 0.3)), "upright_region"),
        (lambda: TaskSettings.from_kwargs(plant, init_noise=(0, 0, 300.0, 0)), "init_noise"),
        (lambda: SensorSettings.from_kwargs(plant, delay=-1), "delay"),
        (lambda: SensorSettings.from_kwargs(plant, measurement_noise=0.1), "measurement_noise"),
        (lambda: ActuatorSettings.from_kwargs(plant, torque_response=2.0), "torque_response"),
        (lambda: ActuatorSettings.from_kwargs(plant, actuation_delay=11.0), "actuation_delay"),
    ]
    for build, needle in cases:
        with pytest.raises(ValueError, match=needle):
            build()


@pytest.mark.parametrize(
    ("make", "typo", "suggested"),
    [
        (PendubotEnv, "torque_nosie", "torque_noise"),
        (PendubotEnv, "render_mod", "render_mode"),
        (lambda **kw: PendubotVectorEnv(num_envs=2, **kw), "paralel", "parallel"),
        (lambda **kw: PendubotVectorEnv(num_envs=2, **kw), "max_episode_step", "max_episode_steps"),
        (lambda **kw: gym.make("pendubot_gym/PendubotSwingUp-v0", **kw), "dleay", "delay"),
        (lambda **kw: gym.make_vec("pendubot_gym/PendubotSwingUp-v0", num_envs=2, **kw), "reward_weight",
         "reward_weights"),
    ],
)
def test_an_unknown_argument_is_named_with_the_closest_valid_names(make, typo, suggested):
    with pytest.raises(UnknownArgumentError, match=f"'{typo}' \\(did you mean '{suggested}'") as caught:
        make(**{typo: 1})
    assert isinstance(caught.value, TypeError) and isinstance(caught.value, ValueError)


def test_an_unknown_argument_far_from_every_name_lists_them_all():
    with pytest.raises(ValueError, match="'xyzzy'; the arguments are actuation_delay, control_dt") as caught:
        PendubotEnv(xyzzy=1)
    assert all(name in str(caught.value) for name in ARGUMENTS)


# -- reward terms in info ------------------------------------------------------------------------


def _added(info: dict, row: int | None = None) -> float:
    """The terms of ``info`` added in the order of REWARD_KEYS (as the compiled step adds them)."""
    total = 0.0
    for key in REWARD_INFO_KEYS:
        total += float(info[key] if row is None else info[key][row])
    return total


#: Options that bring out every term: speeds, torques, upright steps, falls with a weight.
TERM_OPTIONS = {"reward_weights": {"fallen": 3.0, "torque": 0.1}, "measurement_noise": (0.01, 0.05), "delay": 1}


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_the_reward_terms_of_each_step_add_up_to_the_reward(env_id):
    env = gym.make(env_id, **TERM_OPTIONS)
    _, info = env.reset(seed=0)
    assert not any(key in info for key in REWARD_INFO_KEYS)  # a reset has no reward
    rng = np.random.default_rng(0)
    seen = np.zeros(len(REWARD_KEYS), dtype=bool)
    for _ in range(400):
        _, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
        assert _added(info) == reward
        seen |= np.array([info[key] != 0.0 for key in REWARD_INFO_KEYS])
        if terminated or truncated:
            env.reset()
    assert seen[:3].all()  # height, velocity and torque every time; upright and fallen where the task has them


def test_the_batched_envs_reward_terms_add_up_to_the_reward_of_every_sub_env():
    for env_id in ENV_IDS:
        venv = gym.make_vec(env_id, num_envs=5, max_episode_steps=30, **TERM_OPTIONS)
        venv.reset(seed=1)
        rng = np.random.default_rng(1)
        for _ in range(70):  # with autoresets: their rows get reward 0 and every term 0
            _, reward, terminated, truncated, infos = venv.step(rng.uniform(-1, 1, (5, 1)).astype(np.float32))
            for i in range(5):
                assert _added(infos, i) == reward[i]
            assert all(infos[f"_{key}"].all() for key in REWARD_INFO_KEYS)


def test_the_batched_env_gives_the_single_envs_terms():
    kwargs = dict(TERM_OPTIONS, task="balance")
    single = PendubotEnv(**kwargs)
    venv = PendubotVectorEnv(num_envs=2, **kwargs)
    single.reset(seed=4)
    venv.reset(seed=4)
    for _ in range(60):
        _, r1, te1, _, i1 = single.step(np.array([0.4], dtype=np.float32))
        _, r2, te2, _, i2 = venv.step(np.full((2, 1), 0.4, dtype=np.float32))
        assert r1 == r2[0] and all(i1[key] == i2[key][0] for key in REWARD_INFO_KEYS)
        if te1:
            assert i1["reward_fallen"] == -3.0
            break
    assert te1 and te2[0]


def test_a_diverged_step_has_the_diverged_term_and_a_fall_the_fallen_term():
    kwargs = dict(friction="none", max_velocity=30.0, reward_weights={"diverged": 7.0})
    for env in (PendubotEnv(**kwargs), PendubotVectorEnv(num_envs=1, **kwargs)):
        batched = isinstance(env, PendubotVectorEnv)
        env.reset(seed=0)
        for _ in range(2000):
            _, reward, terminated, _, info = env.step(np.ones((1, 1) if batched else 1, dtype=np.float32))
            if (terminated[0] if batched else terminated):
                break
        one = {key: float(info[key][0] if batched else info[key]) for key in REWARD_INFO_KEYS}
        assert (info["diverged"][0] if batched else info["diverged"])
        assert one["reward_diverged"] == -7.0 and one["reward_fallen"] == 0.0
        assert _added(info, 0 if batched else None) == (reward[0] if batched else reward)
    env = PendubotEnv(task="balance", reward_weights={"fallen": 2.5})
    env.reset(seed=0)
    for _ in range(500):
        _, reward, terminated, _, info = env.step(ZERO)
        if terminated:
            break
    assert terminated and info["reward_fallen"] == -2.5 and info["reward_diverged"] == 0.0
    assert _added(info) == reward


C1 = "pendubot_gym/PendubotC1SwingUpFriction-v0"


def test_a_model_file_replaces_the_plant_of_an_id_and_refuses_only_a_plant_passed_with_it():
    """The C.1 scenario registers its plant (params, friction); a model passed alone replaces
    it, the id's other settings (torque limit, period, friction randomisation) stay."""
    model = load_model("dfki_c1_identified")
    for make in (lambda **kw: gym.make(C1, **kw), lambda **kw: gym.make_vec(C1, num_envs=2, **kw)):
        config = make(model="dfki_c1_identified").unwrapped.config
        assert config.params == model.params
        np.testing.assert_array_equal(config.friction, model.friction)
        assert config.actuation_delay == model.actuation_delay
        assert (config.torque_limit, config.control_dt) == (6.0, 0.002) and config.randomization is not None
        plain = make().unwrapped.config  # without a model: the id's plant
        assert plain.params == resolve_params("dfki_c1")
        np.testing.assert_array_equal(plain.friction, resolve_friction(ENV_IDS[C1]["friction"]))
        own = make(params="eom2015").unwrapped.config  # an argument of the call replaces the id's
        assert own.params == resolve_params("eom2015")
        np.testing.assert_array_equal(own.friction, plain.friction)
        for passed in ({"params": "dfki_c1"}, {"friction": "none"}, {"params": "eom2015", "friction": "none"}):
            with pytest.raises(ValueError, match=f"pass either model or {' and '.join(passed)}, not both"):
                make(model="dfki_c1_identified", **passed)
    with pytest.raises(ValueError, match="pass either model or params"):
        PendubotEnv(**ENV_IDS[C1], model="dfki_c1_identified")  # the id's table passed by hand is the call's
    assert json.loads(gym.spec(C1).to_json())["kwargs"]["params"] == "dfki_c1"  # the spec stays plain data
