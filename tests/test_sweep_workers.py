"""scripts/sweep.py workers as separate processes on one study, on SQLite and on a real PostgreSQL
server: two workers finish the 8-cell tiny grid with every cell completed once; a worker killed
(SIGKILL) mid-cell loses only that cell, which the next workers retry; a re-run does nothing.

PostgreSQL: the server of ``PENDUBOT_TEST_POSTGRES_URL`` (.ci/run starts one), else a throwaway
server started here by scripts/ci_postgres.sh (the same helper as CI); no PostgreSQL installed is
a test failure, not a skip.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest
import yaml

from pendubot_gym.training.sweep.storage import make_storage

#: Workers that train every cell of the tiny grid, twice over: minutes.
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "configs" / "sweep" / "tiny.yml"
POSTGRES_ENV = "PENDUBOT_TEST_POSTGRES_URL"
#: heartbeat every 1 s, stale after 3 s: a killed worker's cell is retried within seconds
FAST = ["--heartbeat", "1", "--grace", "3", "--poll", "0.5"]


@pytest.fixture(scope="module")
def postgres_url():
    url = os.environ.get(POSTGRES_ENV)
    if url:
        yield url
        return
    folder = f"/tmp/pendubot-pg-{os.getpid()}-{uuid.uuid4().hex[:8]}"  # traversable by the postgres user
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    script = ROOT / "scripts" / "ci_postgres.sh"
    res = subprocess.run(["bash", str(script), "start", folder, str(port)], capture_output=True, text=True,
                         timeout=120)
    if res.returncode != 0:
        pytest.fail(f"could not start a PostgreSQL server with {script} (exit {res.returncode}): "
                    f"{res.stderr.strip()[-800:]} -- install Debian's postgresql package or set {POSTGRES_ENV}",
                    pytrace=False)
    try:
        yield res.stdout.strip().splitlines()[-1]
    finally:
        subprocess.run(["bash", str(script), "stop", folder], timeout=120)


def test_the_postgresql_storage_keeps_a_small_bounded_connection_pool(postgres_url):
    """A worker holds at most 2 pooled connections and 2 more under a burst (its queries and the
    heartbeat thread): many workers, and the connections of killed ones, stay under the server's
    max_connections."""
    storage = make_storage(postgres_url)
    pool = storage.engine.pool
    assert pool.size() == 2 and pool._max_overflow == 2  # QueuePool keeps the overflow bound private
    assert pool._pre_ping  # a long cell outlives idle connections


def _grid(tmp_path: Path) -> Path:
    data = yaml.safe_load(TINY.read_text())
    data["study"] = f"t_{uuid.uuid4().hex[:10]}"  # one study per test: the PostgreSQL server is shared
    path = tmp_path / "grid.yml"
    path.write_text(yaml.safe_dump(data))
    return path


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    return env


def _worker(grid: Path, url: str, out: Path, log: Path) -> subprocess.Popen:
    cmd = [sys.executable, str(ROOT / "scripts" / "sweep.py"), "run", str(grid), "--storage", url, "--out",
           str(out), *FAST]
    return subprocess.Popen(cmd, stdout=open(log, "w"), stderr=subprocess.STDOUT, env=_env(), cwd=ROOT)


def _wait(procs: list[subprocess.Popen], logs: list[Path], timeout: float = 900) -> None:
    for p, log in zip(procs, logs, strict=True):
        rc = p.wait(timeout=timeout)
        assert rc == 0, f"{log}: exit {rc}\n{log.read_text()[-3000:]}"


def _trials(url: str, grid: Path):
    import optuna

    from pendubot_gym.training.sweep.grid import load_grid
    from pendubot_gym.training.sweep.storage import make_storage

    study = optuna.load_study(study_name=load_grid(grid).study, storage=make_storage(url))
    return study.get_trials(deepcopy=False)


def _check_every_cell_once(url: str, grid: Path, out: Path) -> dict[str, object]:
    from pendubot_gym.training.sweep.grid import load_grid

    cells = [c.key() for c in load_grid(grid).cells()]
    assert len(cells) == 8
    complete: dict[str, list] = {k: [] for k in cells}
    for t in _trials(url, grid):
        if t.state.name == "COMPLETE":
            complete[t.user_attrs["cell"]].append(t)
    assert all(len(v) == 1 for v in complete.values()), {k: [t.number for t in v] for k, v in complete.items()}
    for key, (t,) in complete.items():
        folder = Path(t.user_attrs["artefacts"])
        assert folder.parent == (out / key).resolve()
        assert (folder / "model.zip").exists() and (folder / "sweep_cell.json").exists()
        # the cell's training command as a user runs it (`pendubot train`, the same as scripts/train.py)
        assert t.user_attrs["train"]["command"].startswith("pendubot train --algo ppo")
        ev = t.user_attrs["evaluation"]
        assert ev["nominal"]["runs"] == 2 and ev["shoulder_friction"]["runs"] == 6
        assert [lv["level"] for lv in ev["shoulder_friction"]["levels"]] == [0.0, 1.0, 2.0]
        assert t.value == ev["nominal"]["success"]
    return {k: v[0] for k, v in complete.items()}


def _two_workers_then_rerun(tmp_path: Path, url: str) -> None:
    grid, out = _grid(tmp_path), tmp_path / "cells"
    logs = [tmp_path / "w1.log", tmp_path / "w2.log"]
    procs = [_worker(grid, url, out, log) for log in logs]
    _wait(procs, logs)
    _check_every_cell_once(url, grid, out)
    n_trials = len(_trials(url, grid))
    # a re-run on the finished study does nothing and prints the table
    log = tmp_path / "w3.log"
    _wait([_worker(grid, url, out, log)], [log])
    text = log.read_text()
    assert "all 8 cells done; nothing to run" in text and text.count("| done |") == 8, text
    assert "training" not in text
    assert len(_trials(url, grid)) == n_trials


def _kill_mid_cell_then_finish(tmp_path: Path, url: str) -> None:
    grid, out = _grid(tmp_path), tmp_path / "cells"
    first = _worker(grid, url, out, tmp_path / "killed.log")
    victim = None
    deadline = time.time() + 300
    try:
        while victim is None and time.time() < deadline:
            time.sleep(0.05)
            try:
                trials = _trials(url, grid)
            except Exception:  # noqa: BLE001  (the study does not exist yet)
                continue
            running = [t for t in trials if t.state.name == "RUNNING" and t.user_attrs.get("phase") == "training"]
            if running:
                first.send_signal(signal.SIGKILL)
                victim = running[0].number
    finally:
        first.kill()
        first.wait()
    assert victim is not None, (tmp_path / "killed.log").read_text()[-3000:]
    state = {t.number: t for t in _trials(url, grid)}
    assert state[victim].state.name == "RUNNING"  # killed mid-cell: still RUNNING, no heartbeat any more
    lost = state[victim].user_attrs["cell"]
    logs = [tmp_path / "w1.log", tmp_path / "w2.log"]
    _wait([_worker(grid, url, out, log) for log in logs], logs)
    complete = _check_every_cell_once(url, grid, out)
    final = {t.number: t for t in _trials(url, grid)}
    assert final[victim].state.name == "FAIL"  # failed as stale by a later worker
    retry = complete[lost]
    assert retry.number > victim and retry.system_attrs.get("failed_trial") == victim
    assert Path(retry.user_attrs["artefacts"]).name == f"trial-{retry.number}"  # not the killed attempt's folder


def test_two_workers_on_sqlite_finish_the_grid_once_and_a_rerun_does_nothing(tmp_path):
    _two_workers_then_rerun(tmp_path, f"sqlite:///{tmp_path / 'study.db'}")


def test_a_worker_killed_mid_cell_loses_only_that_cell_on_sqlite(tmp_path):
    _kill_mid_cell_then_finish(tmp_path, f"sqlite:///{tmp_path / 'study.db'}")


def test_two_workers_on_postgresql_finish_the_grid_once_and_a_rerun_does_nothing(tmp_path, postgres_url):
    assert postgres_url.startswith("postgresql://")
    _two_workers_then_rerun(tmp_path, postgres_url)


def test_a_worker_killed_mid_cell_loses_only_that_cell_on_postgresql(tmp_path, postgres_url):
    _kill_mid_cell_then_finish(tmp_path, postgres_url)


_POP = """
import json, sys, warnings
import optuna
from pendubot_gym.training.sweep.storage import make_storage
optuna.logging.set_verbosity(optuna.logging.ERROR)
warnings.simplefilter("ignore")
study = optuna.load_study(study_name="race", storage=make_storage(sys.argv[1], heartbeat=1, grace=60))
got = []
while study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.WAITING,)):
    got.append(study.ask().number)
json.dump(got, open(sys.argv[2], "w"))
"""


@pytest.mark.parametrize("backend", ["sqlite", "postgresql"])
def test_two_processes_never_pop_the_same_waiting_trial(tmp_path, backend, request):
    """Two processes popping 300 enqueued trials as fast as they can: each trial goes to exactly
    one process (on SQLite, Python's sqlite3 made the pop a non-atomic read-then-write: before
    ``BEGIN IMMEDIATE`` about 5 of 300 trials went to both)."""
    import optuna

    from pendubot_gym.training.sweep.storage import make_storage

    url = f"sqlite:///{tmp_path / 'race.db'}" if backend == "sqlite" else request.getfixturevalue("postgres_url")
    name = f"race_{uuid.uuid4().hex[:10]}"  # the PostgreSQL server is shared between tests
    study = optuna.create_study(study_name=name, storage=make_storage(url))
    for i in range(300):
        study.enqueue_trial({"x": i})
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    code = _POP.replace('study_name="race"', f'study_name="{name}"')
    outs = [tmp_path / f"pop{i}.json" for i in range(2)]
    procs = [subprocess.Popen([sys.executable, "-c", code, url, str(o)], env=env) for o in outs]
    for p in procs:
        assert p.wait(timeout=600) == 0
    import json

    a, b = (set(json.loads(o.read_text())) for o in outs)
    assert not a & b, sorted(a & b)
    # (a process that asks when the other has just taken the last one gets a new trial, 300 on)
    assert set(range(300)) <= a | b
