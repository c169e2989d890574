"""``python scripts/benchmark_env.py ARGS`` runs ``pendubot benchmark env ARGS`` (pendubot_gym.cli.benchmark;
--help lists the options)."""

import sys

from pendubot_gym.cli.main import script

if __name__ == "__main__":
    sys.exit(script("benchmark", "env"))
