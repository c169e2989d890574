"""pendubot evaluate (scripts/evaluate.py): the success definition, the report, JSON output, any policy spec."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from agents.policy import Policy
from pendubot_gym import data
from pendubot_gym.benchmarks import evaluation as evaluate
from pendubot_gym.cli import common as cli
from pendubot_gym.cli import evaluate as evaluate_cli

ROOT = Path(__file__).resolve().parents[1]


class Constant(Policy):
    def __init__(self, value: float) -> None:
        self.value = value
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(obs)
        return np.full((*obs.shape[:-1], 1), self.value, dtype=np.float32), None


def test_zero_torque_falls_in_the_balance_task():
    report = evaluate.evaluate(Constant(0.0), "pendubot_gym/PendubotBalance-v0", episodes=4, seed=5)
    assert report["episodes"] == 4 and report["seeds"] == [5, 8]
    assert report["success_rate"] == 0.0 and report["median_swing_up_time_s"] is None
    assert report["mean_length"] < 1000  # the balance task ends when the arm falls
    assert report["failed_seeds"] == [5, 6, 7, 8]


def test_zero_torque_never_swings_up():
    report = evaluate.evaluate(Constant(0.0), "pendubot_gym/PendubotSwingUp-v0", episodes=2)
    assert report["success_rate"] == 0.0 and report["mean_length"] == 1000
    assert np.isfinite(report["mean_return"])


def test_success_needs_the_last_two_seconds_upright():
    from pendubot_gym.rollout.loop import Rollout, success_and_time

    up = np.zeros((3, 1000), dtype=bool)
    up[0, 300:] = True  # upright from 3 s on: success, swing-up time 3.0 s
    up[1, 300:990] = True  # leaves before the end: failure
    up[2, 100:200] = True
    up[2, 850:] = True  # only the last 1.5 s: failure
    r = Rollout(0.01, [0, 1, 2], up, np.full(3, 1000), np.zeros(3, dtype=bool), np.zeros((3, 2, 6)))
    success, t = success_and_time(r, hold=2.0)
    np.testing.assert_array_equal(success, [True, False, False])
    assert t[0] == 3.0


def test_main_writes_json_and_reads_the_model_record(tmp_path):
    out = tmp_path / "report.json"
    argv = ["reference", "--env", "pendubot_gym/PendubotBalance-v0", "--episodes", "2", "--json", str(out)]
    report = evaluate_cli.main(argv)  # `pendubot evaluate`
    assert json.loads(out.read_text())["command"] == "pendubot evaluate " + " ".join(argv)
    # as `python scripts/evaluate.py` runs it (the invocation its report names)
    assert cli.run(evaluate_cli.main, argv, prog="evaluate.py", invocation=("python", "scripts/evaluate.py")) == 0
    saved = json.loads(out.read_text())
    assert saved["success_rate"] == report["success_rate"] and saved["policy"] == "reference"
    assert saved["command"].startswith("python scripts/evaluate.py reference")
    for key in ("success_rate", "mean_return", "median_swing_up_time_s", "episodes", "diverged"):
        assert key in saved


IDENTIFIED = data.model_file("dfki_c1_identified")
C1_RIG = {"model": str(IDENTIFIED), "control_dt": 0.002, "torque_limit": 6.0, "max_episode_steps": 5000}


def test_reference_design_by_spec_on_a_model_file_plant():
    """A rig loaded from a model file is no preset: ``reference`` keeps the default (eom2015)
    design and refuses with a message naming the designs; ``reference@dfki_c1`` takes C.1's
    gains; ``reference@`` alone is refused."""
    import gymnasium as gym
    import pytest

    from pendubot_gym.policies.spec import load_policy

    env = gym.make("pendubot_gym/PendubotSwingUp-v0", **C1_RIG)
    with pytest.raises(ValueError, match=r"does not suit this plant.*reference@<design>.*dfki_c1"):
        load_policy("reference", env)
    assert load_policy("reference@dfki_c1", env).design == "dfki_c1"
    assert load_policy("reference:lqr@dfki_c1", env).use_observer is False
    with pytest.raises(ValueError, match="name a design"):
        load_policy("reference@", env)
    with pytest.raises(ValueError, match=r"reference:extended@<design>"):
        load_policy("reference:extended", env)
    learner = str(ROOT / "models" / "ppo_PendubotC1SwingUpFriction-v0")
    assert load_policy(f"extended-hybrid:{learner}@dfki_c1", env).design == "dfki_c1"
    assert load_policy(f"hybrid:{learner}@dfki_c1", env).design == "dfki_c1"
    with pytest.raises(ValueError, match="name a design"):
        load_policy(f"hybrid:{learner}@", env)


@pytest.mark.slow
def test_extended_reference_swings_up_the_identified_c1_rig():
    """The rig identified from the shared C.1 recordings (rotors, friction on both joints with an
    elbow Stribeck hump, 8 ms actuation delay): the extended reference with C.1's design swings up
    and balances in every episode; the paper's controller, which assumes a frictionless elbow,
    in none (on the identified rig)."""
    ext = evaluate.evaluate("reference:extended@dfki_c1", "pendubot_gym/PendubotSwingUp-v0", episodes=4,
                            env_kwargs=C1_RIG)
    assert ext["successes"] == 4 and ext["diverged"] == 0
    paper = evaluate.evaluate("reference@dfki_c1", "pendubot_gym/PendubotSwingUp-v0", episodes=4, env_kwargs=C1_RIG)
    assert paper["successes"] == 0
