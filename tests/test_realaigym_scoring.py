"""RealAIGym's scorer against the scores RealAIGym publishes for real runs (tests/data/realaigym)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from pendubot_gym.benchmarks.realaigym import scoring as sc

DATA = Path(__file__).parent / "data" / "realaigym"
RUNS = {
    "MC-PILCO_experiment01": "MC-PILCO_experiment01_trajectory.csv.gz",
    "MC-PILCO_experiment02": "MC-PILCO_experiment02_trajectory.csv.gz",
    "ilqr_tvlqr_lqr_experiment01": "ilqr_tvlqr_lqr_experiment01_trajectory_reduced.csv.gz",
}
# their CSV headers -> our criterion names
COLUMNS = {
    "Swingup Success": "success",
    "Swingup Time [s]": "swingup_time",
    "Energy [J]": "energy",
    "Max. Torque [Nm]": "max_tau",
    "Integrated Torque [Nms]": "integ_tau",
    "Torque Cost[N²m²]": "tau_cost",
    "Torque Smoothness [Nm]": "tau_smoothness",
    "Velocity Cost [m²/s²]": "velocity_cost",
}


def published(run: str, version: str) -> dict[str, float]:
    with open(DATA / f"{run}_scores_{version}.csv", encoding="utf-8") as fh:
        row = next(csv.DictReader(fh))
    out = {COLUMNS.get(k, k): float(v) for k, v in row.items()}
    out["score"] = out.pop("RealAI Score")
    return out


@pytest.fixture(scope="module")
def scored() -> dict[str, dict]:
    return {run: sc.score_csv(DATA / name) for run, name in RUNS.items()}


@pytest.mark.parametrize("run", sorted(RUNS))
def test_published_criteria_and_scores(scored, run):
    ours = scored[run]
    v2, v1 = published(run, "v2"), published(run, "v1")
    for key in set(v1) | set(v2):
        if key == "score":
            continue
        want = v1.get(key, v2.get(key))
        assert ours[key] == pytest.approx(want, rel=1e-9, abs=1e-12), key
    # the published real-hardware v2 and v1 scores, to 3 decimals (in fact to 1e-12)
    assert round(ours["score_v2_real_hardware"], 3) == round(v2["score"], 3)
    assert round(ours["score_v1"], 3) == round(v1["score"], 3)
    assert ours["score_v2_real_hardware"] == pytest.approx(v2["score"], abs=1e-12)
    assert ours["score_v1"] == pytest.approx(v1["score"], abs=1e-12)


def test_which_runs_succeed(scored):
    assert scored["MC-PILCO_experiment01"]["success"] == 1.0
    assert scored["ilqr_tvlqr_lqr_experiment01"]["success"] == 0.0
    assert scored["ilqr_tvlqr_lqr_experiment01"]["score_v2_real_hardware"] == 0.0


def test_the_scores_need_their_details():
    """Each detail of their code matters to the published number: the pi in tanh, the real-hardware
    normalisers, the passive joint's torque."""
    t, x, u = sc.read_trajectory_csv(DATA / RUNS["MC-PILCO_experiment01"])
    want = published("MC-PILCO_experiment01", "v2")["score"]
    crit = sc.criteria(t, x, u)
    no_pi = 1 - sum(np.tanh(crit[k] / sc.V2_REAL_HARDWARE[k]) for k in sc.V2_CRITERIA) / 5
    assert abs(no_pi - want) > 0.05
    assert abs(sc.score_v2(crit, "simulation") - want) > 0.05
    assert abs(sc.score_v2(crit, {"swingup_time": 10, "energy": 60, "tau_cost": 20, "tau_smoothness": 1.0,
                                  "velocity_cost": 400}) - want) > 0.05
    assert np.abs(u[:, 1]).max() > 0.1  # the elbow motor was commanded on the rig
    shoulder_only = sc.score_trajectory(t, x, np.stack([u[:, 0], 0 * u[:, 1]], axis=-1))
    assert abs(shoulder_only["score_v2_real_hardware"] - want) > 1e-3


def _hanging_then_up(n: int, up_from: int) -> np.ndarray:
    x = np.zeros((n, 4))
    x[up_from:, 0] = np.pi
    return x


def test_swingup_time_follows_their_loop():
    t = 0.01 * np.arange(10)
    u = np.zeros((10, 2))
    # up from index 4 to the end: time t[4], success
    c = sc.criteria(t, _hanging_then_up(10, 4), u)
    assert c["swingup_time"] == pytest.approx(t[4]) and c["success"] == 1.0
    # the last sample is never tested: down only there still counts as up
    x = _hanging_then_up(10, 4)
    x[-1, 0] = 0.0
    c = sc.criteria(t, x, u)
    assert c["swingup_time"] == pytest.approx(t[4]) and c["success"] == 1.0
    # down at the second-to-last sample: t[-1], no success
    x = _hanging_then_up(10, 4)
    x[-2, 0] = 0.0
    c = sc.criteria(t, x, u)
    assert c["swingup_time"] == t[-1] and c["success"] == 0.0
    # up all along: index 0 is never chosen, the time is t[1]
    c = sc.criteria(t, _hanging_then_up(10, 0), u)
    assert c["swingup_time"] == pytest.approx(t[1])
    # the threshold: 0.9 (l1 + l2) = 0.45 m of tip height, from their kinematics
    x = np.zeros((10, 4))
    at = np.arccos(-0.45 / 0.5)  # both links in line, tip at 0.45 m
    x[:, 0] = at - 1e-6
    assert sc.criteria(t, x, u)["success"] == 0.0
    x[:, 0] = at + 1e-6
    assert sc.criteria(t, x, u)["success"] == 1.0


def test_criteria_definitions_on_a_small_case():
    t = np.array([0.0, 0.5, 1.5])
    x = np.array([[0.0, 0.0, 1.0, 2.0], [0.1, -0.2, 3.0, 0.0], [0.4, -0.2, 0.0, 0.0]])
    u = np.array([[1.0, -0.5], [-2.0, 0.0], [7.0, 0.0]])
    c = sc.criteria(t, x, u)
    assert c["energy"] == pytest.approx(0.1 * 1 + 0.2 * 0.5 + 0.3 * 2 + 0.0)
    assert c["max_tau"] == 7.0  # includes the last sample
    assert c["integ_tau"] == pytest.approx(1.5 * 0.5 + 2 * 1.0)
    assert c["tau_cost"] == pytest.approx((1 + 0.25) * 0.5 + 4 * 1.0)
    assert c["tau_smoothness"] == pytest.approx(np.std([-3.0, 9.0]) + np.std([0.5, 0.0]))
    assert c["velocity_cost"] == pytest.approx(5 * 0.5 + 9 * 1.0)


def test_batched_equals_row_by_row():
    t, x, u = sc.read_trajectory_csv(DATA / RUNS["MC-PILCO_experiment01"])
    x2, u2 = x.copy(), 0.5 * u
    x2[200:, 0] = 0.0  # falls: no success
    batch = sc.score_trajectory(t, np.stack([x, x2]), np.stack([u, u2]))
    for i, (xi, ui) in enumerate(((x, u), (x2, u2))):
        one = sc.score_trajectory(t, xi, ui)
        for key, value in one.items():
            assert batch[key][i] == pytest.approx(value, rel=1e-12, abs=1e-15), key
    assert batch["success"].tolist() == [1.0, 0.0]


@pytest.mark.parametrize(
    ("t", "x", "u", "field"),
    [
        (np.arange(3.0), np.zeros((3, 3)), np.zeros((3, 2)), "x"),
        (np.arange(3.0), np.zeros((3, 4)), np.zeros((3, 1)), "u"),
        (np.arange(4.0), np.zeros((3, 4)), np.zeros((3, 2)), "t"),
        (np.arange(3.0), np.full((3, 4), np.nan), np.zeros((3, 2)), "x"),
        (np.array([0.0, 2.0, 1.0]), np.zeros((3, 4)), np.zeros((3, 2)), "t"),
    ],
)
def test_bad_input_names_the_field(t, x, u, field):
    with pytest.raises(ValueError, match=rf"^{field}"):
        sc.criteria(t, x, u)


def test_csv_errors(tmp_path):
    with pytest.raises(ValueError, match="not found"):
        sc.read_trajectory_csv(tmp_path / "nope.csv")
    bad = tmp_path / "bad.csv"
    bad.write_text("time,pos1,pos2\n0,0,0\n1,0,0\n")
    with pytest.raises(ValueError, match="missing column"):
        sc.read_trajectory_csv(bad)
    with pytest.raises(ValueError, match="unknown normalisers"):
        sc.score_v2(sc.criteria(np.arange(3.0), np.zeros((3, 4)), np.zeros((3, 2))), "lab")


# -- the published leaderboard tables (rounded criteria) -------------------------------------------

def test_published_simulation_rows_follow_our_formulas():
    from pendubot_gym.benchmarks.realaigym import leaderboard as lb

    for name, row in lb.SIMULATION_V2.items():
        crit = dict(row, success=1.0)
        assert sc.score_v2(crit, "simulation") == pytest.approx(row["score"], abs=3e-3), name
        assert abs(sc.score_v2(crit, "real_hardware") - row["score"]) > 0.05, name
    for name, row in lb.SIMULATION_V1.items():
        assert sc.score_v1(dict(row, success=1.0)) == pytest.approx(row["score"], abs=1e-3), name


def test_published_robustness_overall_is_the_mean_of_six():
    from pendubot_gym.benchmarks.realaigym import leaderboard as lb

    for name, row in lb.ROBUSTNESS_V2.items():
        six = [row[k] for k in ("model", "measurement_noise", "u_noise", "u_responsiveness", "delay", "perturbation")]
        assert np.mean(six) == pytest.approx(row["overall"], abs=1.5e-3), name
        # the model category has 210 runs (Ir included): its published percentage is k / 210
        assert min(abs(row["model"] * 210 - k) for k in range(211)) < 0.15, name


def test_published_real_hardware_best_rows_follow_our_formula(scored):
    from pendubot_gym.benchmarks.realaigym import leaderboard as lb

    for name, row in lb.REAL_HARDWARE_V2.items():
        assert sc.score_v2(dict(row, success=1.0), "real_hardware") == pytest.approx(row["best"], abs=1e-3), name
    # MC-PILCO's best published run is its experiment 02
    best = lb.REAL_HARDWARE_V2["MC-PILCO"]["best"]
    assert round(scored["MC-PILCO_experiment02"]["score_v2_real_hardware"], 3) == best


def test_markdown_table_marks_published_rows():
    from pendubot_gym.benchmarks.realaigym import leaderboard as lb
    from pendubot_gym.reporting.realaigym import leaderboard_table

    ours = {"ours-x": {"simulation": {"score_v2": 0.7, "swingup_time": 1.3, "energy": 7.7, "tau_cost": 2.6,
                                      "tau_smoothness": 0.005, "velocity_cost": 49.0}, "robustness": {"overall": 0.93}}}
    table = leaderboard_table(ours)
    lines = table.strip().splitlines()
    assert lines[2].startswith("| ours-x | ours | 0.700 |")
    assert "| History SAC | published | 0.682 |" in table and "| AR-EAPO | published | 0.659 |" in table
    assert len(lines) == 2 + 1 + len(set(lb.SIMULATION_V2) | set(lb.ROBUSTNESS_V2))


def test_written_trajectory_reads_back_bit_for_bit(tmp_path):
    rng = np.random.default_rng(3)
    t = 0.002 * np.arange(50) + 1e-13 * rng.random(50)
    x, u = rng.normal(size=(50, 4)), rng.normal(size=(50, 2))
    for name in ("run.csv", "run.csv.gz"):
        sc.write_trajectory_csv(tmp_path / name, t, x, u)
        t2, x2, u2 = sc.read_trajectory_csv(tmp_path / name)
        # exact but for the loader's shift of q1 to the paper's zero and back (an ulp of pi / 2)
        assert np.array_equal(t2, t) and np.array_equal(x2[:, 1:], x[:, 1:]) and np.array_equal(u2, u)
        assert np.abs(x2[:, 0] - x[:, 0]).max() <= 4.5e-16
    with pytest.raises(ValueError, match="x must have shape"):
        sc.write_trajectory_csv(tmp_path / "bad.csv", t, x[:, :3], u)
    with pytest.raises(ValueError, match="one trajectory per file"):
        sc.write_trajectory_csv(tmp_path / "bad.csv", t, x[None], u[None])


def _hanging_run(n: int = 50) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(9)
    return 0.002 * np.arange(n), rng.normal(size=(n, 4)), rng.normal(size=(n, 2))


@pytest.mark.parametrize("field, value", [("u", 1e200), ("u", 1.7e308), ("u", -1e31), ("x", 1e200), ("x", -1e308)])
def test_huge_inputs_are_refused_never_scored_inf_or_nan(field, value):
    t, x, u = _hanging_run()
    arrays = {"t": t, "x": x, "u": u}
    arrays[field] = arrays[field].copy()
    arrays[field][3, 1] = value
    with pytest.raises(ValueError, match=rf"{field} holds .*over the 1e\+30"):
        sc.score_trajectory(**arrays)
    # at the bound every criterion and score is finite
    arrays[field][3, 1] = 1e30 if value > 0 else -1e30
    res = sc.score_trajectory(**arrays)
    assert all(np.isfinite(v) for v in res.values())


def test_complex_and_boolean_inputs_are_refused():
    t, x, u = _hanging_run()
    with pytest.raises(ValueError, match=r"x must be an array of real numbers, got dtype complex128"):
        sc.score_trajectory(t, x + 1e-3j, u)
    with pytest.raises(ValueError, match=r"u must be an array of real numbers, got dtype bool"):
        sc.score_trajectory(t, x, u > 0)
    with pytest.raises(ValueError, match=r"t must be an array of real numbers"):
        sc.score_trajectory([str(v) for v in t], x, u)
    assert sc.score_trajectory(t, x.astype(np.float32), (10 * u).astype(np.int64))["max_tau"] > 0
