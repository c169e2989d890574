"""pendubot identify (scripts/identify.py): errors before work, the whole workflow on the real excerpt, the
benchmark."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import pendubot_gym  # noqa: F401
from pendubot_gym import data
from pendubot_gym.cli import common as cli
from pendubot_gym.cli import identify
from pendubot_gym.dynamics.model_file import load_model
from pendubot_gym.sysid import load_recording, write_recording
from pendubot_gym.sysid.benchmark import replay_benchmark

ROOT = Path(__file__).resolve().parents[1]
EXCERPT = ROOT / "tests" / "data" / "dfki_c1_excerpt" / "20230629-143601_rows1500-2099.csv"


class _Command:
    """``pendubot identify`` as its command runs it: ``main(argv)`` gives the exit code."""

    @staticmethod
    def main(argv: list[str]) -> int:
        try:
            return cli.run(identify.main, argv, prog="identify.py")
        except SystemExit as exc:  # argparse's own exit on a parse error
            return exc.code

    benchmark = staticmethod(replay_benchmark)


def _script() -> type[_Command]:
    return _Command


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ([], "give recordings"),
        (["nope.csv"], "no such file"),
        ([str(EXCERPT), "--fix", "I1"], "--fix: unknown"),
        ([str(EXCERPT), "--compare", "missing.yaml"], "missing.yaml"),
        ([str(EXCERPT), "--layout", "xyz"], "unknown layout"),
        ([str(EXCERPT), "--horizons", "0"], "--horizons"),
        ([str(EXCERPT), "--test", str(EXCERPT)], "no recording left"),
    ],
)
def test_bad_arguments_one_line_exit_2(capsys, args, match):
    assert _script().main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and match in err and "Traceback" not in err


@pytest.mark.slow
def test_whole_workflow_on_the_excerpt(tmp_path, capsys):
    """The excerpt cut into three recordings of 0.4 s, the workflow of the shared-data run
    (--splits, both torque inputs, DFKI's model compared) with the rigid body fixed (too little
    data for it): model files that gym.make runs, results.json with three splits per input, the
    report's tables and figures; the fitted friction beats the frictionless plant everywhere."""
    rec = load_recording(EXCERPT)
    parts = [write_recording(rec.slice(200 * i, 200 * i + 200), tmp_path / f"part{i}.csv") for i in range(3)]
    out = tmp_path / "out"
    code = _script().main([*map(str, parts), "--splits", "--fix", "M11", "M12", "dM22", "m2lc2", "th4",
                           "--compare", str(data.model_file("dfki_c1_model_1.0")),
                           "--horizons", "0.1", "0.2", "--eval-stride", "0.05", "--refine-horizon", "0.2",
                           "--max-nfev", "3", "--bootstrap", "5", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    res = json.loads((out / "results.json").read_text())
    assert len(res["splits"]) == 3 and res["horizons"] == [0.1, 0.2]
    for split in res["splits"]:
        for torque in ("commanded", "measured"):
            r = split["rollout"][torque]
            assert set(r) == {"identified", "dfki_c1 (frictionless)", "dfki_c1_model_1.0"}
            assert r["identified"]["rms"]["0.2"] < r["dfki_c1 (frictionless)"]["rms"]["0.2"]
            assert len(split["residuals"][torque]["identified"]) == 2
    report = (out / "report.md").read_text()
    for torque in ("commanded", "measured"):
        assert f"## Held-out recordings, {torque} torque" in report
        for fig in (f"friction_{torque}.png", f"rollout_{torque}.png", f"residuals_{torque}.png"):
            assert (out / fig).stat().st_size > 10_000 and f"]({fig})" in report
    model = load_model(out / "identified.yaml")
    assert model.torque_input == "commanded" and model.params.Ir2 > 0
    env = gym.make("pendubot_gym/PendubotSwingUp-v0", control_dt=0.002, **model.env_kwargs())
    env.reset(seed=0)
    obs, *_ = env.step(np.array([0.2], np.float32))
    assert np.isfinite(obs).all()
    assert load_model(out / "identified_measured.yaml").torque_input == "measured"


@pytest.mark.slow
def test_halves_fit_on_one_half_and_score_the_other(tmp_path, capsys):
    """--halves: two more splits, fitted on the first (second) half of every recording and scored
    on the other halves, labelled so; the fit beats the frictionless plant on both."""
    rec = load_recording(EXCERPT)
    path = write_recording(rec, tmp_path / "part0.csv")
    out = tmp_path / "out"
    code = _script().main([str(path), "--halves", "--torque", "commanded", "--fix", "M11", "M12", "dM22",
                           "m2lc2", "th4", "--horizons", "0.1", "0.2", "--eval-stride", "0.05",
                           "--refine-horizon", "0.2", "--max-nfev", "3", "--bootstrap", "5", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    res = json.loads((out / "results.json").read_text())
    labels = ["second halves (fit on the first)", "first halves (fit on the second)"]
    assert [s["test"] for s in res["splits"]] == labels
    assert res["splits"][0]["train"] == ["part0[0:300]"] and res["splits"][1]["train"] == ["part0[300:600]"]
    for split in res["splits"]:
        r = split["rollout"]["commanded"]
        assert r["identified"]["rms"]["0.2"] < r["dfki_c1 (frictionless)"]["rms"]["0.2"]
    assert "second halves (fit on the first)" in (out / "report.md").read_text()


@pytest.mark.slow
def test_prior_from_a_realaigym_yml(tmp_path, capsys):
    """--prior takes a RealAIGym model_parameters.yml (or a model file): its geometry, rotors and
    gear ratios (here 8, not the preset's 6) carry into the identified model; a prior that is
    neither a preset nor a file is one line and exit 2."""
    yml = tmp_path / "model_parameters.yml"
    yml.write_text("m1: 0.52\nm2: 0.63\nl1: 0.2\nl2: 0.3\nr1: 0.2\nr2: 0.256\nI1: 0.031\nI2: 0.051\n"
                   "g: 9.81\nIr: 4.0e-5\ngr: 8\nb1: 0.001\nb2: 0.001\ncf1: 0.16\ncf2: 0.12\n")
    path = write_recording(load_recording(EXCERPT), tmp_path / "rec.csv")
    out = tmp_path / "out"
    common = ["--torque", "commanded", "--fix", "M11", "M12", "dM22", "m2lc2", "th4", "--horizons", "0.1",
              "--refine-horizon", "0.2", "--max-nfev", "2", "--bootstrap", "0", "--out", str(out)]
    assert _script().main([str(path), "--prior", str(yml), *common]) == 0, capsys.readouterr().err
    model = load_model(out / "identified.yaml")
    assert model.params.gr1 == 8 and model.params.gr2 == 8 and model.params.Ir1 == 4.0e-5
    assert _script().main([str(path), "--prior", "no_such_rig", *common]) == 2
    assert "prior 'no_such_rig': neither a preset" in capsys.readouterr().err


def test_benchmark_runs_the_replay(capsys):
    res = _script().benchmark(n_windows=50, repeats=1)
    assert set(res) == {"delay_0ms", "delay_4ms"} and all(v > 0 for v in res.values())


def _excerpt_variant(path: Path, rows: int | None = None, constant: bool = False) -> Path:
    lines = EXCERPT.read_text().splitlines()
    body = lines[1:rows + 1] if rows else lines[1:]
    if constant:
        body = [",".join([r.split(",")[0]] + ["0.1"] * (len(r.split(",")) - 1)) for r in body]
    path.write_text("\n".join([lines[0], *body]) + "\n")
    return path


def test_bad_inputs_one_line_exit_2_before_the_fit(tmp_path, capsys):
    """Each answered in one line naming the problem (and the file), before any fitting."""
    (tmp_path / "bad.yaml").write_text("a: [1,\n")
    (tmp_path / "binary.yaml").write_bytes(bytes(range(256)) * 4)
    (tmp_path / "fake.csv.gz").write_text("time\n")
    (tmp_path / "latin.csv").write_bytes("time,pos_meas1,pos_meas2,tau_con1\n0,1,2,3 \u00e9\n".encode("latin-1"))
    (tmp_path / "long.csv").write_text("time,pos_meas1,pos_meas2,tau_con1\n" + "1" * 200_000 + ",1,2,3\n")
    (tmp_path / "a_file").write_text("")
    short = _excerpt_variant(tmp_path / "short.csv", rows=40)
    still = _excerpt_variant(tmp_path / "still.csv", constant=True)
    lines = EXCERPT.read_text().splitlines()
    (tmp_path / "gap.csv").write_text("\n".join([*lines[:-1], "1e6" + lines[-1][lines[-1].index(","):]]) + "\n")
    out = str(tmp_path / "out")
    cases = [
        # a --prior or --compare file's YAML is read by the arguments module, before the simulator loads
        ([str(EXCERPT), "--prior", str(tmp_path / "bad.yaml")], "--prior: model file"),
        ([str(EXCERPT), "--prior", str(tmp_path / "bad.yaml")], "bad.yaml is not valid YAML"),
        ([str(EXCERPT), "--compare", str(tmp_path / "bad.yaml")], "bad.yaml is not valid YAML"),
        ([str(EXCERPT), "--compare", str(tmp_path / "binary.yaml")], "binary.yaml is not UTF-8 text"),
        ([str(tmp_path / "fake.csv.gz")], "fake.csv.gz: not a gzip file"),
        ([str(tmp_path / "latin.csv")], "latin.csv: not a UTF-8 text file"),
        ([str(tmp_path / "long.csv")], "long.csv: not a readable CSV"),
        ([str(EXCERPT), "--splits"], "--splits holds out each recording in turn: it needs at least two"),
        ([str(short)], "recording short is too short: 40 samples"),
        ([str(still)], "the angles never change in still"),
        ([str(tmp_path / "gap.csv")], "gap.csv: time stamps too irregular: line 601 comes 999996 s after"),
        ([str(EXCERPT), "--refine-horizon", "inf"], "--refine-horizon: must be finite"),
        ([str(EXCERPT), "--eval-stride", "inf"], "--eval-stride: must be finite"),
        ([str(EXCERPT), "--horizons", "0.1", "inf"], "--horizons: must be finite"),
    ]
    for args, match in cases:
        assert _script().main([*args, "--out", out]) == 2, args
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and match in err and "Traceback" not in err, (args, err)
        assert not Path(out).exists(), args  # refused before the output folder is made
    for args in (["--out", str(tmp_path / "a_file")], ["--out", "/proc/x"]):
        assert _script().main([str(EXCERPT), *args]) == 2
        assert "--out" in capsys.readouterr().err


def test_identify_has_debug_for_the_traceback(tmp_path):
    with pytest.raises(cli.UsageError, match="--splits"):
        cli.run(identify.main, [str(EXCERPT), "--splits", "--debug", "--out", str(tmp_path / "o")], prog="identify.py")
