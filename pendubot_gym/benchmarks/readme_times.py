"""The wall time of each command the README and docs/ give a time for, as a new user's first run
sees it: every command in a fresh interpreter with an empty numba cache (``NUMBA_CACHE_DIR`` a
new temporary folder, so the simulator compiles as on a fresh install), its outputs in a
temporary folder, the shipped models found through ``PENDUBOT_MODELS``; one line per command
with the 1-minute load average before and after it.

    python -m pendubot_gym.benchmarks.readme_times                    # every command, in order
    python -m pendubot_gym.benchmarks.readme_times --only evaluate rollout
    python -m pendubot_gym.benchmarks.readme_times --list              # the commands it runs

The figures are single runs: on a machine shared with other work they are upper bounds (the load
averages say how busy it was). The training of the README's table is not run (1.5M steps): its
time is the ``wall_time_s`` its shipped model's ``record.json`` records, printed as such.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

__all__ = ["COMMANDS", "ReadmeCommand", "main", "time_command"]

_ROOT = Path(__file__).resolve().parents[2]
_SWING_UP = "pendubot_gym/PendubotSwingUp-v0"
_SB3_BLOCK = """
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecNormalize
from pendubot_gym.envs.sb3 import make_sb3_vec_env

env = VecNormalize(make_sb3_vec_env("pendubot_gym/PendubotSwingUp-v0", n_envs=16, seed=0))
model = PPO("MlpPolicy", env, n_steps=128, batch_size=512, device="cpu").learn(4_096)
"""


@dataclass(frozen=True)
class ReadmeCommand:
    """A command as a user types it (``words`` after ``pendubot``; ``{out}``: a fresh folder),
    where its time is stated, and a short name for ``--only``."""

    name: str
    words: tuple[str, ...]
    stated_in: str


#: The commands, in the order the README and docs/ give them.
COMMANDS = (
    ReadmeCommand("compare", ("compare", "--out", "{out}/compare"), "README.md (first command, Main commands)"),
    ReadmeCommand("evaluate", ("evaluate", "models/ppo_PendubotSwingUp-v0", "--env", _SWING_UP, "--episodes", "100"),
                  "README.md (Main commands)"),
    ReadmeCommand("reproduce-paper", ("reproduce-paper", "--out", "{out}/paper"), "README.md (Main commands)"),
    ReadmeCommand("elbow-friction", ("elbow-friction", "--out", "{out}/elbow"), "README.md (Main commands)"),
    ReadmeCommand("realaigym-benchmark", ("realaigym", "benchmark", "reference", "--json", "{out}/rg.json"),
                  "README.md (Main commands)"),
    ReadmeCommand("compare-realaigym", ("compare", "--protocol", "realaigym-v2", "--out", "{out}/realaigym"),
                  "docs/realaigym.md"),
    ReadmeCommand("identify-excerpt", ("identify", "tests/data/dfki_c1_excerpt/20230629-143601_rows1500-2099.csv",
                                       "--compare", "dfki_c1_model_1.0", "--out", "{out}/sysid"),
                  "docs/identification.md"),
    ReadmeCommand("rollout", ("rollout", "--out", "{out}/rollout.png"), "README.md (Main commands)"),
    ReadmeCommand("sb3-snippet", ("-c", _SB3_BLOCK), "docs/env.md (the SB3 adapter's example)"),
)


def _load() -> str:
    try:
        return f"{os.getloadavg()[0]:.1f}"
    except (AttributeError, OSError):
        return "n/a"


def time_command(command: ReadmeCommand, timeout: float) -> dict[str, object]:
    """Run ``command`` once from the checkout with a cold numba cache; its wall time (s), exit
    code and the load averages before and after it (``timeout`` s at most: then ``rc`` None)."""
    with tempfile.TemporaryDirectory(prefix="readme-times-") as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "numba-cache"),
                   PENDUBOT_MODELS=str(_ROOT / "models"), SDL_VIDEODRIVER="dummy", MPLBACKEND="Agg")
        words = [w.replace("{out}", tmp) for w in command.words]
        argv = [sys.executable, *words] if words[0] == "-c" else [sys.executable, "-m", "pendubot_gym", *words]
        before, t0 = _load(), time.perf_counter()
        try:
            rc: int | None = subprocess.run(argv, cwd=_ROOT, env=env, capture_output=True, text=True,
                                            timeout=timeout).returncode
        except subprocess.TimeoutExpired:
            rc = None
        return {"name": command.name, "seconds": round(time.perf_counter() - t0, 1), "rc": rc,
                "load_before": before, "load_after": _load(), "stated_in": command.stated_in}


def _training_record() -> str:
    record = _ROOT / "models" / "ppo_PendubotSwingUp-v0" / "record.json"
    try:
        seconds = json.loads(record.read_text())["wall_time_s"]
    except (OSError, KeyError, ValueError):
        return "train: no record.json to read"
    return f"train (not run): the shipped PPO's record.json gives {seconds / 60:.1f} min for its training"


def main(argv: list[str] | None = None) -> int:
    """Time the commands and print the table (one row per command as it ends)."""
    parser = argparse.ArgumentParser(prog="python -m pendubot_gym.benchmarks.readme_times", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", nargs="+", metavar="NAME", choices=[c.name for c in COMMANDS], default=None,
                        help="run only these commands, in this order (default: all of them)")
    parser.add_argument("--timeout", type=float, default=3600.0, help="seconds per command (default: 3600)")
    parser.add_argument("--list", action="store_true", help="print the commands and exit (default: run them)")
    args = parser.parse_args(argv)
    by_name = {c.name: c for c in COMMANDS}
    chosen = list(COMMANDS) if args.only is None else [by_name[name] for name in args.only]  # in the order given
    if args.list:
        for c in chosen:
            print(f"{c.name:20s} pendubot {' '.join(c.words) if c.words[0] != '-c' else '(python block)'}")
        return 0
    print(f"{os.cpu_count()} logical cores; each command with a cold numba cache", flush=True)
    print("| command | seconds | exit | load before / after | stated in |", flush=True)
    print("|---|---|---|---|---|", flush=True)
    for c in chosen:
        r = time_command(c, args.timeout)
        rc = "timeout" if r["rc"] is None else r["rc"]
        print(f"| {c.name} | {r['seconds']} | {rc} | {r['load_before']} / {r['load_after']} | {c.stated_in} |",
              flush=True)
    print(_training_record(), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
