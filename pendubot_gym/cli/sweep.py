"""``pendubot sweep``'s work: the grid checked (every cell's ``pendubot train`` command), the study
opened on its storage, then a worker's cells run (:mod:`pendubot_gym.training.sweep.worker`), the
cells' table or the report (:mod:`pendubot_gym.reporting.sweep`). Its arguments and their checks:
:mod:`pendubot_gym.cli.args.sweep`."""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pendubot_gym.cli import common as cli
from pendubot_gym.cli import train as train_cli
from pendubot_gym.cli.args import sweep as command_args
from pendubot_gym.reporting.sweep import sweep_table, write_report
from pendubot_gym.training import zoo
from pendubot_gym.training.sweep import worker as wk
from pendubot_gym.training.sweep.grid import Cell, Grid
from pendubot_gym.training.sweep.storage import describe_url, make_storage, storage_exists, supports_heartbeat
from pendubot_gym.training.train import TrainOptions, prepare

__all__ = ["cell_options", "check_grid", "check_report_out", "main", "run"]


def cell_options(grid: Grid) -> Callable[[Cell, Path], TrainOptions]:
    """The sweep worker's ``options``: a cell's :class:`pendubot_gym.training.train.TrainOptions`
    from its ``pendubot train`` command line (:meth:`Grid.train_argv`), that command recorded."""

    def options(cell: Cell, folder: Path) -> TrainOptions:
        argv = grid.train_argv(cell, folder)
        return train_cli.parse_options(argv, command=["pendubot", "train", *argv])

    return options


def check_grid(grid: Grid) -> None:
    """Every cell's ``pendubot train`` command is accepted by its own checks (algo, env id, config
    entry, hyperparameters, env kwargs), else a :class:`pendubot_gym.cli.common.UsageError`."""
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
           check: bool = False, create: bool = True):
    """The grid (read by the arguments module, its evaluation set checked against the plant's env
    there too, and by :func:`check_grid` with ``check``), the artefact folder, the storage URL and the storage,
    in that order: a bad grid is refused before the database is touched. Without ``create`` (the
    read-only commands) nothing is created: the storage is None when it is not there yet."""
    grid = args.loaded_grid
    if check:
        check_grid(grid)
    out = Path(args.out or f"runs/sweeps/{grid.study}")
    url = args.storage or f"sqlite:///{out / 'study.db'}"
    if not create and not storage_exists(url):
        return grid, out, url, None
    if url.startswith("sqlite:///") and args.storage is None:
        cli.output_dir(out)
    with cli.user_errors(ValueError, prefix="--storage: "):
        storage = make_storage(url, heartbeat=heartbeat, grace=grace, max_retry=max_retry)
    return grid, out, url, storage


_REPORT_HEAD = re.compile(r"# Sweep `([^`]*)`\s+(\d+) of (\d+) cells complete")


def check_report_out(folder: Path, study: str, complete: int, cells: int) -> None:
    """Refuse a report that would replace a better one: none when no cell is complete, none over
    the ``report.md`` of another study (or a file that is no sweep report), none over a report of
    the same study with more complete cells (a shipped report is not lost to a fresh checkout's
    empty study). :class:`pendubot_gym.cli.common.UsageError` naming the folder."""
    if complete == 0:
        raise cli.UsageError(f"sweep {study}: no cell is complete (0 of {cells}), nothing to report; "
                             "run `pendubot sweep run GRID` first")
    existing = folder / "report.md"
    if not existing.exists():
        return
    head = _REPORT_HEAD.match(existing.read_text(errors="replace"))
    if head is None:
        raise cli.UsageError(f"--report-out {folder} holds a report.md that is not a sweep report; give another folder")
    if head[1] != study:
        raise cli.UsageError(f"--report-out {folder} holds the report of sweep {head[1]}, not {study}; "
                             "give another folder")
    if int(head[2]) > complete:
        raise cli.UsageError(f"--report-out {folder} holds a report of {head[2]} of {head[3]} complete cells, this "
                             f"study has {complete}; give another folder")


def print_table(rows: list[dict[str, Any]]) -> None:
    print(sweep_table(rows))


def run(args: argparse.Namespace, argv: list[str]) -> dict[str, Any]:
    """``run``, ``status`` or ``report`` on checked ``args`` (:func:`pendubot_gym.cli.args.sweep.parse`)."""
    if args.command == "run":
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
    grid, out, url, storage = _setup(args, create=False)
    with cli.user_errors(ValueError):
        study = None if storage is None else wk.find_study(storage, grid)
    rows = wk.cell_status(study, grid)
    if args.command == "status":
        if study is None:
            print(f"sweep {grid.study}: no study on {describe_url(url)} yet (`pendubot sweep run` creates it)")
        print_table(rows)
        return {"rows": rows}
    report_out = Path(args.report_out)
    check_report_out(report_out, grid.study, sum(r["state"] == "done" for r in rows), len(rows))
    cli.output_dir(report_out, "--report-out")
    path = write_report(study, grid, report_out, resamples=args.resamples, level=args.ci, seed=args.bootstrap_seed,
                        storage=describe_url(url))
    print(f"wrote {path}")
    return {"rows": rows, "report": str(path)}


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """``pendubot sweep ARGV`` (default: ``sys.argv[1:]``): parse and check, then run."""
    argv = sys.argv[1:] if argv is None else list(argv)
    return run(command_args.parse(argv), argv)
