"""The elbow-friction study: scoring, sweep batching, evidence helpers, the script's bad input."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from agents.balance import LQRBalancer
from agents.model import NominalModel
from pendubot_gym.benchmarks.elbow_results import ElbowStudyReport, StudyMeta
from pendubot_gym.benchmarks.elbow_study import POLICIES, damping_margin, run_study, score, sweep
from pendubot_gym.cli import common as cli
from pendubot_gym.cli import elbow_friction
from pendubot_gym.policies.search import locate
from pendubot_gym.reporting.elbow import make_figures
from pendubot_gym.rollout.loop import Rollout


def _rollout(amplitude: float) -> Rollout:
    t = 0.002 * np.arange(1, 5001)
    x = np.zeros((1, t.size, 4))
    x[0, :, 0] = math.pi / 2 + amplitude * np.sin(2 * np.pi * t)
    upright = np.ones((1, t.size), dtype=bool)
    return Rollout(0.002, [0], upright, np.array([t.size]), np.array([False]), np.zeros((1, 2, 6)), x)


def test_score_separates_success_from_a_limit_cycle():
    quiet, cycling = score(_rollout(1e-4)), score(_rollout(1e-2))
    assert quiet["success"][0] and quiet["good"][0]
    assert cycling["success"][0] and not cycling["good"][0]
    assert cycling["limit_cycle"][0, 0] == pytest.approx(1e-2, rel=1e-3)


def test_damping_margin_is_the_stability_boundary():
    model = NominalModel.from_params("dfki_c1", 6.0, 0.002)
    k = LQRBalancer(model, discrete=True).K
    b = damping_margin(model, k)
    assert 0.01 < b < 1.0
    a, bm = model.linearization()
    top = np.array([[math.pi / 2, 0.0, 0.0, 0.0]])
    m11, m12, _, _ = model.inertia_and_bias(model.terms(top))
    m_inv = np.linalg.inv([[m11[0], m12[0]], [m12[0], model.m22]])

    def max_re(bu):
        af = a.copy()
        af[2:, 3] -= m_inv[:, 1] * bu
        return np.linalg.eigvals(af - bm @ k[None, :]).real.max()

    assert max_re(0.95 * b) < 0 < max_re(1.05 * b)


@pytest.mark.slow
def test_sweep_gives_one_fraction_per_level():
    out = sweep("extended", coulomb=(0.0, 0.2), viscous=(1e-4,), episodes=2)
    assert out["coulomb"].levels == [0.0, 0.2] and out["viscous"].levels == [1e-4]
    assert out["coulomb"].good == [1.0, 1.0] and out["viscous"].good == [1.0]
    paper = sweep("paper", coulomb=(0.2,), episodes=2)
    assert paper["coulomb"].success == [0.0]


@pytest.mark.parametrize("args, word", [(["--coulomb", "0,x"], "--coulomb"), (["--episodes", "0"], "--episodes"),
                                        (["--viscous", "-1"], "--viscous")])
def test_script_refuses_bad_input_in_one_line(tmp_path, capsys, args, word):
    with pytest.raises(SystemExit) as exc:
        elbow_friction.main(["--out", str(tmp_path), *args])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert word in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "results.json").exists()


def test_script_refuses_an_out_that_is_a_file(tmp_path, capsys):
    target = tmp_path / "file"
    target.write_text("x")
    assert cli.run(elbow_friction.main, ["--out", str(target)], prog="elbow_friction.py") == 2
    assert "--out" in capsys.readouterr().err


@pytest.mark.slow
def test_figures_of_a_tiny_study(tmp_path):
    report, traces = run_study(episodes=3, sweep_episodes=1, coulomb=(0.0, 0.1), viscous=(1e-3,), balance_episodes=1)
    names = make_figures(report, traces, tmp_path, sweep_episodes=1)
    assert names == ["success_vs_elbow_coulomb.png", "success_vs_elbow_viscous.png", "scenario_trajectories.png",
                     "evidence.png"]
    for name in names:
        data = (tmp_path / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, name


def test_the_extended_hybrid_finds_the_shipped_learner():
    learner = Path(locate(POLICIES["extended-hybrid"]).folder)
    assert (learner / "model.zip").is_file() and (learner / "record.json").is_file()
    assert learner.name == "ppo_PendubotC1SwingUpFriction-v0"


def test_results_json_reads_back_to_the_same_bytes(tmp_path):
    """The study's results.json read into the typed report and written again: the same bytes,
    and a bad field named by its path."""
    report, traces = run_study(episodes=2, sweep_episodes=1, coulomb=(0.0,), viscous=(), balance_episodes=1)
    meta = StudyMeta(command="x", episodes=2, seed=0, held_out_seed=1000, sweep_episodes=1, quick=True,
                     figures=[], wall_seconds=1.0)
    text = json.dumps(dataclasses.replace(report, meta=meta).to_json(), indent=2, default=cli.json_default)
    data = json.loads(text)
    assert list(data) == ["done_when", "sweep", "compensated_rig", "evidence", "meta"]
    assert list(data["done_when"]) == ["mapped", "unit-level", "mapped_held_out"]
    assert set(data["done_when"]["mapped"]["extended"]) >= {"energy_budget_median_J", "c_hat_over_true"}
    assert "c_hat_over_true" not in data["done_when"]["mapped"]["paper"]
    back = ElbowStudyReport.from_json(data)
    assert json.dumps(back.to_json(), indent=2, default=cli.json_default) == text
    del data["done_when"]["unit-level"]["paper"]["good"]
    with pytest.raises(ValueError, match=r"done_when\.unit-level\.paper\.good: missing"):
        ElbowStudyReport.from_json(data)


def test_the_full_studys_results_json_reads_back_to_the_same_bytes():
    """tests/data/elbow_results.json: the full study's results.json (its --out path written as
    results/elbow)."""
    text = (Path(__file__).parent / "data" / "elbow_results.json").read_text()
    back = ElbowStudyReport.from_json(json.loads(text))
    assert json.dumps(back.to_json(), indent=2, default=cli.json_default) == text
    assert back.done_when.mapped["extended-hybrid"].n == 100 and back.meta.sweep_episodes == 20
