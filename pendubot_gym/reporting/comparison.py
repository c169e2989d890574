"""Write the comparison report: ``report.md``, ``results.json``, one CSV per table, PNG plots.

:func:`write_report` takes the :class:`~pendubot_gym.benchmarks.comparison_results.ComparisonResults`
that :func:`pendubot_gym.benchmarks.comparison_run.run_comparison` builds (the plant, the
protocol's settings and words, the categories, each policy's summary with the tasks it was run
on, the trajectories, the timing and the speed-up) and writes everything into one folder; ``results.json`` is its
:meth:`~pendubot_gym.benchmarks.comparison_results.ComparisonResults.to_json`.

What a reader needs is in ``report.md`` itself: the protocol in words, every table's columns
defined (:data:`DEFINITIONS`; a test checks every header has one), the sample size of every
number (successes as ``k/N``; plots say how many runs a point stands for), and a policy appears
only in the tables of the tasks it was built for (a balance-only model: the balance table). The
discussion sentences are generated from the numbers only.
"""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path
from typing import Any

import numpy as np

from pendubot_gym.benchmarks.comparison import ELBOW_SWEEPS, NOISE_CATEGORIES, ROBUSTNESS
from pendubot_gym.benchmarks.comparison_results import (
    CategorySummary,
    ComparisonResults,
    LevelSummary,
    Trajectory,
)
from pendubot_gym.benchmarks.records import to_json_dict
from pendubot_gym.policies.grammar import parse_spec
from pendubot_gym.policies.search import record_file
from pendubot_gym.reporting.figures import pyplot, save
from pendubot_gym.reporting.tables import columns_of, format_value, markdown_table, write_csv
from pendubot_gym.rollout.metrics import V2_NORMALISATION, break_at_wraps, limit_cycle_amplitude

__all__ = ["write_report", "summary_rows", "training_cost", "robustness_rows", "balance_rows", "DEFINITIONS",
           "category_figure", "elbow_coulomb_figure", "trajectory_figure", "discussion"]

SUMMARY_COLUMNS = [
    ("policy", "policy"),
    ("nominal_count", "nominal swing-up"),
    ("randomized_count", "rand. friction swing-up"),
    ("hardware_count", "hardware friction swing-up"),
    ("time_to_balance", "time to balance (s, median)"),
    ("swing_up_time", "swing-up time v2 (s, median)"),
    ("energy", "energy (J)"),
    ("max_torque", "max torque (N m)"),
    ("integrated_torque", "integrated torque (N m s)"),
    ("torque_cost", "torque cost (N² m² s)"),
    ("torque_smoothness", "smoothness (N m)"),
    ("velocity_cost", "velocity cost (rad²/s)"),
    ("limit_cycle_qa_mrad", "limit cycle qa (mrad)"),
    ("limit_cycle_qu_mrad", "limit cycle qu (mrad)"),
    ("v2_score", "v2 score (nominal)"),
    ("robustness_score", "robustness (7)"),
    ("robustness_score_v2_six", "robustness (v2 six)"),
    ("training_s", "training wall time (s, record.json)"),
    ("training_steps", "training env steps"),
]

BALANCE_COLUMNS = [
    ("policy", "policy"),
    ("balance_count", "balance"),
    ("balance_randomized_count", "rand. friction balance"),
    ("falls", "falls (nominal / rand.)"),
    ("limit_cycle_qa_mrad", "limit cycle qa (mrad)"),
    ("limit_cycle_qu_mrad", "limit cycle qu (mrad)"),
    ("integrated_torque", "integrated torque (N m s)"),
    ("torque_smoothness", "smoothness (N m)"),
]

CATEGORY_COLUMNS = [
    ("name", "category"),
    ("task", "task"),
    ("description", "what is varied"),
    ("levels", "levels"),
    ("runs_per_level", "runs per level"),
    ("runs", "runs"),
    ("score", "score"),
    ("realaigym", "vs RealAIGym v2"),
]

_V2 = ", ".join(f"{k.replace('_', ' ')} {v:g}" for k, v in V2_NORMALISATION.items())

#: What every column of every table means (keyed by the header as printed).
DEFINITIONS: dict[str, str] = {
    "policy": "the policy spec as `--policies` takes it: `reference` (the paper's controller: robust energy "
              "swing-up, disturbance observer, observer-based LQR balancing), `reference:lqr` (the same without the "
              "observer), `reference:plain` (the plain energy swing-up of [11] with LQR), a model folder (a trained "
              "SB3 policy), `hybrid:<folder>` (that model's swing-up handing over to the reference's balancing).",
    "category": "a set of runs with one thing varied (rows of the categories table).",
    "task": "swing-up: from hanging, swing up and balance; balance: start upright and stay there.",
    "what is varied": "the perturbation and its range.",
    "levels": "the number of distinct values of the varied quantity; `5 × 21`: 21 values for each of 5 "
              "sub-parameters varied one at a time; `4 × 21 + 2 × 11`: 21 values for each of 4 and 11 for each of "
              "2 others; `random draws`: every run draws its own perturbation.",
    "runs per level": "seeded episodes at each level; 1 means every plotted point and every table entry per level is "
                      "a single episode (pass or fail).",
    "runs": "episodes in the category (per policy).",
    "score": "how the category's robustness score is computed from its runs.",
    "vs RealAIGym v2": "how the category differs from the same category of RealAIGym's robustness benchmark v2.",
    "nominal swing-up": "successful episodes / episodes of the `nominal` category (swing-up on the nominal plant).",
    "rand. friction swing-up": "successful episodes / episodes of `friction_randomized` (swing-up, every shoulder "
                               "friction coefficient scaled by a log-uniform draw in [0.5, 2] per episode).",
    "hardware friction swing-up": "successful episodes / episodes of `hardware_friction` (swing-up with DFKI's "
                                  "identified friction of the C.1 rig on both joints, every coefficient scaled by a "
                                  "log-uniform draw in [0.5, 2] per episode).",
    "time to balance (s, median)": "when the arm arrives for good: the start of the final uninterrupted stretch of "
                                   "control steps with the true state inside the success box (to the end of the "
                                   "episode); median over the successful nominal episodes.",
    "swing-up time v2 (s, median)": "RealAIGym's swing-up time: the start of the final uninterrupted stretch with "
                                    "the tip of link 2 above 90 % of l1 + l2; median over the successful nominal "
                                    "episodes. It is earlier than the time to balance because the tip is high "
                                    "before the speeds have settled inside the box.",
    "energy (J)": "RealAIGym's energy, the sum over control steps of |Δqa τ| (the motor's mechanical work); mean "
                  "over the successful episodes (here and in every metric column below).",
    "max torque (N m)": "largest |τ| of the shoulder torque in the episode.",
    "integrated torque (N m s)": "the sum of |τ| dt over the episode.",
    "torque cost (N² m² s)": "RealAIGym's torque cost, the sum of τ² dt.",
    "smoothness (N m)": "RealAIGym's torque smoothness, the standard deviation of the torque's changes between "
                        "control steps; lower is smoother.",
    "velocity cost (rad²/s)": "RealAIGym's velocity cost, the sum of (dqa² + dqu²) dt.",
    "limit cycle qa (mrad)": "half the peak-to-peak of qa − π/2 over the last 2 s of each successful episode (the "
                             "amplitude of the residual oscillation at the top, which friction drives under plain "
                             "LQR), mean over the successes.",
    "limit cycle qu (mrad)": "the same for the elbow angle qu.",
    "v2 score (nominal)": f"RealAIGym's v2 performance score of each nominal episode, success × (1 − 1/5 Σ "
                          f"tanh(π c_i / n_i)) over the five criteria c_i with normalisers n_i ({_V2}), 0 for a "
                          "failed episode; mean over all nominal episodes, so failures count as 0. 1 is the best.",
    "robustness (7)": "the mean of the seven robustness category scores of the next table (`mean (7)` there).",
    "robustness (v2 six)": "the mean over the six categories RealAIGym's robustness benchmark v2 has, leaving out our "
                           "`friction` category (`mean (v2 six)` there). Its levels are those of the categories "
                           "table, so it is not the number of RealAIGym's leaderboard (another arm, another "
                           "control period, two categories with other levels).",
    "training wall time (s, record.json)": "a learner's training wall time as its folder's `record.json` recorded "
                                           "it (`wall_time_s`: that run's machine and load; a hybrid: its "
                                           "learner's); none for a controller.",
    "training env steps": "the env steps of that training (`total_timesteps` of `record.json`).",
    "mean (7)": "the mean of the seven category scores of the row.",
    "mean (v2 six)": "the mean of the six RealAIGym v2 categories (all but `friction`).",
    "all": "successful runs (or runs that kept the arm up) / runs over the seven robustness categories.",
    "balance": "successful episodes / episodes of the `balance` category (start upright, each coordinate perturbed "
               "by up to 0.05, nominal plant); an episode that leaves 0.8 rad of upright in either angle at any step "
               "fails, as the Balance ids end it.",
    "rand. friction balance": "the same with the randomised shoulder friction (`balance_friction_randomized`).",
    "falls (nominal / rand.)": "episodes of the two balance categories in which the arm fell (left the 0.8 rad fall "
                               "limits); the other failures stayed up but outside the success box.",
}
for _c in ROBUSTNESS:
    DEFINITIONS.setdefault(_c, f"the score of category `{_c}` (categories table: what it varies, its levels, runs "
                               "and scoring); in the count tables, its successful runs (or runs that kept the arm up) "
                               "/ runs.")


def _count(cat: CategorySummary | None) -> str | None:
    return None if cat is None else cat.count


def _success(cat: CategorySummary | None) -> float | None:
    return None if cat is None else cat.success


def _swing_up_policies(data: ComparisonResults) -> list[str]:
    return [p for p, s in data.policies.items() if "swing_up" in s.tasks and "nominal" in s.categories]


def _policies_with(data: ComparisonResults, c: str) -> list[str]:
    """The swing-up policies that ran category ``c``."""
    return [p for p in _swing_up_policies(data) if c in data.policies[p].categories]


def training_cost(spec: str) -> tuple[float | None, int | None]:
    """A learner's training wall time (s) and env steps from its folder's ``record.json``
    (``wall_time_s``, ``total_timesteps``; a hybrid's: its learner's); ``(None, None)`` for a
    policy without a record or a record without them."""
    try:
        path = record_file(spec)
        record = json.loads(path.read_text()) if path is not None else {}
    except (OSError, ValueError):
        return None, None
    wall, steps = record.get("wall_time_s"), record.get("total_timesteps")
    return (float(wall) if isinstance(wall, int | float) else None,
            int(steps) if isinstance(steps, int | float) else None)


def summary_rows(data: ComparisonResults) -> list[dict[str, Any]]:
    """One row per policy built for the swing-up: nominal metrics (over the nominal successes),
    the learners' training cost (:func:`training_cost`)."""
    rows = []
    for spec in _swing_up_policies(data):
        s = data.policies[spec]
        cats = s.categories
        nom = cats["nominal"]
        m = nom.metric
        rows.append({
            "policy": spec,
            "nominal_success": nom.success,
            "nominal_count": nom.count,
            "randomized_success": _success(cats.get("friction_randomized")),
            "randomized_count": _count(cats.get("friction_randomized")),
            "hardware_success": _success(cats.get("hardware_friction")),
            "hardware_count": _count(cats.get("hardware_friction")),
            "time_to_balance": m("time_to_balance"),
            "swing_up_time": m("swing_up_time"),
            "energy": m("energy"),
            "max_torque": m("max_torque"),
            "integrated_torque": m("integrated_torque"),
            "torque_cost": m("torque_cost"),
            "torque_smoothness": m("torque_smoothness"),
            "velocity_cost": m("velocity_cost"),
            "limit_cycle_qa_mrad": _mrad(m("limit_cycle_qa")),
            "limit_cycle_qu_mrad": _mrad(m("limit_cycle_qu")),
            "v2_score": nom.v2_score_mean,
            "robustness_score": s.robustness_score,
            "robustness_score_v2_six": s.robustness_score_v2_six,
        })
        rows[-1]["training_s"], rows[-1]["training_steps"] = training_cost(spec)
    return rows


def _mrad(v: float | None) -> float | None:
    return None if v is None else 1e3 * v


def robustness_rows(data: ComparisonResults, key: str = "score") -> list[dict[str, Any]]:
    """One row per policy run on the robustness benchmark: category scores (``key="score"``),
    successes ``k/N`` (``key="count"``), runs that kept the arm up ``k/N`` (``key="held"``) or
    success fractions (``key="success"``, for the CSV)."""
    if key not in ("score", "count", "held", "success"):
        raise ValueError(f"key must be 'score', 'count', 'held' or 'success', got {key!r}")
    rows = []
    for spec in _swing_up_policies(data):
        s = data.policies[spec]
        cats = {c: s.categories[c] for c in ROBUSTNESS if c in s.categories}
        if not cats:
            continue
        row: dict[str, Any] = {"policy": spec}
        for c, cat in cats.items():
            if key == "count":
                row[c] = cat.count
            elif key == "held":
                row[c] = f"{cat.held or 0}/{cat.runs}"
            else:
                row[c] = cat.score if key == "score" else cat.success
        if key == "score":
            row["mean (7)"] = s.robustness_score
            row["mean (v2 six)"] = s.robustness_score_v2_six
        elif key in ("count", "held"):
            ok = sum(cat.successes if key == "count" else (cat.held or 0) for cat in cats.values())
            n = sum(cat.runs for cat in cats.values())
            row["all"] = f"{ok}/{n}"
        else:
            vals = [row[c] for c in ROBUSTNESS if c in row]
            row["mean"] = float(np.mean(vals)) if vals else None
        rows.append(row)
    return rows


def balance_rows(data: ComparisonResults) -> list[dict[str, Any]]:
    """One row per policy run on the balance task (metrics over the nominal balance successes)."""
    rows = []
    for spec, s in data.policies.items():
        bal = s.categories.get("balance")
        if bal is None:
            continue
        rnd = s.categories.get("balance_friction_randomized")
        rows.append({
            "policy": spec,
            "balance_success": bal.success,
            "balance_count": bal.count,
            "balance_randomized_success": _success(rnd),
            "balance_randomized_count": _count(rnd),
            "falls": f"{bal.falls or 0} / {'—' if rnd is None else rnd.falls or 0}",
            "limit_cycle_qa_mrad": _mrad(bal.metric("limit_cycle_qa")),
            "limit_cycle_qu_mrad": _mrad(bal.metric("limit_cycle_qu")),
            "integrated_torque": bal.metric("integrated_torque"),
            "torque_smoothness": bal.metric("torque_smoothness"),
        })
    return rows


def _level_rows(data: ComparisonResults) -> list[dict[str, Any]]:
    return [{"policy": spec, "category": c, **to_json_dict(lv)}
            for spec, s in data.policies.items() for c, v in s.categories.items() for lv in v.levels]


# -- plots ------------------------------------------------------------------------------------------

_OK, _FAIL, _UP = "#1b7837", "#c51b7d", "#e08214"  # green / magenta / orange (apart for red-green blindness too)


def _category_levels(data: ComparisonResults, c: str, specs: list[str], scale: float = 1.0
                     ) -> tuple[list[str], dict[str, list[LevelSummary]]]:
    """The sub-parameters of category ``c`` in the order met, and each policy's levels (their
    values times ``scale``)."""
    per_policy = {p: [dataclasses.replace(lv, level=lv.level * scale) if scale != 1.0 else lv
                      for lv in data.policies[p].categories[c].levels] for p in specs}
    subs = list(dict.fromkeys(lv.sub for levels in per_policy.values() for lv in levels))
    return subs, per_policy


#: categories plotted in other units than their levels' SI ones: (factor, axis label)
_PLOT_UNITS = {"delay": (1e3, "delay (ms)")}


def category_figure(data: ComparisonResults, c: str) -> tuple[Any, str] | None:
    """The figure of robustness category ``c`` and its caption, or None when no policy ran it.

    Categories with one run per level, and those with sub-parameters (the friction category: one
    run per level on the shoulder, repeats on the elbow): pass/fail marks, one row per policy and
    one panel per sub-parameter, a level's repeats side by side in the row (no fraction is drawn
    from a single run, and no policy hides under another's line). Other categories with repeats:
    the success fraction of each level, one panel per policy (small multiples, no offsets), with
    the number of runs per point in the title."""
    plt = pyplot()
    specs = _policies_with(data, c)
    if not specs:
        return None
    scale, label = _PLOT_UNITS.get(c, (1.0, data.labels.get(c, "level")))
    subs, per_policy = _category_levels(data, c, specs, scale)
    runs = sorted({lv.runs for levels in per_policy.values() for lv in levels})
    if runs == [1] or len(subs) > 1:
        return _pass_fail_figure(plt, data, c, specs, subs, per_policy, label)
    return _fraction_figure(plt, data, c, specs, per_policy, label, runs)


def elbow_coulomb_figure(data: ComparisonResults) -> tuple[Any, str] | None:
    """Success against the elbow's Coulomb friction (the friction category's elbow sweep), every
    swing-up policy in its own row, each run a mark; None when no policy ran it."""
    sub = ELBOW_SWEEPS[0][0]
    specs = [p for p in _policies_with(data, "friction")
             if any(r.sub == sub for r in data.policies[p].categories["friction"].levels)]
    if not specs:
        return None
    plt = pyplot()
    per_policy = {p: [r for r in data.policies[p].categories["friction"].levels if r.sub == sub] for p in specs}
    fig, ax = plt.subplots(figsize=(9.5, 0.36 * len(specs) + 2.2), layout="constrained")
    _marks(ax, specs, per_policy, sub)
    runs = "-".join(str(v) for v in sorted({r.runs for lv in per_policy.values() for r in lv}))
    ax.set_xlabel("Coulomb level g4 of the elbow's friction (N m), in the law g4 tanh(g5 v) with g5 = 200/π s/rad: "
                  "within 5 % of g4 above 0.03 rad/s", fontsize=8)
    fig.legend(handles=_mark_legend(plt), loc="outside lower center", ncol=3, fontsize=8, frameon=False)
    ax.set_title(f"Success against friction on the passive joint ({data.plant}, {runs} runs per level, each mark "
                 "one run)", fontsize=10)
    caption = (f"Success against the elbow's Coulomb friction 0-0.3 N m for every swing-up policy (one row each; "
               f"{runs} runs per level side by side, each mark one run: a dot a success, an open circle a failure with "
               "the arm kept up, a cross a failure; the friction category's elbow sweep, the plant's own friction "
               "kept; g5 = 200/π s/rad is the sharpness of the Coulomb term g4 tanh(g5 v) of law (7), within 5 % of "
               "g4 above 0.03 rad/s)")
    return fig, caption


def _marks(ax: Any, specs: list[str], per_policy: dict[str, list[Any]], sub: str) -> None:
    """Pass/fail marks of ``sub``'s levels on ``ax``: one row per policy; a level's runs side by
    side around its row (an offset in the mark's place, never in a value): its successes as dots,
    then its failures that kept the arm up as open circles, then the other failures as crosses."""
    for ip, p in enumerate(specs):
        lv = sorted((r for r in per_policy[p] if r.sub == sub), key=lambda r: r.level)
        pts: dict[str, list[tuple[float, float]]] = {"ok": [], "up": [], "fail": []}
        for r in lv:
            n_ok = int(round(r.success * r.runs))
            n_up = max(int(round((r.held if r.held is not None else r.success) * r.runs)) - n_ok, 0)
            kinds = ["ok"] * n_ok + ["up"] * n_up + ["fail"] * (r.runs - n_ok - n_up)
            for j, kind in enumerate(kinds):
                pts[kind].append((r.level, ip + 0.22 * (j - (r.runs - 1) / 2)))
        for kind, style in (("ok", dict(marker="o", color=_OK)),
                            ("up", dict(marker="o", mfc="white", mec=_UP, mew=1.3)),
                            ("fail", dict(marker="x", color=_FAIL, mew=1.3))):
            if pts[kind]:
                xs, ys = zip(*pts[kind], strict=True)
                ax.plot(xs, ys, ls="none", ms=4.5, **style)
    ax.set_yticks(range(len(specs)), specs, fontsize=7)
    ax.set_ylim(len(specs) - 0.5, -0.5)
    ax.tick_params(axis="x", labelsize=7)
    ax.grid(alpha=0.3, axis="x")


def _mark_legend(plt: Any) -> list[Any]:
    return [plt.Line2D([], [], marker="o", color=_OK, ls="none", label="success"),
            plt.Line2D([], [], marker="o", mfc="white", mec=_UP, mew=1.3, ls="none",
                       label="failure, arm kept up (a speed left the box)"),
            plt.Line2D([], [], marker="x", color=_FAIL, ls="none", mew=1.3, label="failure")]


def _pass_fail_figure(plt, data, c, specs, subs, per_policy, label):
    elbow_subs = {name for name, _, _ in ELBOW_SWEEPS}
    ncol = min(3, len(subs))
    nrow = -(-len(subs) // ncol)
    width = max(3.6 * ncol, 6.0) + 3.2
    fig, axes = plt.subplots(nrow, ncol, figsize=(width, 0.32 * len(specs) * nrow + 1.2 * nrow + 0.9),
                             squeeze=False, sharey=True, layout="constrained")
    flat = list(axes.flat)
    for ax in flat[len(subs):]:
        ax.set_visible(False)
    n_runs = sorted({r.runs for levels in per_policy.values() for r in levels})
    for ax, sub in zip(flat, subs, strict=False):
        _marks(ax, specs, per_policy, sub)
        if len(subs) > 1:
            per = sorted({r.runs for p in specs for r in per_policy[p] if r.sub == sub})
            runs = "-".join(str(v) for v in per)
            ax.set_title(f"{sub} ({runs} run{'s' if runs != '1' else ''} per level)", fontsize=9)
        ax.set_xlabel(sub if sub in elbow_subs else label, fontsize=8)
    fig.legend(handles=_mark_legend(plt), loc="outside lower center", ncol=3, fontsize=8, frameon=False)
    if n_runs == [1]:
        fig.suptitle(f"{c} ({data.plant}): one episode per level and policy, each mark one run", fontsize=10)
        caption = (f"Category `{c}`: every mark is one episode (one run per level and policy): a dot where it "
                   "succeeded, an open circle where it failed with both angles in the success box for the final "
                   f"window (a speed left the box), a cross where it failed otherwise, against the {label}")
    else:
        fig.suptitle(f"{c} ({data.plant}): every policy's runs at each level, each mark one run", fontsize=10)
        caption = (f"Category `{c}`: every mark is one episode, one row per policy and one panel per sub-parameter "
                   "(runs per level in each title; a level's runs side by side in the row): a dot where it succeeded, "
                   "an open circle where it failed with both angles in the success box for the final window (a speed "
                   "left the box), a cross where it failed otherwise")
    return fig, caption


def _fraction_figure(plt, data, c, specs, per_policy, label, runs):
    ncol = min(3, len(specs))
    nrow = -(-len(specs) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.7 * ncol + 0.4, 2.5 * nrow + 0.9), squeeze=False, sharey=True,
                             sharex=True, layout="constrained")
    flat = list(axes.flat)
    for ax in flat[len(specs):]:
        ax.set_visible(False)
    noise = c in NOISE_CATEGORIES
    for ax, p in zip(flat, specs, strict=False):
        lv = sorted(per_policy[p], key=lambda r: r.level)
        x = np.array([r.level for r in lv])
        y = np.array([r.success for r in lv])
        ax.plot(x, y, "-", color="0.55", lw=0.9)
        if lv[0].held is not None:
            h = np.array([r.held for r in lv])
            ax.plot(x, h, "--", color="C0", lw=1.0, label="arm kept up" if p == specs[0] else None)
        if noise:
            passed = np.array([bool(r.passed) for r in lv])
            ax.plot(x[passed], y[passed], "o", color=_OK, ms=4.5, ls="none")
            ax.plot(x[~passed], y[~passed], "o", mfc="white", mec=_FAIL, ms=4.5, ls="none")
            ax.axhline(0.5, color="k", lw=0.6, ls=":")
        else:
            ax.plot(x, y, "o", color="0.3", ms=4, ls="none")
        ax.set_ylim(-0.05, 1.05)
        ax.set_title(p, fontsize=8)
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=7)
    for row in axes:
        row[0].set_ylabel("fraction of the runs", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel(label, fontsize=8)
    n = "-".join(str(r) for r in (runs[:1] + runs[-1:] if len(runs) > 1 else runs))
    if noise:
        handles = [plt.Line2D([], [], marker="o", color=_OK, ls="none", label="success, level passes (> 50 %)"),
                   plt.Line2D([], [], marker="o", mfc="white", mec=_FAIL, ls="none", label="level fails"),
                   plt.Line2D([], [], color="k", lw=0.6, ls=":", label="50 %"),
                   plt.Line2D([], [], color="C0", lw=1.0, ls="--", label="fraction that kept the arm up")]
        fig.legend(handles=handles, loc="outside lower center", ncol=4, fontsize=8, frameon=False)
    fig.suptitle(f"{c} ({data.plant}): fractions of the {n} runs at each level, one panel per policy",
                 fontsize=10)
    caption = (f"Category `{c}`: the fraction of the {n} episodes at each level that succeeded, against the "
               f"{label}, one panel per policy")
    if noise:
        caption += ("; filled: the level passes (more than 50 %, the v2 rule), open: it fails; dotted: 50 %; "
                    "dashed: the fraction of runs that kept both angles in the success box for the final window "
                    "(failures above it left the box by a speed only)")
    return fig, caption


def trajectory_figure(traj: dict[str, Trajectory], title: str, mrad: bool = False, hold: float = 2.0) -> Any:
    """The angles and the shoulder torque of one episode per policy; the legend sits above the
    panels. Swing-up (default): ``qa`` (from the horizontal) and ``qu`` (relative) wrapped to
    [−π, π) by the one wrap (:func:`pendubot_gym.dynamics.angles.wrap`), the line broken at each
    wrap; hanging is ``qa = −π/2`` and upright ``π/2``, both far from the wrap, so every hanging
    start is drawn at the same place whichever side of hanging its noise puts it. ``mrad``
    (balancing): the angles from upright in mrad on an automatic scale, the title giving the
    verdict beside the limit cycle's amplitude (half the peak-to-peak over the last ``hold`` s)."""
    plt = pyplot()
    n = len(traj)
    fig, axes = plt.subplots(n, 2, figsize=(11, (2.2 if mrad else 1.9) * n + 1.0), squeeze=False, sharex=True,
                             layout="constrained")
    for row, (spec, tr) in enumerate(traj.items()):
        t = np.asarray(tr.t)
        x = np.asarray(tr.states)
        u = np.asarray(tr.torque)
        ax = axes[row][0]
        verdict = "success" if tr.success else "failure"
        if mrad:
            series = ((x[:, 0] - np.pi / 2, "qa − π/2"), (x[:, 1], "qu"))
            amp = 1e3 * limit_cycle_amplitude(t, x, hold)
            # on its own line: the verdict beside the amplitude, whatever the length of the spec
            verdict = f"\n{verdict}, limit cycle ±{amp[0]:.3g} / ±{amp[1]:.3g} mrad in qa / qu (last {hold:g} s)"
        else:
            series = ((x[:, 0], "qa (from the horizontal)"), (x[:, 1], "qu (relative)"))
        for k, (angle, name) in enumerate(series):
            tt, yy = break_at_wraps(t, angle)
            ax.plot(tt, 1e3 * yy if mrad else yy, color=f"C{k}", lw=1.0, label=name if row == 0 else None)
        if mrad:
            ax.set_ylabel("mrad")
        else:
            ax.set_ylim(-3.4, 3.4)
            ax.set_yticks([-np.pi, -np.pi / 2, 0, np.pi / 2, np.pi], ["−π", "−π/2", "0", "π/2", "π"])
            ax.set_ylabel("rad")
        ax.set_title(f"{spec}: angles (seed {tr.seed}){verdict}" if mrad
                     else f"{spec}: angles (seed {tr.seed}, {verdict})", fontsize=9)
        ax.grid(alpha=0.3)
        ax = axes[row][1]
        ax.plot(t, u, color="C2", lw=0.8)
        ax.set_ylabel("N m")
        ax.set_title(f"{spec}: shoulder torque", fontsize=9)
        ax.grid(alpha=0.3)
    axes[-1][0].set_xlabel("time (s)")
    axes[-1][1].set_xlabel("time (s)")
    fig.legend(loc="outside lower center", ncol=2, fontsize=10, frameon=False)
    fig.suptitle(title, fontsize=11)
    return fig


def _plot_all(data: ComparisonResults, out: Path) -> list[tuple[str, str]]:
    files = []
    for c in ROBUSTNESS:
        made = category_figure(data, c)
        if made is None:
            continue
        fig, caption = made
        name = f"success_{c}.png"
        save(fig, out / name)
        files.append((name, caption))
    made = elbow_coulomb_figure(data)
    if made is not None:
        fig, caption = made
        save(fig, out / "success_elbow_coulomb.png")
        files.append(("success_elbow_coulomb.png", caption))
    for key, name, title, caption, mrad in (
        ("trajectories", "trajectories.png", "Swing-up: the first nominal episode of each policy",
         "Swing-up: the first nominal episode (seed shown) of each swing-up policy: qa from the horizontal and qu "
         "relative to link 1, wrapped to [−π, π) (left: hanging is qa = −π/2, upright qa = π/2, qu = 0; the line "
         "breaks where an angle wraps) and the applied shoulder torque (right)", False),
        ("balance_trajectories", "balance.png", "Balance: the first balance episode of each policy",
         "Balance task: the first balance episode (seed shown) of each policy: angles from upright in mrad (left, "
         "each panel on its own scale; its title gives the verdict and the limit cycle's amplitude, half the "
         "peak-to-peak over the last 2 s: a success can still oscillate) and the applied shoulder torque (right)",
         True),
    ):
        traj = getattr(data, key)
        if traj:
            fig = trajectory_figure(traj, title, mrad)
            save(fig, out / name, dpi=100)
            files.append((name, caption))
    return files


# -- sentences --------------------------------------------------------------------------------------


def discussion(data: ComparisonResults) -> list[str]:
    """The discussion's sentences, each generated from the numbers of the tables."""
    rows = {r["policy"]: r for r in summary_rows(data)}
    pols = data.policies
    out = []

    def pct(v: float | None) -> str:
        return "—" if v is None else f"{100 * v:.0f} %"

    ok = [p for p, r in rows.items() if r["nominal_success"] is not None]
    if ok:
        top = max(rows[p]["nominal_success"] for p in ok)
        best = [p for p in ok if rows[p]["nominal_success"] == top]
        out.append(f"On the nominal plant the highest swing-up success ({pct(top)}) is reached by " +
                   ", ".join(f"`{p}` (mean v2 score {format_value(rows[p]['v2_score'])})" for p in best) + ".")
        timed = [p for p in ok if rows[p]["time_to_balance"] is not None]
        if timed:
            fast = min(timed, key=lambda p: rows[p]["time_to_balance"])
            slow = max(timed, key=lambda p: rows[p]["time_to_balance"])
            out.append(f"The fastest to balance is `{fast}` (median {format_value(rows[fast]['time_to_balance'])} s), "
                       f"the slowest `{slow}` ({format_value(rows[slow]['time_to_balance'])} s).")
        failing = [p for p in ok if rows[p]["nominal_success"] < 0.5]
        if failing:
            out.append("Below 50 % nominal success: " + ", ".join(f"`{p}` ({pct(rows[p]['nominal_success'])})"
                                                                 for p in failing) + ".")
    rob = {p: pols[p].robustness_score for p in rows if pols[p].robustness_score is not None}
    if rob:
        order = sorted(rob, key=rob.get, reverse=True)
        out.append("Robustness score (mean of the seven categories): " +
                   ", ".join(f"`{p}` {rob[p]:.3f}" for p in order) + ".")
        weakest: dict[str, list[str]] = {}
        for p in order:
            if not rob[p]:
                continue
            cats = {c: pols[p].categories[c].score for c in ROBUSTNESS if c in pols[p].categories}
            low = min(cats.values())
            worst = [c for c in cats if cats[c] <= low + 1e-12]  # every category at the minimum: a tie
            key = (f"`{worst[0]}` ({low:.2f})" if len(worst) == 1
                   else f"{', '.join(f'`{c}`' for c in worst)} (tied at {low:.2f})")
            weakest.setdefault(key, []).append(f"`{p}`")
        for w, ps in weakest.items():
            plural = "ies" if "tied at" in w else "y"
            out.append(f"Weakest categor{plural} of {', '.join(ps)}: {w}.")
    groups: dict[str, list[str]] = {group: [] for group in _GROUPS.values()}
    for p in rob:
        groups[_GROUPS[_kind(p)]].append(p)
    best = {g: max(ps, key=rob.get) for g, ps in groups.items() if ps}
    if len(best) > 1:
        out.append("Best robustness per kind: " + "; ".join(f"{g} `{p}` {rob[p]:.3f}" for g, p in best.items()) + ".")
    if "reference" in rows and "reference:lqr" in rows:
        a, b = rows["reference"]["limit_cycle_qa_mrad"], rows["reference:lqr"]["limit_cycle_qa_mrad"]
        if a is not None and b is not None:
            out.append(f"At the top the observer-based law leaves a limit cycle of {format_value(a)} mrad in qa, "
                       f"LQR alone {format_value(b)} mrad (nominal successes).")
    scores = {p: {c: cat.score for c, cat in pols[p].categories.items()} for p in rows}
    out += _paper_vs_learner(rows, scores, groups, rob)
    for c in ROBUSTNESS:
        ran = [pols[p].categories[c] for p in rows if c in pols[p].categories]
        fails = sum(cat.runs - cat.successes for cat in ran)
        up = sum((cat.held or 0) - cat.successes for cat in ran)
        if fails and up / fails >= 0.5:
            out.append(f"In `{c}`, {up} of the {fails} failed runs (all policies) kept both angles in the success "
                       f"box for the final {_hold_words(data)}: they failed on a speed leaving the box, not by "
                       "falling.")
    none = [c for c in ROBUSTNESS if rows and all(c in pols[p].categories and pols[p].categories[c].successes == 0
                                                   for p in rows)]
    if none:
        out.append("No policy succeeds in any run of " + ", ".join(f"`{c}`" for c in none) +
                   ": at these levels the category does not separate the policies.")
    out += _balance_sentences(data)
    return out


#: The report's group of each parsed policy kind (:data:`pendubot_gym.policies.grammar.KINDS`).
_GROUPS = {"reference": "reference variant", "folder": "pure learner", "hybrid": "hybrid", "extended-hybrid": "hybrid"}


def _kind(name: str) -> str:
    """The parsed kind of a policy named in the results (a name that is no spec: a ``folder``)."""
    try:
        return parse_spec(name).kind
    except ValueError:
        return "folder"


def _balance_sentences(data: ComparisonResults) -> list[str]:
    rows = balance_rows(data)
    if not rows:
        return []
    parts = [f"`{r['policy']}` {r['balance_count']}" + (f" ({r['balance_randomized_count']} with randomised friction)"
                                                         if r["balance_randomized_count"] else "")
             for r in rows]
    return ["On the balance task (starting upright) the successes are: " + ", ".join(parts) + "."]


def _paper_vs_learner(rows: dict[str, dict[str, Any]], scores: dict[str, dict[str, float]],
                      groups: dict[str, list[str]], rob: dict[str, float]) -> list[str]:
    """The paper's controller (``reference``) against the best pure learner and the hybrid:
    ``rows`` by policy (:func:`summary_rows`), ``scores[policy][category]``, the policies by kind
    and their robustness scores."""
    learners = [p for p in groups.get("pure learner", []) if rows.get(p, {}).get("nominal_success") is not None]
    if "reference" not in rows or not learners:
        return []
    ref = rows["reference"]
    best = max(learners, key=lambda p: (rows[p]["nominal_success"], rob.get(p, 0.0)))
    lrn = rows[best]

    def pair(key: str, unit: str = "", pct: bool = False) -> str:
        a, b = ref.get(key), lrn.get(key)
        if pct:
            return "—" if a is None or b is None else f"{100 * a:.0f} % vs {100 * b:.0f} %"
        return f"{format_value(a)} vs {format_value(b)}{unit}"

    out = [f"The paper's controller (`reference`) against the best pure learner (`{best}`): nominal success "
           f"{pair('nominal_success', pct=True)}, randomised friction {pair('randomized_success', pct=True)}; "
           f"median time to balance {pair('time_to_balance', ' s')}; torque smoothness "
           f"{pair('torque_smoothness', ' N m')} (std of the torque steps, lower is smoother); limit cycle at the "
           f"top {pair('limit_cycle_qa_mrad', ' mrad')} in qa; robustness {pair('robustness_score')}."]
    better, worse, equal = [], [], []
    for c in ROBUSTNESS:
        sa = scores.get("reference", {}).get(c)
        sb = scores.get(best, {}).get(c)
        if sa is None or sb is None:
            continue
        (equal if abs(sa - sb) < 1e-9 else better if sa > sb else worse).append(f"`{c}`")
    parts = []
    if better:
        parts.append("the reference scores higher in " + ", ".join(better))
    if worse:
        parts.append("the learner in " + ", ".join(worse))
    if equal:
        parts.append("they tie in " + ", ".join(equal))
    if parts:
        out.append("Per robustness category " + "; ".join(parts) + ".")
    hybrids = [p for p in groups.get("hybrid", []) if p in rows and _kind(p) == "hybrid"]  # the observer's
    if hybrids:
        h = rows[hybrids[0]]
        f = format_value
        out.append(f"The hybrid (`{hybrids[0]}`) swings up in a median {f(h['time_to_balance'])} s to balance "
                   f"(the learner {f(lrn['time_to_balance'])} s, the reference {f(ref['time_to_balance'])} s) "
                   f"and balances with the observer: limit cycle {f(h['limit_cycle_qa_mrad'])} mrad in qa "
                   f"(learner {f(lrn['limit_cycle_qa_mrad'])}, reference {f(ref['limit_cycle_qa_mrad'])}); "
                   f"robustness {f(rob.get(hybrids[0]))}.")
    return out


# -- the report -------------------------------------------------------------------------------------


def _hold_words(data: ComparisonResults) -> str:
    m = re.search(r"last ([0-9.]+) s", data.config.success_rule)
    return f"{float(m.group(1)):g} s" if m else "step"


def _header(data: ComparisonResults) -> list[str]:
    cfg = data.config
    lines = [f"# Policy comparison on `{data.plant}`", ""]
    lines.append(f"Command: `{cfg.command}`")
    lines.append("")
    if cfg.protocol:
        lines.append(cfg.protocol)
        lines.append("")
    pols = ", ".join(f"`{p}`" for p in cfg.policies)
    lines.append(f"Policies: {pols}. Every run has its own seed (category number c, run i: seed {cfg.seed} "
                 "+ 10000 c + i), so every number below is a function of the seed and the budget. Budget: "
                 f"{cfg.episodes} episodes per swing-up and balance category, {cfg.levels} levels per "
                 f"sweep, {cfg.repeats} runs per noise level, {cfg.pulse_runs} pulse runs.")
    return lines


def _limit_cycle_note(data: ComparisonResults) -> str:
    rows = {r["policy"]: r for r in summary_rows(data)}
    lqr = rows.get("reference:lqr", {}).get("limit_cycle_qa_mrad")
    here = f" (here {format_value(lqr)} mrad in qa for `reference:lqr`)" if lqr is not None else ""
    dt = data.config.control_dt
    period = f"{1e3 * dt:g} ms" if dt else "the plant's control period"
    return ("Why the limit cycle of LQR alone differs from the README's 15.6 / 17.9 mrad: that figure (the paper's "
            "claim 1, docs/reference-policy.md) is at a 1 ms control period with the paper's continuous LQR design, "
            "started "
            "near upright from the paper's initial state and measured over the last 5 s; this report runs at "
            f"{period} with the default discrete design (dlqr on the sampled model) after a full swing-up and "
            f"measures the last 2 s{here}.")


def _definitions(headers: list[str], data: ComparisonResults) -> list[str]:
    lines = ["## What the columns mean", ""]
    defs = dict(DEFINITIONS)
    for c in data.categories:
        if c.name in ROBUSTNESS:
            defs[c.name] = (f"category `{c.name}`: {c.description} ({c.runs} runs; score: {c.score}). "
                            "In the count tables: its successful runs / runs, or its runs that kept the arm up "
                            "/ runs.")
    for h in dict.fromkeys(headers):
        lines.append(f"* **{h}**: {defs.get(h, '(no definition)')}")
    lines += ["", "The success box is the set of states around upright given in the protocol paragraph at the top. "
              "Metric columns are means (times: medians) over the successful episodes only, so they stand for "
              "the numerator of the success column of their task; a dash means no successful episode.",
              "", _limit_cycle_note(data), ""]
    return lines


def _load(v: float | None) -> str:
    return "—" if v is None else f"{v:.2f}"


def _appendix(data: ComparisonResults) -> list[str]:
    lines = ["## Appendix: timing and the batched speed-up", ""]
    timing = data.timing
    if timing is not None:
        load = f"{_load(timing.load_start)} / {_load(timing.load_end)}"
        lines.append(f"Machine: {timing.cores or '?'} logical cores; numba may use "
                     f"{timing.numba_threads} threads, torch {timing.torch_threads}. "
                     f"1-minute load average at the start of the command / after the last policy: {load} (other "
                     "processes share the cores; timings are wall-clock and vary with the load).")
        lines.append("")
        lines.append(f"Total wall time {timing.total_s:.1f} s (warm-up and every policy; the speed-up's "
                     "loop below comes after it); per policy: " +
                     ", ".join(f"`{p}` {t:.1f} s" for p, t in timing.per_policy_s.items()) + ".")
        lines.append("")
    for sp in data.speedup:
        steps = sp.control_steps / sp.runs
        used = sp.threaded_runs
        if used in (0, sp.runs):
            way = (f"numba threads {sp.threads}; at the end of the batch every env stepped "
                   f"{'with threads' if used else 'serially'}")
        else:
            way = (f"numba threads {sp.threads}; at the end of the batch {used} of the {sp.runs} runs were in envs "
                   "stepping with threads, the others serially")
        fine = ""
        if sp.env_steps != sp.control_steps:
            fine = (f" ({sp.env_steps:,} env steps: the delay runs step the plant {sp.substeps} times "
                    "per control step)")
        lines.append(
            f"What was timed: the robustness benchmark of `{sp.policy}` on `{sp.plant}` — {sp.runs} runs of "
            f"{steps:.0f} control steps{fine} — as one batch inside the run above: building the "
            f"batched envs, resetting them and stepping them with one `predict` per control step on all rows "
            f"({way}). Wall time {sp.batched_s:.2f} s, {sp.batched_per_run_ms:.2f} ms per run.")
        lines.append("")
        lines.append(
            f"Baseline: {sp.loop_runs} of those runs (evenly over each category's levels, the same number per "
            f"category), each stepped alone through `gym.make` in a Python loop with one `predict` per control step, "
            f"serially, after the same warm-up: {sp.loop_s:.2f} s, {sp.loop_per_run_ms:.1f} ms per run on "
            f"average (load average {_load(sp.load_loop_start)} before, {_load(sp.load_loop_end)} after). Same "
            f"successes as in the batch on those runs: {'yes' if sp.same_success else 'no'}. The loop's time for all "
            f"{sp.runs} runs is estimated per category (its mean loop time per run × its runs): "
            f"{sp.loop_estimate_full_s:.1f} s.")
        lines.append("")
        lines.append(f"Speed-up (estimated loop time / batched time, the same runs): **{sp.ratio:.0f}x**; "
                     "both sides share the cores with whatever else runs (the load averages above), so the ratio "
                     "moves with the load.")
        if sp.per_category:
            lines.append("")
            lines.append("Loop time per run by category: " + ", ".join(
                f"`{c}` {v.loop_per_run_ms:.0f} ms ({v.loop_runs} timed of {v.runs})"
                for c, v in sp.per_category.items()) + ".")
        if sp.plant == "dfki_c1":
            # RealAIGym's pure-Python RK4 loop runs about 3,000 steps/s (their speed, not measured here)
            ext = 1e3 * steps / 3000.0
            lines.append("")
            lines.append(f"For scale (not measured in this run): RealAIGym's pure-Python simulator at about 3,000 "
                         f"RK4 steps/s would take about {ext:.0f} ms per run of {steps:.0f} steps, "
                         f"{ext / sp.batched_per_run_ms:.0f}x the batched time.")
        lines.append("")
    lines.append("CSV files: `summary.csv`, `robustness.csv` (scores), `robustness_success.csv` (success fractions), "
                 "`balance.csv`, `categories.csv`, `levels.csv` (success per policy, category, sub-parameter and "
                 "level); all numbers also in `results.json`.")
    return lines


def write_report(data: ComparisonResults, out_dir: str | Path) -> Path:
    """Write ``report.md``, ``results.json``, CSVs and PNGs into ``out_dir``; returns ``report.md``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = summary_rows(data)
    rob = robustness_rows(data)
    counts = robustness_rows(data, key="count")
    bal = balance_rows(data)
    categories = [to_json_dict(c) for c in data.categories]
    write_csv(out / "summary.csv", summary)
    write_csv(out / "robustness.csv", rob)
    write_csv(out / "robustness_success.csv", robustness_rows(data, key="success"))
    write_csv(out / "balance.csv", bal)
    write_csv(out / "categories.csv", categories)
    write_csv(out / "levels.csv", _level_rows(data))
    figures = _plot_all(data, out)
    (out / "results.json").write_text(json.dumps(data.to_json(), indent=1, default=float))

    cfg = data.config
    lines = _header(data)
    headers: list[str] = []

    def table(rows: list[dict[str, Any]], cols: list[tuple[str, str]] | None) -> None:
        cols = cols or [(k, k) for k in columns_of(rows)]
        headers.extend(h for _, h in cols)
        lines.append(markdown_table(rows, cols) + "\n")

    if categories:
        lines += ["", "## The categories", ""]
        table(categories, CATEGORY_COLUMNS)
    if cfg.notes:
        lines += ["Notes:", ""] + [f"* {n}" for n in cfg.notes] + [""]
    if summary:
        lines += ["## Swing-up on the nominal plant", "",
                  "Successes are successful episodes / episodes; the metric columns are over the successful nominal "
                  "episodes; the v2 score is over all of them.", ""]
        table(summary, SUMMARY_COLUMNS)
    if rob:
        lines += ["## Swing-up robustness", "",
                  "Scores per category (the noise categories: the fraction of levels with more than 50 % successes; "
                  "the others: the fraction of successful runs):", ""]
        table(rob, None)
        lines += ["Successful runs / runs per category:", ""]
        table(counts, None)
        lines += ["Runs that kept the arm up / runs per category: both angles inside the success box for the final "
                  f"{_hold_words(data)}, whatever the speeds (every success, and every failure caused by a speed "
                  "leaving the box alone):", ""]
        table(robustness_rows(data, key="held"), None)
    if bal:
        lines += ["## Balance", "",
                  "Every policy that can balance, from upright (the balance task); metrics over the successful "
                  "nominal balance episodes.", ""]
        table(bal, BALANCE_COLUMNS)
    lines += _definitions(headers, data)
    lines += ["## Discussion (generated from the numbers above)", ""]
    lines += [" ".join(discussion(data)), ""]
    lines += ["## Figures", ""]
    for name, caption in figures:
        lines += [f"![{caption}]({name})", "", f"*{caption}.*", ""]
    lines += _appendix(data)
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path
