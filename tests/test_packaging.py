"""Installable anywhere: the data the code reads is package data, the `pendubot` command and its
subcommands, cheap imports (what a module loads, not how long: the timing is
``pendubot benchmark startup``), thin scripts."""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from pendubot_gym import data
from pendubot_gym.benchmarks.startup import MISTAKES
from pendubot_gym.cli import main as cli_main
from pendubot_gym.dynamics.friction import atan_law
from pendubot_gym.dynamics.model_file import load_model, model_path
from pendubot_gym.envs import registry
from pendubot_gym.training import zoo

ROOT = Path(__file__).resolve().parents[1]
#: Modules that take seconds to import: none may load before a command has checked its arguments.
HEAVY = ("scipy", "numba", "torch", "stable_baselines3", "matplotlib", "control", "optuna", "pandas")


def loaded_after(statement: str) -> list[str]:
    """The heavy modules a fresh interpreter has loaded after ``statement``."""
    code = f"import sys, json; {statement}; print(json.dumps(sorted(m for m in sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    return sorted({m.split(".")[0] for m in json.loads(out.stdout)} & set(HEAVY))


def test_the_c1_friction_of_the_registry_is_their_law_exactly():
    kwargs = registry.ENV_IDS["pendubot_gym/PendubotC1SwingUpFriction-v0"]
    assert kwargs["coulomb"] == "atan"
    for joint, (b, cf) in registry.C1_FRICTION_LAW.items():
        assert kwargs["friction"][joint] == tuple(float(v) for v in atan_law(b, cf))


def test_import_pendubot_gym_loads_nothing_heavy():
    assert loaded_after("import pendubot_gym") == []


@pytest.mark.parametrize("name", sorted(cli_main.COMMANDS))
def test_every_commands_arguments_module_loads_nothing_heavy(name):
    module = f"{cli_main.ARGS_PACKAGE}.{cli_main.COMMANDS[name].module}"
    assert loaded_after(f"import pendubot_gym.cli.main, {module}; {module}.build_parser()") == []


_MISTAKES = """
import json, sys
from pendubot_gym.benchmarks.startup import MISTAKES
from pendubot_gym.cli.main import main
codes = []
for mistake in MISTAKES:
    if mistake.kind != "bad env kwargs":  # the env's own checks: it loads to run them
        try:
            codes.append(main(list(mistake.argv)))
        except SystemExit as exc:  # argparse's exit on a parse error
            codes.append(exc.code)
print(json.dumps({"codes": codes, "modules": sorted(sys.modules)}))
"""


def test_the_benchmarks_mistakes_are_answered_before_anything_heavy_loads(tmp_path):
    """Each mistake ``pendubot benchmark startup`` times (but a bad env kwarg, which the env
    checks) is answered, exit code 2, with no heavy module loaded: before any work module."""
    out = subprocess.run([sys.executable, "-c", _MISTAKES], capture_output=True, text=True, check=True, cwd=tmp_path,
                         env={**os.environ, "PENDUBOT_DEBUG": ""})
    result = json.loads(out.stdout)
    assert len(result["codes"]) == sum(m.kind != "bad env kwargs" for m in MISTAKES), out.stderr
    assert set(result["codes"]) == {2}, out.stderr
    assert sorted({m.split(".")[0] for m in result["modules"]} & set(HEAVY)) == []
    work = {f"{cli_main.WORK_PACKAGE}.{c.module}" for c in cli_main.COMMANDS.values()}
    assert not work & set(result["modules"])


def _imports_inside_functions(path: Path) -> list[tuple[int, str]]:
    """``(line, module)`` of each import statement inside a function of the file ``path``."""
    found = []
    for function in ast.walk(ast.parse(path.read_text())):
        if isinstance(function, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for node in ast.walk(function):
                if isinstance(node, ast.Import):
                    found += [(node.lineno, alias.name) for alias in node.names]
                elif isinstance(node, ast.ImportFrom):
                    found.append((node.lineno, "." * node.level + (node.module or "")))
    return found


def test_no_project_module_is_imported_inside_a_function():
    """Project modules are imported at the top of a module (only optional third-party packages
    are imported where they are used); :mod:`pendubot_gym.cli.main` loads a command's modules by
    name, after its checks."""
    inside = [f"{path.relative_to(ROOT)}:{line}: {module}"
              for package in ("pendubot_gym", "agents") for path in sorted((ROOT / package).rglob("*.py"))
              for line, module in _imports_inside_functions(path)
              if module.split(".")[0] in ("pendubot_gym", "agents") or module.startswith(".")]
    assert inside == []


def test_the_data_is_package_data():
    package = Path(data.__file__).parent
    for path in (data.reference_config(), data.zoo_config("ppo"), data.model_file("dfki_c1_identified")):
        assert path.is_file() and package in path.parents
    assert data.zoo_algos() == ["ppo", "ppo_fast", "sac", "td3"]
    assert data.model_names() == ["dfki_c1_identified", "dfki_c1_model_1.0"]
    assert data.zoo_config("nope") is None and data.model_file("nope") is None
    from agents.reference import DEFAULT_CONFIG_PATH

    assert DEFAULT_CONFIG_PATH == data.reference_config()
    pyproject = (ROOT / "pyproject.toml").read_text()
    assert '"pendubot_gym.data" = ["*.yaml", "models/*.yaml", "zoo/*.yml"]' in pyproject


def test_shipped_models_and_configs_are_found_by_name():
    assert model_path("dfki_c1_identified") == data.model_file("dfki_c1_identified")
    assert load_model("dfki_c1_identified").name == "dfki_c1_identified"
    with pytest.raises(ValueError, match="does not exist .*the shipped models are dfki_c1_identified"):
        model_path("dfki_c1_nope")
    assert zoo.resolve_config(None, "sac") == data.zoo_config("sac")
    assert zoo.resolve_config("td3", "ppo") == data.zoo_config("td3")
    assert zoo.resolve_config("x/td3", "ppo") == Path("x/td3")
    assert zoo.resolve_config(None, "a2c") is None


def test_the_pendubot_command_lists_its_subcommands_and_refuses_an_unknown_one(capsys):
    assert cli_main.main(["--help"]) == 0
    out = capsys.readouterr().out
    for name in ("compare", "evaluate", "train", "identify", "sweep", "realaigym", "rollout", "reproduce-paper",
                 "benchmark", "elbow-friction", "realaigym-optimize", "realaigym-residual"):
        assert f"  {name} " in out, name
    assert cli_main.main(["evalute", "reference"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown command 'evalute'; did you mean evaluate?" in err


def test_python_m_pendubot_gym_is_the_command():
    res = subprocess.run([sys.executable, "-m", "pendubot_gym", "train", "--algo", "nope", "--env", "x"],
                         capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 2 and res.stderr.startswith("pendubot train: error: argument --algo: invalid choice")


def test_pyproject_installs_the_command_and_its_aliases():
    pyproject = (ROOT / "pyproject.toml").read_text()
    assert 'pendubot = "pendubot_gym.cli.main:main"' in pyproject
    assert 'pendubot-compare = "pendubot_gym.cli.main:compare_alias"' in pyproject
    assert 'pendubot-sweep = "pendubot_gym.cli.main:sweep_alias"' in pyproject


@pytest.mark.parametrize("script", sorted(p.name for p in (ROOT / "scripts").glob("*.py")))
def test_scripts_are_thin_shims(script):
    """A script runs its subcommand: no logic, no sys.path edit (the package is installed)."""
    text = (ROOT / "scripts" / script).read_text()
    tree = ast.parse(text)
    assert "sys.path" not in text
    assert [type(n).__name__ for n in tree.body] == ["Expr", "Import", "ImportFrom", "If"], script
    assert "from pendubot_gym.cli.main import script" in text


def test_evaluate_finds_a_shipped_model_by_name_through_models_dir(tmp_path, monkeypatch, capsys):
    """From a folder without models, ``--models DIR`` finds the shipped model by its name (and
    its record's env id); a name found nowhere is one line naming the places looked."""
    from pendubot_gym.cli import common as cli
    from pendubot_gym.cli import evaluate

    monkeypatch.delenv("PENDUBOT_MODELS", raising=False)
    monkeypatch.chdir(tmp_path)
    report = evaluate.main(["ppo_PendubotSwingUp-v0", "--models", str(ROOT / "models"), "--episodes", "1"])
    assert report["env_id"] == "pendubot_gym/PendubotSwingUp-v0" and report["episodes"] == 1
    capsys.readouterr()
    argv = ["no_such_model", "--env", "pendubot_gym/PendubotSwingUp-v0", "--models", str(ROOT / "models")]
    assert cli.run(evaluate.main, argv, prog="pendubot evaluate") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no_such_model" in err and str(ROOT / "models") in err
