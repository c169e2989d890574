"""The command lines: one line and exit code 2 for a user's mistake, before any work; readable help.

Most cases call ``pendubot_gym.cli.common.run(command.main, argv)`` in this process (what ``pendubot
<command>`` and each script do); a few run the real commands in a subprocess, with a package made
unimportable where the case is a missing extra.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from types import SimpleNamespace

import pytest
import yaml

from pendubot_gym import data
from pendubot_gym.benchmarks import comparison, comparison_run
from pendubot_gym.cli import benchmark, compare, evaluate, reproduce_paper, rollout, sweep, train
from pendubot_gym.cli import common as cli
from pendubot_gym.cli.args import benchmark as benchmark_args
from pendubot_gym.cli.args import compare as compare_args
from pendubot_gym.cli.args import elbow_friction as elbow_friction_args
from pendubot_gym.cli.args import evaluate as evaluate_args
from pendubot_gym.cli.args import identify as identify_args
from pendubot_gym.cli.args import realaigym_residual as realaigym_residual_args
from pendubot_gym.cli.args import reproduce_paper as reproduce_paper_args
from pendubot_gym.cli.args import rollout as rollout_args
from pendubot_gym.cli.args import train as train_args
from pendubot_gym.training import zoo

ROOT = Path(__file__).resolve().parents[1]
SWING_UP = "pendubot_gym/PendubotSwingUp-v0"
MODEL = ROOT / "models" / "ppo_PendubotSwingUp-v0"


#: The commands behind scripts/<name>.py (benchmark_env.py: ``pendubot benchmark env``).
SCRIPTS = {"train": train, "evaluate": evaluate, "rollout": rollout, "reproduce_paper": reproduce_paper,
           "benchmark_env": SimpleNamespace(main=lambda argv: benchmark.main(["env", *argv]))}
#: Their parsers, and those of the other commands (in the commands' argument modules).
PARSERS = {"train": train_args.build_parser(), "evaluate": evaluate_args.build_parser(),
           "rollout": rollout_args.build_parser(), "reproduce_paper": reproduce_paper_args.build_parser(),
           "benchmark_env": benchmark_args.build_env_parser(), "compare": compare_args.build_parser(),
           "benchmark_startup": benchmark_args.build_startup_parser(), "identify": identify_args.build_parser(),
           "benchmark_training": benchmark_args.build_training_parser(),
           "elbow_friction": elbow_friction_args.build_parser(),
           "realaigym_residual": realaigym_residual_args.build_parser()}


def run_main(main, argv, capsys) -> tuple[int, str]:
    """Exit code and stderr of ``main`` run as its script runs it."""
    try:
        code = cli.run(main, argv, prog="cmd")
    except SystemExit as exc:  # argparse's own exit on a parse error
        code = exc.code
    return code, capsys.readouterr().err


def assert_one_line(code: int, err: str, *needles: str) -> None:
    assert code == 2, err
    assert err.endswith("\n") and err.count("\n") == 1, err  # exactly one line
    assert "Traceback" not in err and ": error: " in err
    for needle in needles:
        assert needle in err, (needle, err)


@pytest.fixture
def broken_models(tmp_path) -> dict[str, Path]:
    """Copies of a shipped model: a truncated model.zip, a zip without its data, a truncated
    vecnormalize.pkl."""
    out = {}
    for name in ("trunc_zip", "no_data", "trunc_pkl"):
        out[name] = shutil.copytree(MODEL, tmp_path / name)
    data = (MODEL / "model.zip").read_bytes()
    (out["trunc_zip"] / "model.zip").write_bytes(data[: len(data) // 2])
    with zipfile.ZipFile(MODEL / "model.zip") as src, zipfile.ZipFile(out["no_data"] / "model.zip", "w") as dst:
        for item in src.namelist():
            if item != "data":
                dst.writestr(item, src.read(item))
    stats = (MODEL / "vecnormalize.pkl").read_bytes()
    (out["trunc_pkl"] / "vecnormalize.pkl").write_bytes(stats[: len(stats) // 2])
    return out


# -- the shared helpers -----------------------------------------------------------------------------


def test_argparse_types_refuse_bad_values():
    assert cli.positive_int("3") == 3 and cli.nonnegative_int("0") == 0
    for parse, text in ((cli.positive_int, "0"), (cli.positive_int, "-5"), (cli.positive_int, "1.5"),
                        (cli.nonnegative_int, "-1"), (cli.positive_float, "0"), (cli.positive_float, "nan"),
                        (cli.positive_float, "inf"), (cli.finite_float, "x"), (cli.int_at_least(2), "1")):
        with pytest.raises(argparse.ArgumentTypeError):
            parse(text)
    assert cli.float_above(0.0, inclusive=True)("0") == 0.0
    assert cli.yaml_mapping("{a: {b: 2}}") == {"a": {"b": 2}} and cli.yaml_mapping("") == {}
    with pytest.raises(argparse.ArgumentTypeError, match="not valid YAML"):
        cli.yaml_mapping("{a: [1,")
    with pytest.raises(argparse.ArgumentTypeError, match="must be a mapping"):
        cli.yaml_mapping("[1, 2]")
    assert cli.env_id(SWING_UP) == SWING_UP
    with pytest.raises(argparse.ArgumentTypeError, match="did you mean pendubot_gym/PendubotSwingUp-v0"):
        cli.env_id("pendubot_gym/PendubotSwingUP-v0")


def test_outputs_are_checked_before_the_work(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("x")
    with pytest.raises(cli.UsageError, match="is a file, not a folder"):
        cli.output_dir(afile)
    with pytest.raises(cli.UsageError, match="cannot create or write"):
        cli.output_dir("/proc/x")
    assert cli.output_dir(tmp_path / "a" / "b").is_dir()
    with pytest.raises(cli.UsageError, match="is a folder, not a file"):
        cli.output_file(tmp_path, "--json")
    assert cli.output_file(tmp_path / "c" / "r.json", "--json").parent.is_dir()


def test_require_names_the_extra():
    assert cli.require("json") is json
    with pytest.raises(cli.UsageError, match=r"^no_such_pkg is needed for x$"):
        cli.require("no_such_pkg", "for x")
    cli.EXTRAS["no_such_pkg"] = "render"
    try:
        with pytest.raises(cli.UsageError, match=re.escape("pip install -e '.[render]' -c constraints.txt")):
            cli.require("no_such_pkg.sub")
    finally:
        del cli.EXTRAS["no_such_pkg"]


def test_extras_table_matches_pyproject():
    # the [project.optional-dependencies] table, one `name = ["req", ...]` line per extra (tomllib is 3.11+)
    table = (ROOT / "pyproject.toml").read_text().split("[project.optional-dependencies]")[1].split("\n[")[0]
    extras = {m[1]: re.findall(r'"([^"]+)"', m[2]) for m in re.finditer(r"^(\w+) = \[(.*)\]$", table, re.M)}
    assert {"rl", "render", "zoo", "dev"} <= set(extras)
    module_of = {"stable-baselines3": "stable_baselines3", "rl-zoo3": "rl_zoo3", "python-can": "can",
                 "mini-cheetah-motor-driver-socketcan": "motor_driver"}
    for extra, requirements in extras.items():
        for req in requirements:
            name = re.split(r"[<>=!~\[; ]", req, maxsplit=1)[0].lower().replace("_", "-")
            module = module_of.get(name, name.replace("-", "_"))
            if module in ("ruff", "import_linter"):  # commands (ruff, lint-imports), not modules
                continue
            assert cli.EXTRAS.get(module) == extra, (module, extra)
    assert set(cli.EXTRAS.values()) <= set(extras)


def test_check_env_turns_the_envs_error_into_one_line():
    cli.check_env(SWING_UP, {"torque_limit": 3.0})
    with pytest.raises(cli.UsageError, match="--env-kwargs: .*torque_limit"):
        cli.check_env(SWING_UP, {"torque_limit": -1.0})
    with pytest.raises(cli.UsageError, match="bogus"):
        cli.check_env(SWING_UP, {"bogus": 1})


def test_run_gives_one_line_and_debug_gives_the_traceback(capsys, monkeypatch):
    def main(argv):
        raise cli.UsageError("bad\nthing")

    assert_one_line(*run_main(main, [], capsys), "cmd: error: bad thing")
    with pytest.raises(cli.UsageError):
        cli.run(main, ["--debug"])
    monkeypatch.setenv(cli.DEBUG_ENV, "1")
    with pytest.raises(cli.UsageError):
        cli.run(main, [])
    monkeypatch.setenv(cli.DEBUG_ENV, "0")
    assert cli.run(main, []) == 2
    assert cli.run(lambda argv: None, []) == 0

    def bug(argv):
        raise KeyError("a bug")

    with pytest.raises(KeyError):  # not a user's mistake: the traceback stays
        cli.run(bug, [])


# -- help -------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(PARSERS))
def test_help_documents_every_option_in_plain_text(name):
    parser = PARSERS[name]
    text = parser.format_help()
    flat = " ".join(text.split())
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        assert action.help and len(action.help) > 8, action.dest
        if not action.option_strings or action.required:
            continue
        if action.default is None:
            assert "(default: " in action.help, (action.dest, action.help)  # says what happens without it
        elif action.nargs != 0:  # flags are off unless given
            assert f"(default: {action.default})" in flat, action.dest
    assert "``" not in text and ":class:" not in text and ":func:" not in text
    assert not re.search(r"\bhere\b|this machine|~\s*\d+ ?min", text), text


# -- bad inputs: one line, exit code 2 -------------------------------------------------------------


@pytest.mark.parametrize("argv, needle", [
    (["--total-steps", "0"], "--total-steps: must be >= 1, got 0"),
    (["--total-steps", "-5"], "--total-steps: must be >= 1, got -5"),
    (["--n-envs", "0"], "--n-envs: must be >= 1, got 0"),
    (["--hyperparams", "{bogus: 1}"], "'bogus' is neither an RL Zoo setting nor an argument of PPO"),
    (["--hyperparams", "{batch_sise: 64}"], "did you mean batch_size"),
    (["--hyperparams", "{learning_rate: lin_x}"], "--hyperparams: learning_rate must be a number in (0, inf)"),
    (["--hyperparams", "{gamma: 2.0}"], "--hyperparams: gamma 2.0 is out of range: a discount factor in (0, 1]"),
    (["--hyperparams", "{gamma: 0}"], "gamma 0 is out of range"),
    (["--hyperparams", "{batch_size: 0}"], "--hyperparams: batch_size 0 is out of range"),
    (["--hyperparams", "{n_steps: 12.5}"], "--hyperparams: n_steps must be an integer"),
    (["--hyperparams", "{gae_lambda: fast}"], "--hyperparams: gae_lambda must be a number"),
    (["--hyperparams", "{learning_rate: lin_-1}"], "learning_rate 'lin_-1' is out of range"),
    (["--hyperparams", "{ent_coef: auto}"], "ent_coef 'auto' (automatic entropy) is SAC's and TQC's, not PPO's"),
    (["--env-kwargs", '{"torqe_limit": 3}'], "--env-kwargs: unknown pendubot env argument 'torqe_limit' "
                                             "(did you mean 'torque_limit'"),
    (["--env-kwargs", "{torque_limit: -1}"], "--env-kwargs: torque_limit"),
    (["--env-kwargs", "{a: [1,"], "--env-kwargs: not valid YAML"),
    (["--config", "/nonexistent.yml"], "--config /nonexistent.yml"),
])
def test_train_refuses_bad_input(capsys, tmp_path, argv, needle, monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("the training started before the input was checked")

    monkeypatch.setattr(train, "train", refuse)  # the training itself, after every check
    base = ["--algo", "ppo", "--env", "pendubot_gym/PendubotBalance-v0", "--out", str(tmp_path / "run")]
    code, err = run_main(SCRIPTS["train"].main, base + argv, capsys)
    assert_one_line(code, err, needle)
    assert "was raised from the environment creator" not in err
    assert not (tmp_path / "run" / "model.zip").exists()


def test_the_shipped_zoo_files_pass_the_range_checks():
    for algo in ("ppo", "sac", "td3"):
        for env_id, entry in yaml.safe_load(data.zoo_config(algo).read_text()).items():
            zoo.check_values(entry, env_id, algo)
    zoo.check_values({"ent_coef": "auto_0.1", "gamma": 1, "learning_rate": "lin_3e-4"}, "x", "sac")


def test_train_refuses_an_out_file_an_unknown_env_and_algo(capsys, tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("x")
    train = SCRIPTS["train"].main
    assert_one_line(*run_main(train, ["--algo", "ppo", "--env", SWING_UP, "--out", str(afile)], capsys),
                    "is a file, not a folder")
    assert_one_line(*run_main(train, ["--algo", "ppo", "--env", "Pendubot-v9"], capsys), "unknown env id")
    assert_one_line(*run_main(train, ["--algo", "dqn", "--env", SWING_UP], capsys), "invalid choice: 'dqn'")


def test_evaluate_refuses_bad_models_and_input(capsys, tmp_path, broken_models):
    evaluate = SCRIPTS["evaluate"].main
    env = ["--env", SWING_UP, "--episodes", "2"]
    cases = [
        ([str(broken_models["trunc_zip"]), *env], "trunc_zip/model.zip: not a readable SB3 model zip"),
        ([str(broken_models["no_data"]), *env], "no_data/model.zip: not a readable SB3 model zip"),
        ([str(broken_models["trunc_pkl"]), *env], "trunc_pkl/vecnormalize.pkl: not a readable VecNormalize"),
        ([f"hybrid:{broken_models['trunc_pkl']}", *env], "vecnormalize.pkl"),
        ([str(tmp_path / "none"), *env], "no SB3 model at"),
        ([str(tmp_path / "none")], "--env is required"),
        (["reference", "--episodes", "2"], "--env is required: a reference policy (reference) does not name the env"),
        (["reference:extended@dfki_c1"], "--env is required: a reference policy"),
        (["reference", "--env", SWING_UP, "--env-kwargs", '{"torqe_limit": 3}'],
         "unknown pendubot env argument 'torqe_limit' (did you mean 'torque_limit'"),
        (["reference", "--env", SWING_UP, "--episodes", "0"], "--episodes: must be >= 1, got 0"),
        (["reference", "--env", SWING_UP, "--env-kwargs", "{a: [1,"], "--env-kwargs: not valid YAML"),
        (["reference", "--env", SWING_UP, "--env-kwargs", "{delay: -2}"], "--env-kwargs: delay"),
        (["reference", "--env", "pendubot_gym/Nope-v0"], "unknown env id"),
        (["reference", "--env", SWING_UP, "--hold", "11"], "--hold 11 s is longer than the 10 s episodes"),
        (["reference", "--env", SWING_UP, "--json", str(tmp_path)], "--json"),
        (["reference:nope", "--env", SWING_UP], "policy 'reference:nope': unknown reference variant 'nope'; valid"),
    ]
    for argv, needle in cases:
        code, err = run_main(evaluate, argv, capsys)
        assert_one_line(code, err, needle)
        assert "record.json" not in err or "none" in argv[0], err
        assert "was raised from the environment creator" not in err


def test_evaluate_and_train_refuse_bad_model_files_and_episode_lengths_in_one_line(capsys, tmp_path):
    """A model file in --env-kwargs that is a folder, empty, binary or whose contents are wrong,
    and an episode length Gymnasium would read as none: one line naming it, exit code 2."""
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(b"\x00\xff\xfe")
    slow = tmp_path / "delay.yaml"
    slow.write_text("params: dfki_c1\nfriction: none\nactuation_delay: 100\n")
    cases = [
        ({"model": str(tmp_path)}, f"model file {tmp_path} is a directory"),
        ({"model": ""}, "model file path is empty"),
        ({"model": str(binary)}, f"model file {binary} is not UTF-8 text"),
        ({"model": str(slow)}, f"actuation_delay of model file {slow}"),
        ({"max_episode_steps": -1}, "max_episode_steps must be an integer >= 1"),
        ({"max_episode_steps": 0}, "max_episode_steps must be an integer >= 1"),
        ({"max_episode_steps": True}, "max_episode_steps must be an integer >= 1"),
        ({"elbow_compensation": {1: 0, "a": 0}}, "unknown elbow_compensation key(s)"),
    ]
    for kwargs, needle in cases:
        text = json.dumps(kwargs).replace('"1"', "1")  # YAML: the key 1 an integer
        assert_one_line(*run_main(SCRIPTS["evaluate"].main, ["reference", "--env", SWING_UP, "--episodes", "1",
                                                              "--env-kwargs", text], capsys), "--env-kwargs", needle)
        assert_one_line(*run_main(SCRIPTS["train"].main, ["--algo", "ppo", "--env", SWING_UP, "--env-kwargs", text,
                                                           "--out", str(tmp_path / "run")], capsys), needle)
    assert not (tmp_path / "run" / "model.zip").exists()


def test_rollout_and_reproduce_refuse_bad_input(capsys, tmp_path, broken_models):
    rollout, reproduce = SCRIPTS["rollout"].main, SCRIPTS["reproduce_paper"].main
    assert_one_line(*run_main(rollout, ["--seconds", "-1"], capsys), "--seconds: must be > 0, got -1")
    assert_one_line(*run_main(rollout, ["--frames", "0"], capsys), "--frames: must be >= 1, got 0")
    assert_one_line(*run_main(rollout, ["--out", str(tmp_path)], capsys), "is a folder, not a file")
    # the format is checked before the episode runs, not by matplotlib after it
    assert_one_line(*run_main(rollout_args.parse, ["--out", str(tmp_path / "r6.txt")], capsys),
                    "r6.txt: the extension must be one of .png, .pdf, .svg, .jpg (got .txt)")
    assert_one_line(*run_main(rollout, ["--policy", str(broken_models["trunc_zip"]), "--out",
                                        str(tmp_path / "r.png")], capsys), "model.zip")
    assert not (tmp_path / "r.png").exists()
    assert_one_line(*run_main(reproduce, ["--out", "/proc/x"], capsys), "--out /proc/x: cannot create or write")
    assert_one_line(*run_main(reproduce, ["--out", str(tmp_path), "--workers", "0"], capsys), "--workers")
    assert_one_line(*run_main(SCRIPTS["benchmark_env"].main, ["--steps", "0"], capsys), "--steps")


@pytest.fixture
def no_policy_runs(monkeypatch):
    """Fail the test if compare starts any work (warm-up or a policy's protocol)."""

    def refuse(*args, **kwargs):
        raise AssertionError("a policy ran before the input was checked")

    monkeypatch.setattr(comparison_run, "warm_up", refuse)
    monkeypatch.setattr(comparison, "evaluate_policy", refuse)


def test_compare_refuses_bad_input_before_any_policy_runs(capsys, tmp_path, broken_models, no_policy_runs):
    afile = tmp_path / "afile"
    afile.write_text("x")
    out = ["--out", str(tmp_path / "cmp")]
    cases = [
        (["--levels", "0"], "--levels: must be >= 2, got 0"),
        (["--episodes", "-3"], "--episodes: must be >= 1, got -3"),
        (["--duration", "-1"], "--duration: must be > 0, got -1"),
        (["--duration", "1.5"], "--duration must be longer than 2 s"),
        (["--repeats", "0"], "--repeats"),
        (["--plant", "nope"], "invalid choice"),
        (["--policies", "reference", str(broken_models["trunc_zip"])], "model.zip: not a readable SB3 model"),
        (["--policies", f"hybrid:{broken_models['trunc_pkl']}"], "vecnormalize.pkl"),
    ]
    for argv, needle in cases:
        assert_one_line(*run_main(compare.main, out + argv, capsys), needle)
    assert not (tmp_path / "cmp").exists()
    assert_one_line(*run_main(compare.main, ["--out", str(afile)], capsys), f"--out {afile} is a file")
    assert_one_line(*run_main(compare.main, ["--out", "/proc/x"], capsys), "--out /proc/x: cannot create")


def test_compare_lists_the_valid_policies_and_the_models_it_found(capsys, tmp_path, no_policy_runs):
    code, err = run_main(compare.main, ["--policies", "reference", "bogus", "--out", str(tmp_path)], capsys)
    assert_one_line(code, err, "unknown policy 'bogus'", "on --plant eom2015 use reference, reference:lqr, "
                    "reference:plain", "hybrid:<model folder>")
    for spec in compare_args.default_policies("eom2015")[3:]:  # every shipped model (hybrids: by their form)
        assert spec in err or spec.startswith("hybrid:")
    # only what suits the plant, and short
    assert "reference:extended" not in err and "extended-hybrid" not in err and len(err) < 400
    code, err = run_main(compare.main, ["--plant", "dfki_c1", "--policies", "bogus", "--out", str(tmp_path)], capsys)
    assert_one_line(code, err, "on --plant dfki_c1 use", "reference:extended", "extended-hybrid:<model folder>")
    assert "models/ppo_PendubotSwingUp-v0" not in err


# -- the real commands ------------------------------------------------------------------------------

_BLOCKED_RUN = r"""
import importlib.abc, runpy, sys
blocked = set(sys.argv[1].split(","))


class Blocker(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in blocked:
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None


sys.meta_path.insert(0, Blocker())
sys.argv = sys.argv[2:]
runpy.run_path(sys.argv[0], run_name="__main__")
"""


def command(script: str, *argv: str, blocked: tuple[str, ...] = ("no_such_module",)) -> tuple[int, str]:
    """Run ``scripts/<script>.py argv`` in a fresh interpreter where ``blocked`` cannot be imported."""
    result = subprocess.run([sys.executable, "-c", _BLOCKED_RUN, ",".join(blocked),
                             str(ROOT / "scripts" / f"{script}.py"), *argv],
                            capture_output=True, text=True, timeout=300, cwd=ROOT)
    return result.returncode, result.stderr


@pytest.mark.slow
def test_commands_name_the_missing_extra(tmp_path):
    hint = "-c constraints.txt"
    assert_one_line(*command("compare", "--quick", "--out", str(tmp_path / "c"), blocked=("matplotlib",)),
                    "matplotlib is needed for the report's plots: pip install -e '.[render]'", hint)
    assert not (tmp_path / "c").exists()
    assert_one_line(*command("compare", "--quick", "--out", str(tmp_path / "c"), blocked=("stable_baselines3",)),
                    "stable_baselines3 is needed to run models/", "pip install -e '.[rl]'")
    assert_one_line(*command("rollout", "--out", str(tmp_path / "r.png"), blocked=("pygame",)),
                    "pygame is needed to render the frames: pip install -e '.[render]'")
    assert_one_line(*command("evaluate", "reference", "--env", SWING_UP, "--episodes", "1", "--video",
                             str(tmp_path / "v"), blocked=("moviepy",)), "moviepy is needed for --video")
    assert_one_line(*command("train", "--algo", "ppo", "--env", SWING_UP, blocked=("stable_baselines3",)),
                    "stable_baselines3 is needed to train: pip install -e '.[rl]'")


def test_commands_exit_2_with_one_line():
    assert_one_line(*command("compare", "--policies", "bogus"), "unknown policy 'bogus'")
    assert_one_line(*command("reproduce_paper", "--out", "/proc/x"), "--out /proc/x")
    assert_one_line(*command("benchmark_env", "--steps", "0"), "--steps: must be >= 1")
    code, err = command("compare", "--policies", "bogus", "--debug")
    assert code == 1 and "Traceback" in err and "UsageError: unknown policy 'bogus'" in err


def test_compare_plant_choices_are_the_protocols_plants():
    assert sorted(compare_args.PLANT_NAMES) == sorted(comparison.PLANTS)


def test_probe_output_dir_checks_and_leaves_nothing(tmp_path):
    cli.probe_output_dir(tmp_path / "a" / "b")
    assert not (tmp_path / "a").exists()
    with pytest.raises(cli.UsageError, match="--out /proc/x: cannot create"):
        cli.probe_output_dir("/proc/x")
    afile = tmp_path / "f"
    afile.write_text("x")
    with pytest.raises(cli.UsageError, match="is a file"):
        cli.probe_output_dir(afile)
    cli.probe_output_dir(tmp_path)
    assert tmp_path.is_dir()


def test_sweep_status_and_report_on_a_fresh_out_create_nothing(capsys, tmp_path):
    grid, out, report_out = str(ROOT / "configs" / "sweep" / "ppo_swingup.yml"), tmp_path / "fresh", tmp_path / "rep"
    code, _ = run_main(sweep.main, ["status", grid, "--out", str(out)], capsys)
    assert code == 0 and not out.exists()  # a read-only command: no study.db
    assert_one_line(*run_main(sweep.main, ["report", grid, "--out", str(out), "--report-out", str(report_out)], capsys),
                    "sweep ppo_swingup: no cell is complete (0 of 10), nothing to report")
    assert not out.exists() and not (report_out / "report.md").exists()


def test_a_sweep_report_never_replaces_a_better_or_another_studys_report(tmp_path):
    shipped = (ROOT / "reports" / "sweep_ppo_swingup" / "report.md").read_text()
    folder = tmp_path / "rep"
    folder.mkdir()
    sweep.check_report_out(folder, "ppo_swingup", 1, 10)  # an empty folder takes any report
    (folder / "report.md").write_text(shipped)
    sweep.check_report_out(folder, "ppo_swingup", 10, 10)  # the same study, as complete: replaced
    for study, complete, needle in (("other", 10, "holds the report of sweep ppo_swingup, not other"),
                                    ("ppo_swingup", 3, "holds a report of 10 of 10 complete cells, this study has 3")):
        with pytest.raises(cli.UsageError, match=re.escape(needle)):
            sweep.check_report_out(folder, study, complete, 10)
    (folder / "report.md").write_text("# Notes\n")
    with pytest.raises(cli.UsageError, match="not a sweep report"):
        sweep.check_report_out(folder, "ppo_swingup", 10, 10)
