"""The ``pendubot`` command and its subcommands (:data:`COMMANDS`).

    pendubot --help                     # the commands
    pendubot <command> --help           # a command's options and their defaults
    pendubot compare --quick --out /tmp/cmp

A command is two modules, both named after it in :data:`COMMANDS` (``compare``):

* its arguments, :mod:`pendubot_gym.cli.args.compare`: the parser and every check that needs no
  heavy layer (``parse(argv)`` returns the arguments parsed and checked); it imports nothing that
  takes seconds (no scipy, numba, python-control, matplotlib, torch);
* its work, :mod:`pendubot_gym.cli.compare`: imports the layers it runs at its top and runs the
  command on the checked arguments (``run(args, argv)``: the checks that need those layers first,
  then the work and what it prints).

:func:`run_command` imports the first by name, parses and checks, and only then imports the
second by name: a mistake in the arguments is answered in one line before the layers below load.
This dispatch by name is the one place of the command lines that imports a project module inside a
function.
``scripts/<name>.py`` run the same commands through :func:`script`.
"""

from __future__ import annotations

import difflib
import importlib
import os
import sys
from collections.abc import Sequence
from importlib.metadata import version
from pathlib import Path
from typing import Any, NamedTuple

from pendubot_gym.cli import common as cli

__all__ = ["ARGS_PACKAGE", "COMMANDS", "WORK_PACKAGE", "Command", "main", "run_command", "script", "compare_alias",
           "sweep_alias"]


#: The package of the commands' argument modules (``parse(argv)``) and of their work modules (``run(args, argv)``).
ARGS_PACKAGE = "pendubot_gym.cli.args"
WORK_PACKAGE = "pendubot_gym.cli"


class Command(NamedTuple):
    """A subcommand: the name of its two modules (its arguments in :data:`ARGS_PACKAGE`, its work
    in :data:`WORK_PACKAGE`), one line of help, and environment variables set (unless already
    set) before either loads."""

    module: str
    summary: str
    environment: tuple[tuple[str, str], ...] = ()


#: One CPU thread per sweep worker (run more workers for more cores), set before numba and torch
#: load: OpenMP (torch's libgomp) and numba. On shared cores a second thread makes things far
#: slower, not faster: torch's and numba's parallel regions wait for a descheduled thread at every
#: barrier (PPO on the swing-up, 2 cores busy with 4 trainings: 350 env steps/s with the default
#: threads, 4,800 with one).
_ONE_THREAD = (("OMP_NUM_THREADS", "1"), ("NUMBA_NUM_THREADS", "1"))

#: The subcommands, in the order ``pendubot --help`` lists them.
COMMANDS: dict[str, Command] = {
    "compare": Command("compare", "compare the policies under one protocol; write report.md, tables and plots"),
    "evaluate": Command("evaluate", "one policy over N seeded episodes of an env: success rate, return, times"),
    "train": Command("train", "train an SB3 learner from an RL Zoo config; write the model and record.json"),
    "sweep": Command("sweep", "seeds x algorithms x settings on Optuna: run workers, status, report",
                     _ONE_THREAD),
    "identify": Command("identify", "identify a rig from recordings: a model file and a report"),
    "rollout": Command("rollout", "one episode of a policy: what happened, and a picture of it"),
    "reproduce-paper": Command("reproduce_paper", "the paper's section V on the env: figures, results.json"),
    "elbow-friction": Command("elbow_friction", "friction on the passive joint: the study, results.json, figures"),
    "realaigym": Command("realaigym", "RealAIGym's pendubot protocols: score their CSVs, benchmark a policy"),
    "realaigym-optimize": Command("realaigym_optimize", "optimise a swing-up for RealAIGym's leaderboard, "
                                  "ship it as a controller"),
    "realaigym-residual": Command("realaigym_residual", "train a PPO residual on a RealAIGym controller"),
    "run-rig": Command("run_rig", "run a policy on a rig in real time (CAN bus or the software rig), with safety"),
    "benchmark": Command("benchmark", "speed: the envs' steps per second (env), start-up and CLI errors (startup)"),
}


def _usage() -> str:
    width = max(map(len, COMMANDS))
    rows = "\n".join(f"  {name:{width}s}  {c.summary}" for name, c in COMMANDS.items())
    return (f"usage: pendubot <command> [options]   (pendubot <command> --help: its options)\n\n"
            f"The pendubot-gym commands:\n{rows}\n")


def run_command(name: str, argv: Sequence[str], prog: str, invocation: Sequence[str]) -> int:
    """Run the subcommand ``name`` with ``argv`` (``prog`` names it in error lines; ``invocation``
    is the command as typed, for the records it writes)."""
    command = COMMANDS[name]
    for key, value in command.environment:
        os.environ.setdefault(key, value)
    arguments = importlib.import_module(f"{ARGS_PACKAGE}.{command.module}")

    def main(words: list[str]) -> Any:
        args = arguments.parse(words)  # a mistake: UsageError (or argparse's exit 2) before the work loads
        work = importlib.import_module(f"{WORK_PACKAGE}.{command.module}")
        return work.run(args, words)

    return cli.run(main, list(argv), prog=prog, invocation=invocation)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pendubot`` console script."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage(), end="")
        return 0 if argv else 2
    if argv[0] == "--version":
        print(f"pendubot-gym {version('pendubot-gym')}")
        return 0
    name = argv[0]
    if name not in COMMANDS:
        close = difflib.get_close_matches(name, COMMANDS, n=1)
        hint = f"did you mean {close[0]}? " if close else ""
        print(f"pendubot: error: unknown command {name!r}; {hint}the commands are {', '.join(COMMANDS)} "
              "(see pendubot --help)", file=sys.stderr)
        return 2
    return run_command(name, argv[1:], prog=f"pendubot {name}", invocation=("pendubot", name))


def script(name: str, *words: str) -> int:
    """``python scripts/<file>.py ARGS``: the subcommand ``name`` with ``words`` and ARGS (e.g.
    ``script("benchmark", "env")``), named by the script in its error lines and records."""
    file = Path(sys.argv[0]).name
    return run_command(name, [*words, *sys.argv[1:]], prog=file, invocation=("python", f"scripts/{file}"))


def compare_alias() -> int:
    """Entry point of the ``pendubot-compare`` console script (``pendubot compare``)."""
    return run_command("compare", sys.argv[1:], prog="pendubot-compare", invocation=("pendubot-compare",))


def sweep_alias() -> int:
    """Entry point of the ``pendubot-sweep`` console script (``pendubot sweep``)."""
    return run_command("sweep", sys.argv[1:], prog="pendubot-sweep", invocation=("pendubot-sweep",))
