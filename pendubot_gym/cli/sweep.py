r"""Sweeps of seeds x algorithms x training randomisation x env ids on Optuna (pendubot sweep).

  pendubot sweep run configs/sweep/ppo_swingup.yml                  # a worker (repeat in more shells)
  pendubot sweep run GRID --storage postgresql://user@db-host/sweeps --out /shared/sweeps
  pendubot sweep status GRID                                        # the cells' table
  pendubot sweep report GRID --report-out reports/sweep_ppo_swingup # tables, plots, CSV

Every worker runs the same command: it enqueues the grid's cells once (as Optuna trials of the
study named in the grid), then pulls cells until every cell is complete. A worker killed mid-cell
loses that cell only: its heartbeat stops, the next worker fails the trial after --grace seconds
and re-queues the cell. A finished study does nothing and prints the table. The storage is SQLite
by default (--out/study.db); any SQLAlchemy URL or journal:<file> works the same way.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path
from typing import Any

from pendubot_gym.cli import common as cli
from pendubot_gym.cli import train as train_cli
from pendubot_gym.training import zoo

__all__ = ["main", "build_parser", "cell_options"]


def build_parser() -> argparse.ArgumentParser:
    p = cli.ArgumentParser(prog="pendubot sweep", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True, metavar="{run,status,report}")

    def common(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("grid", help="grid YAML file (configs/sweep/*.yml)")
        sp.add_argument("--storage", default=None,
                        help="Optuna storage: an SQLAlchemy URL (sqlite:///f.db, postgresql://user@host:port/db) "
                             "or journal:<file> (default: sqlite:///<out>/study.db)")
        cli.add_out(sp, None, help="artefact folder, one sub-folder per cell (default: runs/sweeps/<study>)")

    run = sub.add_parser("run", help="be a worker: enqueue the grid once, pull cells until it is done",
                         formatter_class=cli.HelpFormatter, description="Be a worker of the sweep.")
    common(run)
    run.add_argument("--heartbeat", type=cli.positive_int, default=30,
                     help="s between a running cell's heartbeats (SQLAlchemy storages)")
    run.add_argument("--grace", type=cli.positive_int, default=120,
                     help="s without a heartbeat after which a running cell is failed and re-queued")
    run.add_argument("--max-retry", type=cli.nonnegative_int, default=3,
                     help="re-queues of a cell whose worker died (a new run re-queues it again)")
    run.add_argument("--poll", type=cli.positive_float, default=5.0,
                     help="s between looks at the study while other workers run the last cells")
    run.add_argument("--max-cells", type=cli.positive_int, default=None,
                     help="stop after this many cells (default: run until the grid is done)")
    run.add_argument("--fail-running", action="store_true",
                     help="first fail every RUNNING cell and re-queue it (journal storage, which has no "
                          "heartbeat: only when no worker is running)")
    st = sub.add_parser("status", help="print the cells' table", formatter_class=cli.HelpFormatter,
                        description="Print the table of the sweep's cells.")
    common(st)
    rep = sub.add_parser("report", help="write report.md, tables (CSV) and plots of the finished cells",
                         formatter_class=cli.HelpFormatter, description="Aggregate the cells over seeds.")
    common(rep)
    rep.add_argument("--report-out", required=True, help="folder of report.md, the CSV files and the PNGs")
    rep.add_argument("--resamples", type=cli.positive_int, default=10_000, help="bootstrap resamples")
    rep.add_argument("--ci", type=cli.float_above(0.0), default=0.95, help="confidence level of the intervals")
    rep.add_argument("--bootstrap-seed", type=cli.nonnegative_int, default=0, help="seed of the bootstrap")
    return p


def cell_options(grid: Any) -> Any:
    """The sweep worker's ``options``: a cell's :class:`pendubot_gym.training.train.TrainOptions`
    from its ``pendubot train`` command line (:meth:`Grid.train_argv`), that command recorded."""

    def options(cell: Any, folder: Path) -> Any:
        argv = grid.train_argv(cell, folder)
        return train_cli.parse_options(argv, command=["pendubot", "train", *argv])

    return options


def check_grid(grid: Any) -> None:
    """Every cell's ``pendubot train`` command is accepted by its own checks (algo, env id, config
    entry, hyperparameters, env kwargs), else a :class:`pendubot_gym.cli.common.UsageError`."""
    # after the argument checks (cli.common: start-up cost)
    from pendubot_gym.training.train import prepare

    cli.available("stable_baselines3", "to train")
    cli.available("torch", "to train")
    for algo in grid.algos:
        if algo not in zoo.ALGOS:
            raise cli.UsageError(f"grid: unknown algorithm {algo!r}; pendubot train's are {', '.join(zoo.ALGOS)}")
    for env in grid.envs:
        try:
            cli.env_id(env)
        except argparse.ArgumentTypeError as exc:
            raise cli.UsageError(f"grid: envs: {exc}") from None
    for name, path in grid.configs.items():
        resolved = zoo.resolve_config(path, name)
        if resolved is None or not resolved.is_file():
            raise cli.UsageError(f"grid: configs.{name}: no file {path} (nor a shipped config of that name)")
    seen = set()
    options = cell_options(grid)
    with tempfile.TemporaryDirectory() as tmp:
        for cell in grid.cells():
            if (cell.algo, cell.env, cell.train) in seen:
                continue
            seen.add((cell.algo, cell.env, cell.train))
            try:
                opts = options(cell, Path(tmp) / cell.key())
            except cli.UsageError as exc:
                raise cli.UsageError(f"grid: scripts/train.py refuses (so does pendubot train) the command of cell "
                                     f"{cell.key()}: {exc}"
                                     ) from None
            try:
                prepare(opts)
            except zoo.ConfigError as exc:
                raise cli.UsageError(f"grid: cell {cell.key()}: {cli.one_line(exc)}") from None


def _setup(args: argparse.Namespace, heartbeat: int = 30, grace: int = 120, max_retry: int | None = 3,
           check: bool = False):
    """The grid (checked by :func:`check_grid` with ``check``), the artefact folder, the storage URL
    and the storage, in that order: a bad grid is refused before the database is touched."""
    # after the argument checks (cli.common: start-up cost)
    from pendubot_gym.training.sweep.grid import load_grid
    from pendubot_gym.training.sweep.storage import make_storage

    cli.available("optuna", "for sweeps")
    cli.available("sqlalchemy", "for sweeps")
    with cli.user_errors(ValueError):
        grid = load_grid(args.grid)
    if check:
        check_grid(grid)
    out = Path(args.out or f"runs/sweeps/{grid.study}")
    url = args.storage or f"sqlite:///{out / 'study.db'}"
    if url.startswith("sqlite:///") and args.storage is None:
        cli.output_dir(out)
    with cli.user_errors(ValueError, prefix="--storage: "):
        storage = make_storage(url, heartbeat=heartbeat, grace=grace, max_retry=max_retry)
    return grid, out, url, storage


def print_table(rows: list[dict[str, Any]]) -> None:
    from pendubot_gym.reporting.sweep import sweep_table  # after the checks (cli.common: start-up cost)

    print(sweep_table(rows))


def main(argv: list[str] | None = None) -> dict[str, Any]:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    # after the argument checks (cli.common: start-up cost)
    from pendubot_gym.training.sweep import worker as wk
    from pendubot_gym.training.sweep.storage import describe_url, supports_heartbeat

    if args.command == "run":
        if args.grace <= args.heartbeat:
            raise cli.UsageError(f"--grace {args.grace} must exceed --heartbeat {args.heartbeat}")
        grid, out, url, storage = _setup(args, args.heartbeat, args.grace, args.max_retry, check=True)
        with cli.user_errors(ValueError):
            study = wk.open_study(storage, grid)
        rows = wk.cell_status(study, grid)
        if all(r["state"] == "done" for r in rows):
            print(f"sweep {grid.study} on {describe_url(url)}: all {len(rows)} cells done; nothing to run")
            print_table(rows)
            return {"ran": [], "complete": True, "rows": rows}
        cli.output_dir(out)
        if args.fail_running:
            failed = wk.fail_running(study)
            print(f"failed and re-queued the running trials {failed}")
        added = wk.enqueue_missing(study, grid)
        hb = (f"heartbeat every {args.heartbeat} s, stale after {args.grace} s" if supports_heartbeat(storage)
              else "no heartbeat on this storage: a killed worker's cell needs --fail-running")
        print(f"sweep {grid.study} on {describe_url(url)}: {len(rows)} cells, {len(added)} enqueued now; {hb}",
              flush=True)
        result = wk.run_worker(study, grid, out, cell_options(grid), poll=args.poll, max_cells=args.max_cells,
                               log=lambda m: print(m, flush=True))
        rows = wk.cell_status(study, grid)
        print_table(rows)
        result["rows"] = rows
        if result["failed"]:
            raise cli.UsageError(f"cells {', '.join(result['failed'])} failed (their error is in the table's trials' "
                                 "user attr 'error'); run the command again to retry them")
        return result
    grid, out, url, storage = _setup(args)
    with cli.user_errors(ValueError):
        study = wk.open_study(storage, grid)
    rows = wk.cell_status(study, grid)
    if args.command == "status":
        print_table(rows)
        return {"rows": rows}

    cli.available("matplotlib", "for the report's plots")
    report_out = cli.output_dir(args.report_out, "--report-out")
    from pendubot_gym.reporting.sweep import write_report  # after the checks (cli.common: start-up cost)

    path = write_report(study, grid, report_out, resamples=args.resamples, level=args.ci, seed=args.bootstrap_seed,
                        storage=describe_url(url))
    print(f"wrote {path}")
    return {"rows": rows, "report": str(path)}
