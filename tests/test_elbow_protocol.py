"""Friction on the elbow in the comparison: the friction category's elbow sweeps, the hardware-friction scenario,
the extended reference and its hybrid among the policies, the report's figures."""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np
import pytest
from comparison_fakes import category, level, policy, results

import pendubot_gym  # noqa: F401
from agents.dfki_friction import HARDWARE
from agents.extended import ExtendedReferencePolicy
from pendubot_gym.benchmarks import comparison as proto
from pendubot_gym.cli import common as cli
from pendubot_gym.cli.args import compare as compare_args
from pendubot_gym.policies.grammar import PolicySpec, parse_spec
from pendubot_gym.policies.spec import load_policy
from pendubot_gym.reporting import comparison as report


@pytest.mark.parametrize("plant", ["eom2015", "dfki_c1"])
def test_friction_category_sweeps_the_elbow_with_repeats(plant):
    cat = proto.build_categories(proto.PLANTS[plant], episodes=2, levels=3, repeats=4, only=["friction"])[0]
    for sub, top, index in proto.ELBOW_SWEEPS:
        runs = [r for r in cat.runs if r.sub == sub]
        levels = sorted({r.level for r in runs})
        assert levels[0] == 0.0 and levels[-1] == pytest.approx(top) and len(levels) == proto.ELBOW_LEVELS
        assert all(sum(r.level == lv for r in runs) == 4 for lv in levels)  # repeats per level
        assert len({r.seed for r in runs}) == len(runs)
        for r in runs:
            elbow = np.asarray(r.options["friction"]["unactuated"])
            assert set(r.options["friction"]) == {"unactuated"}  # the shoulder keeps the plant's friction
            assert elbow[index] == pytest.approx(r.level)
        # a plant that starts exactly at rest gets the Swing-up id's start noise so the repeats differ
        assert all(r.env_kwargs == ({"init_noise": 0.05} if plant == "dfki_c1" else {}) for r in runs)
    assert cat.runs[0].sub == "shoulder (all)"


def test_hardware_friction_category_is_the_c1_friction_scenario_on_each_plant():
    for plant in ("eom2015", "dfki_c1"):
        cat = proto.build_categories(proto.PLANTS[plant], episodes=5, only=["hardware_friction"])[0]
        assert len(cat.runs) == 5 and cat.task == "swing_up"
        kw = cat.runs[0].env_kwargs
        for joint in ("actuated", "unactuated"):
            assert np.allclose(kw["friction"][joint], HARDWARE[joint])
            assert kw["randomize"]["friction"][joint] == (0.5, 2.0)
        env = gym.make(proto.PLANTS[plant].env_id, **{**proto.PLANTS[plant].env_kwargs, **kw})
        _, info = env.reset(seed=3)
        ratio = info["friction"][:, 3] / np.array([HARDWARE["actuated"][3], HARDWARE["unactuated"][3]])
        assert np.all((ratio >= 0.5) & (ratio <= 2.0))


def test_the_extended_reference_and_its_hybrid_run_on_dfki_c1_only():
    dfki = compare_args.default_policies("dfki_c1")
    assert "reference:extended" in dfki and "reference:extended" not in compare_args.default_policies("eom2015")
    env = gym.make(proto.PLANTS["dfki_c1"].env_id, **proto.PLANTS["dfki_c1"].env_kwargs)
    assert isinstance(load_policy("reference:extended", env), ExtendedReferencePolicy)
    args = argparse.Namespace(protocol="project", plant="eom2015", policies=["reference:extended"], duration=None,
                              out="/tmp/x")
    with pytest.raises(cli.UsageError, match="dfki_c1"):
        compare_args.check(args)
    assert parse_spec("extended-hybrid:models/x") == PolicySpec("extended-hybrid", folder="models/x")


def _fake_data():
    levels = []
    for sub in ("shoulder (all)", "viscous g6"):
        levels += [level(sub, s, 1, float(s < 1)) for s in (0.0, 1.0, 2.0)]
    for sub, top, _ in proto.ELBOW_SWEEPS:
        levels += [level(sub, float(s), 5, 1.0 - s / top) for s in np.linspace(0, top, 4)]
    pol = policy({"nominal": category(1, 1), "friction": category(levels=levels)}, tasks=["swing_up"])
    return results({"reference": pol, "reference:extended": pol}, plant="dfki_c1")


def test_report_draws_the_friction_category_per_sub_parameter_and_the_elbow_figure():
    data = _fake_data()
    fig, caption = report.category_figure(data, "friction")
    titles = [ax.get_title() for ax in fig.axes if ax.get_visible() and ax.get_title()]
    assert len(titles) == 4 and any("elbow Coulomb" in t and "5 runs" in t for t in titles)
    assert any("shoulder (all)" in t and "1 run per" in t for t in titles)
    fig2, caption2 = report.elbow_coulomb_figure(data)
    ax = fig2.axes[0]
    assert [t.get_text() for t in ax.get_yticklabels()] == ["reference", "reference:extended"]  # a row each
    xs = np.concatenate([ln.get_xdata() for ln in ax.get_lines()])
    assert len(xs) == 2 * 4 * 5  # a mark per run: 2 policies, 4 levels of 5 runs
    assert np.allclose(np.unique(xs), np.linspace(0, 0.3, 4))  # at the levels' values, never offset in x
    assert "0-0.3 N m" in caption2
    assert report.elbow_coulomb_figure(results({}, plant="x")) is None
    row = report.summary_rows(results({"p": policy({"nominal": category(2, 2), "hardware_friction": category(1, 2)},
                                                   tasks=["swing_up"])}, plant="x"))[0]
    assert row["hardware_success"] == 0.5 and row["hardware_count"] == "1/2"
