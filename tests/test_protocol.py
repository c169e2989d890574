"""The comparison protocol (pendubot_gym.benchmarks.comparison) and the compare command end to end."""

from __future__ import annotations

import json

import gymnasium as gym
import matplotlib  # noqa: E402,F401  (the render extra; CI installs it)
import numpy as np
import pytest

import pendubot_gym  # noqa: F401
from pendubot_gym.benchmarks import comparison as proto
from pendubot_gym.benchmarks.records import to_json_dict
from pendubot_gym.policies.spec import load_policy

PLANT = proto.PLANTS["eom2015"]
STEPS = 150


def _reference(plant=PLANT):
    env = gym.make(plant.env_id, **plant.env_kwargs)
    try:
        return load_policy("reference", env)
    finally:
        env.close()


def _categories(seed=0):
    return proto.build_categories(PLANT, episodes=3, levels=3, repeats=2, pulse_runs=2, seed=seed)


def test_categories_cover_the_protocol():
    cats = {c.name: c for c in _categories()}
    assert list(cats) == ["nominal", "friction_randomized", *proto.ROBUSTNESS[:6], "friction", "hardware_friction",
                          "balance", "balance_friction_randomized"]
    assert len(cats["model"].runs) == 5 * 3
    assert {r.sub for r in cats["model"].runs} == {"m1 lc1", "I1", "m2 lc2", "m2", "I2"}
    assert [r.level for r in cats["torque_response"].runs] == pytest.approx([0.1, 1.0, 1.9])
    assert len(cats["velocity_noise"].runs) == 3 * 2
    by_cat = [{r.seed for r in c.runs} for c in cats.values()]
    assert sum(len(s) for s in by_cat) == len(set().union(*by_cat))  # no seed shared between categories
    assert {c.task for c in cats.values()} == {"swing_up", "balance"}
    assert [c.name for c in cats.values() if c.task == "balance"] == ["balance", "balance_friction_randomized"]
    assert all(c.description for c in cats.values())


def test_delay_levels_exist_below_one_control_period():
    """eom2015 acts every 10 ms on 1 ms RK4 steps: 21 levels of 0-20 ms are 21 distinct delays of
    whole 1 ms steps (the old whole-control-step levels were 0-4 steps, and every policy fails
    the first)."""
    full = proto.build_categories(PLANT, 1, 21, 1, 1, only=["delay"])[0]
    assert [r.perturb["delay_s"] for r in full.runs] == pytest.approx(0.001 * np.arange(21))
    assert [r.level for r in full.runs] == pytest.approx(0.001 * np.arange(21))
    assert all(r.env_kwargs == {} for r in full.runs)  # the plant's own env: one batch with the others
    assert "0-20 ms" in full.realaigym
    dfki = proto.build_categories(proto.PLANTS["dfki_c1"], 1, 21, 1, 1, only=["delay"])[0]
    assert [r.perturb["delay"] for r in dfki.runs] == list(range(21))  # 0-40 ms in their 2 ms steps
    assert dfki.realaigym == ""


def _fine_stepped(policy, seed, delay_ms, n_steps):
    """The reference for SubstepDelay: the plant stepped every 1 ms (control_dt = sim_dt) with the
    policy's action held for 10 steps, the policy seeing the observation of ``delay_ms`` steps ago."""
    env = gym.make(PLANT.env_id, max_episode_steps=10 * n_steps, control_dt=0.001, **PLANT.env_kwargs)
    obs, info = env.reset(seed=seed)
    history = [obs.astype(np.float64)]
    states = [info["state"]]
    policy.reset()
    state, start = None, np.ones(1, dtype=bool)
    for _ in range(n_steps):
        seen = history[max(len(history) - 1 - delay_ms, 0)][None, :6]
        action, state = policy.predict(seen, state=state, episode_start=start, deterministic=True)
        start = np.zeros(1, dtype=bool)
        for _ in range(10):
            obs, _, _, _, info = env.step(np.asarray(action, dtype=np.float32).reshape(1))
            history.append(obs.astype(np.float64))
        states.append(info["state"])
    env.close()
    return np.array(states)


def test_substep_delay_is_the_finely_stepped_plant():
    """A delay of 3 or 13 RK4 steps (not whole control steps) gives, bit for bit, the trajectory
    of the plant stepped every 1 ms with the action held; 10 steps are one control step of the
    plain delay line; 0 is no delay (the loop's equality is in test_batched_equals_one_env_at_a_time)."""
    policy = _reference()
    runs = [proto.Run(0.0, 7, perturb={"delay_s": 0.003}), proto.Run(0.0, 8, perturb={"delay_s": 0.013}),
            proto.Run(0.0, 9, perturb={"delay_s": 0.010}), proto.Run(0.0, 9, perturb={"delay": 1}),
            proto.Run(0.0, 5, perturb={"delay_s": 0.0}), proto.Run(0.0, 5), proto.Run(0.0, 4, perturb={"delay": 2})]
    res = proto.run_category(policy, proto.Category("x", "", runs), PLANT, n_steps=STEPS, keep=len(runs))
    for row, (seed, ms) in enumerate(((7, 3), (8, 13))):
        np.testing.assert_array_equal(res.states[row], _fine_stepped(policy, seed, ms, STEPS))  # bit for bit
    np.testing.assert_array_equal(res.states[2], res.states[3])
    np.testing.assert_array_equal(res.states[4], res.states[5])
    assert not np.array_equal(res.states[0], _fine_stepped(policy, 7, 0, STEPS))  # 3 ms does change the run
    with pytest.raises(ValueError, match="whole number of RK4 substeps"):
        proto.run_category(policy, proto.Category("x", "", [proto.Run(0.0, 1, perturb={"delay_s": 0.0005})]),
                           PLANT, n_steps=3)


def test_pulses_scaled_to_the_arm_and_clear_of_the_hold_window():
    peaks = proto.pulse_peaks(PLANT)
    th = pendubot_gym.PRESETS["eom2015"].theta
    dk = pendubot_gym.PRESETS["dfki_c1"].theta
    assert peaks == pytest.approx((5.0 * (th[0] + th[1] + 2 * th[2]) / (dk[0] + dk[1] + 2 * dk[2]),
                                   5.0 * th[1] / dk[1]))
    assert peaks == pytest.approx((1.359, 0.4688), abs=1e-3)
    assert proto.pulse_peaks(proto.PLANTS["dfki_c1"]) == (5.0, 5.0)  # RealAIGym's own amplitudes
    cat = proto.build_categories(PLANT, 1, 3, 1, 50, only=["pulses"])[0]
    for run in cat.runs:
        pulses = run.options["torque_pulses"]
        assert len(pulses) == 6
        for t0, width, ta, tu in pulses:
            assert t0 + width <= PLANT.duration - PLANT.hold  # over before the final 2 s
            a, peak = (abs(ta), peaks[0]) if ta else (abs(tu), peaks[1])
            assert 0.1 * peak <= a <= peak
        assert 0.1 <= run.level <= 1.0
        assert run.level == pytest.approx(max(max(abs(p[2]) / peaks[0], abs(p[3]) / peaks[1]) for p in pulses))
    # dfki_c1 keeps the previous protocol's draws: 0.5-5 N m on both joints, starts before 9.7 s
    def previous(rng, duration):
        pulses = []
        for joint in (0, 1):
            for _ in range(1000):
                starts = np.sort(rng.uniform(0.0, duration - 0.3, 3))
                if np.all(np.diff(starts) >= 1.0):
                    break
            for t0 in starts:
                width = np.sqrt(2 * np.pi) * rng.uniform(0.05, 0.1)
                amp = rng.uniform(0.5, 5.0) * rng.choice([-1.0, 1.0])
                pulses.append((float(t0), float(width), amp if joint == 0 else 0.0, amp if joint == 1 else 0.0))
        return pulses

    for seed in range(70000, 70010):
        assert proto.random_pulses(np.random.default_rng(seed), 10.0, peaks=(5.0, 5.0)) == \
            previous(np.random.default_rng(seed), 10.0)


def test_balance_runs_start_upright_and_a_fall_fails():
    policy = _reference()
    cat = proto.build_categories(PLANT, 4, 3, 1, 1, only=["balance"])[0]
    res = proto.run_category(policy, cat, PLANT, keep=4)
    assert np.all(np.abs(res.states[:, 0, 0] - np.pi / 2) <= 0.05)
    assert res.success.all() and not res.fell.any()
    # a "policy" that always pushes: the arm falls and every run fails
    class Push:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.ones((len(obs), 1)), None

    push = proto.run_category(Push(), cat, PLANT)
    assert push.fell.all() and not push.success.any()
    x = np.zeros((3, 2, 4))
    x[:, :, 0] = np.pi / 2
    x[1, 1, 0] = np.pi / 2 + 0.81
    x[2, 0, 1] = -0.81
    np.testing.assert_array_equal(proto.fell(x), [False, True, True])


def test_policy_tasks_reads_the_training_id(tmp_path):
    assert proto.policy_tasks("models/ppo_PendubotBalanceRandomized-v0") == ("balance",)
    assert proto.policy_tasks("models/ppo_PendubotSwingUp-v0") == ("swing_up", "balance")
    for spec in ("reference", "reference:lqr", "reference:plain", "hybrid:models/ppo_PendubotSwingUp-v0"):
        assert proto.policy_tasks(spec) == ("swing_up", "balance")
    (tmp_path / "record.json").write_text(json.dumps({"env_id": "pendubot_gym/PendubotBalance-v0"}))
    assert proto.policy_tasks(str(tmp_path / "model.zip")) == ("balance",)


def test_describe_category_counts_runs_and_levels():
    cats = {c.name: proto.describe_category(c) for c in _categories()}
    assert cats["velocity_noise"].levels == "3" and cats["velocity_noise"].runs_per_level == "2"
    assert cats["model"].levels == "5 × 3" and cats["model"].runs == 15 and cats["model"].one_run_per_level
    assert cats["nominal"].levels == "1" and cats["nominal"].runs_per_level == "3"
    assert cats["pulses"].levels == "2 random draws"
    assert "more than 50 %" in cats["torque_noise"].score
    assert "{" not in PLANT.describe() and "10 ms" in PLANT.describe()


def test_same_seed_same_table_and_seed_matters():
    policy = _reference()
    only = ("nominal", "torque_noise", "pulses", "model")

    def table(seed):
        cats = [c for c in _categories(seed) if c.name in only]
        res = {c.name: proto.run_category(policy, c, PLANT, n_steps=STEPS) for c in cats}
        return res, proto.summarize(res)

    a, sa = table(0)
    b, sb = table(0)
    for name in only:
        np.testing.assert_array_equal(a[name].states, b[name].states)
        np.testing.assert_array_equal(a[name].metrics["energy"], b[name].metrics["energy"])
    sa, sb = to_json_dict(sa), to_json_dict(sb)
    strip = [("categories", c, k) for c in only for k in ("wall_time_s",)]
    for _, c, k in strip:
        sa["categories"][c].pop(k)
        sb["categories"][c].pop(k)
    assert json.dumps(sa, sort_keys=True) == json.dumps(sb, sort_keys=True)
    c, _ = table(1)
    assert not np.array_equal(a["nominal"].states, c["nominal"].states)


def test_perturbations_match_the_env_realism():
    """Delay and torque response applied by the protocol equal the env's own kwargs (the response
    up to the float32 rounding of the action the protocol sends)."""
    policy = _reference()
    for perturb, kwargs, atol in (({"delay": 2}, {"delay": 2}, 1e-12),
                                  ({"torque_response": 0.5}, {"torque_response": 0.5}, 1e-3)):
        cat = proto.Category("x", "", [proto.Run(0.0, 7, perturb=perturb)])
        ours = proto.run_category(policy, cat, PLANT, n_steps=STEPS)
        env_cat = proto.Category("x", "", [proto.Run(0.0, 7, env_kwargs=kwargs)])
        theirs = proto.run_category(policy, env_cat, PLANT, n_steps=STEPS)
        np.testing.assert_allclose(ours.states, theirs.states, rtol=0, atol=atol)


def test_batched_equals_one_env_at_a_time():
    policy = _reference()
    cats = {c.name: c for c in _categories()}
    for name in ("torque_noise", "velocity_noise", "pulses", "delay", "balance"):
        cat = cats[name]
        batched = proto.run_category(policy, cat, PLANT, n_steps=STEPS)
        rows = list(range(len(cat.runs)))
        success, _ = proto.run_loop(policy, cat, PLANT, rows, n_steps=STEPS)
        np.testing.assert_array_equal(success, batched.success)


def test_one_batch_equals_one_batch_per_category():
    """The robustness benchmark as one batch (run_categories, the compare's default) gives every
    run exactly the numbers of its category's own batch: runs do not depend on their batch."""
    policy = _reference()
    cats = [c for c in _categories() if c.name in proto.ROBUSTNESS]
    merged = proto.run_categories(policy, cats, PLANT, n_steps=STEPS)
    assert list(merged) == [c.name for c in cats]
    assert sum(r.wall_time for r in merged.values()) > 0
    for c in cats:
        alone = proto.run_category(policy, c, PLANT, n_steps=STEPS)
        np.testing.assert_array_equal(merged[c.name].success, alone.success)
        np.testing.assert_array_equal(merged[c.name].states, alone.states)
        for key, val in alone.metrics.items():
            np.testing.assert_array_equal(merged[c.name].metrics[key], val)


def test_noise_category_score_counts_passing_levels():
    runs = [proto.Run(level, i) for i, level in enumerate([0.0, 0.0, 0.5, 0.5])]
    res = proto.CategoryResult("torque_noise", runs, np.array([True, True, True, False]), np.zeros(4),
                           np.zeros(4, bool), {}, 0.0, 0)
    assert res.score() == 0.5  # level 0.5 has exactly 50 %: not above
    res.name = "model"
    assert res.score() == 0.75


def test_paper_vs_learner_sentences_follow_the_numbers():
    from pendubot_gym.reporting.comparison import _paper_vs_learner

    def row(success, ttb, lc):
        return {"nominal_success": success, "randomized_success": success, "time_to_balance": ttb,
                "torque_smoothness": 0.3, "limit_cycle_qa_mrad": lc, "robustness_score": 0.5}

    rows = {"reference": row(0.9, 2.0, 1.0), "models/a": row(1.0, 1.2, 9.0), "models/b": row(0.5, 1.0, 9.0)}
    cats = {"reference": {"model": 0.5, "pulses": 0.1, "delay": 0.2}, "models/a": {"model": 0.7, "pulses": 0.1,
                                                                                   "delay": 0.0}}
    out = " ".join(_paper_vs_learner(rows, cats, {"pure learner": ["models/a", "models/b"]},
                                     {"models/a": 0.4, "models/b": 0.9}))
    assert "best pure learner (`models/a`)" in out  # highest nominal success wins over robustness
    assert "nominal success 90 % vs 100 %" in out and "limit cycle at the top 1 vs 9 mrad" in out
    assert "the reference scores higher in `delay`" in out and "the learner in `model`" in out
    assert "they tie in `pulses`" in out


def test_held_marks_failures_on_a_speed_bound_only():
    """Under 0.22 N m of torque noise the reference keeps the arm within a few mrad of upright but
    the elbow speed leaves the box's 1 rad/s: a failure with ``held``; every success is held."""
    policy = _reference()
    runs = [proto.Run(0.22, 40020, perturb={"torque_noise": 0.22}), proto.Run(0.0, 40020)]
    res = proto.run_category(policy, proto.Category("torque_noise", "", runs), PLANT, keep=2)
    assert not res.success[0] and res.held[0]
    assert res.success[1] and res.held[1]
    assert np.abs(res.states[0, -200:, 3]).max() > 1.0  # a speed out of the box
    rows = res.level_table(0.5)
    assert rows[0]["held"] == 1.0 and rows[0]["success"] == 0.0
    assert proto.summarize({"torque_noise": res}).categories["torque_noise"].held == 2
