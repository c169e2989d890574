"""The PPO residual on a RealAIGym controller: its training env steps the benchmark's simulator,
its policy acts in the exact protocol as in training."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from agents.trajectory import TrajectoryPolicy
from pendubot_gym.benchmarks.realaigym import protocol as rp
from pendubot_gym.policies import controller_folder as ct
from pendubot_gym.policies import residual as rs
from pendubot_gym.training import residual as rt

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "models" / "realaigym_trajopt_tvlqr"


class PhaseResidual:
    """A stand-in network: a residual that depends on the phase and the base torque features."""

    def __init__(self):
        self.calls = 0

    def predict(self, feats, state=None, episode_start=None, deterministic=True):
        self.calls += 1
        feats = np.asarray(feats)
        return np.clip(np.sin(7.0 * feats[:, 6]) * 0.8 - 0.3 * feats[:, 8], -1, 1)[:, None].astype(np.float32), None


class FixedRuns:
    """A sampler that hands out the given runs in turn."""

    def __init__(self, runs):
        self.runs = list(runs)
        self.i = 0

    def draw(self):
        run = self.runs[self.i % len(self.runs)]
        self.i += 1
        return run


@pytest.fixture(scope="module", autouse=True)
def one_torch_thread():
    """The networks here are tiny: one torch thread (as the commands set it) is many times faster
    on two busy cores."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="module")
def tracker():
    return TrajectoryPolicy.load(SHIPPED)


def test_training_env_is_the_benchmark_with_the_policy_s_residual(tracker):
    """The env's episodes, driven by a residual computed from its observations, end in the same
    final states as the exact protocol running the ResidualPolicy with that residual."""
    runs = rp.robustness_runs(0)
    pick = [runs[i] for i in rp.sample_rows(runs, 1)]  # one run of each category
    steps = 600  # the benchmark's first 600 steps (the swing-up), hold 5
    env = rt.ResidualVecEnv.make(tracker, tracker.x, n_envs=len(pick), hold=5, scale=2.0, episode_steps=steps,
                                 sampler=FixedRuns(pick), desync=False, smooth=0.01)
    net = PhaseResidual()
    obs = env.reset()
    for _ in range(steps // 5):
        act, _ = net.predict(obs)
        obs, rew, done, infos = env.step(act)
        assert np.all(np.isfinite(rew))
    assert done.all() and all(i["full"] for i in infos)
    policy = rs.ResidualPolicy(tracker, PhaseResidual(), scale=2.0, hold=5, n_traj=tracker.u.size, smooth=0.01)
    st = rp.Stepper(pick, steps)
    policy.reset()
    start = np.ones(len(pick), dtype=bool)
    for _ in range(steps):
        a, _ = policy.predict(rp._observation(st.measure()), episode_start=start)
        start[:] = False
        st.step(np.clip(np.asarray(a, dtype=np.float64).reshape(-1), -1, 1) * 6.0)
    want = rp.to_theirs(st.x)
    got = np.stack([i["x_final"] for i in infos])
    assert np.array_equal(got, want)
    # and the residual changed the motion (the test would pass trivially otherwise)
    plain = rp.Stepper(pick, steps)
    tracker.reset()
    start[:] = True
    for _ in range(steps):
        a, _ = tracker.predict(rp._observation(plain.measure()), episode_start=start)
        start[:] = False
        plain.step(np.clip(np.asarray(a, dtype=np.float64).reshape(-1), -1, 1) * 6.0)
    assert np.abs(rp.to_theirs(plain.x) - want).max() > 1e-3


def test_residual_is_held_for_hold_steps(tracker):
    net = PhaseResidual()
    policy = rs.ResidualPolicy(tracker, net, scale=1.0, hold=4, n_traj=tracker.u.size)
    obs = np.tile(rp._observation(np.array([[-np.pi / 2, 0.0, 0.0, 0.0]])), (3, 1))
    for _ in range(10):
        policy.predict(obs)
    assert net.calls == 3  # steps 0, 4, 8
    zero = rs.ResidualPolicy(TrajectoryPolicy.load(SHIPPED), None, scale=1.0, hold=4, n_traj=tracker.u.size)
    tracker2 = TrajectoryPolicy.load(SHIPPED)
    for _ in range(5):
        a, _ = zero.predict(obs)
        b, _ = tracker2.predict(obs)
        assert np.array_equal(a, b)
    with pytest.raises(ValueError, match="scale"):
        rs.ResidualPolicy(tracker, None, scale=-1.0, hold=1, n_traj=10)
    assert rs.smoothing(0.0) == 1.0 and rs.smoothing(0.002) == pytest.approx(1 - np.exp(-1))
    with pytest.raises(ValueError, match="smooth"):
        rs.smoothing(-0.1)


def test_sampler_draws_within_the_benchmark_ranges_reproducibly():
    a = [rt.RunSampler(np.random.default_rng(5)).draw() for _ in range(1)]
    s1, s2 = rt.RunSampler(np.random.default_rng(5)), rt.RunSampler(np.random.default_rng(5))
    d1, d2 = [s1.draw() for _ in range(300)], [s2.draw() for _ in range(300)]
    assert [(r.category, r.sub, r.level, r.seed) for r in d1] == [(r.category, r.sub, r.level, r.seed) for r in d2]
    assert a[0].level == d1[0].level
    levels = rp.model_levels()
    kinds = {r.category for r in d1}
    assert kinds == {"nominal", *rp.CATEGORIES}
    for r in d1:
        if r.category == "model":
            assert levels[r.sub].min() <= r.level <= levels[r.sub].max()
        assert 0 <= r.meas_sigma <= 0.5 and 0 <= r.u_sigma <= 1.1 and 0.1 <= r.u_response <= 2.0
        assert 0 <= r.delay <= 0.04 and (r.perturbation is not None) == (r.category == "perturbation")
    with pytest.raises(ValueError, match="unknown kinds"):
        rt.RunSampler(np.random.default_rng(0), weights={"bogus": 1.0})


def _load_script():
    from pendubot_gym.cli import realaigym_residual

    return realaigym_residual


@pytest.mark.slow
def test_training_command_saves_a_controller_the_protocol_loads(tmp_path):
    from pendubot_gym.cli import common as cli

    script = _load_script()
    out = tmp_path / "res"
    argv = ["--out", str(out), "--timesteps", "256", "--n-envs", "2", "--n-steps", "128", "--batch-size", "64",
            "--eval-seeds", "--debug"]
    # as `python scripts/realaigym_residual.py` runs it (the invocation its record names)
    assert cli.run(script.main, argv, prog="realaigym_residual.py",
                   invocation=("python", "scripts/realaigym_residual.py")) == 0
    evaluation = json.loads((out / "evaluation.json").read_text())
    for name in ("residual.zip", "vecnormalize.pkl", "controller.yaml", "record.json", "evaluation.json"):
        assert (out / name).is_file(), name
    record = json.loads((out / "record.json").read_text())
    assert record["command"].startswith("python scripts/realaigym_residual.py --out ")
    policy = rp.make_policy(str(out))
    assert isinstance(policy, rs.ResidualPolicy) and isinstance(policy.base, ct.FallbackPolicy)
    sim = rp.simulation_benchmark(policy)
    assert sim["score_v2"] == pytest.approx(evaluation["simulation_v2"]["score_v2"], abs=1e-12)


@pytest.mark.parametrize("argv, needle", [
    (["--gamma", "1.5"], "--gamma must be <= 1"),
    (["--batch-size", "100000"], "--batch-size 100000 exceeds a rollout"),
    (["--base", "models"], "--base models: "),
    (["--reward-weights", "{bogus: 1}"], "--reward-weights: "),
    (["--scale", "0"], "--scale: must be > 0"),
])
def test_training_command_refuses_bad_input(argv, needle, tmp_path, capsys):
    from pendubot_gym.cli import common as cli

    script = _load_script()
    try:
        code = cli.run(script.main, ["--out", str(tmp_path / "o")] + argv, prog="realaigym_residual.py")
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and needle in err, err
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_shipped_residual_beats_both_leaderboards_as_recorded():
    """models/realaigym_residual_ppo (PPO residual on the shipped tracker): the exact protocol gives
    the numbers of its evaluation.json, above History SAC's 0.682 and AR-EAPO's 0.913 (seed 0)."""
    folder = ROOT / "models" / "realaigym_residual_ppo"
    recorded = json.loads((folder / "evaluation.json").read_text())
    policy = rp.make_policy("models/realaigym_residual_ppo")
    sim = rp.simulation_benchmark(policy)
    # The score is a continuous function of a 10 s swing-up driven by a float32 network: torch picks
    # its matrix kernels by CPU (AVX2, AVX-512), so on another machine than the recording's the
    # actions differ in their last bits and the score by ~1e-9 relative (seen: 2.5e-9). 1e-6 still
    # pins the recorded number far below the leaderboard's three digits; the success counts below
    # are exact on any machine.
    assert sim["score_v2"] == pytest.approx(recorded["simulation_v2"]["score_v2"], rel=1e-6) and sim["score_v2"] > 0.682
    rob = rp.robustness_benchmark(policy, seed=0)
    assert len(rob.runs) == 722
    assert rob.scores() == pytest.approx(recorded["robustness_v2"]["seed_0"]["scores"], abs=1e-12)
    assert rob.scores()["overall"] > 0.913
    record = json.loads((folder / "record.json").read_text())
    assert record["command"].startswith("python scripts/realaigym_residual.py --out models/realaigym_residual_ppo ")
