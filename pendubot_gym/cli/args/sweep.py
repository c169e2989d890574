r"""Sweeps of seeds x algorithms x training randomisation x env ids on Optuna (pendubot sweep).

  pendubot sweep run configs/sweep/ppo_swingup.yml                  # a worker (repeat in more shells)
  pendubot sweep run GRID --storage postgresql://user@db-host/sweeps --out /shared/sweeps
  pendubot sweep status GRID                                        # the cells' table
  pendubot sweep report GRID --report-out results/sweep_ppo_swingup # tables, plots, CSV

Every worker runs the same command: it enqueues the grid's cells once (as Optuna trials of the
study named in the grid), then pulls cells until every cell is complete. A worker killed mid-cell
loses that cell only: its heartbeat stops, the next worker fails the trial after --grace seconds
and re-queues the cell. A finished study does nothing and prints the table. The storage is SQLite
by default (--out/study.db); any SQLAlchemy URL or journal:<file> works the same way.
"""

from __future__ import annotations

import argparse

from pendubot_gym.cli import common as cli
from pendubot_gym.training.sweep.evalset import check_plant
from pendubot_gym.training.sweep.grid import load_grid
from pendubot_gym.training.sweep.storage import refuse_memory_sqlite

__all__ = ["build_parser", "parse"]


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
                     help="s without a heartbeat after which a running cell is failed and re-queued; under load "
                          "keep it at least --heartbeat + 60 (a heartbeat may wait that long for SQLite's lock)")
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
    rep.add_argument("--report-out", required=True,
                     help="folder of report.md, the CSV files and the PNGs (refused when it holds the report of "
                          "another study or one with more complete cells)")
    rep.add_argument("--resamples", type=cli.positive_int, default=10_000, help="bootstrap resamples")
    rep.add_argument("--ci", type=cli.float_above(0.0), default=0.95, help="confidence level of the intervals")
    rep.add_argument("--bootstrap-seed", type=cli.nonnegative_int, default=0, help="seed of the bootstrap")
    return p


def parse(argv: list[str]) -> argparse.Namespace:
    """The arguments, checked before the storage is opened: ``--grace`` against ``--heartbeat``,
    ``--storage`` not an in-memory SQLite database, optuna and SQLAlchemy installed (run: SB3 and
    torch too; report: matplotlib, ``--report-out`` writable); then the grid file is read and its
    fields checked (``args.loaded_grid``), its evaluation set against the plant's env
    (:func:`pendubot_gym.training.sweep.evalset.check_plant`), before the work module and its heavy
    layers load."""
    args = build_parser().parse_args(argv)
    if args.command == "run" and args.grace <= args.heartbeat:
        raise cli.UsageError(f"--grace {args.grace} must exceed --heartbeat {args.heartbeat}")
    if args.storage is not None:
        with cli.user_errors(ValueError, prefix="--storage: "):
            refuse_memory_sqlite(args.storage)
    cli.available("optuna", "for sweeps")
    cli.available("sqlalchemy", "for sweeps")
    if args.command == "run":
        cli.available("stable_baselines3", "to train")
        cli.available("torch", "to train")
    if args.command == "report":
        cli.available("matplotlib", "for the report's plots")
        cli.probe_output_dir(args.report_out, "--report-out")
    with cli.user_errors(ValueError):
        args.loaded_grid = load_grid(args.grid)
        check_plant(args.loaded_grid.evaluation, f"grid {args.grid}: evaluation")
    return args
