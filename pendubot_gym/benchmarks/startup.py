"""Start-up cost (``pendubot benchmark startup``): ``import pendubot_gym`` against ``import
gymnasium``, and the time a command takes to answer a user's mistake.

Every figure comes from a fresh interpreter (``python -c`` / ``python -m pendubot_gym``), so no
module is cached in the process; the operating system's file cache is warm after the first run,
as it is for a user's second command. Import times are measured inside the interpreter (from just
before the ``import`` statement to just after it: the interpreter's own start is the same for both
and left out); the imports alternate, so both see the same load of the machine, and the median of
the repeats counts. A mistake's time is the wall time of the whole command, interpreter included,
until it exits.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

__all__ = ["MISTAKES", "Mistake", "MistakeResult", "import_seconds", "compare_imports", "time_mistakes", "worst"]

_IMPORT = "import time; t = time.perf_counter(); import {module}; print(time.perf_counter() - t)"
_SWING_UP = "pendubot_gym/PendubotSwingUp-v0"


@dataclass(frozen=True)
class Mistake:
    """A command line with one user's mistake of the kind ``kind``, answered by exit code 2 and
    one line; ``files``: ``(name, text)`` pairs written into the command's empty folder first;
    ``early``: answered by the command's arguments module, before any heavy module loads (else by
    its work module: checks that need the env or the data read)."""

    kind: str
    argv: tuple[str, ...]
    files: tuple[tuple[str, str], ...] = ()
    early: bool = True


#: A sweep grid (the shape of configs/sweep/tiny.yml) with ``{extra}`` for one bad field.
_GRID = ("study: s\nalgos: [ppo]\nseeds: [0]\ntotal_steps: 256\n"
         "evaluation: {{plant: eom2015, episodes: 2, friction_levels: {levels}, runs_per_level: {runs}}}\n{extra}")
#: A recording in the identification's default layout: 0.2 s of 2 ms samples, hanging at rest.
_RECORDING = "time,pos1,pos2,vel1,vel2,tau_cmd1\n" + "".join(f"{0.002 * i:.3f},0,0,0,0,0\n" for i in range(100))
#: A trajectory in RealAIGym's layout with torques no float can score.
_HUGE_TRAJECTORY = ("time,pos_meas1,pos_meas2,vel_meas1,vel_meas2,tau_con1,tau_con2\n"
                    + "".join(f"{0.002 * i:.3f},0,0,0,0,1e200,0\n" for i in range(100)))


def _grid(levels: str = "[0.0, 1.0]", runs: int = 2, extra: str = "") -> tuple[tuple[str, str], ...]:
    return (("grid.yml", _GRID.format(levels=levels, runs=runs, extra=extra)),)


#: The mistakes timed: one of each kind for the commands that do long work.
MISTAKES: tuple[Mistake, ...] = (
    Mistake("bad option value", ("compare", "--episodes", "0")),
    Mistake("bad option value", ("rollout", "--seconds", "-1")),
    Mistake("bad option value", ("identify", "data.csv", "--cutoff", "x")),
    Mistake("unknown algo", ("train", "--algo", "nope", "--env", _SWING_UP)),
    Mistake("unknown command", ("evalute", "reference")),
    Mistake("missing model path", ("evaluate", "models/no_such_model", "--env", _SWING_UP)),
    Mistake("missing model path", ("realaigym", "benchmark", "no_such_model")),
    Mistake("missing model path", ("compare", "--protocol", "realaigym-v2", "--policies", "no_such_model")),
    Mistake("missing model path", ("realaigym-residual", "--out", "out", "--base", "no_such_controller")),
    Mistake("missing recording", ("identify", "no_such_recording.csv")),
    Mistake("bad env kwargs", ("evaluate", "reference", "--env", _SWING_UP, "--env-kwargs", "{delay: -2}"),
            early=False),
    Mistake("bad env kwargs", ("train", "--algo", "ppo", "--env", _SWING_UP, "--env-kwargs", "{torque_limit: -1}"),
            early=False),
    Mistake("bad output path", ("train", "--algo", "ppo", "--env", _SWING_UP, "--out", "/proc/x")),
    Mistake("bad output path", ("reproduce-paper", "--out", "/proc/x")),
    Mistake("bad output path", ("compare", "--out", "/proc/x")),
    Mistake("bad storage", ("sweep", "run", "grid.yml", "--storage", "sqlite://"), _grid()),
    Mistake("bad storage", ("sweep", "status", "grid.yml", "--storage", "sqlite://"), _grid()),
    Mistake("missing grid", ("sweep", "run", "no_such_grid.yml")),
    Mistake("bad grid", ("sweep", "run", "grid.yml"), _grid(extra="1: x\nzz: y\n")),
    Mistake("bad grid", ("sweep", "run", "grid.yml"), _grid(levels="[1.0e+9]"), early=False),
    Mistake("bad grid", ("sweep", "run", "grid.yml"), _grid(runs=10_000_000)),
    Mistake("bad option value", ("identify", "data.csv", "--refine-horizon", "inf"), (("data.csv", _RECORDING),)),
    Mistake("bad option value", ("identify", "data.csv", "--eval-stride", "inf"), (("data.csv", _RECORDING),)),
    Mistake("bad output path", ("identify", "data.csv", "--out", "/proc/x"), (("data.csv", _RECORDING),)),
    Mistake("bad prior", ("identify", "data.csv", "--prior", "prior.yaml"),
            (("data.csv", _RECORDING), ("prior.yaml", "m1: [unclosed\n")), early=False),
    Mistake("missing recording", ("realaigym", "score", "no_such_run.csv")),
    Mistake("unscorable input", ("realaigym", "score", "huge.csv", "--json", "scores.json"),
            (("huge.csv", _HUGE_TRAJECTORY),), early=False),
)


@dataclass(frozen=True)
class MistakeResult:
    """How a command answered a :class:`Mistake`: exit code, wall seconds, stderr."""

    mistake: Mistake
    code: int
    seconds: float
    stderr: str

    @property
    def one_line(self) -> bool:
        """Exit code 2 and exactly one line on stderr, no traceback."""
        return self.code == 2 and self.stderr.count("\n") == 1 and "Traceback" not in self.stderr


def import_seconds(module: str, python: str = sys.executable) -> float:
    """Seconds ``import module`` takes in a fresh interpreter."""
    out = subprocess.run([python, "-c", _IMPORT.format(module=module)], capture_output=True, text=True, check=True)
    return float(out.stdout.strip())


def compare_imports(modules: Sequence[str] = ("gymnasium", "pendubot_gym"), repeats: int = 7,
                    python: str = sys.executable) -> dict[str, list[float]]:
    """``{module: seconds of each repeat}``, the modules imported in turn in each repeat (one
    untimed round first: the file cache)."""
    for module in modules:
        import_seconds(module, python)
    times: dict[str, list[float]] = {m: [] for m in modules}
    for _ in range(repeats):
        for module in modules:
            times[module].append(import_seconds(module, python))
    return times


def median(values: Sequence[float]) -> float:
    """The median of ``values``."""
    return statistics.median(values)


def time_mistakes(mistakes: Sequence[Mistake] = MISTAKES, python: str = sys.executable, timeout: float = 120.0
                  ) -> list[MistakeResult]:
    """Run each mistake as ``python -m pendubot_gym ARGS`` in an empty temporary folder of its own
    (its ``files`` written there first); a command still running after ``timeout`` s is stopped
    and counted with exit code -1."""
    results = []
    env = {**os.environ, "PENDUBOT_DEBUG": ""}
    for mistake in mistakes:
        with tempfile.TemporaryDirectory() as folder:
            for name, text in mistake.files:
                Path(folder, name).write_text(text)
            t0 = time.perf_counter()
            try:
                out = subprocess.run([python, "-m", "pendubot_gym", *mistake.argv], capture_output=True, text=True,
                                     cwd=folder, env=env, timeout=timeout)
                code, stderr = out.returncode, out.stderr
            except subprocess.TimeoutExpired:
                code, stderr = -1, f"no answer within {timeout:g} s\n"
            results.append(MistakeResult(mistake, code, time.perf_counter() - t0, stderr))
    return results


def worst(results: Sequence[MistakeResult]) -> MistakeResult:
    """The slowest answer of ``results`` (non-empty)."""
    return max(results, key=lambda r: r.seconds)
