"""The comparison protocol (pendubot_gym.evaluation.protocol) and the compare command end to end."""

from __future__ import annotations

import json

import gymnasium as gym
import matplotlib  # noqa: E402,F401  (the render extra; CI installs it)
import numpy as np
import pytest

import pendubot_gym  # noqa: F401
from pendubot_gym.evaluation import protocol as proto

PLANT = proto.PLANTS["eom2015"]
STEPS = 150


def _reference(plant=PLANT):
    env = gym.make(plant.env_id, **plant.env_kwargs)
    try:
        return proto.load_compare_policy("reference", env)
    finally:
        env.close()


def _categories(seed=0):
    return proto.build_categories(PLANT, episodes=3, levels=3, repeats=2, pulse_runs=2, seed=seed)


def test_categories_cover_the_protocol():
    cats = {c.name: c for c in _categories()}
    assert list(cats) == ["nominal", "friction_randomized", *proto.ROBUSTNESS[:6], "friction"]
    assert len(cats["model"].runs) == 5 * 3
    assert {r.sub for r in cats["model"].runs} == {"m1 lc1", "I1", "m2 lc2", "m2", "I2"}
    assert [r.level for r in cats["torque_response"].runs] == pytest.approx([0.1, 1.0, 1.9])
    assert [r.perturb["delay"] for r in cats["delay"].runs] == [0, 2, 4]  # 0, 0.02, 0.04 s at 10 ms
    assert len(cats["velocity_noise"].runs) == 3 * 2
    # 21 levels of 0-0.04 s at 10 ms are 5 distinct delays
    full = {c.name: c for c in proto.build_categories(PLANT, 1, 21, 1, 1, only=["delay"])}
    assert [r.perturb["delay"] for r in full["delay"].runs] == [0, 1, 2, 3, 4]
    by_cat = [{r.seed for r in c.runs} for c in cats.values()]
    assert sum(len(s) for s in by_cat) == len(set().union(*by_cat))  # no seed shared between categories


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
    for name in ("torque_noise", "velocity_noise", "pulses"):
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


def test_compare_quick_end_to_end(tmp_path):
    from pendubot_gym.evaluation.compare import main

    out = tmp_path / "cmp"
    data = main(["--quick", "--out", str(out), "--no-progress", "--loop-runs", "2", "--duration", "3",
                 "--policies", "reference", "models/ppo_PendubotSwingUp-v0"])
    for f in ("report.md", "results.json", "summary.csv", "robustness.csv", "levels.csv", "trajectories.png",
              "success_model.png", "success_pulses.png"):
        assert (out / f).exists(), f
    results = json.loads((out / "results.json").read_text())
    assert set(results["policies"]) == {"reference", "models/ppo_PendubotSwingUp-v0"}
    report = (out / "report.md").read_text()
    assert "| policy | nominal success" in report and "Speed-up per run" in report
    assert data["speedup"][0]["same_success"]
    # the generated paper-vs-learner sentences name both and compare their numbers
    assert "The paper's controller (`reference`) against the best pure learner (`models/ppo_PendubotSwingUp-v0`)" \
        in report


def test_paper_vs_learner_sentences_follow_the_numbers():
    from pendubot_gym.evaluation.report import _paper_vs_learner

    def row(success, ttb, lc):
        return {"nominal_success": success, "randomized_success": success, "time_to_balance": ttb,
                "torque_smoothness": 0.3, "limit_cycle_qa_mrad": lc, "robustness_score": 0.5}

    rows = {"reference": row(0.9, 2.0, 1.0), "models/a": row(1.0, 1.2, 9.0), "models/b": row(0.5, 1.0, 9.0)}
    cats = {"reference": {"model": 0.5, "pulses": 0.1, "delay": 0.2}, "models/a": {"model": 0.7, "pulses": 0.1,
                                                                                   "delay": 0.0}}
    pols = {p: {"categories": {c: {"score": v} for c, v in cs.items()}} for p, cs in cats.items()}
    out = " ".join(_paper_vs_learner(rows, pols, {"pure learner": ["models/a", "models/b"]},
                                     {"models/a": 0.4, "models/b": 0.9}))
    assert "best pure learner (`models/a`)" in out  # highest nominal success wins over robustness
    assert "nominal success 90 % vs 100 %" in out and "limit cycle at the top 1 vs 9 mrad" in out
    assert "the reference scores higher in `delay`" in out and "the learner in `model`" in out
    assert "they tie in `pulses`" in out
