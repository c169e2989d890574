"""pendubot_gym.training.sweep in one process: the grid file, refusals before any work, the statistics, the
enqueue / skip rules, the journal storage, the report; RL Zoo's own -optimize on our env ids."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import optuna
import pytest
import yaml

from pendubot_gym import data
from pendubot_gym.cli import common as cli
from pendubot_gym.cli.sweep import cell_options, main
from pendubot_gym.reporting import stats
from pendubot_gym.reporting.sweep import write_report
from pendubot_gym.training.sweep import evaluation
from pendubot_gym.training.sweep import worker as wk
from pendubot_gym.training.sweep.evalset import LADDER, MAX_RUNS, EvalSet, check_plant
from pendubot_gym.training.sweep.grid import Cell, grid_from_mapping, load_grid
from pendubot_gym.training.sweep.storage import make_storage, supports_heartbeat

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "configs" / "sweep" / "tiny.yml"


def tiny(**changes) -> dict:
    data = yaml.safe_load(TINY.read_text())
    data.update(changes)
    return data


def write(tmp_path: Path, data: dict, name: str = "grid.yml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


# -- the grid ---------------------------------------------------------------------------------------


def test_the_grid_files_load_and_cells_are_the_product():
    g = load_grid(TINY)
    cells = g.cells()
    assert len(cells) == 2 * 2 * 2 and len({c.key() for c in cells}) == 8
    assert cells[0] == Cell("ppo", "pendubot_gym/PendubotSwingUp-v0", "nominal", 0)
    assert cells[0].key() == "ppo_PendubotSwingUp-v0_nominal_s0"
    argv = g.train_argv(cells[-1], "/x")
    assert argv[:8] == ["--algo", "ppo", "--env", "pendubot_gym/PendubotSwingUpRandomized-v0", "--seed", "1",
                        "--out", "/x"]
    assert json.loads(argv[argv.index("--env-kwargs") + 1]) == g.train["shoulder_0.5-2"]
    assert argv[argv.index("--total-steps") + 1] == "256"
    real = load_grid(ROOT / "configs" / "sweep" / "ppo_swingup.yml")
    assert len(real.seeds) >= 5 and real.total_steps is None and 1.0 in real.evaluation.friction_levels


@pytest.mark.parametrize("changes, match", [
    ({"color": 1}, "unknown field.*color"),
    ({"study": "a b"}, "'study' must be a name"),
    ({"seeds": [0, 0]}, "'seeds' lists an entry twice"),
    ({"seeds": [-1]}, "'seeds' must be >= 0"),
    ({"seeds": ["0"]}, "every entry of 'seeds' must be a int"),
    ({"train": {"x": [1]}}, "train.x must be a mapping"),
    ({"configs": {"sac": "configs/sac.yml"}}, "'configs' names sac, not in 'algos'"),
    ({"total_steps": 0}, "'total_steps' must be a positive integer"),
    ({"train_args": ["--seed", "3"]}, "'train_args' may not give --seed"),
    ({"evaluation": {"friction_levels": [1.0, -1.0]}}, "friction_levels: every level must be a finite number >= 0"),
    ({"evaluation": {"runs_per_level": 0}}, "runs_per_level: must be an integer >= 1"),
    # the whole evaluation set is checked when the grid is read, before any cell trains
    ({"evaluation": {"runs_per_level": 10_000_000}},
     r"evaluation: 60000100 runs \(episodes 100 .* runs_per_level 10000000\) exceed 20000"),
    ({"evaluation": {"episodes": 30_000}}, r"evaluation: 30120 runs \(episodes 30000 "),
    # keys of mixed types: sorted or dumped as canonical JSON they cannot be compared
    ({1: "x", "zz": "y"}, "grid: key 1 is not a string but a int; every key must be a string"),
    ({"hyperparams": {1: 2, "gamma": 0.9}}, "key 1 in hyperparams is not a string"),
    ({"train": {"nominal": {"friction": {True: 1}}}}, r"key True in train.nominal.friction is not a string"),
    ({"evaluation": {1.5: 2, "seed": 0}}, "key 1.5 in evaluation is not a string"),
])
def test_a_bad_grid_field_is_named(changes, match):
    with pytest.raises(ValueError, match=match):
        grid_from_mapping({**tiny(), **changes})


def test_the_evaluation_set_is_checked_against_the_plant_and_its_bounds_are_what_they_say():
    """An unknown plant and a ladder level whose friction needs too many RK4 substeps are refused
    by check_plant (when the grid is read, before any training); MAX_RUNS runs and a stiff level still inside the
    substep limit are accepted."""
    with pytest.raises(ValueError, match="evaluation.plant: unknown plant 'nope'"):
        check_plant(EvalSet(plant="nope"))
    with pytest.raises(ValueError, match=r"evaluation.friction_levels: level 1e\+09: the plant eom2015 refuses its "
                                         r"friction: .*too many RK4 substeps"):
        check_plant(EvalSet(friction_levels=(1.0, 1e9)))
    assert EvalSet.from_mapping({"episodes": MAX_RUNS - 120}).n_runs == MAX_RUNS
    check_plant(EvalSet(friction_levels=(100.0,)))


def test_a_ladder_level_the_plant_refuses_is_answered_by_the_arguments_module(tmp_path):
    """The plant check runs while the arguments are parsed, before the work module loads SB3 and
    torch: the mistake is answered as fast as a bad --env-kwargs."""
    grid = write(tmp_path, tiny(evaluation={"friction_levels": [1.0, 1e9]}))
    code = ("import sys, json\n"
            "from pendubot_gym.cli.args import sweep\n"
            "from pendubot_gym.cli.common import UsageError\n"
            f"try:\n    sweep.parse(['run', {str(grid)!r}, '--out', {str(tmp_path / 'out')!r}])\n"
            "except UsageError as exc:\n"
            "    print(json.dumps([str(exc), sorted(m.split('.')[0] for m in sys.modules)]))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    message, modules = json.loads(out.stdout)
    assert "friction_levels: level 1e+09" in message and "too many RK4 substeps" in message
    assert not {"stable_baselines3", "torch", "optuna"} & set(modules)
    assert not (tmp_path / "out").exists()


def test_the_evaluation_set_is_the_protocols_categories_with_a_friction_ladder():
    e = EvalSet(episodes=3, randomized_episodes=2, friction_levels=(0.0, 2.0), runs_per_level=4)
    cats = {c.name: c for c in evaluation.categories(e)}
    assert list(cats) == ["nominal", "friction_randomized", LADDER]
    assert len(cats["nominal"].runs) == 3 and len(cats["friction_randomized"].runs) == 2
    assert cats["friction_randomized"].randomize
    ladder = cats[LADDER].runs
    assert [r.level for r in ladder] == [0.0] * 4 + [2.0] * 4
    assert len({r.seed for r in ladder}) == 8  # each run its own start
    g1_at_2 = ladder[-1].options["friction"]["actuated"][0]
    assert ladder[0].options["friction"]["actuated"][0] == 0.0 and g1_at_2 > 0
    # the same set every time (the cells are compared on the same runs)
    again = evaluation.categories(EvalSet(episodes=3))[0].runs
    assert [r.seed for r in again] == [r.seed for r in cats["nominal"].runs]


# -- refusals before any work -----------------------------------------------------------------------


def refused(argv: list[str], capsys) -> str:
    assert cli.run(main, argv, prog="sweep.py") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


def test_bad_input_is_refused_in_one_line_before_any_work(tmp_path, capsys):
    good = write(tmp_path, tiny())
    out = tmp_path / "out"
    assert "no such" in refused(["run", str(tmp_path / "missing.yml")], capsys).lower()
    err = refused(["run", str(good), "--storage", "nosuchdialect://x/y", "--out", str(out)], capsys)
    assert "--storage" in err and "nosuchdialect" in err
    err = refused(["run", str(good), "--storage", "postgresql://nobody@127.0.0.1:1/x", "--out", str(out)], capsys)
    assert "cannot open the database" in err
    err = refused(["run", str(write(tmp_path, tiny(algos=["xyz"], configs={}), "a.yml")), "--out", str(out / "a")],
                  capsys)
    assert "unknown algorithm 'xyz'" in err
    err = refused(["run", str(write(tmp_path, tiny(envs=["pendubot_gym/PendubotSwingUp-v9"]), "b.yml")),
                   "--out", str(out / "b")], capsys)
    assert "unknown env id 'pendubot_gym/PendubotSwingUp-v9'" in err
    bad_kwargs = tiny(train={"wide": {"randomize": {"friction": {"actuated": [0.25, 4.0]}}}})
    err = refused(["run", str(write(tmp_path, bad_kwargs, "c.yml")), "--out", str(out / "c")], capsys)
    assert "cell ppo_PendubotSwingUp-v0_wide_s0" in err and "randomize.friction.actuated" in err
    err = refused(["run", str(write(tmp_path, tiny(hyperparams={"gama": 0.9}), "d.yml")), "--out", str(out / "d")],
                  capsys)
    assert "'gama'" in err and "gamma" in err
    err = refused(["run", str(write(tmp_path, tiny(train_args=["--eval-freq", "x"]), "e.yml")),
                   "--out", str(out / "e")], capsys)
    assert "train.py refuses" in err and "--eval-freq" in err
    bad_level = tiny(evaluation={**tiny()["evaluation"], "friction_levels": [1.0, 1e9]})
    err = refused(["run", str(write(tmp_path, bad_level, "g.yml")), "--out", str(out / "g")], capsys)
    assert "evaluation.friction_levels: level 1e+09" in err and "too many RK4 substeps" in err
    assert not (out / "g").exists()  # nothing trained, no folder made
    mixed = write(tmp_path, tiny(), "h.yml")
    mixed.write_text(mixed.read_text() + "1: x\nzz: y\n")
    err = refused(["status", str(mixed), "--out", str(out / "h")], capsys)
    assert "key 1 is not a string" in err
    for command in ("run", "status", "report"):  # an in-memory database would hold no shared study
        for url in ("sqlite://", "sqlite:///:memory:", "sqlite+pysqlite://"):
            extra = ["--report-out", str(tmp_path / "r")] if command == "report" else []
            err = refused([command, str(good), "--storage", url, "--out", str(out / "m"), *extra], capsys)
            assert f"--storage: storage {url!r} is an in-memory SQLite database" in err, err
    with pytest.raises(ValueError, match="in-memory SQLite"):
        make_storage("sqlite:///file:x?mode=memory&uri=true")
    err = refused(["run", str(good), "--heartbeat", "5", "--grace", "5", "--out", str(out / "f")], capsys)
    assert "--grace 5 must exceed --heartbeat 5" in err
    # nothing trained: no cell folder anywhere
    assert not list(tmp_path.rglob("model.zip"))


# -- statistics -------------------------------------------------------------------------------------


def test_wilson_interval_known_values():
    lo, hi = stats.wilson(5, 10)
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    lo, hi = stats.wilson(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    assert stats.wilson(10, 10)[1] == 1.0
    assert all(math.isnan(v) for v in stats.wilson(0, 0))


def test_iqm_and_bootstrap():
    assert stats.iqm([0, 1, 2, 3, 4, 5, 6, 7]) == pytest.approx(3.5)  # mean of 2..5
    assert stats.iqm([0.0, 1.0]) == 0.5
    x = [0.2, 0.4, 0.9, 1.0, 0.6]
    lo, hi = stats.bootstrap_ci(x, seed=3)
    assert lo < np.mean(x) < hi and 0.2 <= lo and hi <= 1.0
    assert stats.bootstrap_ci(x, seed=3) == (lo, hi)  # seeded
    assert stats.bootstrap_ci(x, "iqm", seed=3) != (lo, hi)
    assert stats.bootstrap_ci([1.0, 1.0, 1.0]) == (1.0, 1.0)
    assert all(math.isnan(v) for v in stats.bootstrap_ci([0.5]))


# -- enqueue, skip, fail-running, journal -----------------------------------------------------------


@pytest.mark.filterwarnings("ignore:Heartbeat of storage:UserWarning")  # study.ask by hand, as a worker would
def test_enqueue_is_idempotent_and_only_the_lowest_live_copy_of_a_cell_runs(tmp_path):
    grid = load_grid(TINY)
    study = wk.open_study(make_storage(f"sqlite:///{tmp_path / 's.db'}"), grid)
    assert len(wk.enqueue_missing(study, grid)) == 8
    assert wk.enqueue_missing(study, grid) == [] and len(study.trials) == 8
    first = grid.cells()[0]
    study.enqueue_trial(first.params(), user_attrs={"cell": first.key()})  # a racing worker's copy
    copy = study.trials[-1]
    assert "also queued as trial 0 (waiting)" in wk._skip_reason(study, copy, first.key())
    assert wk._skip_reason(study, study.trials[0], first.key()) is None
    t0 = study.ask()  # pops trial 0
    assert t0.number == 0 and t0.user_attrs["cell"] == first.key()
    study.tell(t0, 1.0)
    assert "already completed by trial 0" in wk._skip_reason(study, copy, first.key())
    # another grid on the same study is refused, naming the field
    other = grid_from_mapping(tiny(seeds=[0, 1, 2]))
    with pytest.raises(ValueError, match="holds another grid.*seeds"):
        wk.open_study(make_storage(f"sqlite:///{tmp_path / 's.db'}"), other)


@pytest.mark.slow
def test_journal_storage_runs_the_same_worker_and_fail_running_requeues(tmp_path, capsys):
    data = tiny(envs=["pendubot_gym/PendubotSwingUp-v0"], seeds=[0], train={"nominal": {}})
    grid = grid_from_mapping(data)
    storage = make_storage(f"journal:{tmp_path / 'journal.log'}")
    assert not supports_heartbeat(storage)
    assert supports_heartbeat(make_storage(f"sqlite:///{tmp_path / 'x.db'}"))
    study = wk.open_study(storage, grid)
    wk.enqueue_missing(study, grid)
    dead = study.ask()  # a worker that died holding the cell: RUNNING for ever without a heartbeat
    assert dead.user_attrs["cell"] == grid.cells()[0].key()
    assert wk.fail_running(study) == [dead.number]
    states = [t.state.name for t in study.trials]
    assert states == ["FAIL", "WAITING"] and study.trials[1].system_attrs["failed_trial"] == dead.number
    result = wk.run_worker(study, grid, tmp_path / "cells", cell_options(grid), poll=0.1, log=lambda m: None)
    assert result["complete"] and len(result["ran"]) == 1
    (done,) = [t for t in study.trials if t.state.name == "COMPLETE"]
    assert done.number == 1 and Path(done.user_attrs["artefacts"], "model.zip").exists()


@pytest.mark.slow
def test_a_worker_whose_running_cell_another_process_fails_goes_on_with_the_next_cell(tmp_path):
    """While the worker trains its first cell, another process sets that trial FAIL through
    Optuna's storage API (as a late heartbeat or --fail-running does): the worker says so in one
    line, keeps that trial's folder, does not count it, and runs the next cell to completion."""
    from optuna.trial import TrialState

    data = tiny(envs=["pendubot_gym/PendubotSwingUp-v0"], seeds=[0, 1], train={"nominal": {}})
    grid = grid_from_mapping(data)
    url = f"sqlite:///{tmp_path / 's.db'}"
    study = wk.open_study(make_storage(url, heartbeat=2, grace=600), grid)
    wk.enqueue_missing(study, grid)
    other = optuna.load_study(study_name=grid.study, storage=make_storage(url, heartbeat=2, grace=600))
    real = cell_options(grid)
    failed_by_other: list[int] = []

    def options(cell, folder):
        if not failed_by_other:  # the first cell: RUNNING now; the other process fails it
            (running,) = other.get_trials(states=(TrialState.RUNNING,))
            assert other._storage.set_trial_state_values(running._trial_id, state=TrialState.FAIL)
            failed_by_other.append(running.number)
        return real(cell, folder)

    lines: list[str] = []
    result = wk.run_worker(study, grid, tmp_path / "cells", options, poll=0.1, log=lines.append)
    first, second = grid.cells()
    assert result["taken_over"] == failed_by_other == [0] and result["ran"] == [1]
    assert result["failed"] == [first.key()] and not result["complete"]  # a new run re-enqueues it
    (line,) = [m for m in lines if "taken over" in m]
    assert line.startswith(f"trial 0: cell {first.key()}: taken over") and "kept but not counted" in line
    assert (tmp_path / "cells" / first.key() / "trial-0" / "model.zip").exists()  # kept
    states = {t.number: t.state.name for t in study.get_trials()}
    assert states == {0: "FAIL", 1: "COMPLETE"}
    assert "evaluation" not in study.trials[0].user_attrs  # nothing written on the failed trial
    assert Path(study.trials[1].user_attrs["artefacts"], "sweep_cell.json").exists()


@pytest.mark.filterwarnings("ignore:Heartbeat of storage:UserWarning")  # study.ask by hand, as a worker would
def test_the_heartbeat_thread_survives_a_failed_write(tmp_path):
    """A heartbeat write that raises (a lock held past its timeout) is a miss, not the end of
    the heartbeat: the next beat is recorded. On the study's storage, as the worker runs it
    (Optuna wraps the storage made here in a cache)."""
    import threading

    study = optuna.create_study(storage=make_storage(f"sqlite:///{tmp_path / 'h.db'}", heartbeat=1, grace=600),
                                study_name="hb")
    storage = study._storage
    trial = study.ask()
    real, calls, recorded = storage.record_heartbeat, [], threading.Event()

    def flaky(trial_id):
        calls.append(trial_id)
        if len(calls) == 1:
            raise RuntimeError("database is locked")
        real(trial_id)
        recorded.set()

    storage.record_heartbeat = flaky
    with wk.Heartbeat(storage, trial._trial_id) as hb:
        assert recorded.wait(30)
    assert hb.misses == 1 and hb.beats >= 1 and hb.interval == 1
    assert storage._get_stale_trial_ids(study._study_id) == []  # a fresh heartbeat: not stale
    storage._backend.grace_period = 0  # no grace: the trial's recorded heartbeat is stale at once
    time.sleep(1.1)
    assert storage._get_stale_trial_ids(study._study_id) == [trial._trial_id]  # a heartbeat was recorded
    with wk.Heartbeat(make_storage(f"journal:{tmp_path / 'j.log'}"), 0) as none:
        assert none.interval is None  # no heartbeat on the journal storage: a no-op


# -- the report -------------------------------------------------------------------------------------


def _fake_cell(study, grid, cell: Cell, nominal: int, ladder: list[int]) -> None:
    runs = grid.evaluation.runs_per_level
    ev = {"nominal": {"runs": 2, "successes": nominal, "success": nominal / 2, "levels": [
        {"level": 0.0, "runs": 2, "successes": nominal}]},
          LADDER: {"runs": runs * len(ladder), "successes": sum(ladder), "success": sum(ladder) / (runs * len(ladder)),
                   "levels": [{"level": lv, "runs": runs, "successes": k}
                              for lv, k in zip(grid.evaluation.friction_levels, ladder, strict=True)]}}
    dist = {k: optuna.distributions.CategoricalDistribution(v) for k, v in grid.choices().items()}
    study.add_trial(optuna.create_trial(value=nominal / 2, params=cell.params(), distributions=dist,
                                        user_attrs={"cell": cell.key(), "evaluation": ev,
                                                    "train": {"wall_time_s": 10.0 + cell.seed}}))


def test_report_aggregates_over_seeds_with_intervals_and_defines_every_column(tmp_path):
    data = tiny(envs=["pendubot_gym/PendubotSwingUp-v0"], seeds=[0, 1, 2, 3], train={"nominal": {}, "wide": {}})
    grid = grid_from_mapping(data)
    study = wk.open_study(make_storage(f"sqlite:///{tmp_path / 's.db'}"), grid)
    for cell in grid.cells():
        if cell.train == "nominal":
            _fake_cell(study, grid, cell, 2 if cell.seed < 2 else 1, [2, 2 - cell.seed % 2, 0])
        elif cell.seed < 3:  # one cell of this setting not done: 3 seeds
            _fake_cell(study, grid, cell, 0, [1, 0, 0])
    path = write_report(study, grid, tmp_path / "rep", resamples=2000)
    text = path.read_text()
    for col in ("seeds", "runs_per_seed", "mean_ci", "iqm", "episodes", "pooled_ci", "friction_scale"):
        assert f"- `{col}`:" in text, col
    assert "7 of 8 cells complete" in text
    with open(tmp_path / "rep" / "summary.csv") as f:
        rows = {(r["train"], r["category"]): r for r in csv.DictReader(f)}
    nom = rows[("nominal", "nominal")]
    assert nom["seeds"] == "4" and float(nom["mean"]) == pytest.approx(0.75)  # 1, 1, 0.5, 0.5
    assert nom["episodes"] == "6/8" and nom["runs_per_seed"] == "2"
    assert rows[("wide", "nominal")]["seeds"] == "3" and float(rows[("wide", "nominal")]["mean"]) == 0.0
    with open(tmp_path / "rep" / "ladder.csv") as f:
        ladder = [r for r in csv.DictReader(f) if r["train"] == "nominal"]
    assert [float(r["friction_scale"]) for r in ladder] == [0.0, 1.0, 2.0]
    assert float(ladder[1]["mean"]) == pytest.approx(0.75)  # per seed 1, 0.5, 1, 0.5
    assert ladder[1]["episodes"] == "6/8" and ladder[0]["mean_ci"] == "[1.00, 1.00]"
    lo, hi = (float(v) for v in ladder[1]["mean_ci"].strip("[]").split(","))
    assert 0.5 <= lo < 0.75 < hi <= 1.0
    assert (tmp_path / "rep" / "success_vs_friction.png").stat().st_size > 10_000
    with open(tmp_path / "rep" / "cells.csv") as f:
        assert len(list(csv.DictReader(f))) == 7 * (1 + 3)


# -- RL Zoo's tuning on our ids ---------------------------------------------------------------------


@pytest.mark.slow
def test_rl_zoo_optimize_on_our_env_id_with_an_optuna_storage(tmp_path):
    """docs/sweeps.md's tuning command on a tiny budget: two trials in an SQLite study."""
    db = tmp_path / "tune.db"
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "pendubot_gym/PendubotSwingUp-v0",
           "--gym-packages", "pendubot_gym", "-conf", str(data.zoo_config("ppo")), "-optimize",
           "--n-trials", "2", "--n-timesteps", "512", "--n-evaluations", "1", "--eval-episodes", "1",
           "--n-eval-envs", "1", "--sampler", "random", "--pruner", "none", "--n-jobs", "1", "--seed", "0",
           "--storage", f"sqlite:///{db}", "--study-name", "tune", "--no-optim-plots", "-f", str(tmp_path / "logs"),
           "-params", "n_envs:1"]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=900, cwd=tmp_path,
                         env={**__import__("os").environ, "OMP_NUM_THREADS": "1"})
    assert res.returncode == 0, res.stderr[-3000:]
    study = optuna.load_study(study_name="tune", storage=f"sqlite:///{db}")
    assert len([t for t in study.trials if t.state.name == "COMPLETE"]) == 2
    assert {"n_steps_pow", "learning_rate"} <= set(study.trials[0].params)
