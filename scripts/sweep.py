"""Sweeps on Optuna: ``python scripts/sweep.py {run,status,report} GRID ...`` (see --help);
the code is pendubot_gym/training/sweep and pendubot_gym/cli/sweep.py (console script pendubot-sweep)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

# one thread per worker, set before numba and torch load (see pendubot_gym.cli.sweep.single_threaded)
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from pendubot_gym.cli.sweep import console  # noqa: E402

if __name__ == "__main__":
    sys.exit(console())
