"""``pendubot benchmark training``: the batched evaluation against the lockstep one, a tiny run of
the whole benchmark (its report, figure and figures' consistency) and its argument checks."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pendubot_gym.benchmarks.evaluation import run_episodes, run_episodes_batched, score_batched
from pendubot_gym.cli.main import main
from pendubot_gym.rollout.loop import success_and_time

pytest.importorskip("stable_baselines3")

SWING_UP = "pendubot_gym/PendubotSwingUp-v0"
RANDOMIZED = "pendubot_gym/PendubotSwingUpRandomized-v0"

TINY = """\
pendubot_gym/PendubotSwingUp-v0:
  n_timesteps: 512
  policy: MlpPolicy
  n_envs: 4
  normalize: true
  n_steps: 64
  batch_size: 64
  n_epochs: 1
  policy_kwargs: "dict(net_arch=[16])"
"""


class Pumping:
    """A stateless policy that pumps energy by the shoulder's speed (swings some episodes up)."""

    def reset(self) -> None:
        pass

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        obs = np.atleast_2d(obs)
        return np.clip(2.0 * obs[:, 4:5] + 0.5 * obs[:, 1:2], -1, 1).astype(np.float32), state


@pytest.mark.parametrize("env_id", [SWING_UP, RANDOMIZED])
def test_batched_evaluation_is_the_lockstep_one(env_id):
    seeds = [1_000_000 + i for i in range(6)]
    batched = run_episodes_batched(Pumping(), env_id, seeds, {"max_episode_steps": 300})
    lockstep, returns = run_episodes(Pumping(), env_id, seeds, {"max_episode_steps": 300})
    assert np.array_equal(batched.upright, lockstep.upright)
    assert np.array_equal(batched.length, lockstep.length)
    np.testing.assert_array_equal(batched.returns, returns)
    for a, b in zip(success_and_time(batched, hold=0.5), success_and_time(lockstep, hold=0.5), strict=True):
        np.testing.assert_array_equal(a, b)
    rate = score_batched(Pumping(), env_id, 6, 1_000_000, {"max_episode_steps": 300}, hold=0.5)
    assert rate == (pytest.approx(success_and_time(lockstep, hold=0.5)[0].mean()), pytest.approx(returns.mean()))


def test_tiny_benchmark_writes_its_report(tmp_path, capsys):
    config = tmp_path / "tiny.yml"
    config.write_text(TINY)
    out = tmp_path / "out"
    code = main(["benchmark", "training", "--recipes", f"ppo:{config}", "--envs", SWING_UP, "--seeds", "2",
                 "--interval", "0.1", "--episodes", "3", "--budget", "60", "--out", str(out)])
    assert code == 0
    result = json.loads((out / "results.json").read_text())
    assert result["command"].startswith("pendubot benchmark training --recipes ppo:")
    assert [r["seed"] for r in result["runs"]] == [0, 1]
    for run in result["runs"]:
        assert run["steps"] == 512 and run["checkpoints"]
        assert run["checkpoints"][-1]["steps"] == 512  # the last evaluation is at the end
        clocks = [c["train_s"] for c in run["checkpoints"]]
        assert clocks == sorted(clocks) and clocks[-1] <= run["train_s"] + 1e-6
        cpu = [c["cpu_s"] for c in run["checkpoints"]]
        assert cpu == sorted(cpu) and 0 < cpu[-1] <= run["cpu_s"] + 1e-6
        # a random policy never holds the top: no time to the target
        assert run["reached_s"] is None and all(c["success"] == 0.0 for c in run["checkpoints"])
        profile = run["profile"]
        assert all(v >= 0 for v in profile.values())
        assert profile["evaluation"] == pytest.approx(sum(c["eval_s"] for c in run["checkpoints"]))
        parts = profile["env_step"] + profile["inference"] + profile["gradient"] + profile["overhead"]
        assert parts == pytest.approx(run["train_s"], abs=2e-3)
    assert result["summary"][0]["reached"] == "0/2" and result["summary"][0]["never"] == "0, 1"
    report = (out / "report.md").read_text()
    assert "Load average" in report and "success_PendubotSwingUp-v0.png" in report
    assert (out / "success_PendubotSwingUp-v0.png").stat().st_size > 1000
    assert (out / "runs.csv").read_text().count("\n") == 3
    assert "to 95 %: never" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["--recipes", "ppo"], "not ALGO:CONFIG"),
    (["--recipes", "nope:ppo"], "unknown algorithm 'nope'"),
    (["--recipes", "ppo:no_such.yml"], "no_such.yml"),
    (["--envs", "pendubot_gym/PendubotBalance-v0", "--recipes", "ppo:ppo_fast"], "has no entry"),
    (["--target", "1.5"], "--target 1.5"),
    (["--out", "/proc/x"], "--out"),
    (["--interval", "0"], "--interval"),
])
def test_mistakes_are_one_line(argv, message, capsys):
    try:
        code = main(["benchmark", "training", *argv])
    except SystemExit as exc:  # argparse's own answer to a bad value
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
