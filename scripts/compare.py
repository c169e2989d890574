"""Compare the project's policies under one protocol and write the report.

    python scripts/compare.py --out results/compare            # defaults: all policies, eom2015
    python scripts/compare.py --plant dfki_c1 --out results/compare_dfki
    python scripts/compare.py --quick --out /tmp/cmp          # a tiny budget (tests)

A thin entry point: the command is ``pendubot_gym.cli.compare`` (also installed as
``pendubot-compare``); the protocol ``pendubot_gym.benchmarks.comparison``; the report
``pendubot_gym.reporting.comparison``. ``--help`` lists the options.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from pendubot_gym.cli import common as cli  # noqa: E402
from pendubot_gym.cli.compare import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(cli.run(main, prog="compare.py"))
