"""The policy spec grammar (one parser), the model search path, and one loader for every kind."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import pendubot_gym  # noqa: F401
from agents.extended import ExtendedReferencePolicy
from agents.reference import ReferencePolicy
from pendubot_gym.benchmarks.comparison import PLANTS, policy_tasks
from pendubot_gym.cli import common as pcli
from pendubot_gym.cli import compare as compare_cli
from pendubot_gym.cli.args import compare as compare_args
from pendubot_gym.cli.args import evaluate as evaluate_args
from pendubot_gym.policies import search
from pendubot_gym.policies.controller_folder import FallbackPolicy
from pendubot_gym.policies.grammar import FORMS, PolicySpec, parse_spec
from pendubot_gym.policies.hybrid import HybridPolicy
from pendubot_gym.policies.residual import ResidualPolicy
from pendubot_gym.policies.sb3 import SB3ModelPolicy
from pendubot_gym.policies.search import locate, record_file
from pendubot_gym.policies.spec import load_policy

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"
SWING = "ppo_PendubotSwingUp-v0"

# -- the grammar ------------------------------------------------------------------------------------

PARSED = {
    "reference": PolicySpec("reference", variant="paper"),
    "reference:paper": PolicySpec("reference", variant="paper"),
    "reference:observer": PolicySpec("reference", variant="paper"),
    "reference:lqr": PolicySpec("reference", variant="lqr"),
    "reference:plain": PolicySpec("reference", variant="plain"),
    "reference:extended": PolicySpec("reference", variant="extended"),
    "reference@dfki_c1": PolicySpec("reference", variant="paper", design="dfki_c1"),
    "reference:lqr@dfki_c1": PolicySpec("reference", variant="lqr", design="dfki_c1"),
    "reference:plain@continuous": PolicySpec("reference", variant="plain", design="continuous"),
    "reference:extended@dfki_c1": PolicySpec("reference", variant="extended", design="dfki_c1"),
    "models/ppo_PendubotSwingUp-v0": PolicySpec("folder", folder="models/ppo_PendubotSwingUp-v0"),
    "ppo_PendubotSwingUp-v0": PolicySpec("folder", folder="ppo_PendubotSwingUp-v0"),
    "/abs/run": PolicySpec("folder", folder="/abs/run"),
    "runs/td3:best": PolicySpec("folder", folder="runs/td3", file="best_model.zip"),
    "td3_x:best": PolicySpec("folder", folder="td3_x", file="best_model.zip"),
    "runs/td3/model_300000_steps.zip": PolicySpec("folder", folder="runs/td3", file="model_300000_steps.zip"),
    "model.zip": PolicySpec("folder", folder=".", file="model.zip"),
    "hybrid:models/ppo_PendubotSwingUp-v0": PolicySpec("hybrid", folder="models/ppo_PendubotSwingUp-v0"),
    "hybrid:models/x@dfki_c1": PolicySpec("hybrid", design="dfki_c1", folder="models/x"),
    "hybrid:models/x:best@dfki_c1": PolicySpec("hybrid", design="dfki_c1", folder="models/x", file="best_model.zip"),
    "extended-hybrid:models/x": PolicySpec("extended-hybrid", folder="models/x"),
    "extended-hybrid:/a/b/m.zip@dfki_c1": PolicySpec("extended-hybrid", design="dfki_c1", folder="/a/b", file="m.zip"),
    # a folder may hold '@': after a hybrid's last '@' the design, unless it is the rest of the path
    "hybrid:/runs/a@2": PolicySpec("hybrid", design="2", folder="/runs/a"),
    "hybrid:/runs/a@2/": PolicySpec("hybrid", folder="/runs/a@2"),
    "hybrid:/runs/a@2/model.zip": PolicySpec("hybrid", folder="/runs/a@2", file="model.zip"),
    "hybrid:/runs/a@2:best": PolicySpec("hybrid", folder="/runs/a@2", file="best_model.zip"),
    "hybrid:/runs/a@2/m.zip@dfki_c1": PolicySpec("hybrid", design="dfki_c1", folder="/runs/a@2", file="m.zip"),
    "extended-hybrid:/runs/a@2:best@dfki_c1": PolicySpec("extended-hybrid", design="dfki_c1", folder="/runs/a@2",
                                                         file="best_model.zip"),
    "hybrid:/runs/x@y.zip": PolicySpec("hybrid", folder="/runs", file="x@y.zip"),
    "runs/a@2/": PolicySpec("folder", folder="runs/a@2"),
}


@pytest.mark.parametrize("text", PARSED)
def test_every_form_parses_to_its_spec_and_back(text):
    spec = parse_spec(text)
    assert spec == PARSED[text]
    assert parse_spec(str(spec)) == spec  # the canonical text names the same spec


@pytest.mark.parametrize("text, why", [
    ("", "empty"),
    (" reference", "blank at an end"),
    ("reference@", "name a design after '@'"),
    ("reference:", "unknown reference variant ''"),
    ("reference:foo", "unknown reference variant 'foo'"),
    ("reference:lqr:best", "unknown reference variant 'lqr:best'"),
    ("reference@x:lqr", "a design is a name"),
    ("reference@a b", "a design is a name"),
    ("hybrid:", "name a folder"),
    ("hybrid:@dfki_c1", "name a folder"),
    ("hybrid:models/x@", "name a design after '@'"),
    ("extended-hybrid::best", "name a folder"),
    ("hybird:models/x", "unknown kind 'hybird'"),
    (":best", "name a folder"),
])
def test_a_bad_spec_is_one_line_naming_the_valid_forms(text, why):
    with pytest.raises(ValueError) as err:
        parse_spec(text)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(f"policy {text!r}: ") and why in msg
    assert msg.endswith(f"valid forms: {FORMS}")
    for form in ("reference[:paper|:lqr|:plain|:extended][@<design>]", "<folder>[:best]", "hybrid:<folder>",
                 "extended-hybrid:<folder>"):
        assert form in msg


def test_a_hybrid_folder_whose_name_holds_an_at_is_written_back_with_a_slash():
    spec = PolicySpec("hybrid", folder="/runs/a@2")
    assert str(spec) == "hybrid:/runs/a@2/" and parse_spec(str(spec)) == spec
    assert str(PolicySpec("hybrid", folder="/runs/a@2", design="dfki_c1")) == "hybrid:/runs/a@2@dfki_c1"
    assert parse_spec("hybrid:/runs/a@2@dfki_c1") == PolicySpec("hybrid", design="dfki_c1", folder="/runs/a@2")


def test_a_hybrid_folder_with_an_at_is_found_and_written_without_the_slash_is_explained(tmp_path):
    folder = _model_dir(tmp_path / "run@3")
    found = locate(f"hybrid:{folder}/@dfki_c1")
    assert (found.folder, found.design) == (str(folder.resolve()), "dfki_c1")
    assert locate(f"hybrid:{folder}/model.zip").folder == str(folder.resolve())
    with pytest.raises(FileNotFoundError, match=rf"the folder '{folder}' exists: .*hybrid:{folder}/\)"):
        locate(f"hybrid:{folder}")


def test_parsing_reads_no_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert parse_spec("models/nowhere:best").folder == "models/nowhere"  # no folder needed to parse


# -- the search path --------------------------------------------------------------------------------


def _model_dir(path: Path, file: str = "model.zip") -> Path:
    path.mkdir(parents=True)
    (path / file).write_bytes(b"")
    return path


def test_the_search_order_is_as_written_then_the_variable_then_local_models(tmp_path, monkeypatch):
    cwd, first, second = tmp_path / "cwd", tmp_path / "first", tmp_path / "second"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    monkeypatch.setenv(search.ENV_VAR, os.pathsep.join([str(first), "", str(second)]))
    local = _model_dir(cwd / "models" / "m")
    assert search.find_folder("m", ("model.zip",)) == local.resolve()  # ./models last, but the only one
    in_second = _model_dir(second / "m")
    assert search.find_folder("m", ("model.zip",)) == in_second.resolve()
    in_first = _model_dir(first / "m")
    assert search.find_folder("m", ("model.zip",)) == in_first.resolve()
    written = _model_dir(cwd / "m")
    assert search.find_folder("m", ("model.zip",)) == written.resolve()  # as written wins
    # 'models/<name>' is also looked for as '<name>' in each directory
    assert search.find_folder("models/m", ("model.zip",)) == local.resolve()  # as written: ./models/m
    (local / "model.zip").unlink()
    assert search.find_folder("models/m", ("model.zip",)) == in_first.resolve()
    # a directory without the file needed does not count
    with pytest.raises(FileNotFoundError):
        search.find_folder("m", ("controller.yaml",))
    assert search.candidates("m") == [Path("m"), first / "m", second / "m", Path("models") / "m"]
    assert search.candidates(str(tmp_path / "abs")) == [tmp_path / "abs"]  # an absolute path: as written only


def test_a_folder_not_found_is_one_line_naming_the_spec_and_every_place(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv(search.ENV_VAR, str(tmp_path / "zoo"))
    env = gym.make("pendubot_gym/PendubotSwingUp-v0")
    for spec in ("nowhere", "hybrid:models/nowhere@dfki_c1", "nowhere:best"):
        with pytest.raises(FileNotFoundError) as err:
            load_policy(spec, env)
        msg = str(err.value)
        folder = parse_spec(spec).folder
        assert "\n" not in msg and msg.startswith(f"policy {spec!r}: no SB3 model") and f" at {folder!r}: " in msg
        for place in search.candidates(folder):
            assert str(place) in msg
        assert search.ENV_VAR in msg and "--models DIR" in msg
    assert "no folder with best_model.zip in" in msg


def test_use_models_dir_goes_first_and_refuses_a_non_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv(search.ENV_VAR, str(tmp_path / "later"))
    _model_dir(tmp_path / "later" / "m")
    given = _model_dir(tmp_path / "given" / "m").parent
    assert search.use_models_dir("given") == given.resolve()
    assert os.environ[search.ENV_VAR].split(os.pathsep) == [str(given.resolve()), str(tmp_path / "later")]
    assert search.find_folder("m", ("model.zip",)) == (given / "m").resolve()
    with pytest.raises(ValueError, match=r"^--models nope: not a directory$"):
        search.use_models_dir("nope")


def test_model_folders_lists_each_name_once_in_search_order(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv(search.ENV_VAR, str(tmp_path / "zoo"))
    first = _model_dir(tmp_path / "zoo" / "b")
    _model_dir(tmp_path / "models" / "b")
    _model_dir(tmp_path / "models" / "a")
    _model_dir(tmp_path / "models" / "c", "controller.yaml")
    assert search.model_folders() == {"a": Path("models") / "a", "b": first}
    assert list(search.model_folders(("controller.yaml",))) == ["c"]


def test_a_shipped_model_is_found_from_another_directory_through_the_variable(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    env = gym.make("pendubot_gym/PendubotSwingUp-v0")
    monkeypatch.delenv(search.ENV_VAR, raising=False)
    with pytest.raises(FileNotFoundError, match="no SB3 model at 'models/ppo_PendubotSwingUp-v0'"):
        load_policy(f"models/{SWING}", env)
    monkeypatch.setenv(search.ENV_VAR, str(MODELS))
    obs = np.array([[0.0, -1.0, 1.0, 0.0, 0.1, -0.2], [1.0, 0.0, 0.0, 1.0, 0.0, 0.3]])
    expected, _ = SB3ModelPolicy.load(MODELS / SWING).predict(obs)
    for spec in (SWING, f"models/{SWING}", f"models/{SWING}/model.zip"):
        policy = load_policy(spec, env)
        assert isinstance(policy, SB3ModelPolicy)
        np.testing.assert_array_equal(policy.predict(obs)[0], expected)
    assert isinstance(load_policy(f"hybrid:{SWING}", env), HybridPolicy)
    assert locate(f"hybrid:models/{SWING}").folder == str((MODELS / SWING).resolve())
    assert record_file(f"models/{SWING}") == (MODELS / SWING / "record.json").resolve()
    assert policy_tasks("models/ppo_PendubotBalanceRandomized-v0") == ("balance",)


def test_the_shipped_defaults_resolve_from_an_empty_folder_in_a_fresh_interpreter(tmp_path):
    """As after ``pip install`` outside the checkout: no repository look-up, only the search path."""
    code = ("from pendubot_gym.benchmarks.realaigym import protocol as rp; "
            "from pendubot_gym.cli.args.compare import default_policies; "
            "specs = default_policies('eom2015'); assert 'models/ppo_PendubotSwingUp-v0' in specs, specs; "
            "print(type(rp.make_policy('models/realaigym_residual_ppo')).__name__)")
    env = dict(os.environ, PYTHONPATH=str(ROOT), PENDUBOT_MODELS=str(MODELS))
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "ResidualPolicy"
    env.pop("PENDUBOT_MODELS")
    code = "from pendubot_gym.cli.args.compare import default_policies; print(default_policies('eom2015'))"
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=300)
    assert out.stdout.strip() == "['reference', 'reference:lqr', 'reference:plain']"  # no models found


# -- one loader for every kind ----------------------------------------------------------------------


def _env(plant: str = "eom2015"):
    return gym.make(PLANTS[plant].env_id, **PLANTS[plant].env_kwargs)


def test_every_reference_variant_builds_what_it_names():
    env = _env()
    built = {s: load_policy(s, env) for s in ("reference", "reference:observer", "reference:lqr", "reference:plain")}
    assert all(type(p) is ReferencePolicy for p in built.values())
    assert [(p.use_observer, p.robust_swing_up) for p in built.values()] == [(True, True), (True, True),
                                                                            (False, True), (False, False)]
    assert load_policy("reference:plain@dfki_c1", _env("dfki_c1")).design == "dfki_c1"
    assert isinstance(load_policy("reference:extended", _env("dfki_c1")), ExtendedReferencePolicy)


def test_a_plants_reference_design_applies_unless_the_spec_names_one():
    plant = PLANTS["dfki_c1"]
    assert plant.reference_overrides == {"design": "dfki_c1"}
    env = _env()  # the eom2015 arm, so that the default design and dfki_c1's differ
    for spec in ("reference", "reference:paper", "reference:lqr", "reference:plain"):
        assert load_policy(spec, env).design == "discrete"
        assert load_policy(spec, env, plant.reference_overrides).design == "dfki_c1"
        assert load_policy(f"{spec}@continuous", env, plant.reference_overrides).design == "continuous"
    hybrid = load_policy(f"hybrid:models/{SWING}", env, plant.reference_overrides)
    assert isinstance(hybrid, HybridPolicy) and hybrid.design == "dfki_c1"
    assert load_policy(f"hybrid:models/{SWING}@continuous", env, plant.reference_overrides).design == "continuous"
    # other override keys are deep-merged into the plant's design
    tuned = load_policy("reference", env, {"design": "discrete", "swing_up": {"KP": 1.5}})
    assert tuned.settings["swing_up"]["KP"] == 1.5
    # the extended reference's designs are its own: a plant's ReferencePolicy design is not passed
    ext = load_policy("reference:extended", _env("dfki_c1"), plant.reference_overrides)
    assert isinstance(ext, ExtendedReferencePolicy)


def test_a_controller_folder_and_its_fallback_are_built_on_the_same_env():
    env = _env("dfki_c1")
    tvlqr = load_policy("models/realaigym_trajopt_tvlqr", env, PLANTS["dfki_c1"].reference_overrides)
    assert isinstance(tvlqr, FallbackPolicy) and type(tvlqr.fallback) is ReferencePolicy
    assert tvlqr.fallback.design == "dfki_c1" and tvlqr.fallback.model.control_dt == 0.002
    assert locate("models/realaigym_trajopt_tvlqr").kind == "controller"
    assert locate("models/ppo_PendubotSwingUp-v0").kind == "sb3"
    residual = load_policy("models/realaigym_residual_ppo", env, PLANTS["dfki_c1"].reference_overrides)
    assert isinstance(residual, ResidualPolicy) and isinstance(residual.base, FallbackPolicy)


def test_a_policy_object_is_returned_as_a_policy():
    policy = load_policy("reference", _env())
    assert load_policy(policy, None) is policy
    assert load_policy(parse_spec("reference:lqr"), _env()).use_observer is False


# -- one grammar for every command ------------------------------------------------------------------

#: Specs every command that takes a policy must treat alike: on each plant, accepted by all
#: (``None``) or refused by all with the reason given. ``<AT>`` is a copy of a model folder whose
#: name holds an ``@``.
ACROSS_COMMANDS = {
    "reference@dfki_c1": (None, None),
    "reference:lqr@discrete": ("reference design 'discrete' does not suit this plant", None),
    f"hybrid:models/{SWING}@dfki_c1": (None, None),
    "hybrid:<AT>/@dfki_c1": (None, None),
    "hybrid:<AT>/model.zip@dfki_c1": (None, None),
    "reference@nosuch": ("unknown reference design 'nosuch'",) * 2,
    f"hybrid:models/{SWING}@nosuch": ("unknown reference design 'nosuch'",) * 2,
    "hybrid:models/nowhere@dfki_c1": ("models/nowhere",) * 2,  # the folder named, with or without quotes
    "reference:nope": ("unknown reference variant 'nope'",) * 2,
}
#: The commands of each plant: (command, compare's arguments or evaluate's env id).
COMMANDS = (
    [("compare --plant dfki_c1", ["--plant", "dfki_c1"]),
     ("compare --protocol realaigym-v2", ["--protocol", "realaigym-v2"]),
     ("evaluate", "pendubot_gym/PendubotC1SwingUpFriction-v0")],
    [("compare", []), ("evaluate", "pendubot_gym/PendubotSwingUp-v0")],
)


def _answer(check) -> str | None:
    """None when ``check()`` accepts, else its one-line usage error."""
    try:
        check()
    except pcli.UsageError as exc:
        message = str(exc)
        assert "\n" not in message
        return message
    return None


@pytest.mark.parametrize("spec", ACROSS_COMMANDS)
def test_compare_evaluate_and_the_realaigym_protocol_accept_or_refuse_a_spec_alike(spec, tmp_path, monkeypatch):
    """Each command's checks and its policies built once, as before its episodes: ``compare``
    (the project's protocol), ``compare --protocol realaigym-v2`` and ``evaluate``, on the C.1
    plant and on the paper's."""
    monkeypatch.chdir(ROOT)
    at = tmp_path / "run@2"
    at.mkdir()
    for name in ("model.zip", "vecnormalize.pkl", "record.json"):
        (at / name).write_bytes((MODELS / SWING / name).read_bytes())
    text = spec.replace("<AT>", str(at))

    def compare(arguments):
        args = compare_args.parse([*arguments, "--policies", text, "--out", str(tmp_path / "out"), "--no-progress"])
        compare_cli.validate(args)

    def evaluate(env_id):
        args = evaluate_args.parse([text, "--env", env_id])
        with pcli.user_errors(FileNotFoundError, ValueError, prefix=f"policy {text!r}: "):
            load_policy(args.policy, gym.make(args.env))

    for commands, why in zip(COMMANDS, ACROSS_COMMANDS[spec], strict=True):
        for command, how in commands:
            answer = _answer(lambda how=how: evaluate(how) if isinstance(how, str) else compare(how))
            if why is None:
                assert answer is None, f"{command} refused {text}: {answer}"
            else:
                assert answer is not None and why in answer and text in answer, f"{command}: {answer}"
