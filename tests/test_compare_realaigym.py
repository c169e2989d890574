"""``compare --protocol realaigym-v2``: RealAIGym's leaderboards v2 in the comparison command."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from golden_json import without_keys

from pendubot_gym.benchmarks import comparison, comparison_run
from pendubot_gym.benchmarks.realaigym import evaluation
from pendubot_gym.benchmarks.realaigym import leaderboard as lb
from pendubot_gym.benchmarks.realaigym import protocol as rp
from pendubot_gym.benchmarks.realaigym.evaluation import DEFAULT_POLICIES
from pendubot_gym.benchmarks.realaigym.results import RealAIGymResults
from pendubot_gym.cli import common as cli
from pendubot_gym.cli import compare
from pendubot_gym.cli.args import compare as compare_args

SHIPPED = "models/realaigym_trajopt_tvlqr"


def run_main(argv, capsys) -> tuple[int, str]:
    try:
        code = cli.run(compare.main, argv, prog="compare.py")
    except SystemExit as exc:  # argparse's own exit on a parse error
        code = exc.code
    return code, capsys.readouterr().err


@pytest.fixture
def no_runs(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("a benchmark ran before the input was checked")

    monkeypatch.setattr(evaluation, "evaluate", refuse)
    monkeypatch.setattr(comparison_run, "warm_up", refuse)
    monkeypatch.setattr(comparison, "evaluate_policy", refuse)


@pytest.mark.parametrize("argv, needle", [
    (["--levels", "5"], "--levels does not apply to --protocol realaigym-v2"),
    (["--duration", "4"], "--duration does not apply"),
    (["--episodes", "7"], "--episodes does not apply"),
    (["--policies", "no_such_model"], "policy 'no_such_model'"),
    (["--policies", "hybrid:tests"], "policy 'hybrid:tests'"),
])
def test_bad_input_is_one_line_before_any_run(argv, needle, capsys, tmp_path, no_runs):
    code, err = run_main(["--protocol", "realaigym-v2", "--out", str(tmp_path / "r")] + argv, capsys)
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err and needle in err, err
    assert not (tmp_path / "r").exists()


def test_unknown_protocol_names_the_choices(capsys, no_runs):
    code, err = run_main(["--protocol", "realaigym"], capsys)
    assert code == 2 and "'project', 'realaigym-v2'" in err and err.count("\n") == 1


def test_dfki_plant_is_allowed_and_defaults_are_the_shipped_ones(tmp_path):
    args = compare_args.parse(["--protocol", "realaigym-v2", "--plant", "dfki_c1", "--out", str(tmp_path)])
    assert compare.validate(args) == list(DEFAULT_POLICIES)
    assert set(args.built_policies) == set(DEFAULT_POLICIES)
    assert compare_args.build_parser().parse_args([]).protocol == "project"  # the default stays the project's


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """The folder ``compare --protocol realaigym-v2 --quick`` wrote for the shipped tracker."""
    out = tmp_path_factory.mktemp("realaigym") / "rep"
    assert cli.run(compare.main, ["--protocol", "realaigym-v2", "--quick", "--no-progress", "--policies", SHIPPED,
                                  "--out", str(out)], prog="compare.py") == 0
    return out


@pytest.mark.slow
def test_quick_report_puts_ours_beside_the_published_rows(quick_run):
    out = quick_run
    md = (out / "report.md").read_text()
    js = json.loads((out / "results.json").read_text())
    ours = js["policies"][SHIPPED]
    # the simulation leaderboard is the exact one even with --quick: the shipped score, above History SAC
    assert ours["simulation"]["score_v2"] == pytest.approx(0.6987, abs=5e-4) and ours["simulation"]["success"] == 1
    assert md.index(f"| `{SHIPPED}` | ours | **0.699** |") < md.index("| History SAC | published | **0.682** |")
    for name in lb.ROBUSTNESS_V2:
        assert f"| {name} | published |" in md
    # the quick robustness rows are a sample, and say so
    assert ours["sampled"] is True and ours["robustness_runs"] == 2 * len(rp.CATEGORIES) and js["sample"] == 2
    assert "ours (sample)" in md and "Quick check, not the leaderboard" in md
    lc = js["loop_check"]
    assert lc["policy"] == SHIPPED and lc["loop_runs"] == len(rp.CATEGORIES) and lc["same_success"] is True
    assert "the same successes as the batch" in md
    assert "--protocol realaigym-v2 --quick" in md  # the command that made it


#: The results.json of the quick run above, as the command writes it (numbers, layout, key order).
GOLDEN = Path(__file__).parent / "data" / "realaigym_quick_results.json"
#: What moves from run to run: wall times, the --out path in the command.
_TIMING_KEYS = {"wall_s", "robustness_wall_s", "loop_s", "loop_per_run_ms", "batched_s", "batched_per_run_ms",
                "loop_estimate_full_s", "ratio", "command"}


@pytest.mark.slow
def test_quick_results_json_is_the_golden_file_but_for_timings(quick_run):
    text = (quick_run / "results.json").read_text()
    ours, golden = (without_keys(json.loads(t), _TIMING_KEYS) for t in (text, GOLDEN.read_text()))
    assert ours == golden and json.dumps(ours) == json.dumps(golden)  # the numbers and the layout
    for raw in (text, GOLDEN.read_text()):  # and the typed results read back to the same bytes
        back = RealAIGymResults.from_json(json.loads(raw))
        assert json.dumps(back.to_json(), indent=2, default=float) + "\n" == raw
    assert back.policies[SHIPPED].robustness_levels["u_noise"][0].runs >= 1


def test_loop_check_detects_a_different_success():
    from pathlib import Path

    from pendubot_gym.policies.controller_folder import TrajectoryPolicy

    tracker = TrajectoryPolicy.load(Path(__file__).resolve().parents[1] / SHIPPED)
    res = rp.robustness_benchmark(tracker, categories=["u_responsiveness"], sample=2)
    assert res.sampled and [r.level for r in res.runs] == pytest.approx([0.1, 2.0])
    assert rp.loop_check(tracker, res, 2)["same_success"] is True
    res.success = ~res.success
    assert rp.loop_check(tracker, res, 2)["same_success"] is False


def test_sample_rows_spreads_over_every_category():
    runs = rp.robustness_runs(0)
    rows = rp.sample_rows(runs, 3)
    cats = [runs[i].category for i in rows]
    assert [cats.count(c) for c in rp.CATEGORIES] == [3] * len(rp.CATEGORIES)
    first = {c: next(i for i, r in enumerate(runs) if r.category == c) for c in rp.CATEGORIES}
    assert all(i in rows for i in first.values())  # the first run of each category is in the sample
    assert rp.sample_rows(runs, 10_000) == list(range(len(runs)))
    with pytest.raises(ValueError, match="per_category"):
        rp.sample_rows(runs, 0)
    assert np.all(np.diff(rows) > 0)
