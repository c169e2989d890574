"""pendubot realaigym (scripts/realaigym.py): the scorer and the benchmark from the command line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pendubot_gym.benchmarks.realaigym import scoring as sc
from pendubot_gym.cli import realaigym, realaigym_optimize
from pendubot_gym.cli.args import realaigym as realaigym_args
from pendubot_gym.cli.args import realaigym_optimize as realaigym_optimize_args
from pendubot_gym.training import trajopt

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "realaigym"


@pytest.fixture(scope="module")
def cli():
    return realaigym


def test_score_writes_the_published_scores(cli, tmp_path, capsys):
    f = DATA / "MC-PILCO_experiment02_trajectory.csv.gz"
    out = tmp_path / "s.json"
    assert cli.main(["score", str(f), "--json", str(out)])[str(f)]["success"] == 1.0
    res = json.loads(out.read_text())[str(f)]
    assert round(res["score_v2_real_hardware"], 3) == 0.598 and round(res["score_v1"], 3) == 0.843
    assert "score_v2_real_hardware" in capsys.readouterr().out


def _run(main, argv, capsys) -> tuple[int, str]:
    """Exit code and stderr of ``main`` run as its script's ``__main__`` runs it."""
    from pendubot_gym.cli import common as pcli

    try:
        code = pcli.run(main, argv, prog="realaigym.py")
    except SystemExit as exc:  # argparse's own exit on a parse error
        code = exc.code
    return code, capsys.readouterr().err


@pytest.mark.parametrize("argv, needle", [
    (["score", "nope.csv"], "no such file: nope.csv"),
    (["score", str(DATA / "README.md")], "README.md: "),
    (["benchmark", "no_model"], "cannot load policy 'no_model'"),
    (["score", str(DATA / "x.csv"), "--json", "/proc/x/s.json"], "--json"),
    (["benchmark", "reference", "--seed", "-1"], "--seed: must be >= 0"),
    (["bogus"], "invalid choice: 'bogus'"),
])
def test_user_mistakes_exit_2_with_one_line(cli, argv, needle, capsys):
    code, err = _run(cli.main, argv, capsys)
    assert code == 2 and err.endswith("\n") and err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith("realaigym.py") and ": error: " in err and needle in err, err


@pytest.fixture(scope="module")
def optimize():
    return realaigym_optimize


@pytest.mark.parametrize("argv, needle", [
    (["--out", "{tmp}", "--duration", "1"], "need --warm-duration <= --duration"),
    (["--out", "{tmp}", "--R", "0"], "--R: must be > 0"),
    (["--out", "{tmp}", "--Q", "1", "1", "1"], "--Q: expected 4 arguments"),
    (["--out", "{tmp}", "--Q", "1", "-1", "1", "1"], "--Q: must be >= 0"),
    (["--out", "{tmp}", "--iterations", "0"], "--iterations: must be >= 1"),
    (["--out", "/proc/x"], "--out /proc/x: cannot create"),
    ([], "the following arguments are required: --out"),
])
def test_optimize_refuses_bad_input_before_optimising(optimize, argv, needle, capsys, tmp_path, monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("optimised before the input was checked")

    monkeypatch.setattr(trajopt, "optimize", refuse)
    code, err = _run(optimize.main, [a.replace("{tmp}", str(tmp_path / "o")) for a in argv], capsys)
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err and needle in err, err
    assert not (tmp_path / "o").exists()


def test_benchmark_simulation_writes_their_layout(cli, tmp_path):
    csv = tmp_path / "sim_swingup.csv"
    out = tmp_path / "b.json"
    cli.main(["benchmark", "reference", "--skip-robustness", "--trajectory-csv", str(csv), "--json", str(out)])
    res = json.loads(out.read_text())["simulation_v2"]
    again = sc.score_csv(csv)
    t, x, u = sc.read_trajectory_csv(csv)
    assert t.shape == (5000,) and x.shape == (5000, 4) and u.shape == (5000, 2)
    assert again["score_v2_simulation"] == res["score_v2"] and again["energy"] == res["energy"]
    assert res["success"] == 1.0 and "robustness_v2" not in json.loads(out.read_text())


def test_help_documents_every_option():
    import argparse

    parsers = [realaigym_optimize_args.build_parser(), realaigym_args.build_parser()]
    sub = next(a for a in parsers[1]._actions if isinstance(a, argparse._SubParsersAction))
    parsers += list(sub.choices.values())
    for parser in parsers:
        flat = " ".join(parser.format_help().split())
        for action in parser._actions:
            if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
                continue
            assert action.help and len(action.help) > 8, action.dest
            if not action.option_strings or action.required or action.nargs == 0:
                continue
            if action.default is None:
                assert "(default: " in action.help, action.dest
            else:
                assert f"(default: {action.default})" in flat, action.dest
        assert "``" not in flat and ":func:" not in flat


def test_score_of_huge_torques_exits_2_before_writing_json(cli, tmp_path, capsys):
    huge = tmp_path / "huge.csv"
    rows = "".join(f"{0.002 * k},0.1,0.2,0,0,{1e200 if k == 5 else 0.1},0\n" for k in range(30))
    huge.write_text("time,pos_meas1,pos_meas2,vel_meas1,vel_meas2,tau_con1,tau_con2\n" + rows)
    out = tmp_path / "s.json"
    code, err = _run(cli.main, ["score", str(huge), "--json", str(out)], capsys)
    assert code == 2 and err.count("\n") == 1 and "huge.csv: u holds 1e+200" in err, err
    assert not out.exists()


def test_json_is_never_written_with_non_finite_numbers(cli, tmp_path, capsys, monkeypatch):
    """Should a score ever be non-finite, no invalid JSON (NaN, Infinity) is written."""
    f = DATA / "MC-PILCO_experiment02_trajectory.csv.gz"
    real = sc.score_csv(f)
    monkeypatch.setattr(sc, "score_csv", lambda path: {**real, "energy": float("nan"), "tau_cost": float("inf")})
    out = tmp_path / "s.json"
    code, err = _run(cli.main, ["score", str(f), "--json", str(out)], capsys)
    assert code == 2 and err.count("\n") == 1 and "non-finite numbers" in err and "energy" in err, err
    assert not out.exists()
