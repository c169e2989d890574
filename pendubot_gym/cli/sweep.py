r"""Sweeps of seeds x algorithms x training randomisation x env ids on Optuna (scripts/sweep.py,
console script pendubot-sweep).

  python scripts/sweep.py run configs/sweep/ppo_swingup.yml                  # a worker (repeat in more shells)
  python scripts/sweep.py run GRID --storage postgresql://user@db-host/sweeps --out /shared/sweeps
  python scripts/sweep.py status GRID                                        # the cells' table
  python scripts/sweep.py report GRID --report-out reports/sweep_ppo_swingup # tables, plots, CSV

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
from pendubot_gym.reporting.sweep import sweep_table, write_report
from pendubot_gym.training.sweep import worker as wk
from pendubot_gym.training.sweep.grid import load_grid
from pendubot_gym.training.sweep.storage import describe_url, make_storage, supports_heartbeat
from pendubot_gym.training.sweep.worker import train_module

__all__ = ["main", "build_parser", "console"]


def build_parser() -> argparse.ArgumentParser:
    p = cli.ArgumentParser(prog="sweep.py", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True, metavar="{run,status,report}")

    def common(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("grid", help="grid YAML file (configs/sweep/*.yml)")
        sp.add_argument("--storage", default=None,
                        help="Optuna storage: an SQLAlchemy URL (sqlite:///f.db, postgresql://user@host:port/db) "
                             "or journal:<file> (default: sqlite:///<out>/study.db)")
        sp.add_argument("--out", default=None,
                        help="artefact folder, one sub-folder per cell (default: runs/sweeps/<study>)")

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


def check_grid(grid: Any) -> None:
    """Every cell's train.py command is accepted by train.py's own checks (algo, env id, config
    entry, hyperparameters, env kwargs), else a :class:`pendubot_gym.cli.common.UsageError`."""

    train = train_module()
    for algo in grid.algos:
        if algo not in train.ALGOS:
            raise cli.UsageError(f"grid: unknown algorithm {algo!r}; train.py's are {', '.join(train.ALGOS)}")
    for env in grid.envs:
        try:
            cli.env_id(env)
        except argparse.ArgumentTypeError as exc:
            raise cli.UsageError(f"grid: envs: {exc}") from None
    for name, path in grid.configs.items():
        if not Path(path).is_file():
            raise cli.UsageError(f"grid: configs.{name}: no file {path}")
    seen = set()
    with tempfile.TemporaryDirectory() as tmp:
        for cell in grid.cells():
            if (cell.algo, cell.env, cell.train) in seen:
                continue
            seen.add((cell.algo, cell.env, cell.train))
            parser = train.build_parser()

            def refuse(message: str, cell: Any = cell) -> None:
                raise cli.UsageError(f"grid: train.py refuses the command of cell {cell.key()}: "
                                     f"{cli.one_line(message)}")

            parser.error = refuse  # type: ignore[method-assign]
            args = parser.parse_args(grid.train_argv(cell, Path(tmp) / cell.key()))
            try:
                train._prepare(args)
            except cli.UsageError as exc:
                raise cli.UsageError(f"grid: cell {cell.key()}: {exc}") from None


def _setup(args: argparse.Namespace, heartbeat: int = 30, grace: int = 120, max_retry: int | None = 3,
           check: bool = False):
    """The grid (checked by :func:`check_grid` with ``check``), the artefact folder, the storage URL
    and the storage, in that order: a bad grid is refused before the database is touched."""

    cli.require("optuna", "for sweeps")
    cli.require("sqlalchemy", "for sweeps")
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

    print(sweep_table(rows))


def main(argv: list[str] | None = None) -> dict[str, Any]:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)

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
        result = wk.run_worker(study, grid, out, poll=args.poll, max_cells=args.max_cells,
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

    cli.require("matplotlib", "for the report's plots")
    report_out = cli.output_dir(args.report_out, "--report-out")
    path = write_report(study, grid, report_out, resamples=args.resamples, level=args.ci, seed=args.bootstrap_seed,
                        storage=describe_url(url))
    print(f"wrote {path}")
    return {"rows": rows, "report": str(path)}


def single_threaded() -> None:
    """One CPU thread per worker (run more workers for more cores): OpenMP (torch's libgomp, read
    when torch loads it) and numba. On shared cores a second thread makes things far slower, not
    faster: torch's and numba's parallel regions wait for a descheduled thread at every barrier
    (PPO on the swing-up, 2 cores busy with 4 trainings: 350 env steps/s with the default
    threads, 4,800 with one)."""
    import os

    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")  # read when numba is first imported
    if "numba" in sys.modules:
        import numba

        numba.set_num_threads(1)


def console() -> int:
    """Entry point of the ``pendubot-sweep`` console script."""
    single_threaded()
    return cli.run(main, prog="sweep.py")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(console())
