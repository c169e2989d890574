"""The realaigym-v2 report: our policies in one table with the published leaderboard rows."""

from __future__ import annotations

import dataclasses
import json

from pendubot_gym.benchmarks.realaigym import leaderboard as lb
from pendubot_gym.benchmarks.realaigym.evaluation import evaluate
from pendubot_gym.benchmarks.realaigym.results import RobustnessScores
from pendubot_gym.reporting import realaigym as rr


def test_report_puts_ours_beside_the_published_rows(tmp_path):
    data = evaluate(["models/realaigym_trajopt_tvlqr"], robustness=False)
    # a robustness entry as RobustnessResult.scores() gives it, to check the second table
    entry = data.policies["models/realaigym_trajopt_tvlqr"]
    data.policies["models/realaigym_trajopt_tvlqr"] = dataclasses.replace(
        entry, robustness=RobustnessScores(model=0.5, measurement_noise=0.25, u_noise=1.0, u_responsiveness=1.0,
                                           delay=0.75, perturbation=0.5, overall=0.6666),
        complete=False, robustness_runs=701, robustness_wall_s=5.0)
    path = rr.write_report(data, tmp_path / "rep", command="python scripts/compare.py --protocol realaigym-v2")
    md = path.read_text()
    sim_v2 = data.policies["models/realaigym_trajopt_tvlqr"].simulation.score_v2
    assert f"| `models/realaigym_trajopt_tvlqr` | ours | **{sim_v2:.3f}** |" in md
    for name, row in lb.SIMULATION_V2.items():
        assert f"| {name} | published | **{row['score']:.3f}** |" in md
    for name, row in lb.ROBUSTNESS_V2.items():
        assert f"| {name} | published |" in md and f"**{row['overall']:.3f}**" in md
    assert "ours (no Ir runs)" in md and "189 of its 210 runs" in md
    # our row sits above History SAC's in the simulation table (sorted by score)
    assert md.index("`models/realaigym_trajopt_tvlqr` | ours | **") < md.index("| History SAC | published")
    js = json.loads((tmp_path / "rep" / "results.json").read_text())
    assert js["published"]["simulation_v2"]["History SAC"]["score"] == 0.682
    assert (tmp_path / "rep" / "swingup.png").stat().st_size > 10_000
    assert (tmp_path / "rep" / "robustness.csv").read_text().count("published") == len(lb.ROBUSTNESS_V2)
