"""``python scripts/benchmark_startup.py ARGS`` runs ``pendubot benchmark startup ARGS``
(pendubot_gym.cli.benchmark; --help lists the options)."""

import sys

from pendubot_gym.cli.main import script

if __name__ == "__main__":
    sys.exit(script("benchmark", "startup"))
