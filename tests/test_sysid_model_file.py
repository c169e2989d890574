"""The model file: round trip, errors naming the field, DFKI's yml, the env built from it."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import pendubot_gym  # noqa: F401
from agents import ReferencePolicy
from pendubot_gym import data
from pendubot_gym.dynamics import model_file, yaml_file
from pendubot_gym.dynamics.friction import (
    atan_law,
    atan_law_coefficients,
    atan_law_torque,
    friction_torque,
    validate_coefficients,
)
from pendubot_gym.dynamics.model_file import ModelFile, load_model, model_from_dfki_yaml, save_model
from pendubot_gym.dynamics.params import PRESETS
from pendubot_gym.sysid.workflow import load_prior

ROOT = Path(__file__).resolve().parents[1]
DFKI_FILE = data.model_file("dfki_c1_model_1.0")
IDENTIFIED_FILE = data.model_file("dfki_c1_identified")


def test_round_trip_is_exact(tmp_path):
    params = PRESETS["dfki_c1_hw"].replace(Ir2=1.234567890123e-4)
    friction = np.array([[0.01, 120.0, 12.0, 0.15, 120.0, 0.002], [0.0, 0.0, 0.0, 0.1, 80.0, 1e-3]])
    m = ModelFile(params, friction, 0.0043, "x", "commanded", {"note": np.float64(1.5), "list": np.arange(3)})
    back = load_model(save_model(m, tmp_path / "m.yaml", header="a header\nline two"))
    assert back.params == params
    assert back.friction.tobytes() == friction.tobytes()
    assert (back.actuation_delay, back.name, back.torque_input) == (0.0043, "x", "commanded")
    assert back.identification == {"note": 1.5, "list": [0, 1, 2]}
    assert (tmp_path / "m.yaml").read_text().startswith("# a header\n# line two\n")


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("params: dfki_c1\n", r"missing 'friction'"),
        ("params: {preset: dfki_c1, Ir1: -1}\nfriction: none\n", r"params\.Ir1"),
        ("params: dfki_c1\nfriction: {actuated: [1, 2, 3]}\n", r"friction\.actuated"),
        ("params: dfki_c1\nfriction: none\nactuation_delay: -0.1\n", r"actuation_delay"),
        ("params: dfki_c1\nfriction: none\nspeed: 3\n", r"unknown key.*speed"),
        ("params: dfki_c1\nfriction: none\nformat: other/2\n", r"format"),
        ("[1, 2]\n", r"mapping"),
        ("params: {\n", r"not valid YAML"),
    ],
)
def test_bad_model_files_name_the_problem(tmp_path, text, match):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ValueError, match=match):
        load_model(path)
    with pytest.raises(ValueError, match="does not exist"):
        load_model(tmp_path / "none.yaml")


@pytest.mark.parametrize(("b", "cf", "k"), [(0.001, 0.16, 100.0), (0.001, 0.12, 100.0), (0.05, 1.0, 30.0)])
def test_atan_law_in_eq7_within_its_documented_error(b, cf, k):
    """atan_law_coefficients: non-negative, a valid eq. (7) (hump with g2 >= g3), g6 = b, and the
    curve within 3.2 % of cf of b v + cf atan(k v) for |v| <= 20 rad/s; one tanh alone cannot."""
    g = atan_law_coefficients(b, cf, k)
    validate_coefficients(g)
    assert np.all(g >= 0) and g[5] == b and g[1] >= g[2]
    v = np.linspace(-20, 20, 400_001)
    err = np.abs(friction_torque(v, g) - atan_law_torque(v, b, cf, k))
    assert err.max() <= 0.032 * cf
    assert friction_torque(-v, g) == pytest.approx(-friction_torque(v, g))
    # the best single tanh is far worse near zero speed
    vp = v[v >= 0]
    single = min(np.abs(cf * np.pi / 2 * np.tanh(g5 * vp) - cf * np.arctan(k * vp)).max()
                 for g5 in np.geomspace(k / 20, k * 5, 400))
    assert single > 4 * err.max()
    # scaling: the law's shape depends on k v, its size on cf
    g2 = atan_law_coefficients(b, 2 * cf, k)
    np.testing.assert_allclose(g2[[0, 3]], 2 * g[[0, 3]], rtol=1e-12)
    np.testing.assert_allclose(g2[[1, 2, 4]], g[[1, 2, 4]], rtol=1e-12)


def test_atan_law_refuses_bad_input():
    np.testing.assert_array_equal(atan_law_coefficients(0.002, 0.0), [0, 0, 0, 0, 0, 0.002])
    for kwargs, name in (({"b": -1e-3, "cf": 0.1}, "b"), ({"b": 0.0, "cf": np.nan}, "cf"),
                         ({"b": 0.0, "cf": 0.1, "k": 0.0}, "k")):
        with pytest.raises(ValueError, match=rf"atan law: {name}\b"):
            atan_law_coefficients(**kwargs)


def test_dfki_model_file_is_their_model_1_0():
    """The shipped file: the preset dfki_c1_hw and their friction exactly (the atan Coulomb form,
    coefficients (0, 0, 0, cf, 100, b))."""
    m = load_model(DFKI_FILE)
    assert m.params == PRESETS["dfki_c1_hw"] and m.coulomb == "atan"
    for j, cf in enumerate((0.16, 0.12)):
        np.testing.assert_array_equal(m.friction[j], atan_law(0.001, cf))
        assert m.identification["friction_map_worst_error_Nm"][j] == 0.0


def test_dfki_yml_import(tmp_path):
    path = tmp_path / "model_parameters.yml"
    path.write_text("m1: 0.5\nm2: 0.6\nl1: 0.2\nl2: 0.3\nr1: 0.2\nr2: 0.25\nI1: 0.03\nI2: 0.05\ng: 9.81\n"
                    "Ir: 1e-4\ngr: 6\nb1: 0.01\nb2: 0.0\ncf1: 0.1\ncf2: 0.0\n")
    m = model_from_dfki_yaml(path)
    assert m.params.I1 == pytest.approx(0.03 - 0.5 * 0.04) and m.params.Ir2 == 1e-4 and m.params.gr1 == 6
    assert m.coulomb == "atan" and m.friction[0].tolist() == [0, 0, 0, 0.1, 100.0, 0.01]
    assert m.friction[1].tolist() == [0, 0, 0, 0, 100.0, 0]  # cf = b = 0: no friction
    path.write_text("m1: 1\n")
    with pytest.raises(ValueError, match="missing"):
        model_from_dfki_yaml(path)


@pytest.mark.parametrize("path", [DFKI_FILE, IDENTIFIED_FILE], ids=["dfki_model_1.0", "identified"])
def test_env_from_a_model_file_runs_the_reference_and_a_learner(path):
    """gym.make with a shipped model file's plant (DFKI's, and the one identified from the shared
    recordings: rotors, friction on both joints, actuation delay): the reference policy built from
    it (its dfki_c1 design) and a shipped learner run (smoke: finite, no divergence)."""
    m = load_model(path)
    env = gym.make("pendubot_gym/PendubotSwingUp-v0", control_dt=0.002, torque_limit=6.0, max_episode_steps=500,
                   **m.env_kwargs())
    np.testing.assert_array_equal(env.unwrapped.episode.p, m.model_vector())
    policy = ReferencePolicy.from_env(env, design="dfki_c1")  # the reference's design for this rig
    np.testing.assert_array_equal(policy.model.rotor, m.params.rotor)
    obs, _ = env.reset(seed=0)
    for _ in range(200):
        action, _ = policy.predict(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        assert np.isfinite(obs).all() and not info["diverged"]
    from pendubot_gym.policies.spec import load_policy

    learner = load_policy(str(ROOT / "models" / "ppo_PendubotSwingUp-v0"), env)
    obs, _ = env.reset(seed=1)
    for _ in range(50):
        action, _ = learner.predict(obs)
        obs, *_ = env.step(action)
        assert np.isfinite(obs).all()


# -- reading: YAML 1.2 exponent floats, the file named in every error, bounded work --------------

VALID = "format: pendubot_gym.model/1\nparams: {preset: dfki_c1, Ir1: 6e-5, gr1: 6, Ir2: 1E-4, gr2: 6}\n"


def test_an_exponent_without_a_dot_is_a_float_as_in_yaml_1_2(tmp_path):
    """PyYAML (YAML 1.1) reads ``6e-5`` as a string; a model file reads it as the number."""
    path = tmp_path / "rig.yaml"
    path.write_text(VALID + "friction: {actuated: [0, 0, 0, 1.5e-1, 2E+1, 1e-3], unactuated: [0, 0, 0, 0, 0, -0e0]}\n"
                    "actuation_delay: 4e-3\n")
    m = load_model(path)
    assert (m.params.Ir1, m.params.Ir2) == (6e-5, 1e-4)
    assert m.friction[0].tolist() == [0, 0, 0, 0.15, 20.0, 1e-3] and m.actuation_delay == 4e-3
    assert gym.make("pendubot_gym/PendubotSwingUp-v0", model=str(path)).unwrapped.config.params.Ir1 == 6e-5
    path.write_text(VALID.replace("6e-5", "'6e-5'") + "friction: none\n")  # a quoted number stays a string
    with pytest.raises(ValueError, match=r"params\.Ir1 must be a real number, got '6e-5'"):
        load_model(path)


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        (b"params: dfki_c1\nfriction: none\nactuation_delay: 100\n", "actuation_delay"),
        (b"params: dfki_c1\nfriction: {actuated: [0, 0, 0, 1, 1e9, 0]}\n", "substeps"),
        (b"params: dfki_c1\nfriction: none\nidentification: [1, 2]\n", "identification must be a mapping"),
        (b"params: dfki_c1\nfriction: none\nname: [1]\n", "name"),
        (b"params: dfki_c1\nfriction: none\ntorque_input: 3\n", "torque_input"),
        (b"params: dfki_c1\nfriction: none\n1: x\nzz: y\n", "unknown key(s) ['zz', 1]"),
        (b"params: {preset: dfki_c1, Ir2: 1e300}\nfriction: none\n", "rotors"),
        (b"\x00\xff\xfe binary", "not UTF-8 text"),
        (b"params: dfki_c1\nfriction: none\nnotes: !!timestamp nonsense\n", "not valid YAML"),
        (b"params: dfki_c1\nfriction: none\nnotes: " + b"9" * 5000 + b"\n", "not valid YAML"),
        (b"params: dfki_c1\nfriction: none\nnotes: " + b"[" * 20000 + b"]" * 20000 + b"\n", "model file"),
    ],
)
def test_every_error_of_a_model_files_contents_names_the_file(tmp_path, content, needle):
    path = tmp_path / "rig.yaml"
    path.write_bytes(content)
    with pytest.raises(ValueError) as err:
        gym.make("pendubot_gym/PendubotSwingUp-v0", model=str(path))
    assert str(path) in str(err.value) and needle in str(err.value), err.value


def test_a_directory_an_empty_path_and_a_non_string_are_clear_errors(tmp_path):
    with pytest.raises(ValueError, match=rf"model file {tmp_path} is a directory"):
        load_model(tmp_path)
    with pytest.raises(ValueError, match="model file path is empty"):
        load_model("")
    with pytest.raises(TypeError, match="got int: 5"):
        load_model(5)
    for model, needle in ((str(tmp_path), "is a directory"), ("", "path is empty"), (5, "got int: 5")):
        with pytest.raises(ValueError, match=needle):
            gym.make("pendubot_gym/PendubotSwingUp-v0", model=model)


def test_a_model_file_is_read_within_bounds(tmp_path, monkeypatch):
    """Too large a file is refused before parsing; too many values, and aliases, while parsing;
    libyaml parses when PyYAML has it."""
    if yaml.__with_libyaml__:
        assert issubclass(yaml_file._Loader, yaml.CSafeLoader)
    path = tmp_path / "rig.yaml"
    path.write_text("params: dfki_c1\nfriction: none\nnotes: '" + "a" * model_file.MAX_MODEL_BYTES + "'\n")
    with monkeypatch.context() as patch:
        patch.setattr(yaml, "load", lambda *a, **k: pytest.fail("parsed"))
        with pytest.raises(ValueError, match=rf"{path} is larger than {model_file.MAX_MODEL_BYTES} bytes"):
            load_model(path)
    path.write_text("params: dfki_c1\nfriction: none\nidentification: {x: [" + "1," * model_file.MAX_MODEL_NODES
                    + "1]}\n")
    with pytest.raises(ValueError, match=rf"{path} holds more than {model_file.MAX_MODEL_NODES} YAML values"):
        load_model(path)
    path.write_text("params: dfki_c1\nfriction: none\nidentification:\n  a: &a [1, 2]\n  b: [*a, *a]\n")
    with pytest.raises(ValueError, match="aliases"):
        load_model(path)
    path.write_text("params: dfki_c1\nfriction: none\nnotes: '" + "a" * (model_file.MAX_MODEL_BYTES - 100) + "'\n")
    assert load_model(path).params == PRESETS["dfki_c1"]  # a long text is cheap and fine
    assert load_model(IDENTIFIED_FILE).identification["recordings"]  # the shipped files are far below


def test_a_realaigym_gear_ratio_of_zero_is_refused_not_read_as_one(tmp_path):
    """DFKI's ``gr`` defaults to 1 only when absent, for a model to compare with and for
    identify's ``--prior`` (both read RealAIGym's yml through model_from_dfki_yaml)."""
    path = tmp_path / "model_parameters.yml"
    base = "m1: 0.5\nm2: 0.6\nl1: 0.2\nl2: 0.3\nr1: 0.2\nr2: 0.25\nI1: 0.03\nI2: 0.05\ng: 9.81\nIr: 6e-5\n"
    path.write_text(base + "gr: 0\n")
    for load in (model_from_dfki_yaml, load_prior):
        with pytest.raises(ValueError, match=rf"{path}.*gr1 \(gear ratio\) must be > 0"):
            load(str(path))
    path.write_text(base)
    assert load_prior(str(path)).gr1 == 1.0 and load_prior(str(path)).Ir1 == 6e-5
    path.write_text(base + "gr: six\n")
    with pytest.raises(ValueError, match=rf"{path}: gr must be a number"):
        model_from_dfki_yaml(path)
    path.write_text(base + "gr: 6\ncf1: -0.1\n")
    with pytest.raises(ValueError, match=rf"{path}: atan law: cf"):
        model_from_dfki_yaml(path)


def test_explicitly_tagged_values_count_against_the_budget_too(tmp_path):
    """The parser asks the resolver only about untagged values; the constructor counts the rest."""
    path = tmp_path / "rig.yaml"
    path.write_text("params: dfki_c1\nfriction: none\nidentification: {x: [" + "!!str a," * model_file.MAX_MODEL_NODES
                    + "b]}\n")
    with pytest.raises(ValueError, match=rf"{path} holds more than {model_file.MAX_MODEL_NODES} YAML values"):
        load_model(path)
