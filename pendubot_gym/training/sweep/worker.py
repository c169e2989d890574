"""Workers of a sweep: the grid's cells as Optuna trials, pulled until every cell is complete.

The protocol (every worker runs the same code on the same study, in any process or machine):

1. :func:`open_study` creates or loads the study and stores the grid in it (a worker with
   another grid is refused); :func:`enqueue_missing` enqueues (``study.enqueue_trial``) every cell
   that has no COMPLETE, WAITING or RUNNING trial, its key in the trial's user attr ``cell``.
   Two workers starting together may both enqueue a cell; step 3 makes the copy a no-op.
2. :func:`run_worker` loops: fail stale trials (Optuna's heartbeat; each failed one is re-queued as a
   WAITING copy by ``RetryHeartbeatStaleTrialCallback``), stop when every cell has a COMPLETE
   trial, else take a WAITING trial (``study.ask`` pops one atomically; :class:`Heartbeat`'s
   thread records the trial's heartbeat while the cell runs, ``study.tell`` ends it), or wait
   while other workers run the last cells.
3. A popped trial is skipped (state PRUNED, user attr ``skipped``, printed) when its cell already
   has a COMPLETE trial or a WAITING / RUNNING trial of a lower number: of several live copies of a
   cell only the lowest-numbered runs, so no cell runs twice to completion.
4. The cell trains through :func:`pendubot_gym.training.train.train` (the options of its
   ``pendubot train`` command line, the grid's :meth:`~pendubot_gym.training.sweep.grid.Grid.train_argv`,
   given by the caller's ``options``; that command and record.json recorded)
   into ``<out>/<cell key>/trial-<number>/`` (one folder per attempt: a worker declared stale
   while still alive cannot overwrite its successor's files), then is evaluated on the grid's
   fixed evaluation set. Its results go to the trial's user attrs (``train``, ``evaluation``,
   ``artefacts``, ``worker``) and value (nominal success fraction), and to ``sweep_cell.json``.

A cell whose training raises is FAIL (the worker goes on with other cells and reports it); a new
``run`` re-enqueues it. A cell that another process failed while this worker ran it (its heartbeat
was late by more than the grace period, or ``--fail-running`` ran meanwhile) is *taken over*: the
worker logs one line, keeps what it wrote in the trial's folder (not counted: the trial stays
FAIL) and goes on with the next cell; the copy that replaced it runs as any other.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import threading
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pendubot_gym.training.sweep.evaluation import LADDER, evaluate_model
from pendubot_gym.training.sweep.grid import Cell, Grid
from pendubot_gym.training.sweep.storage import _quiet, supports_heartbeat
from pendubot_gym.training.train import TrainOptions, train

__all__ = ["open_study", "find_study", "enqueue_missing", "cell_trials", "cell_status", "run_worker", "fail_running",
           "Heartbeat", "GRID_ATTR", "CellOptions"]

#: study user attr holding the grid's canonical JSON
GRID_ATTR = "sweep_grid"
#: The training options of a cell writing into a folder (``pendubot sweep`` parses the cell's
#: ``pendubot train`` command line, :meth:`Grid.train_argv`).
CellOptions = Callable[[Cell, Path], TrainOptions]


def _check_grid(study: Any, grid: Grid) -> str | None:
    """The grid JSON the study holds (None if none); ``ValueError`` when it is another grid's."""
    stored = study.user_attrs.get(GRID_ATTR)
    mine = grid.to_json()
    if stored is not None and stored != mine:
        old, new = json.loads(stored), json.loads(mine)
        diff = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
        raise ValueError(f"study {grid.study!r} on this storage holds another grid (fields differ: {', '.join(diff)}); "
                         "give the study another name or use the grid it was created with")
    return stored


def open_study(storage: Any, grid: Grid) -> Any:
    """The study of ``grid`` on ``storage`` (created when missing), holding the grid's JSON;
    ``ValueError`` when the study holds another grid."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(study_name=grid.study, storage=storage, direction="maximize", load_if_exists=True)
    if _check_grid(study, grid) is None:
        study.set_user_attr(GRID_ATTR, grid.to_json())
    return study


def find_study(storage: Any, grid: Grid) -> Any | None:
    """The study of ``grid`` on ``storage`` read only: None when the storage has no study of that
    name (nothing is created); ``ValueError`` when the study holds another grid."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    if grid.study not in {s.study_name for s in optuna.get_all_study_summaries(storage, include_best_trial=False)}:
        return None
    study = optuna.load_study(study_name=grid.study, storage=storage)
    _check_grid(study, grid)
    return study


def cell_trials(study: Any, grid: Grid) -> dict[str, list[Any]]:
    """``{cell key: its trials (FrozenTrial), in number order}`` for every cell of the grid
    (``study`` None: a study not created yet, no trials)."""
    out: dict[str, list[Any]] = {c.key(): [] for c in grid.cells()}
    for t in study.get_trials(deepcopy=False) if study is not None else ():
        key = t.user_attrs.get("cell")
        if key in out:
            out[key].append(t)
    return out


def _states(trials: list[Any]) -> set[str]:
    return {t.state.name for t in trials}


def enqueue_missing(study: Any, grid: Grid) -> list[str]:
    """Enqueue every cell without a COMPLETE, WAITING or RUNNING trial; the keys enqueued."""
    added = []
    for cell in grid.cells():
        trials = cell_trials(study, grid)[cell.key()]
        if _states(trials) & {"COMPLETE", "WAITING", "RUNNING"}:
            continue
        study.enqueue_trial(cell.params(), user_attrs={"cell": cell.key()})
        added.append(cell.key())
    return added


def cell_status(study: Any, grid: Grid) -> list[dict[str, Any]]:
    """One row per cell: its state (``done``, ``running``, ``waiting``, ``failed``, ``not queued``),
    the trial that completed it, its successes and the worker."""
    rows = []
    for key, trials in cell_trials(study, grid).items():
        done = [t for t in trials if t.state.name == "COMPLETE"]
        states = _states(trials)
        state = ("done" if done else "running" if "RUNNING" in states else "waiting" if "WAITING" in states
                 else "failed" if "FAIL" in states else "not queued")
        row: dict[str, Any] = {"cell": key, "state": state, "trials": len(trials),
                               "trial": done[0].number if done else None}
        if done:
            ev = done[0].user_attrs.get("evaluation", {})
            for name, res in ev.items():
                row[name] = f"{res['successes']}/{res['runs']}"
            row["train_s"] = done[0].user_attrs.get("train", {}).get("wall_time_s")
            row["worker"] = done[0].user_attrs.get("worker")
        rows.append(row)
    return rows


def fail_running(study: Any) -> list[int]:
    """Fail every RUNNING trial and re-queue its cell (the journal storage's stand-in for the
    heartbeat: run it only when no worker is running). The trial numbers failed."""
    import optuna
    from optuna.storages import RetryHeartbeatStaleTrialCallback
    from optuna.trial import TrialState


    failed = []
    for t in study.get_trials(deepcopy=True, states=(TrialState.RUNNING,)):
        # FrozenTrial._trial_id is the storage's id of the trial (Optuna's own fail_stale_trials uses it)
        if study._storage.set_trial_state_values(t._trial_id, state=TrialState.FAIL):
            with _quiet(optuna):
                RetryHeartbeatStaleTrialCallback()(study, t)
            failed.append(t.number)
    return failed


def _skip_reason(study: Any, trial: Any, key: str) -> str | None:
    """Why this popped trial must not run (a COMPLETE or lower-numbered live copy), else None."""
    for t in study.get_trials(deepcopy=False):
        if t.number == trial.number or t.user_attrs.get("cell") != key:
            continue
        if t.state.name == "COMPLETE":
            return f"cell {key} already completed by trial {t.number}"
        if t.state.name in ("WAITING", "RUNNING") and t.number < trial.number:
            return f"cell {key} is also queued as trial {t.number} ({t.state.name.lower()}), which runs it"
    return None


def _objective(study: Any, grid: Grid, out_root: Path, log: Callable[[str], None], seen: list[int],
               options: CellOptions) -> Callable[[Any], float]:
    """The objective of one cell; appends each trial's number to ``seen``."""
    import optuna

    cells = {c.key(): c for c in grid.cells()}

    def objective(trial: Any) -> float:
        seen.append(trial.number)
        key = trial.user_attrs.get("cell")
        if key not in cells:
            # study.ask made a new trial: another worker popped the last waiting one first
            trial.set_user_attr("skipped", "no waiting cell was left when this worker asked")
            raise optuna.TrialPruned("no waiting cell left")
        cell: Cell = cells[key]
        for name, choices in grid.choices().items():  # the enqueued values (registers the distributions)
            trial.suggest_categorical(name, choices)
        reason = _skip_reason(study, trial, key)
        if reason:
            trial.set_user_attr("skipped", reason)
            log(f"trial {trial.number}: skipped: {reason}")
            raise optuna.TrialPruned(reason)
        folder = (out_root / key / f"trial-{trial.number}").resolve()
        worker = f"{socket.gethostname()}:{os.getpid()}"
        trial.set_user_attr("worker", worker)
        trial.set_user_attr("artefacts", str(folder))
        trial.set_user_attr("phase", "training")
        log(f"trial {trial.number}: cell {key}: training -> {folder}")
        t0 = time.time()
        try:
            return _train_and_evaluate(trial, cell, folder, worker, t0)
        except optuna.exceptions.UpdateFinishedTrialError:
            raise  # failed by another process meanwhile: nothing can be written on it any more
        except Exception as exc:
            trial.set_user_attr("error", f"{type(exc).__name__}: {' '.join(str(exc).split())}"[:2000])
            raise

    def _train_and_evaluate(trial: Any, cell: Cell, folder: Path, worker: str, t0: float) -> float:
        key = cell.key()
        record = train(options(cell, folder))
        trial.set_user_attr("train", {k: record.get(k) for k in ("command", "wall_time_s", "steps_per_s",
                                                                 "total_timesteps", "n_envs", "env_kwargs")})
        trial.set_user_attr("phase", "evaluating")
        evaluation = evaluate_model(str(folder), grid.evaluation)
        trial.set_user_attr("evaluation", evaluation)
        trial.set_user_attr("phase", "done")
        trial.set_user_attr("cell_wall_s", round(time.time() - t0, 1))
        summary = {"cell": cell.params() | {"key": key}, "trial": trial.number, "worker": worker,
                   "train": trial.user_attrs.get("train"), "evaluation": evaluation, "study": grid.study}
        (folder / "sweep_cell.json").write_text(json.dumps(summary, indent=2) + "\n")
        value = evaluation["nominal" if "nominal" in evaluation else LADDER]["success"]
        log(f"trial {trial.number}: cell {key}: done in {time.time() - t0:.0f} s, "
            + ", ".join(f"{n} {r['successes']}/{r['runs']}" for n, r in evaluation.items()))
        return value

    return objective


class Heartbeat:
    """A running trial's heartbeat, recorded every ``storage.get_heartbeat_interval()`` s on a
    daemon thread while the ``with`` block runs (a no-op on a storage without heartbeat).

    Training holds the interpreter only in short stretches (torch and the compiled kernel release
    it), so the thread keeps its period under load; a write that fails (a database lock held past
    its timeout, a dropped connection) is retried at the next beat instead of ending the thread,
    as Optuna's own heartbeat thread would. A beat can still be late by the storage's lock wait
    (SQLite: 60 s), hence the documented minimum of ``--grace``: ``--heartbeat`` + 60 s."""

    def __init__(self, storage: Any, trial_id: int) -> None:
        self.storage, self.trial_id = storage, trial_id
        self.interval = storage.get_heartbeat_interval() if supports_heartbeat(storage) else None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.beats = 0
        self.misses = 0

    def beat(self) -> None:
        """Record one heartbeat now (a failed write counts as a miss)."""
        try:
            self.storage.record_heartbeat(self.trial_id)
            self.beats += 1
        except Exception:  # noqa: BLE001 - any storage error: the next beat tries again
            self.misses += 1

    def _run(self) -> None:
        while not self._stop.wait(self.interval):
            self.beat()

    def __enter__(self) -> Heartbeat:
        if self.interval is not None:
            self.beat()
            self._thread = threading.Thread(target=self._run, name=f"heartbeat-{self.trial_id}", daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()


def _run_one(study: Any, objective: Callable[[Any], float]) -> tuple[Any, bool]:
    """Pop one WAITING trial, run ``objective`` on it under a :class:`Heartbeat` and tell its end
    (COMPLETE with the value, PRUNED, or FAIL when it raised). Returns ``(trial, taken_over)``:
    ``taken_over`` when another process failed the trial meanwhile (nothing more is written on it)."""
    import optuna
    from optuna.trial import TrialState

    with warnings.catch_warnings():
        # Optuna's advice to use Study.optimize with a heartbeat: this loop records the heartbeat itself
        warnings.filterwarnings("ignore", "Heartbeat of storage is supposed to be used with Study.optimize")
        trial = study.ask()
    value, state = None, TrialState.FAIL
    with Heartbeat(study._storage, trial._trial_id):  # Trial._trial_id: the storage's id (Optuna's own use)
        try:
            value, state = objective(trial), TrialState.COMPLETE
        except optuna.TrialPruned:
            state = TrialState.PRUNED
        except optuna.exceptions.UpdateFinishedTrialError:
            return trial, True
        except KeyboardInterrupt:
            # stopped by hand: the cell is FAIL at once (a new run re-queues it), as Study.optimize does
            with _quiet(optuna), contextlib.suppress(ValueError, optuna.exceptions.UpdateFinishedTrialError):
                study.tell(trial, state=TrialState.FAIL)
            raise
        except Exception:  # noqa: BLE001 - the objective recorded it; the cell is FAIL, the worker goes on
            state = TrialState.FAIL
    try:
        with _quiet(optuna):
            study.tell(trial, value if state == TrialState.COMPLETE else None, state=state)
    except (ValueError, optuna.exceptions.UpdateFinishedTrialError):
        # "Cannot tell a FAIL trial": failed by another process between the objective and here
        if study._storage.get_trial(trial._trial_id).state != TrialState.RUNNING:
            return trial, True
        raise
    return trial, False


def run_worker(study: Any, grid: Grid, out_root: str | Path, options: CellOptions, poll: float = 5.0,
               max_cells: int | None = None, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Pull cells until every cell of ``grid`` is complete (or nothing is left that this worker
    can run, or ``max_cells`` cells ran here), each trained with ``options(cell, folder)``.
    Returns ``{"ran": [...], "skipped": n, "failed": [...], "taken_over": [...], "complete": bool}``
    (``failed``: cells with no COMPLETE trial and nothing live left; ``taken_over``: the trials
    another process failed while this worker ran them)."""
    import optuna
    from optuna.trial import TrialState


    out_root = Path(out_root)
    seen: list[int] = []
    objective = _objective(study, grid, out_root, log, seen, options)
    ran: list[int] = []
    taken_over: list[int] = []
    skipped = 0
    waited = False
    n_cells = len(grid.cells())
    while True:
        running = {t.number for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))}
        with _quiet(optuna):
            optuna.storages.fail_stale_trials(study)
        for t in study.get_trials(deepcopy=False, states=(TrialState.FAIL,)) if running else ():
            if t.number in running:
                log(f"trial {t.number}: cell {t.user_attrs.get('cell')}: no heartbeat (its worker stopped): failed "
                    "and re-queued")
        by_cell = cell_trials(study, grid)
        done = [k for k, ts in by_cell.items() if "COMPLETE" in _states(ts)]
        if len(done) == n_cells:
            return {"ran": ran, "skipped": skipped, "failed": [], "taken_over": taken_over, "complete": True}
        if max_cells is not None and len(ran) >= max_cells:
            return {"ran": ran, "skipped": skipped, "failed": [], "taken_over": taken_over, "complete": False}
        if study.get_trials(deepcopy=False, states=(TrialState.WAITING,)):
            waited = False
            trial, lost = _run_one(study, objective)
            if lost:
                seen.clear()
                taken_over.append(trial.number)
                log(f"trial {trial.number}: cell {trial.user_attrs.get('cell')}: taken over: another process failed "
                    f"it while this worker ran it; its artefacts in {trial.user_attrs.get('artefacts', '(none yet)')} "
                    "are kept but not counted; going on with the next cell")
                continue
            if not seen:
                continue
            last = next(t for t in study.get_trials(deepcopy=False) if t.number == seen[-1])
            seen.clear()
            if last.state == TrialState.PRUNED:
                skipped += 1
            elif last.state == TrialState.COMPLETE:
                ran.append(last.number)
            elif last.state == TrialState.FAIL:
                log(f"trial {last.number}: cell {last.user_attrs.get('cell')} FAILED: "
                    f"{last.user_attrs.get('error', 'see the log above')}")
            continue
        live = [k for k, ts in by_cell.items() if k not in done and "RUNNING" in _states(ts)]
        if live:
            if not waited:
                log(f"{len(done)}/{n_cells} cells done; waiting for {len(live)} running elsewhere: {', '.join(live)}")
                waited = True
            time.sleep(poll)
            continue
        failed = [k for k in by_cell if k not in done]
        return {"ran": ran, "skipped": skipped, "failed": failed, "taken_over": taken_over, "complete": False}
