"""The comparison report as a reader sees it: tables, definitions, figures, appendix.

One quick compare run (reference, the swing-up learner, the balance-only learner) feeds most
tests; the figure tests also build figures from synthetic results.
"""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from comparison_fakes import category, level, policy, results  # noqa: E402
from golden_json import without_keys  # noqa: E402

from pendubot_gym.benchmarks.comparison import ROBUSTNESS  # noqa: E402
from pendubot_gym.benchmarks.comparison_results import ComparisonResults, Trajectory  # noqa: E402
from pendubot_gym.reporting import comparison as rp  # noqa: E402

BALANCE_MODEL = "models/ppo_PendubotBalanceRandomized-v0"
SWING_MODEL = "models/ppo_PendubotSwingUp-v0"
#: The results.json of the quick run below, as the command writes it (numbers, layout, key order).
GOLDEN = Path(__file__).parent / "data" / "compare_quick_results.json"
#: What moves from run to run: wall times, load averages, the threads' choice, the --out path.
_TIMING_KEYS = {"wall_time_s", "timing", "batched_s", "batched_per_run_ms", "loop_s", "loop_per_run_ms",
                "loop_estimate_full_s", "ratio", "load_loop_start", "load_loop_end", "threaded_runs", "command"}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    from pendubot_gym.cli.compare import main

    out = tmp_path_factory.mktemp("cmp")
    data = main(["--quick", "--out", str(out), "--no-progress", "--loop-runs", "2", "--duration", "3",
                 "--policies", "reference", SWING_MODEL, BALANCE_MODEL])
    return data, out, (out / "report.md").read_text()


def _tables(report: str) -> list[tuple[str, list[str], list[list[str]]]]:
    """(section title, header cells, body rows) of every markdown table in ``report``."""
    lines = report.splitlines()
    out, section = [], ""
    for i, line in enumerate(lines):
        if line.startswith("## "):
            section = line[3:]
        if line.startswith("|---") and i > 0 and lines[i - 1].startswith("|"):
            cells = [c.strip() for c in lines[i - 1].strip("|").split("|")]
            body = []
            for row in lines[i + 1:]:
                if not row.startswith("|"):
                    break
                body.append([c.strip() for c in row.strip("|").split("|")])
            out.append((section, cells, body))
    return out


def _section(report: str, title: str) -> str:
    start = report.index(f"## {title}")
    end = report.find("\n## ", start + 1)
    return report[start:end if end >= 0 else None]


def test_compare_writes_every_file(run):
    data, out, report = run
    for f in ("report.md", "results.json", "summary.csv", "robustness.csv", "balance.csv", "categories.csv",
              "levels.csv", "trajectories.png", "balance.png", "success_model.png", "success_pulses.png",
              "success_delay.png", "success_torque_noise.png"):
        assert (out / f).exists(), f
    results = json.loads((out / "results.json").read_text())
    assert set(results["policies"]) == {"reference", SWING_MODEL, BALANCE_MODEL}
    assert data.speedup[0].same_success
    assert "The paper's controller (`reference`) against the best pure learner (`models/ppo_PendubotSwingUp-v0`)" \
        in report


def test_results_json_is_the_golden_file_but_for_timings(run):
    _, out, _ = run
    ours, golden = (without_keys(json.loads(p.read_text()), _TIMING_KEYS) for p in (out / "results.json", GOLDEN))
    assert ours == golden  # every number the same, to the last bit
    assert json.dumps(ours) == json.dumps(golden)  # and every key in the same place


def test_results_json_reads_back_to_the_same_bytes(run):
    data, out, _ = run
    for text in ((out / "results.json").read_text(), GOLDEN.read_text()):
        back = ComparisonResults.from_json(json.loads(text))
        assert json.dumps(back.to_json(), indent=1, default=float) == text
    assert json.dumps(data.to_json(), indent=1, default=float) == (out / "results.json").read_text()
    assert back.policies[BALANCE_MODEL].tasks == ("balance",) and back.policies["reference"].categories[
        "velocity_noise"].levels[0].passed is not None


def test_results_json_errors_name_the_field():
    good = json.loads(GOLDEN.read_text())
    bad = json.loads(GOLDEN.read_text())
    del bad["policies"]["reference"]["categories"]["nominal"]["runs"]
    with pytest.raises(ValueError, match=r"^policies\.reference\.categories\.nominal\.runs: missing"):
        ComparisonResults.from_json(bad)
    bad = json.loads(GOLDEN.read_text())
    bad["speedup"][0]["runs"] = "many"
    with pytest.raises(ValueError, match=r"speedup\[0\]\.runs: expected int, got 'many'"):
        ComparisonResults.from_json(bad)
    bad = {**good, "extra": 1}
    with pytest.raises(ValueError, match="unknown field.*extra"):
        ComparisonResults.from_json(bad)


def test_balance_model_is_not_ranked_on_the_swing_up(run):
    data, out, report = run
    cats = data.policies[BALANCE_MODEL].categories
    assert set(cats) == {"balance", "balance_friction_randomized"}  # never run on a swing-up category
    assert data.policies[BALANCE_MODEL].robustness_score is None
    for name in ("summary.csv", "robustness.csv", "robustness_success.csv"):
        policies = [r["policy"] for r in csv.DictReader((out / name).open())]
        assert BALANCE_MODEL not in policies and "reference" in policies, name
    for section, _, body in _tables(report):
        names = [r[0] for r in body]
        if section.startswith("Swing-up"):
            assert BALANCE_MODEL not in names and SWING_MODEL in names, section
        if section == "Balance":
            assert names == ["reference", SWING_MODEL, BALANCE_MODEL]  # every policy that can balance
    ranking = next(x for x in _section(report, "Discussion").split(". ") if x.startswith("Robustness score"))
    assert "`reference`" in ranking and BALANCE_MODEL not in ranking
    assert f"`{BALANCE_MODEL}` was trained on a Balance id" in report  # the line saying why


def test_every_column_of_every_table_is_defined(run):
    _, _, report = run
    tables = _tables(report)
    assert len(tables) >= 5  # categories, summary, robustness scores and counts, balance
    defined = _section(report, "What the columns mean")
    for section, headers, _ in tables:
        for h in headers:
            assert f"**{h}**" in defined, (section, h)
    for words in ("v2 six", "time to balance", "swing-up time v2", "limit cycle", "README's 15.6"):
        assert words in defined, words


def test_header_states_the_protocol_in_words(run):
    _, _, report = run
    header = report[:report.index("\n## ")]
    assert "{" not in header and "}" not in header  # no Python dict
    assert "the policy acts every 10 ms" in header and "RK4 in steps of 1 ms" in header
    assert "for the last 2 s of the episode" in header and "Episodes of 3 s" in header


def test_sample_sizes_are_shown(run):
    data, _, report = run
    for section, headers, body in _tables(report):
        for col in ("nominal swing-up", "rand. friction swing-up", "balance", "all"):
            if col in headers:
                k = headers.index(col)
                assert all(re.fullmatch(r"\d+/\d+", r[k]) for r in body), (section, col)
    rows = {r.name: r for r in data.categories}
    assert rows["model"].runs_per_level == "1" and rows["velocity_noise"].runs_per_level == "2"


def test_appendix_states_measurement_and_load(run):
    _, _, report = run
    app = _section(report, "Appendix")
    for words in ("logical cores", "load average at the start of the command / after the last policy",
                  "What was timed", "runs of 300 control steps", "Baseline: 7 of those runs", "at the end of the batch",
                  "Speed-up (estimated loop time"):
        assert words in app, words


def _synthetic(specs=("a", "b", "c")):
    """Results where every policy has the same per-level successes (the case the old offsets were for)."""
    levels = {
        "model": [level(s, lv, 1, float(lv < 1.1)) for s in ("m1 lc1", "I2") for lv in (0.75, 1.0, 1.25)],
        "velocity_noise": [level("", lv, 10, sc, passed=sc > 0.5) for lv, sc in ((0.0, 1.0), (0.25, 0.5), (0.5, 0.0))],
    }
    return results({p: policy({"nominal": category(1, 1),
                               **{c: category(1, 2, score=0.5, levels=lv) for c, lv in levels.items()}})
                    for p in specs})


def _legend_clear_of_axes(fig) -> None:
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    assert legends
    for leg in legends:
        box = leg.get_window_extent(renderer)
        for ax in fig.axes:
            if ax.get_visible():
                assert not box.overlaps(ax.get_window_extent(renderer)), "legend covers a panel"


def test_success_plots_stay_in_the_unit_interval_without_offsets():
    data = _synthetic()
    fig, caption = rp.category_figure(data, "velocity_noise")
    panels = [ax for ax in fig.axes if ax.get_visible()]
    assert len(panels) == 3  # one panel per policy
    assert panels[0].get_ylabel() == "fraction of the runs"
    for ax in panels:
        for line in ax.get_lines():
            y = np.asarray(line.get_ydata(), dtype=float)
            if line.get_linestyle() == ":":
                continue  # the 50 % guide
            assert np.all((y >= 0) & (y <= 1)), y
            assert set(np.round(y, 12)) <= {0.0, 0.5, 1.0}  # the values themselves, no offsets
    assert "10 runs" in fig._suptitle.get_text() and "10 episodes" in caption
    _legend_clear_of_axes(fig)
    plt.close(fig)


def test_one_run_categories_are_pass_fail_marks():
    data = _synthetic()
    fig, caption = rp.category_figure(data, "model")
    assert "one run per level" in caption and "one episode per level" in fig._suptitle.get_text()
    panels = [a for a in fig.axes if a.get_visible()]
    assert len(panels) == 2  # one per sub-parameter
    assert [t.get_text() for t in panels[0].get_yticklabels()] == ["a", "b", "c"]
    for ax in panels:
        assert not ax.get_ylabel().startswith("fraction")
        assert list(ax.get_yticks()) == [0, 1, 2]
        for line in ax.get_lines():
            y = np.asarray(line.get_ydata(), dtype=float)
            assert set(y) <= {0.0, 1.0, 2.0}  # policy rows, not fractions
            assert line.get_marker() in ("o", "x")
    _legend_clear_of_axes(fig)
    plt.close(fig)


def test_trajectory_lines_break_at_wraps_and_the_legend_covers_nothing(run):
    data, _, _ = run
    # a spinning elbow wraps many times
    t = np.linspace(0, 5, 501)
    spin = np.stack([np.full_like(t, -np.pi / 2) + 0.5 * t, 7.0 * t, np.zeros_like(t), np.zeros_like(t)], axis=1)
    traj = {**data.trajectories, "spin": Trajectory(t=t, states=spin, torque=np.zeros_like(t), seed=0,
                                                    success=False)}
    fig = rp.trajectory_figure(traj, "test")
    checked = 0
    for ax in fig.axes:
        if ax.get_ylabel() != "rad":
            continue
        for line in ax.get_lines():
            y = np.asarray(line.get_ydata(), dtype=float)
            pairs = np.isfinite(y[1:]) & np.isfinite(y[:-1])
            assert np.all(np.abs(np.diff(y))[pairs] <= np.pi), "a vertical jump at a wrap"
            assert np.all(np.abs(y[np.isfinite(y)]) <= np.pi)
            checked += 1
    assert checked == 2 * len(traj)
    _legend_clear_of_axes(fig)
    plt.close(fig)


def test_every_figure_of_the_run_has_its_legend_outside_the_panels(run):
    data, _, _ = run
    for c in ROBUSTNESS:
        fig, _ = rp.category_figure(data, c)
        _legend_clear_of_axes(fig)
        plt.close(fig)


def test_discussion_says_when_a_category_separates_nothing():
    data = _synthetic()
    for s in data.policies.values():
        s.categories["pulses"] = category(0, 50, score=0.0)
    text = " ".join(rp.discussion(data))
    assert "No policy succeeds in any run of `pulses`" in text and "`model`" not in text.split("No policy")[1]
    data.policies["b"].categories["pulses"] = category(1, 50, success=0.0, score=0.0)
    assert "No policy succeeds" not in " ".join(rp.discussion(data))


def test_the_summary_gives_each_learners_training_cost_from_its_record(tmp_path, monkeypatch):
    record = json.loads((Path(__file__).resolve().parents[1] / SWING_MODEL / "record.json").read_text())
    expected = (record["wall_time_s"], record["total_timesteps"])
    assert rp.training_cost(SWING_MODEL) == expected
    assert rp.training_cost(f"hybrid:{SWING_MODEL}") == expected
    assert rp.training_cost("reference") == (None, None)
    folder = tmp_path / "no_figures"
    folder.mkdir()
    (folder / "record.json").write_text('{"algo": "ppo"}')
    assert rp.training_cost(str(folder)) == (None, None)
    assert ("training_s", "training wall time (s, record.json)") in rp.SUMMARY_COLUMNS
    assert "training wall time (s, record.json)" in rp.DEFINITIONS and "training env steps" in rp.DEFINITIONS


def _expected_levels(rows: list[dict[str, str]]) -> str:
    """A category's levels column from its levels.csv rows of one policy: ``n`` for one
    quantity, ``k × n`` (``+``-joined by level count) for sub-parameters."""
    per_sub: dict[str, set[str]] = {}
    for r in rows:
        per_sub.setdefault(r["sub"], set()).add(r["level"])
    if list(per_sub) == [""]:
        return str(len(per_sub[""]))
    counts: dict[int, int] = {}  # in the order of the sub-parameters' first rows
    for levels in per_sub.values():
        counts[len(levels)] = counts.get(len(levels), 0) + 1
    return " + ".join(f"{k} × {n}" for n, k in counts.items())


def test_report_counts_agree_with_its_csv_files(run):
    _, out, report = run
    with open(out / "levels.csv") as f:
        levels = list(csv.DictReader(f))
    (_, head, body), = [t for t in _tables(report) if t[0] == "The categories"]
    col = {name: head.index(name) for name in ("category", "levels", "runs")}
    checked = 0
    for row in body:
        name = row[col["category"]]
        mine = [r for r in levels if r["category"] == name and r["policy"] == levels[0]["policy"]]
        if not mine:
            continue
        assert int(row[col["runs"]]) == sum(int(r["runs"]) for r in mine), name
        if "random" not in row[col["levels"]]:
            assert row[col["levels"]] == _expected_levels(mine), name
            checked += 1
    assert checked >= 8
    friction = [r for r in levels if r["category"] == "friction" and r["policy"] == levels[0]["policy"]]
    assert _expected_levels(friction) == "4 × 3 + 2 × 11"  # the quick budget's 3 shoulder levels, 11 on the elbow
    # the count table: successes / runs per policy and category, as levels.csv sums them
    (_, head, body), = [t for t in _tables(report) if t[1][:2] == ["policy", "model"] and t[1][-1] == "all"][:1]
    for row in body:
        for c, cell in zip(head[1:-1], row[1:-1], strict=True):
            mine = [r for r in levels if r["category"] == c and r["policy"] == row[0]]
            ok = sum(round(float(r["success"]) * int(r["runs"])) for r in mine)
            assert cell == f"{ok}/{sum(int(r['runs']) for r in mine)}", (row[0], c)


def test_a_tie_for_the_weakest_category_is_reported_as_a_tie():
    scores = {"model": 0.8, "velocity_noise": 0.2, "torque_noise": 0.2, "torque_response": 0.5, "delay": 0.9,
              "pulses": 0.6, "friction": 0.7}
    data = results({"a": policy({"nominal": category(1, 1), **{c: category(1, 2, score=v) for c, v in scores.items()}},
                                robustness_score=0.5)})
    text = " ".join(rp.discussion(data))
    assert "Weakest categories of `a`: `velocity_noise`, `torque_noise` (tied at 0.20)." in text
